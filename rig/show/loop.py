"""The performance loop: controls in, a rendered face out, at a fixed frame rate.

Events arrive on each device's reader thread and wait on the device's queue; no event is
dropped. Every frame the loop takes everything waiting from each device (devices in the
mapping's order), feeds each event to the `MappingState` in order, asks it for the value
of every target at the frame's time, evaluates the engine and renders. A frame therefore
uses the newest value of every target.

Determinism (what makes a take replay exactly): the frame's `time` is seconds since the
take's start `t0`, and the mapping is asked for ``values(t0 + time)``; the per-device
count of events consumed by each frame is recorded, so a replay feeds exactly the
events each frame saw (`rig.takes.replay`). Frame slots are counted from `t0` too: frame
f is made f/fps seconds into the show, as the take's script plays it (the devices open
after `t0`, so a take's first frame is a few after 0).

Two frame clocks (`latency`): "fixed" makes a frame at the start of every slot (frame f
at f/fps), whatever arrives; "low" makes a frame when an event arrives: each device tells
the loop of an event as it is delivered (devices.delivery's listeners), and the loop, which
waits on that instead of sleeping to the next slot, starts a frame at once, unless a frame
was already made in the current slot (then it starts at the next slot's start: at most one
frame a slot, so never above the display rate; the loop being one thread, never two
frames at once). Between events, a low-latency loop makes a frame at a slot's start only
while the mapping's values still move with time (a filter settling, a control easing to
rest, a button's ramp) by more than `STILL` since the last frame. A low-latency frame's number is the slot it starts in,
floor(time * fps), and so still rises by at least one frame to frame; its `time` is when it
started, kept in the take, so a replay asks the mapping for the same times.

Per frame the loop counts engine time, render time, missed frame slots (a frame that
could not start within its slot), and latency: from the newest event used (its arrival
time) to the frame being ready.

The loop writes nothing itself: the window, the video, the take, the HUD and OSC out are
listeners (rig.show.listener), told of every frame; rig.show.show sets a show up.
"""
from __future__ import annotations

import dataclasses
import math
import signal
import threading
import time as _time
from collections import deque
from collections.abc import Callable, Mapping as MappingType, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from devices.base import CONNECTION, ControlEvent, Device
from faces_base.errors import UserError
from rig.show.listener import ShowListener

if TYPE_CHECKING:
    from faces_core.engine.engine import Frame, Gaze
    from rig.mapping.state import Command, Mapping

DEFAULT_FPS = 60.0
#: the frame clocks: a frame every slot, or a frame when an event arrives
LATENCY_MODES = ("fixed", "low")
#: a low-latency loop between events: values that moved less than this since the last frame
#: (in a target's units: intensity, gaze) make no new frame
STILL = 1e-3
#: seconds the loop goes on after every simulator has played its scenario
SIMULATION_TAIL_S = 0.15
#: frames the HUD's latency percentiles are taken over
RECENT_FRAMES = 240


@dataclass
class DeviceStatus:
    """What the HUD shows of one device."""

    name: str
    url: str
    kind: str
    connected: bool = True
    events: int = 0
    dropped: int = 0
    gaps: int = 0


@dataclass
class FrameReport:
    """One frame's figures, handed to the listeners (window, video, take...) and kept in stats.
    `values` are the mapping's; `shown` what the face showed (the same, unless a listener
    laid something under them: an overdub's script). `consumed` is the count of events
    taken from each device up to this frame (a replay feeds each frame exactly these)."""

    frame: int
    time: float
    values: dict[str, float]
    engine_ms: float
    render_ms: float
    frame_ms: float
    latency_ms: float | None
    device_latency_ms: dict[str, float]
    missed: int
    consumed: dict[str, int] = field(default_factory=dict)
    shown: dict[str, float] = field(default_factory=dict)


class Histogram:
    """Milliseconds counted into fixed bins (0.05 ms wide up to 2 s, then one overflow bin),
    so a show of any length keeps its percentiles in constant memory."""

    BIN_MS = 0.05
    BINS = 40_000

    def __init__(self) -> None:
        self.counts = np.zeros(self.BINS + 1, dtype=np.int64)
        self.count = 0
        self.maximum = 0.0

    def add(self, ms: float) -> None:
        self.counts[min(self.BINS, max(0, int(ms / self.BIN_MS)))] += 1
        self.count += 1
        self.maximum = max(self.maximum, ms)

    def percentile(self, q: float) -> float | None:
        """The q-th percentile (to the bin's middle; the maximum in the overflow bin)."""
        if not self.count:
            return None
        rank = max(1, int(np.ceil(q / 100.0 * self.count)))
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        if index >= self.BINS:
            return self.maximum
        return min(self.maximum, (index + 0.5) * self.BIN_MS)

    def percentiles(self) -> dict[str, float | None]:
        return {f"p{q}_ms": self.percentile(q) for q in (50, 95, 99)}


@dataclass
class LoopStats:
    """Figures over a whole run, in constant memory (histograms; the last few frames kept
    for the HUD)."""

    frames: int = 0
    missed_frames: int = 0
    engine: Histogram = field(default_factory=Histogram)
    render: Histogram = field(default_factory=Histogram)
    engine_render: Histogram = field(default_factory=Histogram)   # the two together, per frame
    frame: Histogram = field(default_factory=Histogram)
    latency: Histogram = field(default_factory=Histogram)
    #: latency less the frame's own engine + render: how long the newest event waited for its frame
    waiting: Histogram = field(default_factory=Histogram)
    #: the waiting's two parts: the loop still making the frame before (one frame at a time),
    #: then the time to the frame's start after that (the slot's start, the loop waking)
    waiting_busy: Histogram = field(default_factory=Histogram)
    waiting_start: Histogram = field(default_factory=Histogram)
    devices: dict[str, Histogram] = field(default_factory=dict)
    recent_latency_ms: deque = field(default_factory=lambda: deque(maxlen=RECENT_FRAMES))
    events: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0

    def summary(self) -> dict[str, Any]:
        """Latency and timing percentiles in ms, frames, misses, events per device."""
        return {
            "frames": self.frames, "missed_frames": self.missed_frames, "seconds": self.seconds,
            "fps": self.frames / self.seconds if self.seconds > 0 else 0.0,
            "latency": self.latency.percentiles(), "waiting": self.waiting.percentiles(),
            "waiting_busy": self.waiting_busy.percentiles(), "waiting_start": self.waiting_start.percentiles(),
            "engine": self.engine.percentiles(),
            "render": self.render.percentiles(), "engine_render": self.engine_render.percentiles(),
            "frame": self.frame.percentiles(),
            "devices": {name: h.percentiles() for name, h in self.devices.items()},
            "events": dict(self.events),
        }


def dropped_count(device: Device) -> int:
    """Everything a device counted as lost (its `dropped` counters by kind, summed)."""
    dropped = getattr(device, "dropped", 0)
    if isinstance(dropped, MappingType):
        return int(sum(dropped.values()))
    return int(dropped or 0)


def device_kind(url: str) -> str:
    """tablet, midi, hid or can, from a device URL's scheme."""
    scheme = url.partition("://")[0].lower().removeprefix("sim+")
    return {"summa": "tablet", "wacom4": "tablet"}.get(scheme, scheme)


def raw_log_name(device: str, url: str) -> str:
    """The file a device's raw input log is written to inside a take directory."""
    return f"{device}.raw"


def open_mapping_devices(devices: MappingType[str, str], *, raw_logs: MappingType[str, Path] | None = None,
                         keep_going: bool = False, warn: Callable[[str], None] | None = None,
                         mapping: Any = None) -> dict[str, Device]:
    """Open every device of a mapping (name -> URL), each with its raw log when given.

    A device that cannot be opened is an error naming the `mapping` file and line of its
    entry, then the device's own error (which says what to check), unless `keep_going`
    (then it is left out, with a warning). Devices already opened are closed on error."""
    from devices import open_device

    opened: dict[str, Device] = {}
    try:
        for name, url in devices.items():
            options: dict[str, Any] = {}
            if raw_logs and name in raw_logs:
                options["log"] = str(raw_logs[name])
            try:
                opened[name] = open_device(url, **options)
            except UserError as exc:
                message = f"{device_entry(mapping, name, url)} cannot be opened: {exc}"
                if not keep_going:
                    raise UserError(message) from None
                if warn is not None:
                    warn(message + "; going on without it (--keep-going)")
    except BaseException:
        for device in opened.values():
            device.close()
        raise
    return opened


def device_entry(mapping: Any, name: str, url: str) -> str:
    """A device of the mapping, for an error: where its [devices] entry is, when known."""
    path = getattr(mapping, "path", None)
    if path is None:
        return f"device {name!r} ({url})"
    line = getattr(mapping, "device_lines", {}).get(name)
    return f"{path}{'' if line is None else f':{line}'}: device {name!r}"


class FaceEngine(Protocol):
    """What the loop asks of the engine (faces_core.Engine): the face for a frame's state."""

    def evaluate(self, intensities: MappingType[str, float], gaze: Gaze = None,
                 pupil: float | None = None) -> Frame: ...


class FaceRenderer(Protocol):
    """What the loop asks of the renderer (faces_core.render.renderer.Renderer): an image."""

    def render(self, frame_or_positions: Frame, normals: np.ndarray | None = None,
               tint: MappingType[str, float] | None = None) -> np.ndarray: ...


class ControlState(Protocol):
    """What the loop asks of the mapping's state (rig.mapping.state.MappingState)."""

    targets: list[str]

    def feed(self, event: ControlEvent) -> list[Command]: ...

    def values(self, t: float) -> dict[str, float]: ...


class PerformanceLoop:
    """The frame clock, the mapping, the engine and the renderer joined; see the module docstring.

    `devices` maps the mapping's device names to open devices. Every event of the show goes
    to `listeners` (rig.show.listener.ShowListener: window, video, take, OSC out...), in
    their order. `clock` is the time source (time.monotonic, the devices' own clock); `t0`
    the show's start on it (default: the first frame's time).
    """

    def __init__(self, mapping: Mapping, devices: MappingType[str, Device], *, engine: FaceEngine,
                 renderer: FaceRenderer | None = None, fps: float = DEFAULT_FPS,
                 state: ControlState | None = None, listeners: Sequence[ShowListener] = (),
                 clock: Callable[[], float] = _time.monotonic, t0: float | None = None,
                 latency: str = "fixed"):
        from rig.mapping.state import MappingState

        if not fps > 0 or not math.isfinite(fps):
            raise UserError(f"--fps must be a positive number, got {fps}")
        if latency not in LATENCY_MODES:
            raise UserError(f"--latency must be one of {', '.join(LATENCY_MODES)}, got {latency!r}")
        self.latency = latency
        self.mapping = mapping
        self.devices = dict(devices)
        self.engine = engine
        self.renderer = renderer
        self.fps = float(fps)
        self.period = 1.0 / self.fps
        self.state: ControlState = state if state is not None else MappingState(mapping)
        self.listeners: list[ShowListener] = list(listeners)
        self.clock = clock
        self.stats = LoopStats()
        self.consumed: dict[str, int] = {name: 0 for name in self.devices}
        self.status = {name: DeviceStatus(name, mapping.devices.get(name, getattr(d, "url", name)),
                                          device_kind(mapping.devices.get(name, getattr(d, "url", name))),
                                          connected=bool(getattr(d, "connected", True)))
                       for name, d in self.devices.items()}
        self.frame = -1
        self.t0 = t0
        self._stop = threading.Event()
        self._arrived = threading.Event()   # set by the devices' listeners (low latency)
        self._started = False
        self._finished = False
        self.last_values: dict[str, float] = {}
        self.last_report: FrameReport | None = None
        self._last_ready: float | None = None  # when the frame before was ready (clock time)

    # -- control ------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask the loop to stop after the current frame (thread-safe; signal handlers call it)."""
        self._stop.set()
        self._arrived.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def simulations_finished(self) -> bool:
        """True when every device is a simulator that has played its whole scenario."""
        from sim.simulator import simulator_of

        sims = [simulator_of(d) for d in self.devices.values()]
        return bool(sims) and all(s is not None and s.finished.is_set() for s in sims)

    def start(self) -> None:
        """Tell the listeners the show starts (once; `run` and the first `step` do it)."""
        if not self._started:
            self._started = True
            for listener in self.listeners:
                listener.started(self)

    def finish(self) -> None:
        """Tell every listener the show is over (once), each even when one before it failed;
        the first failure is raised after all were told."""
        if self._finished:
            return
        self._finished = True
        failure: BaseException | None = None
        for listener in self.listeners:
            try:
                listener.stopped(self)
            except BaseException as exc:  # noqa: BLE001 - every listener closes its file first
                failure = failure or exc
        if failure is not None:
            raise failure

    # -- one frame ----------------------------------------------------------------------
    def take_events(self) -> dict[str, list[ControlEvent]]:
        """Everything waiting on each device's queue, renamed to the mapping's device name."""
        taken: dict[str, list[ControlEvent]] = {}
        for name, device in self.devices.items():
            events = device.poll()
            if events and events[0].device != name:
                events = [dataclasses.replace(e, device=name) for e in events]
            taken[name] = events
        return taken

    def step(self, now: float, frame: int | None = None) -> FrameReport:
        """Make one frame at time `now` (the clock's time): events, mapping, engine, render.
        `frame` is its number (default: the one after the last; never lower than that)."""
        from rig.mapping.targets import frame_state

        self.start()
        if self.t0 is None:
            self.t0 = now
        self.frame = self.frame + 1 if frame is None else max(self.frame + 1, frame)
        time_s = now - self.t0
        t = self.t0 + time_s
        for listener in self.listeners:
            listener.frame_starting(self.frame, t, self)
        newest: dict[str, float] = {}
        for name, events in self.take_events().items():
            status = self.status[name]
            for event in events:
                self._feed(name, event)
            if events:
                self.consumed[name] += len(events)
                status.events += len(events)
                data = [e.time for e in events if e.control != CONNECTION]
                if data:
                    newest[name] = max(data)
            status.dropped = dropped_count(self.devices[name])
        values = self.state.values(t)
        self.last_values = values
        started = _time.perf_counter()
        shown: MappingType[str, float] = values
        for listener in self.listeners:
            shown = listener.face(self.frame, shown)
        shown = dict(shown)
        fs = frame_state(shown, self.frame)
        result = self.engine.evaluate(fs.intensities, gaze=fs.gaze, pupil=fs.pupil)
        engine_done = _time.perf_counter()
        image = None
        if self.renderer is not None:
            image = self.renderer.render(result, tint=fs.tint)
        render_done = _time.perf_counter()
        ready = self.clock()
        if newest:
            self._count_waiting(max(newest.values()), now)
        self._last_ready = ready
        latency = {name: (ready - stamp) * 1000.0 for name, stamp in newest.items()}
        report = FrameReport(
            frame=self.frame, time=time_s, values=values, engine_ms=(engine_done - started) * 1000.0,
            render_ms=(render_done - engine_done) * 1000.0, frame_ms=(ready - now) * 1000.0,
            latency_ms=(ready - max(newest.values())) * 1000.0 if newest else None,
            device_latency_ms=latency, missed=self.stats.missed_frames, consumed=dict(self.consumed),
            shown=shown)
        self._count(report)
        self.last_report = report
        for listener in self.listeners:
            listener.frame_made(report, image, self)
        return report

    def last_step(self) -> FrameReport:
        """One more frame, now, in the slot of its time (a show's last, after its devices
        closed: what they delivered before closing)."""
        now = self.clock()
        if self.t0 is not None:
            self.frame = max(self.frame, int((now - self.t0) // self.period) - 1)
        return self.step(now)

    def slot(self, now: float) -> int:
        """The frame slot `now` falls in (counted from t0)."""
        return int((now - (self.t0 if self.t0 is not None else now)) // self.period)

    def _feed(self, name: str, event: ControlEvent) -> None:
        status = self.status[name]
        if event.control == CONNECTION:
            connected = event.value > 0.5
            if connected != status.connected:
                status.connected = connected
                if not connected:
                    status.gaps += 1
                for listener in self.listeners:
                    listener.device_changed(name, connected, event.time - (self.t0 or 0.0), self)
        for command in self.state.feed(event) or ():
            for listener in self.listeners:
                listener.command(command, self)

    def _count_waiting(self, arrived: float, start: float) -> None:
        """Split the newest event's wait for its frame to start: the part while the frame
        before was still being made, and the part from then (or the arrival) to the start."""
        before = self._last_ready if self._last_ready is not None else arrived
        busy = min(max(0.0, before - arrived), max(0.0, start - arrived))
        self.stats.waiting_busy.add(busy * 1000.0)
        self.stats.waiting_start.add(max(0.0, start - max(arrived, before)) * 1000.0)

    def _count(self, report: FrameReport) -> None:
        stats = self.stats
        stats.frames += 1
        stats.engine.add(report.engine_ms)
        stats.render.add(report.render_ms)
        stats.engine_render.add(report.engine_ms + report.render_ms)
        stats.frame.add(report.frame_ms)
        if report.latency_ms is not None:
            stats.latency.add(report.latency_ms)
            stats.waiting.add(max(0.0, report.latency_ms - report.engine_ms - report.render_ms))
            stats.recent_latency_ms.append(report.latency_ms)
        for name, ms in report.device_latency_ms.items():
            if name not in stats.devices:
                stats.devices[name] = Histogram()
            stats.devices[name].add(ms)
        stats.events = {name: s.events for name, s in self.status.items()}

    # -- the clock ----------------------------------------------------------------------
    def run(self, *, duration: float | None = None, until_simulations_end: bool = False,
            max_frames: int | None = None, realtime: bool = True,
            handle_signals: bool = False) -> LoopStats:
        """Run frames until `duration` seconds, the simulators' end, `max_frames`, or `stop()`
        (a listener's, e.g. the window closed; Ctrl-C with `handle_signals`). With `realtime` False
        the frames follow one another as fast as they go (benchmarks); frame slots are then
        still `1/fps` apart in the recorded time base only if the caller's clock says so.
        A low-latency loop (`latency` "low") makes its frames on arrival; see the module docstring."""
        if self.latency == "low":
            return self._run_on_arrival(duration=duration, until_simulations_end=until_simulations_end,
                                        max_frames=max_frames, handle_signals=handle_signals)
        previous = self._install_signals() if handle_signals else None
        self.start()
        start = self.clock()
        if self.t0 is None:
            self.t0 = start
        next_slot = start
        if self.frame < 0:   # frames count slots from t0: frame f is made f/fps into the show
            first = max(0, math.ceil((start - self.t0) / self.period - 1e-9))
            self.frame = first - 1
            next_slot = self.t0 + first * self.period
        tail_end: float | None = None
        try:
            while not self._stop.is_set():
                now = self.clock()
                if realtime:
                    if now < next_slot:
                        _time.sleep(next_slot - now)
                        now = self.clock()
                    late = int((now - next_slot) // self.period)
                    if late > 0:
                        self.stats.missed_frames += late
                        self.frame += late
                        next_slot += late * self.period
                    next_slot += self.period
                self.step(now)
                elapsed = now - start
                if duration is not None and elapsed + self.period > duration + 1e-9:
                    break
                if max_frames is not None and self.stats.frames >= max_frames:
                    break
                if until_simulations_end and tail_end is None and self.simulations_finished():
                    tail_end = elapsed + SIMULATION_TAIL_S  # what is still on the wire arrives
                if tail_end is not None and elapsed >= tail_end:
                    break
        except KeyboardInterrupt:
            pass
        finally:
            self.stats.seconds = self.clock() - start
            if previous is not None:
                self._restore_signals(previous)
        return self.stats

    def _run_on_arrival(self, *, duration: float | None, until_simulations_end: bool,
                        max_frames: int | None, handle_signals: bool) -> LoopStats:
        """The low-latency clock: a frame when an event arrives, at most one a slot."""
        previous = self._install_signals() if handle_signals else None
        self.start()
        start = self.clock()
        if self.t0 is None:
            self.t0 = start
        for device in self.devices.values():
            device.add_listener(self._on_event)
        self._arrived.set()                    # a first frame of what is waiting (or of the rest face)
        tail_end: float | None = None
        try:
            while not self._stop.is_set():
                now = self.clock()
                next_slot = self.t0 + (self.slot(now) + 1) * self.period
                if not self._arrived.is_set():
                    self._arrived.wait(max(0.0, next_slot - now))
                now = self.clock()                 # after the wake: never before the event that woke it
                if self._stop.is_set():
                    break
                arrived = self._arrived.is_set()
                due = arrived or self._moving(now)
                if due:
                    slot = self.slot(now)
                    if slot <= self.frame:         # this slot has its frame: the next slot's start
                        wait = self.t0 + (self.frame + 1) * self.period - now
                        if wait > 0:
                            _time.sleep(wait)
                        now = self.clock()
                        slot = max(self.frame + 1, self.slot(now))
                    self._arrived.clear()          # what arrives from here on is the next frame's
                    self.step(now, slot)
                elapsed = now - start
                if duration is not None and elapsed >= duration - 1e-9:
                    break
                if max_frames is not None and self.stats.frames >= max_frames:
                    break
                if until_simulations_end and tail_end is None and self.simulations_finished():
                    tail_end = elapsed + SIMULATION_TAIL_S
                if tail_end is not None and elapsed >= tail_end:
                    break
        except KeyboardInterrupt:
            pass
        finally:
            for device in self.devices.values():
                device.remove_listener(self._on_event)
            self.stats.seconds = self.clock() - start
            if previous is not None:
                self._restore_signals(previous)
        return self.stats

    def _on_event(self, event: ControlEvent) -> None:
        """A device delivered an event (on its own thread): wake the low-latency loop."""
        self._arrived.set()

    def _moving(self, now: float) -> bool:
        """The mapping's values at `now` moved from the last frame's by more than `STILL`
        (a filter settles towards its last sample for a long while, ever more slowly)."""
        values = self.state.values(now)
        last = self.last_values
        return values.keys() != last.keys() or any(abs(v - last[k]) > STILL for k, v in values.items())

    def _install_signals(self) -> dict:
        if threading.current_thread() is not threading.main_thread():
            return {}
        previous = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: self.stop())
        return previous

    @staticmethod
    def _restore_signals(previous: dict) -> None:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
