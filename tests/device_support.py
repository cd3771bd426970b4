"""What the device tests share: waiting on conditions rather than for fixed times, and
comparing events.

The device tests run beside rendering tests on two loaded cores, so a thread may stall
for a while: every wait here is for a condition, with a generous limit, and a test only
relies on a quiet spell (`settle`) once everything it waits for has happened.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from devices.base import ControlEvent, Device
from sim.simulator import simulator_of

#: seconds to wait for anything that should happen in a fraction of one
LIMIT = 30.0

CAN_FAULTS = Path(__file__).resolve().parent.parent / "sim" / "scenarios" / "can_faults.scn"


def essence(events: list[ControlEvent]) -> list[tuple]:
    """What events say, without their arrival times."""
    return [(e.control, e.raw, e.value, e.kind, e.pressed) for e in events]


def controls(events: list[ControlEvent]) -> list[tuple[str, int]]:
    return [(e.control, e.raw) for e in events]


def wait_for(condition: Callable[[], object], what: str, limit: float = LIMIT) -> None:
    """Return once `condition()` holds; fail the test if it has not within `limit` seconds."""
    deadline = time.monotonic() + limit
    while not condition():
        assert time.monotonic() < deadline, f"waited {limit:g} s for {what}"
        time.sleep(0.01)


def collect_until(device: Device, done: Callable[[list[ControlEvent]], object], what: str,
                  limit: float = LIMIT) -> list[ControlEvent]:
    """The device's events from now until `done(events)` holds (checked as each arrives)."""
    events: list[ControlEvent] = []
    deadline = time.monotonic() + limit
    while not done(events):
        assert time.monotonic() < deadline, f"waited {limit:g} s for {what}; events so far: {essence(events)[-5:]}"
        for event in device.events(timeout=0.1):
            events.append(event)
            if done(events):
                break
    return events


def until_quiet(device: Device, settle: float = 0.5, limit: float = LIMIT) -> list[ControlEvent]:
    """The device's events until it has been quiet for `settle` seconds.

    Quiet is counted in waits of 0.1 s, each of which must pass without an event, rather
    than by the clock alone: a process stalled as a whole (a loaded machine, a long
    garbage collection) stops the reader thread too, and would otherwise pass for a
    quiet device while what the simulator sent is still on its way."""
    events: list[ControlEvent] = []
    needed = max(1, round(settle / 0.1))
    quiet = 0
    deadline = time.monotonic() + limit
    while quiet < needed:
        assert time.monotonic() < deadline, f"{device.name} never fell quiet for {settle:g} s in {limit:g} s"
        got = list(device.events(timeout=0.1))
        events += got
        quiet = 0 if got else quiet + 1
    return events


def played(device: Device, settle: float = 0.5, limit: float = LIMIT) -> list[ControlEvent]:
    """Every event of a ``sim+`` device once its simulator has played the whole scenario:
    what came while it played, then what arrives until it is quiet for `settle` seconds."""
    simulator = simulator_of(device)
    assert simulator is not None, f"{device.name} has no simulator"
    events = collect_until(device, lambda _: simulator.finished.is_set(), "the simulator to finish its scenario",
                           limit)
    return events + until_quiet(device, settle, limit)


def replayed_on_its_own(log) -> list[ControlEvent]:
    """A raw log decoded by nothing but what it says itself: its device URL and its notes."""
    from devices.rawlog import read_raw_log, replay
    from devices.registry import decoder_for

    raw = read_raw_log(log)
    return replay(log, decoder_for(raw.device, raw.notes), status=True)


def can_faults_pulled_longer(folder: Path) -> Path:
    """sim/scenarios/can_faults.scn with the box's connector pulled for 1.6 s rather than 0.5.

    A process stalled for a few tenths of a second (a loaded machine, a long garbage
    collection) sends the frames from just before the pull late, in one burst, so the
    driver sees a shorter silence than the scenario's; 1.6 s stays longer than any
    node timeout the tests use plus such a stall."""
    text = CAN_FAULTS.read_text()
    for old, new in (("duration 1.6", "duration 2.6"), ("fault unplug 0.6 1.1", "fault unplug 0.6 2.2")):
        assert old in text, f"{CAN_FAULTS} no longer says {old!r}"
        text = text.replace(old, new)
    path = folder / "can_faults_long_pull.scn"
    path.write_text(text)
    return path
