"""A mapping started from the studio names files inside the workspace, and nowhere else.

Every key of a mapping that names a path is tried with a path outside the workspace
(absolute, `..`, a symlink out): the start is refused with a line naming the key, and
nothing outside is created or opened. Shipped files (sim/scenarios/...) stay allowed.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

from studio_support import start_studio
from test_studio_server import page, reply

_opened: list[str] = []
_watching = [False]


def _audit(event, args):
    if _watching[0] and event == "open" and args and isinstance(args[0], (str, bytes, os.PathLike)):
        _opened.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


@pytest.fixture
def rig(tmp_path, monkeypatch):
    """A studio whose workspace is tmp/ws, run from tmp/cwd, beside tmp/outside."""
    ws, cwd, outside = tmp_path / "ws", tmp_path / "cwd", tmp_path / "outside"
    for folder in (ws, cwd, outside):
        folder.mkdir()
    (outside / "secret.toml").write_text("first line of a secret\n")
    (outside / "secret.scn").write_text("first line of a secret\n")
    (outside / "existing.raw").write_text("keep me\n")
    (ws / "link.scn").symlink_to(outside / "secret.scn")
    (ws / "linkdir").symlink_to(outside)
    monkeypatch.chdir(cwd)
    server = start_studio(ws)
    yield server, ws, cwd, outside
    server.close()


def hostile_cases(port: int, outside: Path) -> list[tuple[str, str, str]]:
    """(what, mapping text, the key the refusal names)."""
    studio_url = f"studio://127.0.0.1:{port}"
    control = '[[control]]\ninput = "d/AU12"\ntarget = "AU12"\n'
    tracker_control = '[[tracker]]\ndevice = "d"\ntable = "{}"\n'

    def device(url: str) -> str:
        return f'[devices]\nd = "{url}"\n' + control

    return [
        ("raw log, absolute", device(f"{studio_url}?log={outside}/x.raw"), "'d', option log="),
        ("raw log, replacing a file", device(f"{studio_url}?log={outside}/existing.raw"), "'d', option log="),
        ("raw log, ..", device(f"{studio_url}?log=../x.raw"), "'d', option log="),
        ("raw log, symlinked folder", device(f"{studio_url}?log=linkdir/x.raw"), "'d', option log="),
        ("tracker table, /etc/passwd", f'[devices]\nd = "{studio_url}"\n' + tracker_control.format("/etc/passwd"),
         "table"),
        ("tracker table, ..", f'[devices]\nd = "{studio_url}"\n' + tracker_control.format("../outside/secret.toml"),
         "table"),
        ("scenario, /etc/passwd", device("sim+midi://?scenario=/etc/passwd"), "'d', option scenario="),
        ("scenario, ..", device("sim+midi://?scenario=../outside/secret.scn"), "'d', option scenario="),
        ("scenario, symlink out", device("sim+midi://?scenario=link.scn"), "'d', option scenario="),
        ("scenario of a device table", '[devices]\nd = { url = "sim+midi://?scenario=/etc/passwd", '
         'feedback = true }\n' + control, "'d', option scenario="),
        ("dbc, absolute", device(f"sim+can://?scenario=sim/scenarios/demo_box.scn&dbc={outside}/secret.toml"),
         "'d', option dbc="),
        ("dbc of a real bus, ..", device("can://virtual/vcan0?dbc=../outside/secret.toml"), "'d', option dbc="),
        ("OpenFace CSV, absolute", device("openface:///etc/passwd"), "'d'"),
        ("OpenFace CSV, ..", device("openface://../outside/secret.scn"), "'d'"),
        ("serial port, a file", device("summa:///etc/passwd"), "'d'"),
        ("serial port, relative", device("summa://secret.scn"), "'d'"),
    ]


def outside_listing(outside: Path, cwd: Path) -> dict[str, list[str]]:
    return {str(folder): sorted(p.name for p in folder.iterdir()) for folder in (outside, cwd, cwd.parent)}


def test_every_path_key_of_a_hostile_mapping_is_refused(rig):
    server, ws_folder, cwd, outside = rig
    before = outside_listing(outside, cwd)
    ws, _ = page(server)
    hostile = {"/etc/passwd", str(outside / "secret.toml"), str(outside / "secret.scn"),
               str(outside / "existing.raw")}
    try:
        for what, text, key in hostile_cases(server.port, outside):
            (ws_folder / "hostile.toml").write_text(text)
            _opened.clear()
            _watching[0] = True
            try:
                ws.send(json.dumps({"action": "rig_start", "mapping": "hostile.toml", "take": "t1"}))
                answer = reply(ws, timeout=30)
            finally:
                _watching[0] = False
            assert answer["type"] == "error", (what, answer)
            message = answer["message"]
            assert "hostile.toml:" in message and key in message, (what, message)
            assert "first line" not in message and "root:" not in message, (what, message)
            touched = sorted({p for p in _opened if os.path.realpath(p) in hostile})
            assert not touched, (what, touched)
            assert server.call(lambda: server.server.studio.live.session) is None, what
    finally:
        ws.close()
    assert outside_listing(outside, cwd) == before
    assert (outside / "existing.raw").read_text() == "keep me\n"
    assert not (ws_folder / "t1").exists()


def test_take_and_overdub_names_stay_inside(rig):
    server, ws_folder, cwd, outside = rig
    (ws_folder / "ok.toml").write_text(f'[devices]\nd = "studio://127.0.0.1:{server.port}"\n'
                                       '[[control]]\ninput = "d/AU12"\ntarget = "AU12"\n')
    ws, _ = page(server)
    for msg in ({"action": "rig_start", "mapping": "ok.toml", "take": "../take"},
                {"action": "rig_start", "mapping": "ok.toml", "take": str(outside / "take")},
                {"action": "rig_start", "mapping": "../outside/secret.toml"},
                {"action": "rig_overdub", "mapping": "ok.toml", "targets": "AU12", "out": "linkdir/x.scr"}):
        ws.send(json.dumps(msg))
        assert reply(ws)["type"] == "error", msg
    ws.close()
    assert sorted(p.name for p in outside.iterdir()) == ["existing.raw", "secret.scn", "secret.toml"]


def test_the_rig_runs_a_copy_with_the_paths_made_absolute_inside(rig):
    from rig.mapping.state import load_mapping, resolved_devices
    from rig.studio.mapping_paths import studio_mapping
    from rig.studio.workspace import Workspace

    server, ws_folder, cwd, outside = rig
    (ws_folder / "maps").mkdir()
    (ws_folder / "maps" / "table.toml").write_text(
        (Path(__file__).resolve().parents[3] / "configs" / "arkit_to_facs.toml").read_text())
    (ws_folder / "maps" / "page.toml").write_text(
        "# the page's sliders and a shipped scenario\n"
        f'[devices]\npage = "studio://127.0.0.1:{server.port}?log=logs/page.raw"\n'
        'faders = "sim+midi://?scenario=sim/scenarios/demo_faders.scn&profile=generic"\n'
        'phone = "sim+livelink://?scenario=sim/scenarios/livelink_smile.scn"\n'
        '[[control]]\ninput = "page/AU12"\ntarget = "AU12"\n'
        '[[tracker]]\ndevice = "phone"\ntable = "table.toml"\n')
    copy = studio_mapping(Workspace(ws_folder), "maps/page.toml")
    assert copy.parent == ws_folder / ".studio"
    mapping = load_mapping(copy)
    urls = resolved_devices(mapping)
    assert f"log={ws_folder}/maps/logs/page.raw" in urls["page"]
    assert (ws_folder / "maps" / "logs").is_dir()
    assert "scenario=" in urls["faders"] and "/sim/scenarios/demo_faders.scn" in urls["faders"]
    assert f'table = "{ws_folder}/maps/table.toml"' in copy.read_text()
    assert copy.read_text().startswith("# the page's sliders")     # comments and lines kept


def test_a_studio_rig_writes_its_raw_log_in_the_workspace(rig):
    server, ws_folder, cwd, outside = rig
    studio = server.server.studio
    (ws_folder / "page.toml").write_text(
        f'[mapping]\nfps = 30\n[devices]\npage = "studio://127.0.0.1:{server.port}?log=page.raw"\n'
        '[[control]]\ninput = "page/AU12"\ntarget = "AU12"\nfilter = "none"\ntakeover = "jump"\n')
    ws, _ = page(server)
    try:
        ws.send(json.dumps({"action": "rig_start", "mapping": "page.toml"}))
        assert reply(ws)["type"] == "ok"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            status = server.call(lambda: studio.live.session.status())
            if status.get("devices") and status["devices"][0]["connected"]:
                break
            time.sleep(0.05)
        ws.send(json.dumps({"action": "rig_stop"}))
        assert reply(ws)["type"] == "ok"
        while time.monotonic() < deadline and server.call(lambda: studio.live.session.running):
            time.sleep(0.05)
    finally:
        ws.close()
    assert (ws_folder / "page.raw").is_file()
    assert not (cwd / "page.raw").exists()
