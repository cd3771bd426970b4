"""Motorised faders follow the script the studio plays: a running rig's surfaces, or a chosen
mapping's, get the script's positions frame by frame, as the simulated MIDI port records them."""
from __future__ import annotations

import json
import threading
import time

import mido
import pytest

from faces_base.errors import UserError
from faces_core.animate.script import write_script
from faces_core.animate.sequence import FacialSequence
from rig.studio.protocol import parse_message
from rig.studio.state import Studio
from rig.studio.workspace import Workspace
from sim.simulator import simulator_of

FRAMES = 30
MAPPING = """\
[mapping]
name = "a Mackie fader"
fps = 30

[devices]
surface = { url = "sim+midi://?scenario=still.scn&profile=mackie", feedback = true }

[[control]]
input = "surface/fader:1"
target = "AU12"
filter = "none"
"""


@pytest.fixture
def studio(tmp_path):
    (tmp_path / "still.scn").write_text("duration 60\n")     # nobody moves the fader
    (tmp_path / "rig.toml").write_text(MAPPING)
    (tmp_path / "plain.toml").write_text(MAPPING.replace(", feedback = true", ""))
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, FRAMES - 1, 0.0, 0.8, "linear")
    write_script(seq, tmp_path / "rise.scr")
    studio = Studio(Workspace(tmp_path))
    yield studio
    studio.stop_rig()
    wait_for(lambda: not studio.live.running)


def act(studio, **msg):
    return studio.apply(parse_message(json.dumps(msg)))


def wait_for(condition, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    ready = threading.Event()
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        ready.wait(0.01)


def pitches(device) -> list[int]:
    return [mido.Message.from_bytes(list(b)).pitch + 8192 for b in simulator_of(device).received_bytes()]


def played(studio) -> list[int]:
    """Play the script as the page does (a script_frame message a frame); the positions each
    frame's AU12 gives a linear 14-bit fader, the changes only."""
    act(studio, action="script_open", path="rise.scr")
    for k in range(FRAMES):
        act(studio, action="script_frame", frame=k)
    wanted = [round(0.8 * k / (FRAMES - 1) * 16383) for k in range(FRAMES)]
    return [v for i, v in enumerate(wanted) if i == 0 or v != wanted[i - 1]]


def test_a_running_rigs_faders_follow_the_played_script_then_the_rig_again(studio):
    act(studio, action="rig_start", mapping="rig.toml")
    wait_for(lambda: studio.live.feedback() is not None and studio.live.feedback().sent["surface"] > 0)
    feedback = studio.live.feedback()
    (device,) = [s.device for s in feedback.surfaces.values()]
    assert pitches(device) == [0]            # the rig's own face: AU12 at rest, the fader at the bottom
    script = played(studio)
    # the script leads: its frames' positions, in order, each sent once (frame 0 is where the fader is)
    assert pitches(device) == [0] + script[1:]
    assert not feedback.follows_show
    # a slider moved in the studio shows the rig again: its frames take the fader back to AU12's 0
    act(studio, action="set", name="AU1", value=0.2)
    assert studio.source == "rig" and feedback.follows_show
    wait_for(lambda: pitches(device)[-1] == 0)
    assert pitches(device) == [0] + script[1:] + [0]


def test_a_chosen_mappings_faders_follow_the_script_with_no_rig(studio):
    reply = act(studio, action="surfaces", mapping="rig.toml").reply
    assert reply["surfaces"]["mapping"] == "rig.toml"
    (surface,) = studio.surfaces.feedback.surfaces.values()
    script = played(studio)
    assert pitches(surface.device) == script
    assert studio.snapshot()["surfaces"] == {"mapping": "rig.toml", "sent": {"surface": len(script)},
                                             "warnings": []}
    act(studio, action="script_frame", frame=5)                  # scrubbing back moves the fader back
    assert pitches(surface.device)[-1] == script[5]
    act(studio, action="surfaces", off=True)
    assert studio.surfaces.feedback is None and surface.device.closed
    assert studio.snapshot()["surfaces"] is None


def test_the_chosen_surfaces_close_for_a_rig_and_open_again_after_it(studio):
    act(studio, action="surfaces", mapping="rig.toml")
    first = next(iter(studio.surfaces.feedback.surfaces.values())).device
    act(studio, action="rig_start", mapping="plain.toml")      # a show of its own, no surfaces
    assert first.closed and studio.surfaces.feedback is None   # a show opens the ports itself
    wait_for(lambda: studio.live.status().get("devices"))
    played(studio)
    assert studio.surfaces.feedback is None                    # nothing opened while the show runs
    act(studio, action="rig_stop")
    wait_for(lambda: not studio.live.running)
    script = played(studio)
    (again,) = [s.device for s in studio.surfaces.feedback.surfaces.values()]
    assert again is not first and pitches(again) == script


def test_a_mapping_without_feedback_is_refused(studio):
    with pytest.raises(UserError, match="no device has feedback = true"):
        act(studio, action="surfaces", mapping="plain.toml")
    with pytest.raises(UserError, match="no such mapping file"):
        act(studio, action="surfaces", mapping="nothing.toml")


def test_the_studios_overdub_moves_the_faders_along_the_script(studio):
    act(studio, action="script_open", path="rise.scr")
    act(studio, action="rig_overdub", mapping="rig.toml", targets="AU12", out="dubbed.scr")
    wait_for(lambda: studio.live.finished_pass is not None)
    assert studio.live.finished_pass.written, studio.live.finished_pass.error
    device = studio.live.session.loop.devices["surface"]
    wanted = [round(0.8 * k / (FRAMES - 1) * 16383) for k in range(FRAMES)]
    sent, result = pitches(device), studio.live.finished_pass.result
    # the untouched fader is taken along the script, frame by frame, each position once (a frame
    # the loop missed is a position skipped)
    assert sent[0] == 0 and sent[-1] == wanted[-1] and set(sent) <= set(wanted)
    assert all(a < b for a, b in zip(sent, sent[1:]))
    if result.missed_frames == 0:
        assert sent == [v for i, v in enumerate(wanted) if i == 0 or v != wanted[i - 1]]
    assert result.feedback_sent == {"surface": len(sent)}


def test_over_the_servers_websocket_the_played_frames_reach_the_faders_in_order(tmp_path):
    from studio_support import start_studio
    from test_studio_server import page, reply

    (tmp_path / "still.scn").write_text("duration 60\n")
    (tmp_path / "rig.toml").write_text(MAPPING)
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, FRAMES - 1, 0.0, 0.8, "linear")
    write_script(seq, tmp_path / "rise.scr")
    server = start_studio(tmp_path)
    ws, _ = page(server)
    try:
        messages = [{"action": "surfaces", "mapping": "rig.toml"}, {"action": "script_open", "path": "rise.scr"},
                    *({"action": "script_frame", "frame": k} for k in range(FRAMES))]
        for n, msg in enumerate(messages, 1):
            ws.send(json.dumps({**msg, "seq": n}))
            answer = reply(ws, timeout=30)
            assert answer["type"] == "ok" and answer.get("seq") == n, answer
        studio = server.server.studio
        (surface,) = studio.surfaces.feedback.surfaces.values()
        wanted = [round(0.8 * k / (FRAMES - 1) * 16383) for k in range(FRAMES)]
        assert pitches(surface.device) == [v for i, v in enumerate(wanted) if i == 0 or v != wanted[i - 1]]
    finally:
        ws.close()
        server.close()
    assert surface.device.closed        # the studio closing closes the surfaces it opened
