"""Take directories: recording, reading back, surviving SIGKILL, damaged files."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from devices.rawlog import read_raw_log
from faces_base.errors import FileFormatError, UserError
from rig.takes.take import FLUSH_SECONDS, TakeRecorder, next_take_dir, read_take

from device_support import wait_for

from repo import ROOT
TARGETS = ["AU12", "AU1L", "gaze.x", "pupil"]


def _record(take_dir: Path, n: int = 30) -> TakeRecorder:
    manifest = {"fps": 60, "t0": 1234.5678901234567, "head": "default",
                "mapping": "[mapping]\nname = \"test\"\n", "devices": {"faders": "sim+midi://x"}}
    rec = TakeRecorder.create(take_dir, manifest, TARGETS, ["faders"])
    for i in range(n):
        values = {t: (i / n) * (k + 1) / 5 for k, t in enumerate(TARGETS)}
        rec.write_frame(i, i / 60, values, {"faders": 2 * i})
    rec.mark("marker", 0.25, 15, "chorus starts")
    rec.mark("gap-start", 0.3, 18, "faders")
    return rec


def test_round_trip(tmp_path):
    rec = _record(tmp_path / "t")
    assert rec.raw_log_path("faders") == tmp_path / "t" / "faders.raw"
    rec.close()
    take = read_take(tmp_path / "t")
    assert take.targets == TARGETS and take.devices == ["faders"]
    assert take.fps == 60 and take.t0 == 1234.5678901234567
    assert list(take.frames) == list(range(30))
    assert take.times[7] == 7 / 60                     # repr round-trips exactly
    assert take.values.shape == (30, 4)
    assert take.values[10, 1] == (10 / 30) * 2 / 5
    assert list(take.consumed["faders"]) == [2 * i for i in range(30)]
    assert [m.kind for m in take.marks] == ["marker", "gap-start"]
    assert take.marks[0].detail == "chorus starts" and take.marks[1].frame == 18
    assert take.manifest["mapping"].startswith("[mapping]")
    assert take.device_urls == {"faders": "sim+midi://x"}
    assert not take.truncated
    with pytest.raises(UserError, match="no target 'AU99'"):
        take.track("AU99")


def test_next_take_dir_never_reuses(tmp_path):
    assert next_take_dir(tmp_path) == tmp_path / "faces-take-1"
    (tmp_path / "faces-take-1").mkdir()
    (tmp_path / "faces-take-7").mkdir()
    assert next_take_dir(tmp_path) == tmp_path / "faces-take-8"


def test_create_refuses_an_existing_take(tmp_path):
    _record(tmp_path / "t").close()
    with pytest.raises(UserError, match="not an empty folder"):
        TakeRecorder.create(tmp_path / "t", {"fps": 60, "t0": 0.0}, TARGETS, [])
    with pytest.raises(UserError, match="'fps'"):
        TakeRecorder.create(tmp_path / "u", {"t0": 0.0}, TARGETS, [])


def test_flushed_while_recording(tmp_path):
    """Without close(), what was written reaches the files by itself, within the promised
    100 ms (the background flush runs every FLUSH_SECONDS, 50 ms): waited for up to ten
    flush periods, room for a loaded machine, and still well under the second a
    too-slow flush would take."""
    rec = _record(tmp_path / "t", n=5)
    try:
        def flushed():
            take = read_take(tmp_path / "t")
            return len(take.frames) == 5 and len(take.marks) == 2
        wait_for(flushed, "the 5 frames and 2 marks to reach the files without close()", limit=10 * FLUSH_SECONDS)
    finally:
        rec.close()


def test_cut_last_line_is_dropped(tmp_path):
    _record(tmp_path / "t").close()
    frames = tmp_path / "t" / "frames.tsv"
    text = frames.read_text()
    frames.write_text(text[:-9])                     # the last row loses its end
    take = read_take(tmp_path / "t")
    assert len(take.frames) == 29 and take.truncated
    assert len(take.consumed["faders"]) == 29


@pytest.mark.parametrize("damage, message", [
    (lambda s: s.replace("\t0.5\t", "\tx\t", 1), r"frames.tsv:\d+: .*expected a number, found 'x'"),
    (lambda s: s.replace("frame\ttime", "frame\tclock"), r"frames.tsv:1: expected a header"),
    (lambda s: s.replace("\n5\t", "\n4\t", 1), r"frames.tsv:7: frame 4 does not follow frame 4"),
    (lambda s: "\n".join(ln if i != 3 else ln + "\t1" for i, ln in enumerate(s.split("\n"))),
     r"frames.tsv:4: expected 6 tab-separated columns, found 7"),
])
def test_damaged_take_errors(tmp_path, damage, message):
    _record(tmp_path / "t").close()
    frames = tmp_path / "t" / "frames.tsv"
    frames.write_text(damage(frames.read_text()))
    with pytest.raises(FileFormatError, match=message):
        read_take(tmp_path / "t")


def test_damaged_marks_and_manifest(tmp_path):
    _record(tmp_path / "t").close()
    marks = tmp_path / "t" / "marks.tsv"
    marks.write_text(marks.read_text().replace("marker", "bookmark"))
    with pytest.raises(FileFormatError, match=r"marks.tsv:2: unknown mark 'bookmark'"):
        read_take(tmp_path / "t")
    (tmp_path / "t" / "take.toml").write_text("fps = = 3\n")
    with pytest.raises(FileFormatError, match=r"take.toml:1: not valid TOML"):
        read_take(tmp_path / "t")
    with pytest.raises(UserError, match="not found"):
        read_take(tmp_path / "nowhere")


CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from devices.rawlog import RawLogWriter
    from rig.takes.take import TakeRecorder
    take_dir = Path(sys.argv[1])
    t0 = time.monotonic()
    rec = TakeRecorder.create(take_dir, {"fps": 60, "t0": t0}, ["AU12", "gaze.x"], ["faders"])
    log = RawLogWriter(rec.raw_log_path("faders"), "sim+midi://test")
    frame = 0
    while True:
        now = time.monotonic()
        log.write(bytes([0xb0, 7, frame % 128]), now)
        rec.write_frame(frame, now - t0, {"AU12": (frame % 60) / 60, "gaze.x": 0.0}, {"faders": frame + 1})
        print(repr(now - t0), flush=True)       # what the recorder has been handed, for the test
        frame += 1
        time.sleep(max(0.0, t0 + frame / 60 - time.monotonic()))
""")


def test_sigkill_mid_take_leaves_a_readable_take(tmp_path):
    take_dir = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(take_dir)], stdout=subprocess.PIPE, env=env)
    try:
        for _ in range(5):
            child.stdout.readline()
        time.sleep(0.6)
        killed_at = time.monotonic()
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=10)
    assert child.returncode == -signal.SIGKILL
    handed = [float(line) for line in child.stdout.read().split()]   # frames written after the first five
    take = read_take(take_dir)
    last = take.t0 + take.times[-1]
    assert len(take.frames) >= 30
    # every frame handed to the recorder more than 100 ms before the kill is in the take, so on a
    # machine that kept the recorder running the take ends no more than 100 ms before the kill
    due = [t for t in handed if take.t0 + t <= killed_at - 0.1]
    assert due and take.times[-1] >= due[-1]
    stalled = killed_at - (take.t0 + handed[-1])        # the recorder's own stall, on a loaded machine
    assert killed_at - last <= 0.1 + max(0.0, stalled), f"the take ends {killed_at - last:.3f} s before the kill"
    assert np.all(np.diff(take.frames) == 1)
    log = read_raw_log(take.raw_log_path("faders"))
    assert len(log.chunks) >= len(take.frames)        # the raw log kept every chunk too
    # the command makes a script of the killed take, ending at its last whole frame
    from faces_core.animate.script import read_facial_script
    from rig.cli import main
    assert main(["take", "script", str(take_dir), "--out", str(tmp_path / "killed.scr")]) == 0
    seq = read_facial_script(tmp_path / "killed.scr")
    assert seq.fps == 60 and seq.last_frame == len(take.frames) - 1
