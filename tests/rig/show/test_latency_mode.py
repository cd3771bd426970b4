"""The low-latency frame clock: a frame when an event arrives, at most one a slot, replayable."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from device_support import wait_for
from devices.delivery import Delivery
from devices.events import ControlEvent
from devices.losses import Losses
from faces_base.errors import UserError
from rig.mapping.state import load_mapping
from rig.show.listener import ShowListener
from rig.show.loop import PerformanceLoop
from rig.show.show import Show
from rig.takes.replay import replay_take
from rig.takes.take import read_take

HAND = """\
[mapping]
name = "a hand on a fader"

[devices]
fader = "sim+midi://?scenario=unused.scn&profile=generic"

[[control]]
input = "fader/cc:1:1"
target = "AU12"
filter = "none"
"""

BOX = """\
[mapping]
name = "one box"
fps = 60

[devices]
box = "sim+can://?scenario={dir}/box.scn"

[[control]]
input = "box/slider:1"
target = "AU26"
{filter}
"""


class HandDevice:
    """A device the test moves itself: each event is delivered as a real device delivers it."""

    url = "sim+midi://?scenario=unused.scn&profile=generic"
    connected = True
    dropped = 0

    def __init__(self, name: str = "fader"):
        self.name = name
        self._delivery = Delivery(name, Losses(name))
        self.moves = 0

    def move(self) -> float:
        """One fader move, stamped on arrival like a device's; returns its arrival time."""
        self.moves += 1
        arrival = time.monotonic()
        self._delivery.put(ControlEvent(self.name, "cc:1:1", self.moves, self.moves / 127.0, arrival))
        return arrival

    def poll(self):
        return self._delivery.poll()

    def add_listener(self, callback) -> None:
        self._delivery.add_listener(callback)

    def remove_listener(self, callback) -> None:
        self._delivery.remove_listener(callback)

    def close(self) -> None:
        pass


class NoEngine:
    def evaluate(self, intensities, gaze=None, pupil=None):
        return None


class Frames(ShowListener):
    """Every frame made, and whether one ever started while another was being made."""

    def __init__(self):
        self.reports = []
        self.making = False
        self.overlapped = False
        self.threads: set[int] = set()

    def frame_starting(self, frame, t, loop):
        self.overlapped = self.overlapped or self.making
        self.making = True
        self.threads.add(threading.get_ident())

    def frame_made(self, report, image, loop):
        self.making = False
        self.reports.append(report)


@pytest.fixture
def hand_loop(tmp_path):
    """A low-latency loop at 2 fps (half-second slots) on a hand-moved fader, running on its thread."""
    (tmp_path / "rig.toml").write_text(HAND)
    mapping = load_mapping(tmp_path / "rig.toml")
    device = HandDevice()
    frames = Frames()
    loop = PerformanceLoop(mapping, {"fader": device}, engine=NoEngine(), fps=2.0, listeners=[frames],
                           t0=time.monotonic(), latency="low")
    runner = threading.Thread(target=loop.run, daemon=True)
    runner.start()
    wait_for(lambda: frames.reports, "the first frame")
    yield loop, device, frames
    loop.stop()
    runner.join(timeout=30)
    assert not runner.is_alive()


def consuming(frames: Frames, moves: int):
    wait_for(lambda: frames.reports and frames.reports[-1].consumed["fader"] >= moves, f"a frame of move {moves}")
    return next(r for r in frames.reports if r.consumed["fader"] >= moves)


def test_an_idle_loop_makes_a_frame_when_an_event_arrives_not_at_the_next_tick(hand_loop):
    loop, device, frames = hand_loop
    for _ in range(3):
        before = len(frames.reports)
        # a slot with no frame yet: move the fader at its very start
        wait_for(lambda: loop.slot(time.monotonic()) > loop.frame, "a free slot")
        arrival = device.move()
        frame = consuming(frames, device.moves)
        assert frames.reports.index(frame) == before            # the first frame after the event
        assert loop.t0 + frame.time >= arrival                   # it started after the event arrived
        assert frame.frame == loop.slot(arrival)                 # in the event's own slot: no tick waited for
        assert frame.consumed["fader"] == device.moves and frame.values["AU12"] == device.moves / 127.0
        assert frame.latency_ms is not None and frame.latency_ms >= 0
    assert not frames.overlapped and len(frames.threads) == 1   # never two frames at once


def test_a_second_event_in_a_slot_waits_for_the_next_slot(hand_loop):
    loop, device, frames = hand_loop
    last = frames.reports[-1]
    wait_for(lambda: loop.slot(time.monotonic()) > last.frame, "a free slot")
    device.move()
    first = consuming(frames, device.moves)
    arrival = device.move()                                      # same slot, its frame already made
    second = consuming(frames, device.moves)
    assert frames.reports.index(second) == frames.reports.index(first) + 1
    assert second.frame == first.frame + 1
    assert loop.t0 + second.time >= arrival
    assert second.time >= second.frame * loop.period - 1e-9     # not before the next slot's start
    frame_numbers = [r.frame for r in frames.reports]
    assert frame_numbers == sorted(set(frame_numbers))           # at most one frame a slot


def test_idle_loop_makes_no_frames_while_nothing_moves(hand_loop):
    loop, device, frames = hand_loop
    made = len(frames.reports)
    start = loop.slot(time.monotonic())
    wait_for(lambda: loop.slot(time.monotonic()) >= start + 2, "two slots to pass")
    assert len(frames.reports) == made


def box_rig(folder, filter_line: str, seconds: float = 0.6):
    (folder / "box.scn").write_text(f"duration {seconds}\ncurve slider:1 linear 0:0 {seconds}:1\n")
    mapping = folder / "rig.toml"
    mapping.write_text(BOX.format(dir=folder, filter=filter_line))
    return mapping


@pytest.mark.parametrize("filter_line", ['filter = "none"', 'filter = "one-euro"'], ids=["no-filter", "one-euro"])
def test_a_low_latency_take_replays_bit_for_bit(tmp_path, filter_line):
    take_dir = tmp_path / "take"
    with Show.open(box_rig(tmp_path, filter_line), render=False, record=take_dir, latency="low") as show:
        stats = show.run()
    assert stats.frames > 5 and stats.missed_frames == 0
    take = read_take(take_dir)
    assert take.manifest["latency"] == "low"
    slots = np.floor(take.times * take.fps + 1e-9).astype(np.int64)
    assert (np.diff(take.frames) >= 1).all()                     # never above the display rate
    assert (take.frames >= slots).all() and (take.frames <= slots + 1).all()   # a frame is numbered by its slot
    off_grid = np.abs(take.times - take.frames / take.fps) > 1e-6
    assert off_grid.any()                                        # frames at the events' times, not the ticks'
    result = replay_take(take_dir)
    assert result.exact, result.mismatches
    assert result.events["box"] == take.consumed["box"][-1] > 0


def test_a_fixed_take_keeps_its_ticks(tmp_path):
    take_dir = tmp_path / "take"
    with Show.open(box_rig(tmp_path, 'filter = "none"'), render=False, record=take_dir) as show:
        show.run()
    take = read_take(take_dir)
    assert take.manifest["latency"] == "fixed"
    assert replay_take(take_dir).exact


def test_an_unknown_frame_clock_is_a_clear_error(tmp_path):
    with pytest.raises(UserError, match="--latency must be one of fixed, low"):
        with Show.open(box_rig(tmp_path, ""), render=False, latency="soon"):
            pass


def test_faces_perform_latency_low_records_a_take_that_replays(tmp_path, capsys):
    from rig.cli import build_parser, main

    take_dir = tmp_path / "take"
    code = main(["perform", str(box_rig(tmp_path, 'filter = "none"')), "--latency", "low", "--headless",
                 "--record", str(take_dir), "--size", "32x32", "--video", str(tmp_path / "take.gif")])
    assert code == 0 and "frames:" in capsys.readouterr().out
    assert read_take(take_dir).manifest["latency"] == "low"
    assert main(["take", "replay", str(take_dir)]) == 0
    assert "exactly" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        build_parser().parse_args(["perform", "--latency", "soon"])


def test_a_settling_filter_makes_frames_between_events_while_the_face_moves(tmp_path):
    from rig.show.loop import STILL

    (tmp_path / "rig.toml").write_text(HAND.replace('"none"', '"one-euro"'))
    device, frames = HandDevice(), Frames()
    loop = PerformanceLoop(load_mapping(tmp_path / "rig.toml"), {"fader": device}, engine=NoEngine(), fps=20.0,
                           listeners=[frames], t0=time.monotonic(), latency="low")
    runner = threading.Thread(target=loop.run, daemon=True)
    runner.start()
    try:
        wait_for(lambda: frames.reports, "the first frame")
        for _ in range(40):
            device.move()
        consuming(frames, device.moves)
        moved = len(frames.reports)
        # no event from here on: frames follow the filter as it eases towards the last move,
        # each one only once the face has moved by more than STILL since the frame before
        wait_for(lambda: len(frames.reports) > moved + 4, "frames of the settling filter")
        values = [r.values["AU12"] for r in frames.reports[moved - 1:]]
        steps = np.diff(values)
        assert (steps > STILL).all(), steps
        assert values[-1] < device.moves / 127.0
        assert frames.reports[-1].consumed["fader"] == device.moves
    finally:
        loop.stop()
        runner.join(timeout=30)


class GatedEngine:
    """An engine whose frames wait at a gate the test opens: a frame still being made."""

    def __init__(self):
        self.gate = threading.Event()
        self.gate.set()
        self.entered = threading.Event()

    def evaluate(self, intensities, gaze=None, pupil=None):
        self.entered.set()
        assert self.gate.wait(30)
        return None


def test_waiting_is_split_into_the_frame_before_and_the_start_after_it(tmp_path):
    (tmp_path / "rig.toml").write_text(HAND)
    device, frames, engine = HandDevice(), Frames(), GatedEngine()
    loop = PerformanceLoop(load_mapping(tmp_path / "rig.toml"), {"fader": device}, engine=engine, fps=2.0,
                           listeners=[frames], t0=time.monotonic(), latency="low")
    runner = threading.Thread(target=loop.run, daemon=True)
    runner.start()
    try:
        wait_for(lambda: frames.reports, "the first frame")
        wait_for(lambda: loop.slot(time.monotonic()) > loop.frame, "a free slot")
        engine.gate.clear()
        engine.entered.clear()
        device.move()
        wait_for(engine.entered.is_set, "the frame of the first move to start")
        arrival = device.move()                          # while that frame is still being made
        opened = time.monotonic()
        engine.gate.set()
        second = consuming(frames, 2)
        assert second.consumed["fader"] == 2
        stats = loop.stats
        assert stats.waiting_busy.count == stats.waiting_start.count == stats.waiting.count
        # the second move waited for the first's frame to end, then for the next slot's start
        assert stats.waiting_busy.maximum >= (opened - arrival) * 1000.0
        assert stats.waiting_start.maximum > 0
        busy = loop.stats.summary()["waiting_busy"]
        assert set(busy) == {"p50_ms", "p95_ms", "p99_ms"}
    finally:
        engine.gate.set()
        loop.stop()
        runner.join(timeout=30)
    assert not runner.is_alive()
