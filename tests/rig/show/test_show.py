"""A show built by Show.open, followed by listeners; the status line on a terminal and in a pipe."""
from __future__ import annotations

import io
import os
import threading

import numpy as np
import pytest

from faces_base.errors import UserError
from rig.show.listener import ShowListener
from rig.show.loop import FrameReport
from rig.show.output import Hud, StatusLine
from rig.show.show import Show

BOX = """\
[mapping]
name = "one box"
fps = 30

[devices]
box = "sim+can://?scenario={dir}/box.scn"

[[control]]
input = "box/slider:1"
target = "AU26"
takeover = "jump"
filter = "none"
"""


def box_rig(folder, seconds: float = 0.6):
    (folder / "box.scn").write_text(f"duration {seconds}\ncurve slider:1 linear 0:0 {seconds}:1\n")
    mapping = folder / "rig.toml"
    mapping.write_text(BOX.format(dir=folder))
    return mapping


class Events(ShowListener):
    """Every event, in order, as (name, frame)."""

    def __init__(self):
        self.seen: list[tuple[str, int]] = []
        self.reports: list[FrameReport] = []

    def started(self, loop):
        self.seen.append(("started", loop.frame))

    def frame_starting(self, frame, t, loop):
        self.seen.append(("starting", frame))

    def face(self, frame, values):
        self.seen.append(("face", frame))
        return {**values, "AU12": 0.5}          # what the face shows: AU12 laid under the mapping's

    def frame_made(self, report, image, loop):
        self.seen.append(("made", report.frame))
        self.reports.append(report)

    def stopped(self, loop):
        self.seen.append(("stopped", loop.frame))


def test_a_show_tells_its_listeners_every_event_in_order_and_closes(tmp_path):
    events = Events()
    with Show.open(box_rig(tmp_path), render=False, record=tmp_path / "take", listeners=[events]) as show:
        assert show.fps == 30 and show.take is not None and show.loop.listeners[0] is show.take
        show.run()
    names = [name for name, _ in events.seen]
    assert names[0] == "started" and names[-1] == "stopped" and names.count("started") == 1
    frames = [frame for name, frame in events.seen if name == "made"]
    assert len(frames) >= 10 and frames == sorted(frames)
    for k in frames:                                      # each frame: starting, face, made
        i = events.seen.index(("made", k))
        assert events.seen[i - 2:i] == [("starting", k), ("face", k)]
    last = events.reports[-1]
    assert last.values["AU26"] > 0.5 and "AU12" not in last.values and last.shown["AU12"] == 0.5
    assert show.devices and all(d._closed for d in show.devices.values())      # the devices are closed
    from rig.takes.take import read_take

    take = read_take(tmp_path / "take")
    assert [m.kind for m in take.marks][::len(take.marks) - 1] == ["record-start", "record-stop"]
    assert list(take.frames) == frames                    # the take is the frames the listeners saw
    # frames count from the take's start: frame f is f/fps seconds into it
    assert np.all(np.abs(take.times - take.frames / 30.0) < 2.5 / 30)


def test_a_show_that_fails_before_its_first_frame_leaves_no_take(tmp_path):
    class Refuses(ShowListener):
        def started(self, loop):
            raise UserError("no")

    with pytest.raises(UserError, match="no"):
        with Show.open(box_rig(tmp_path), render=False, record=tmp_path / "take", listeners=[Refuses()]) as show:
            show.run()
    assert not (tmp_path / "take").exists()


def test_a_listener_stops_the_show(tmp_path):
    class Enough(ShowListener):
        made = 0

        def frame_made(self, report, image, loop):
            self.made += 1
            if self.made == 4:
                loop.stop()

    with Show.open(box_rig(tmp_path, seconds=30), render=False, listeners=[Enough()]) as show:
        stats = show.run()
    assert stats.frames == 5 and stats.seconds < 20      # 4, then the last one after the devices closed


def test_stop_from_another_thread(tmp_path):
    events = Events()
    with Show.open(box_rig(tmp_path, seconds=30), render=False, listeners=[events]) as show:
        threading.Timer(0.3, show.stop).start()
        show.run()
    assert events.seen[-1][0] == "stopped" and show.stats.seconds < 20


def _report(frame: int, time: float) -> FrameReport:
    return FrameReport(frame=frame, time=time, values={"AU12": 0.5}, engine_ms=1.0, render_ms=1.0, frame_ms=2.0,
                       latency_ms=3.0, device_latency_ms={}, missed=0)


class _Loop:
    fps = 60.0
    status = {}

    class stats:
        frames = 1
        recent_latency_ms = [3.0]


def _status_run(stream, seconds: float) -> None:
    """`seconds` of frames at 60 fps through a HUD and a status line, on a clock of their own."""
    now = [0.0]
    hud = Hud()
    line = StatusLine(hud, stream=stream, clock=lambda: now[0])
    loop = _Loop()
    for k in range(int(seconds * 60)):
        now[0] = k / 60
        report = _report(k, now[0])
        hud.frame_made(report, None, loop)
        line.frame_made(report, None, loop)
    line.stopped(loop)


def test_the_status_line_into_a_pipe_is_a_line_every_few_seconds():
    read_end, write_end = os.pipe()
    with os.fdopen(write_end, "w") as stream:
        assert not stream.isatty()
        _status_run(stream, 20.0)
    with os.fdopen(read_end) as pipe:
        text = pipe.read()
    lines = text.splitlines()
    assert "\r" not in text and len(lines) == 5            # at 0, 5, 10, 15 s and the last frame's
    assert all("fps" in line and "latency" in line for line in lines)


def test_the_status_line_on_a_terminal_is_rewritten_in_place():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    _status_run(stream, 2.0)
    text = stream.getvalue()
    assert text.count("\r") == 8 and text.endswith("\n") and text.count("\n") == 1   # every 0.25 s
