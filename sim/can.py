"""A simulated CAN slider box: a scenario sent as DBC-encoded frames on python-can's virtual bus.

Every frame of the DBC (configs/sliderbox.dbc: two frames of four 12-bit sliders and
a buttons frame) is encoded with cantools from the scenario's values each cycle (the
DBC's GenMsgCycleTime, 10 ms = 100 Hz) and sent on a ``virtual`` bus channel, so the
receiving side is the real CAN driver: python-can bus, filters, Notifier, DBC decoding.
Signal ``SliderN`` takes the scenario control ``slider:N``; ``ButtonN`` is 1 while
``button:N`` is held. Faults: ``noise`` sends COUNT frames of random id and data,
``drop`` loses the next COUNT frames, ``unplug`` silences the box until the fault ends.

``sim+can://?scenario=FILE&dbc=configs/sliderbox.dbc`` opens the CAN driver on it.
"""
from __future__ import annotations

import itertools
import os
import random
import threading
import time as _time
from collections import deque
from collections.abc import Iterator

import can

from devices.can import DEFAULT_DBC, CanDatabase, CanDevice, CanSignal, load_dbc
from devices.url import DeviceURL
from sim.pacing import paced
from sim.scenario import Sample, Scenario, scenario_for
from sim.simulator import attach_simulator

_channels = itertools.count(1)


def raw_for(signal: CanSignal, value: float) -> int:
    """The raw signal value whose normalised value is nearest `value`."""
    lo, hi = signal.minimum, signal.maximum
    if lo < 0:
        v = min(max(value, -1.0), 1.0)
        physical = v * hi if v >= 0 else -v * lo
    else:
        physical = lo + min(max(value, 0.0), 1.0) * (hi - lo)
    return round((physical - signal.offset) / signal.scale)


def cycle_rate(db: CanDatabase) -> float:
    """Frames per second: from the fastest GenMsgCycleTime in the DBC, else 100 Hz."""
    cycles = [m.cycle_time for m, _ in db.frames.values() if m.cycle_time]
    return 1000.0 / min(cycles) if cycles else 100.0


def box_frames(scenario: Scenario, db: CanDatabase, rate: float | None = None, *,
               hold: bool = False) -> Iterator[tuple[float, list[can.Message]]]:
    """(time, frames) for every cycle of the box, faults applied; with `hold`, the box
    goes on repeating its final state after the scenario ends, as a real box does."""
    rate = rate or cycle_rate(db)
    drop = 0
    samples = scenario.sample(rate)
    if hold:
        ticks = itertools.count(round(scenario.duration * rate) + 1)
        final = scenario.values(scenario.duration)
        samples = itertools.chain(samples, (Sample(k / rate, final, [], []) for k in ticks))
    for sample in samples:
        frames: list[can.Message] = []
        for fault in sample.faults:
            if fault.kind == "noise":
                rng = random.Random(fault.seed)
                for _ in range(fault.count):
                    frames.append(can.Message(arbitration_id=rng.randrange(0x800), is_extended_id=False,
                                              data=rng.randbytes(rng.randrange(9))))
            elif fault.kind == "drop":
                drop += fault.count
        if scenario.unplugged(sample.t):
            continue
        down = scenario.buttons_down(sample.t)
        for definition, signals in db.frames.values():
            raw = {}
            for s in signals:
                if s.button:
                    raw[s.name] = 1 if s.control in down else 0
                else:
                    raw[s.name] = raw_for(s, sample.values.get(s.control, 0.0))
            data = definition.encode(raw, scaling=False, strict=False)
            frames.append(can.Message(arbitration_id=definition.frame_id, is_extended_id=definition.is_extended_frame,
                                      data=data))
        if drop:
            lost = min(drop, len(frames))
            frames, drop = frames[lost:], drop - lost
        if frames:
            yield sample.t, frames


class SimulatedSliderBox:
    """Sends a scenario's frames on a virtual bus channel in real time, from `start()`."""

    def __init__(self, scenario: Scenario, db: CanDatabase, channel: str | None = None):
        # after the scenario the box repeats its last state until closed
        self.scenario = scenario
        self.db = db
        self.channel = channel or f"faces-sim-can-{os.getpid()}-{next(_channels)}"
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        #: (time.monotonic() sent, frame) for the latest frames put on the bus
        self.sent: deque[tuple[float, can.Message]] = deque(maxlen=100_000)
        #: set once the scenario has been sent to its end (the box then repeats its last state)
        self.finished = threading.Event()

    @property
    def playable(self) -> set[str]:
        """The scenario controls this box sends: the signals of its DBC file."""
        return set(self.db.controls)

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._play, name="simulated CAN slider box", daemon=True)
            self._thread.start()

    def _play(self) -> None:
        bus = can.Bus(interface="virtual", channel=self.channel)
        try:
            timeline = box_frames(self.scenario, self.db, hold=True)
            for _, frames in paced(timeline, self._stop, tick=0.05, waiting=self._watch_clock):
                for frame in frames:
                    self.sent.append((_time.monotonic(), frame))
                    bus.send(frame)
        finally:
            bus.shutdown()

    def _watch_clock(self, elapsed: float) -> None:
        # by the clock, not by the frames: a box whose frames are all being lost still plays on
        if elapsed >= self.scenario.duration:
            self.finished.set()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


def open_url(url: DeviceURL) -> CanDevice:
    """``sim+can://?scenario=FILE&dbc=configs/sliderbox.dbc&log=FILE.asc&timeout=0.25``."""
    url.check_options(["scenario", "dbc", "log", "timeout"])
    scenario = scenario_for(url)
    db = load_dbc(url.get_str("dbc", str(DEFAULT_DBC)))
    box = SimulatedSliderBox(scenario, db)

    def open_bus() -> can.BusABC:
        return can.Bus(interface="virtual", channel=box.channel, can_filters=db.filters())

    device = CanDevice(url.text, open_bus, db, log_path=url.get_str("log"),
                       node_timeout=url.get_float("timeout", 0.25, minimum=0.01, maximum=60.0),
                       after_open=box.start)
    attach_simulator(device, box)
    return device
