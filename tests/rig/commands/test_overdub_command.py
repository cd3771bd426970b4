"""`faces overdub` end to end: a script played while a simulated MIDI fader records onto AU12."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from faces_core.animate.script import read_facial_script, write_script
from faces_core.animate.sequence import FacialSequence
from repo import ROOT
from rig.show.overdub_pass import overdub

FRAMES = 105           # 1.75 s at 60 fps

MAPPING = """\
[mapping]
name = "one fader"

[devices]
faders = "sim+midi://?scenario={dir}/fader.scn&profile=generic"

[[control]]
input = "faders/cc:1:1"
target = "AU12"
filter = "none"
takeover = "jump"
"""

# the fader rests at 0.1 for half a second, rises to 0.9 by 0.8 s, stays up and is let go
# there (no more moves). The fader plays from its opening, a moment before the script's first
# frame: the half second at rest is the margin for a loaded machine stalling the test process.
FADER = "duration 1.75\ncurve slider:1 linear 0:0.1 0.5:0.1 0.8:0.9\n"


def au(seq, name: str, frame: int) -> float:
    return seq.state(frame).intensities.get(name, 0.0)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    folder = tmp_path_factory.mktemp("overdub")
    (folder / "fader.scn").write_text(FADER)
    mapping = folder / "rig.toml"
    mapping.write_text(MAPPING.format(dir=folder))
    seq = FacialSequence(fps=60)
    seq.add_au(12, 0, FRAMES - 1, 0.3, 0.3, "linear")
    seq.add_au(1, 0, FRAMES - 1, 0.0, 0.6, "accelerate-decelerate")
    script = folder / "base.scr"
    write_script(seq, script)
    return folder, mapping, script, read_facial_script(script)


def run_mode(rig, mode: str, punch=None, name: str = "") -> tuple[FacialSequence, dict]:
    folder, mapping, script, _ = rig
    out = folder / f"{name or mode}.scr"
    result = overdub(script, mapping, ["AU12"], mode=mode, punch=punch, out=out, size=(32, 32),
                     render=(mode == "write" and punch is None))
    return read_facial_script(out), result


def first_report(recorded: np.ndarray, before: float) -> int:
    """The first frame the fader's first report reached (frames before it record `before`)."""
    reported = np.flatnonzero(np.abs(recorded - before) > 1e-9)
    assert len(reported), "no report of the fader reached the take"
    return int(reported[0])


def check_others_unchanged(base, merged) -> None:
    for frame in range(FRAMES):
        assert au(merged, "AU1", frame) == pytest.approx(au(base, "AU1", frame), abs=0.01 + 1e-9)


def test_write_replaces_the_track_with_the_fader(rig):
    base = rig[3]
    merged, result = run_mode(rig, "write")
    recorded = result.recorded["AU12"]
    assert result.frames_played + result.missed_frames >= FRAMES - 5   # the whole script played
    # the fader's own values: frames before its first report arrived show the script's 0.3,
    # the first report is the fader at rest, then it only rises
    first = first_report(recorded, before=0.3)
    assert recorded[first] < 0.15
    assert np.all(np.diff(recorded[first:]) >= 0)
    assert recorded[-10:].min() > 0.85
    for frame in range(FRAMES):
        assert au(merged, "AU12", frame) == pytest.approx(recorded[frame], abs=0.01 + 1e-9)
    check_others_unchanged(base, merged)


def test_write_inside_a_punch_range_only(rig):
    base = rig[3]
    merged, result = run_mode(rig, "write", punch=(30, 60), name="punch")
    recorded = result.recorded["AU12"]
    for frame in range(FRAMES):
        expected = recorded[frame] if 30 <= frame <= 60 else au(base, "AU12", frame)
        assert au(merged, "AU12", frame) == pytest.approx(expected, abs=0.01 + 1e-9), frame
    assert au(merged, "AU12", 80) == pytest.approx(0.3, abs=0.011)
    check_others_unchanged(base, merged)


def test_latch_keeps_the_script_until_the_first_move(rig):
    base = rig[3]
    merged, result = run_mode(rig, "latch")
    moving = result.moving["AU12"]
    first = int(np.flatnonzero(moving)[0])
    assert first > 0
    for frame in range(first):
        assert au(merged, "AU12", frame) == pytest.approx(au(base, "AU12", frame), abs=0.011)
    assert au(merged, "AU12", FRAMES - 1) > 0.85      # latched to the fader after the first touch
    check_others_unchanged(base, merged)


def test_touch_glides_back_to_the_script_when_let_go(rig):
    base = rig[3]
    merged, result = run_mode(rig, "touch")
    moving = result.moving["AU12"]
    touched = np.flatnonzero(moving)
    assert len(touched)
    last = int(touched[-1])
    assert last < FRAMES - 20                          # the fader stopped at 0.8 s
    assert au(merged, "AU12", last) > 0.8
    assert au(merged, "AU12", FRAMES - 1) == pytest.approx(0.3, abs=0.011)   # back on the script's curve
    check_others_unchanged(base, merged)


def test_trim_adds_the_fader_to_the_curve(rig):
    base = rig[3]
    merged, result = run_mode(rig, "trim")
    recorded = result.recorded["AU12"]
    for frame in range(FRAMES):
        expected = min(1.0, au(base, "AU12", frame) + recorded[frame])
        assert au(merged, "AU12", frame) == pytest.approx(expected, abs=0.01 + 1e-9)
    first = first_report(recorded, before=0.0)                       # the fader at rest
    assert au(merged, "AU12", first) == pytest.approx(0.4, abs=0.03)  # 0.3 + the fader's 0.1
    check_others_unchanged(base, merged)


def test_overdub_command_line_errors(rig, tmp_path):
    folder, mapping, script, _ = rig
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("DISPLAY", None)
    out = subprocess.run([sys.executable, "-m", "rig", "overdub", str(script), str(mapping), "--targets", "AU6",
                          "--out", str(tmp_path / "x.scr")], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "AU6" in out.stderr and "drives: AU12" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "x.scr").exists()
    out = subprocess.run([sys.executable, "-m", "rig", "overdub", str(script), str(mapping), "--targets", "AU12",
                          "--punch", "9:3", "--out", str(tmp_path / "x.scr")], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2 and "punch" in out.stderr
