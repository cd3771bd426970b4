"""A fresh workspace starts the rig: the Rig panel's choices and Construct's limits, over
the studio's WebSocket protocol."""
from __future__ import annotations

import json
import time
import tomllib

import numpy as np
import pytest
from websockets.sync.client import connect

from studio_support import start_studio
from faces_base.errors import UserError
from repo import ROOT


def open_page(server):
    """A page's WebSocket past its welcome, mesh and first frame; and the welcome."""
    ws = connect(f"ws://127.0.0.1:{server.port}/ws", additional_headers={"Origin": f"http://127.0.0.1:{server.port}"},
                 max_size=None).__enter__()
    welcome = json.loads(ws.recv(timeout=10))
    ws.recv(timeout=10)
    ws.recv(timeout=10)
    return ws, welcome


def ask(ws, timeout=20, **msg):
    """Send one message; its ok or error reply."""
    ws.send(json.dumps(msg))
    deadline = time.monotonic() + timeout
    while True:
        data = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(data, str) and json.loads(data)["type"] in ("ok", "error"):
            return json.loads(data)


def wait_for(server, ws, check, timeout=60):
    """Wait until check(rig status) holds, reading what the page is sent meanwhile; the last status."""
    deadline = time.monotonic() + timeout
    while True:
        status = server.call(server.server.studio.rig_status) or {}
        if check(status) or time.monotonic() > deadline:
            return status
        until = time.monotonic() + 0.1
        try:
            while time.monotonic() < until:
                ws.recv(timeout=0.05)
        except TimeoutError:
            pass


def stop_rig(ws, server, timeout=60):
    """Stop the rig from the page, then wait until it has really ended (a show still
    starting has no status yet: the studio's own `running` is what says it is over)."""
    assert ask(ws, action="rig_stop")["type"] == "ok"
    deadline = time.monotonic() + timeout
    while server.call(lambda: server.server.studio.live.running) and time.monotonic() < deadline:
        wait_for(server, ws, lambda s: False, timeout=0.2)
    assert not server.call(lambda: server.server.studio.live.running), "the rig did not stop"


@pytest.fixture
def fresh(tmp_path):
    server = start_studio(tmp_path)
    ws, welcome = open_page(server)
    pages = [ws]
    yield server, ws, welcome, tmp_path
    if server.call(lambda: server.server.studio.live.running):
        ws, _ = open_page(server)          # the test may have closed its page
        pages.append(ws)
        stop_rig(ws, server)
    for page in pages:
        page.close()
    server.close()


def test_a_fresh_workspace_is_offered_the_page_the_shipped_mappings_and_simulated_devices(fresh):
    server, ws, welcome, root = fresh
    offers = {o["id"]: o for o in welcome["layout"]["rig_starts"]}
    assert welcome["layout"]["rig_starts"][0]["id"] == "page"          # nothing of its own yet: the page first
    for name in ("demo", "midi_faders", "mackie", "livelink", "summagraphics", "spacenavigator"):
        assert offers[f"shipped:{name}"]["file"] == f"{name}.toml"
    assert "shipped:arkit_to_facs" not in offers                         # a table, not a mapping
    for name in ("midi_faders", "mackie", "livelink", "summagraphics", "spacenavigator", "sliderbox"):
        assert offers[f"simulated:{name}"]["group"] == "simulated devices"
    reply = ask(ws, action="rig_start", mapping="rig.toml")
    assert reply["type"] == "error" and "rig.toml: no such mapping file" in reply["message"]
    assert "choose one to start from" in reply["message"]
    reply = ask(ws, action="rig_start", start_from="shipped:nowhere")
    assert reply["type"] == "error" and "shipped:demo" in reply["message"]
    assert not list(root.glob("*.toml"))


def test_record_from_nothing_takes_the_pages_own_sliders(fresh):
    server, ws, _, root = fresh
    reply = ask(ws, action="rig_start", start_from="page", port=server.port, record=True)
    assert reply == {"type": "ok", "action": "rig_start", "seq": None, "mapping": "page.toml", "take": "take1"}
    mapping = tomllib.loads((root / "page.toml").read_text())
    assert mapping["devices"]["page"] == f"studio://127.0.0.1:{server.port}"
    shipped = tomllib.loads((ROOT / "configs" / "studio" / "page.toml").read_text())
    assert mapping["control"] == shipped["control"]                     # the page's mapping, as shipped
    status = wait_for(server, ws, lambda s: s.get("devices") and s["devices"][0]["connected"]
                      and s.get("frames", 0) > 3)
    assert status["running"] and status["take"] == "take1", status
    assert ask(ws, action="set", name="AU12", value=0.8)["type"] == "ok"
    status = wait_for(server, ws, lambda s: s.get("values", {}).get("AU12") == pytest.approx(0.8), timeout=30)
    assert status["values"]["AU12"] == pytest.approx(0.8)
    stop_rig(ws, server)
    assert server.call(server.server.studio.live.takes)[0] == {"name": "take1", "script": "take1/take.scr"}
    assert ask(ws, action="script_open", path="take1/take.scr")["type"] == "ok"
    seq = server.call(lambda: server.server.studio.scripts.sequence)
    assert max(seq.state(t).intensities.get("AU12", 0.0) for t in range(seq.first_frame, seq.last_frame + 1)) \
        == pytest.approx(0.8, abs=0.02)
    # the next take is the next free name; the page's mapping, edited, follows the studio's address
    text = (root / "page.toml").read_text().replace(f"127.0.0.1:{server.port}", "127.0.0.1:1") + "# mine\n"
    (root / "page.toml").write_text(text)
    reply = ask(ws, action="rig_start", start_from="page", port=server.port, record=True)
    assert reply["take"] == "take2"
    written = (root / "page.toml").read_text()
    assert f"studio://127.0.0.1:{server.port}" in written and "# mine" in written
    stop_rig(ws, server)


def test_a_shipped_mapping_is_copied_into_the_workspace_and_starts(fresh):
    server, ws, _, root = fresh
    reply = ask(ws, action="rig_start", start_from="shipped:demo")
    assert reply["type"] == "ok" and reply["mapping"] == "demo.toml" and reply["take"] is None
    assert (root / "demo.toml").read_text() == (ROOT / "configs" / "demo.toml").read_text()
    status = wait_for(server, ws, lambda s: len(s.get("devices") or []) == 4 and s.get("frames", 0) > 3)
    assert status["running"] and all(d["connected"] for d in status["devices"]), status
    stop_rig(ws, server)
    (root / "demo.toml").write_text((root / "demo.toml").read_text().replace("fps = 60", "fps = 30"))
    assert ask(ws, action="rig_start", start_from="shipped:demo")["mapping"] == "demo.toml"
    assert "fps = 30" in (root / "demo.toml").read_text()               # the workspace's copy is kept
    stop_rig(ws, server)
    ws.close()
    ws, welcome = open_page(server)                                    # and offered first next time
    assert welcome["layout"]["rig_starts"][0] == {"id": "workspace:demo.toml", "group": "in the workspace",
                                                  "label": "demo.toml: Built-in demo rig (simulated devices)",
                                                  "file": "demo.toml"}


def test_a_simulated_device_starts_from_its_mapping(fresh):
    server, ws, _, root = fresh
    reply = ask(ws, action="rig_start", start_from="simulated:midi_faders", record=True)
    assert reply["mapping"] == "midi_faders_simulated.toml" and reply["take"] == "take1"
    mapping = tomllib.loads((root / "midi_faders_simulated.toml").read_text())
    assert mapping["devices"]["faders"].startswith("sim+midi://?scenario=sim/scenarios/midi_sliders.scn")
    status = wait_for(server, ws, lambda s: s.get("devices") and s["devices"][0]["events"] > 0)
    assert status["devices"][0]["connected"] and status["devices"][0]["events"] > 0, status
    stop_rig(ws, server)


def test_construct_outside_a_bar_is_refused_over_the_wire_and_the_studio_goes_on(fresh):
    server, ws, welcome, root = fresh
    studio = server.server.studio
    assert welcome["layout"]["bars"]["limits"]["scale"] == {"min": 0.7, "max": 1.3, "rest": 1.0}
    before = server.call(lambda: studio.head.positions.copy())
    reply = ask(ws, action="construct", step={"bone": "mandible", "scale": 10})
    assert reply["type"] == "error"
    assert reply["message"] == "construct: bone scale = 10 is out of range [0.7, 1.3]"
    assert ask(ws, action="recipe_save", path="r.toml")["message"] == "no Construct or Modify steps to save yet"
    np.testing.assert_array_equal(server.call(lambda: studio.head.positions.copy()), before)
    assert ask(ws, action="construct", step={"bone": "mandible", "scale": 1.2})["type"] == "ok"
    assert ask(ws, action="recipe_save", path="r.toml")["type"] == "ok"
    assert tomllib.loads((root / "r.toml").read_text()) == {"step": [{"bone": "mandible", "scale": 1.2}]}
    assert ask(ws, action="undo", target="construct")["type"] == "ok"
    np.testing.assert_array_equal(server.call(lambda: studio.head.positions.copy()), before)


def test_a_construct_step_the_head_cannot_take_leaves_the_studio_as_it_was_over_the_wire(fresh):
    server, ws, _, root = fresh
    studio = server.server.studio
    step = {"feature": "eyelids", "scale": 1.1, "side": "l"}
    assert ask(ws, action="construct", step=step)["type"] == "ok"
    before = server.call(lambda: (studio.head.positions.copy(), studio.modelling.undo_depth))
    reply = ask(ws, action="construct", step={**step, "scale": 0.7}, drag=True)   # the bar dragged on
    assert reply["type"] == "error" and "inside the eyeball" in reply["message"]
    after = server.call(lambda: (studio.head.positions.copy(), studio.modelling.undo_depth))
    np.testing.assert_array_equal(after[0], before[0])
    assert after[1] == before[1] == 1
    assert ask(ws, action="recipe_save", path="lids.toml")["type"] == "ok"
    assert tomllib.loads((root / "lids.toml").read_text()) == {"step": [step]}
    assert ask(ws, action="undo", target="construct")["type"] == "ok"
    assert ask(ws, action="undo", target="construct")["message"] == "nothing to undo in Construct and Modify"


def test_only_the_workspaces_own_mappings_are_offered(tmp_path):
    from rig.studio import rig_starts
    from rig.studio.workspace import Workspace

    root, elsewhere = tmp_path / "ws", tmp_path / "elsewhere"
    root.mkdir()
    elsewhere.mkdir()
    mapping = '[devices]\npad = "sim+midi://"\n[[control]]\ninput = "pad/cc:1:1"\ntarget = "AU12"\n'
    (elsewhere / "out.toml").write_text(mapping)
    (root / "link.toml").symlink_to(elsewhere / "out.toml")             # a link out of the workspace
    (root / "mine.toml").write_text(mapping)
    (root / "expressions.toml").write_text("[joy]\nindex = 9\nactions = {}\n")   # not a mapping
    (root / "broken.toml").write_text("[devices\n")
    offers = rig_starts.offers(Workspace(root))
    assert [o["id"] for o in offers if o["group"] == "in the workspace"] == ["workspace:mine.toml"]
    with pytest.raises(UserError, match="outside the workspace"):
        rig_starts.prepare(Workspace(root), "workspace:link.toml", None)
