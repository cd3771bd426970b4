"""`faces take script | info | replay` on recorded takes."""
from __future__ import annotations

import numpy as np

from faces_core.animate.script import read_facial_script
from rig.cli import main
from rig.takes.fitting import playback_error
from rig.takes.take import TakeRecorder, read_take


def _take(tmp_path, cut: bool = False):
    rec = TakeRecorder.create(tmp_path / "faces-take-1", {"fps": 30, "t0": 5.0, "head": "default",
                                                           "devices": {"faders": "sim+midi://a", "puck": "sim+summa://b"}},
                              ["AU12", "gaze.x", "gaze.z"], ["faders", "puck"])
    for i in range(90):
        rec.write_frame(i, i / 30, {"AU12": min(1.0, i / 40), "gaze.x": 0.3 * np.sin(i / 10), "gaze.z": 2.0},
                        {"faders": i, "puck": 2 * i})
    rec.mark("gap-start", 1.0, 30, "puck")
    rec.mark("gap-end", 1.5, 45, "puck")
    rec.mark("marker", 2.0, 60, "button")
    rec.close()
    if cut:
        frames = tmp_path / "faces-take-1" / "frames.tsv"
        frames.write_text(frames.read_text()[:-5])
    return tmp_path / "faces-take-1"


def test_take_script_writes_a_script_that_replays(tmp_path, capsys):
    take_dir = _take(tmp_path, cut=True)
    assert main(["take", "script", str(take_dir), "--tolerance", "0.005", "--check"]) == 0
    out = capsys.readouterr().out
    assert "take.scr: " in out and "cut short" in out and "largest difference" in out
    seq = read_facial_script(take_dir / "take.scr")
    take = read_take(take_dir)
    assert len(take.frames) == 89
    assert playback_error(seq, take) <= 0.005
    assert not list(take_dir.glob(".*.tmp"))                 # written by temp file and rename


def test_take_info(tmp_path, capsys):
    assert main(["take", "info", str(_take(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "30 fps, 90 frames, 2.967 s" in out
    assert "- faders: sim+midi://a, 89 events, no raw log, no gaps" in out
    assert "  2 devices:" in out and "  3 targets: AU12, gaze.x, gaze.z" in out
    assert "- puck: sim+summa://b, 178 events, no raw log, 1 gap (0.50 s)" in out
    assert "  1 marker:" in out and "frame 60 (2.000 s) button" in out


def test_take_info_counts_one_of_a_kind_in_the_singular(tmp_path, capsys):
    rec = TakeRecorder.create(tmp_path / "one", {"fps": 30, "t0": 0.0, "devices": {"faders": "sim+midi://a"}},
                              ["AU12"], ["faders"])
    rec.write_frame(0, 0.0, {"AU12": 0.5}, {"faders": 1})
    rec.close()
    assert main(["take", "info", str(tmp_path / "one")]) == 0
    out = capsys.readouterr().out
    assert "30 fps, 1 frame, " in out
    assert "  1 target: AU12" in out and "  1 device:" in out and "- faders: sim+midi://a, 1 event," in out
    assert "  0 markers" in out
    assert "devices" not in out and "targets" not in out


def test_take_errors_are_one_line(tmp_path, capsys):
    assert main(["take", "script", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    take_dir = _take(tmp_path)
    (take_dir / "consumed.tsv").write_text("frame\tfaders\tpuck\n0\t1\n")
    assert main(["take", "info", str(take_dir)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("consumed.tsv:2: expected 3 tab-separated columns, found 2") and "\n" not in err
    assert main(["take", "script", str(take_dir), "--tolerance", "-1"]) == 2
    assert "--tolerance" in capsys.readouterr().err


RIG = """\
[mapping]
name = "one fader"

[devices]
faders = "sim+midi://?scenario={dir}/faders.scn&profile=generic"

[[control]]
input = "faders/cc:1:1"
target = "AU12"
takeover = "jump"

[[button]]
input = "faders/note:1:36"
action = "marker"
"""


def test_take_replay_and_info_of_a_performed_take(tmp_path, capsys):
    from rig.show.performance import PerformOptions, perform

    (tmp_path / "faders.scn").write_text("duration 0.8\ncurve slider:1 smooth 0:0 0.4:1 0.8:0.2\n"
                                         "press button:1 0.3 0.4\n")
    mapping = tmp_path / "rig.toml"
    mapping.write_text(RIG.format(dir=tmp_path))
    take_dir = tmp_path / "faces-take-1"
    perform(mapping, PerformOptions(headless=True, record=take_dir, render=False, storyboard=False, status=False))
    capsys.readouterr()
    assert main(["take", "replay", str(take_dir)]) == 0
    assert "reproduces frames.tsv exactly" in capsys.readouterr().out
    assert main(["take", "info", str(take_dir)]) == 0
    out = capsys.readouterr().out
    take = read_take(take_dir)
    assert "- faders: sim+midi://" in out and f"{take.consumed['faders'][-1]} events, raw log, no gaps" in out
    assert "  1 device:" in out and "  1 marker:" in out
    # a value changed after the performance is found by the replay
    frames = take_dir / "frames.tsv"
    lines = frames.read_text().split("\n")
    row = lines[len(lines) // 2].split("\t")
    row[2] = repr(float(row[2]) + 0.25)
    lines[len(lines) // 2] = "\t".join(row)
    frames.write_text("\n".join(lines))
    assert main(["take", "replay", str(take_dir)]) == 1
    out = capsys.readouterr().out
    assert "differs from frames.tsv in 1 value over" in out and "AU12: recorded" in out
