"""The studio's rig and overdub sessions: start, stop, running, status, and the end of a pass."""
from __future__ import annotations

import threading

import pytest

from faces_core.animate.script import read_facial_script
from rig.studio.rig_session import OverdubDone, OverdubSession, RigSession

BOX = """\
[mapping]
fps = 25
[devices]
box = "sim+can://?scenario={dir}/box.scn"
[[control]]
input = "box/slider:1"
target = "AU6"
takeover = "jump"
filter = "none"
"""


def box_rig(folder, seconds: float):
    (folder / "box.scn").write_text(f"duration {seconds}\ncurve slider:1 linear 0:0.9 {seconds}:0.9\n")
    mapping = folder / "rig.toml"
    mapping.write_text(BOX.format(dir=folder))
    return mapping


def test_a_rig_session_starts_reports_and_stops(tmp_path):
    frames = []
    seen = threading.Event()

    def on_report(report) -> None:
        frames.append(report)
        seen.set()

    session = RigSession(box_rig(tmp_path, 60), tmp_path / "take1", on_report)
    assert not session.running
    session.start()
    assert session.running and session.loop is not None
    assert seen.wait(30)
    status = session.status()
    assert status["running"] and status["recording"] and status["devices"][0]["name"] == "box"
    session.stop()
    assert not session.running
    status = session.status()
    assert status["script"].endswith("take1/take.scr") and status["error"] is None
    assert frames and frames[0].values.keys() == {"AU6"}


def test_an_overdub_pass_ends_with_its_merged_script(tmp_path):
    (tmp_path / "base.scr").write_text("FRAME_RATE 25\nAU 12\nSTART_FRAME 0\nEND_FRAME 20\n"
                                      "START_TENSION 0\nEND_TENSION 1\n")
    done: list[OverdubDone] = []
    ended = threading.Event()

    def on_done(result: OverdubDone) -> None:
        done.append(result)
        assert not session.running           # the page hears it as stopped
        ended.set()

    session = OverdubSession(tmp_path / "base.scr", box_rig(tmp_path, 3), ["AU6"], "write", None,
                             tmp_path / "dubbed.scr", lambda values: None, on_done=on_done)
    session.start()
    assert ended.wait(60)
    (result,) = done
    assert result.written and result.out == tmp_path / "dubbed.scr" and result.error is None
    assert result.result.targets == ["AU6"] and result.result.frames == 21
    seq = read_facial_script(result.out)
    assert seq.state(15).intensities["AU6"] == pytest.approx(0.9, abs=0.02)
    assert session.status()["overdub"]["done"]


def test_an_overdub_pass_that_fails_says_why(tmp_path):
    done: list[OverdubDone] = []
    ended = threading.Event()
    session = OverdubSession(tmp_path / "missing.scr", box_rig(tmp_path, 3), ["AU6"], "write", None,
                             tmp_path / "dubbed.scr", lambda values: None,
                             on_done=lambda result: (done.append(result), ended.set()))
    session.start()
    assert ended.wait(60)
    (result,) = done
    assert not result.written and "missing.scr" in result.error and result.result is None
    assert not session.running and not (tmp_path / "dubbed.scr").exists()
