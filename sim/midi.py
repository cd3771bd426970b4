"""A simulated MIDI control surface: a scenario played as raw MIDI bytes.

The surface turns a scenario into the bytes a real surface would put on its MIDI
cable, tick by tick: for each control of the profile whose encoded message changed,
the message (14-bit pairs MSB then LSB, NRPN as CC 99/98/6/38), button presses as note
on / note on with velocity 0, with running status inside each burst (each burst
starts with a full status byte, as surfaces that refresh running status do). Faults
corrupt the stream: ``noise`` inserts random bytes, ``drop`` loses bytes, ``unplug``
makes the port vanish until the end of the fault; when a port connects again the
surface first sends the state of all its controls, as surfaces do when they come back.

`SimulatedMidiInput` is a mido input port (``mido.ports.BaseInput``) whose messages
come from parsing those bytes with mido's parser, so everything after the wire is the
real decoding path. `SimulatedMidiOutput` is the surface's output port: the messages
the rig sends it (motorised fader positions, LEDs) are kept, as raw bytes, in the
surface's `received`.
``sim+midi://?scenario=FILE&profile=cc14&rate=100`` opens the
MIDI driver on such a port; ``din=1`` paces the bytes at 31250 baud as a DIN cable does
(a 3-byte message takes 0.96 ms), instead of USB MIDI's unpaced delivery.
"""
from __future__ import annotations

import math
import queue
import random
import threading
import time as _time
from collections import deque
from collections.abc import Callable, Iterator

import mido

from devices.midi import MidiDevice
from devices.midi_messages import RunningStatusFramer, encode, with_running_status
from devices.midi_profiles import MidiProfile, load_midi_profile
from devices.url import DeviceURL
from sim.pacing import paced
from sim.scenario import Scenario, scenario_for
from sim.simulator import attach_simulator

DEFAULT_RATE = 100.0  # ticks per second: how often the surface scans its controls
DIN_BAUD = 31250      # a 5-pin DIN MIDI cable: 10 bits a byte, 0.96 ms for a 3-byte message


def midi_wire(scenario: Scenario, profile: MidiProfile, rate: float = DEFAULT_RATE) -> Iterator[tuple[float, bytes]]:
    """(time, bytes) for each tick that puts bytes on the wire, faults applied."""
    last: dict[str, bytes] = {}
    drop = 0
    for sample in scenario.sample(rate):
        unplugged = scenario.unplugged(sample.t)
        messages: list[bytes] = []
        for name, control in profile.controls.items():
            if control.type in ("note", "touch"):
                continue
            value = sample.values.get(name)
            if value is None:
                continue
            encoded = b"".join(encode(profile, control, value))
            if last.get(name) != encoded:
                last[name] = encoded
                messages.extend(encode(profile, control, value))
        for button in sample.buttons:
            control = profile.controls.get(button.control)
            if control is not None and control.type in ("note", "touch"):
                messages.extend(encode(profile, control, 1.0, pressed=button.pressed))
        data = bytearray()
        for fault in sample.faults:
            if fault.kind == "noise":
                data += random.Random(fault.seed).randbytes(fault.count)
            elif fault.kind == "drop":
                drop += fault.count
        data += with_running_status(messages)
        if drop:
            lost = min(drop, len(data))
            data, drop = data[lost:], drop - lost
        if data and not unplugged:
            yield sample.t, bytes(data)


def state_bytes(scenario: Scenario, profile: MidiProfile, t: float) -> bytes:
    """Every control's message at `t`: what the surface sends when a port connects again."""
    messages: list[bytes] = []
    for name, control in profile.controls.items():
        if control.type not in ("note", "touch") and name in scenario.curves:
            messages.extend(encode(profile, control, scenario.curves[name].value(t)))
    return with_running_status(messages)


class SimulatedSurface:
    """Plays a scenario's MIDI bytes in real time to whichever port is connected."""

    def __init__(self, scenario: Scenario, profile: MidiProfile, rate: float = DEFAULT_RATE, *, din: bool = False):
        self.scenario = scenario
        self.profile = profile
        self.rate = rate
        #: pace the bytes at 31250 baud, as on a DIN cable (USB MIDI, the default, is not paced)
        self.din = din
        self._wire_free_at = 0.0
        self._wires: list[queue.Queue[bytes | None]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._start = 0.0
        self._plugged = True
        self._watched = -math.inf   # when the cable was last looked at (seconds into the scenario)
        #: (time.monotonic() sent, bytes) for the latest chunks put on the wire
        self.sent: deque[tuple[float, bytes]] = deque(maxlen=100_000)
        #: set once the whole scenario has been played
        self.finished = threading.Event()
        #: (time.monotonic() received, the message's bytes) for each message the rig sent the surface
        self.received: deque[tuple[float, bytes]] = deque(maxlen=100_000)

    def receive(self, message: bytes) -> None:
        """The rig sent the surface a message (a fader to move, an LED to light)."""
        self.received.append((_time.monotonic(), bytes(message)))

    def received_bytes(self) -> list[bytes]:
        """The messages the rig sent, in order, as raw bytes."""
        return [data for _, data in list(self.received)]

    @property
    def playable(self) -> set[str]:
        """The scenario controls this surface sends: those its profile maps to MIDI messages."""
        return set(self.profile.controls)

    def elapsed(self) -> float:
        return _time.monotonic() - self._start if self._thread is not None else 0.0

    def plugged_in(self) -> bool:
        return not self.scenario.unplugged(self.elapsed())

    def connect(self) -> queue.Queue[bytes | None]:
        """A wire to receive the bytes on; starts the performance on first connection."""
        if not self.plugged_in():
            raise OSError("simulated MIDI surface is unplugged")
        wire: queue.Queue[bytes | None] = queue.Queue()
        with self._lock:
            if self._thread is not None:  # plugged back in: the surface announces its state
                wire.put(state_bytes(self.scenario, self.profile, self.elapsed()))
            self._wires.append(wire)
            if self._thread is None:
                self._start = _time.monotonic()
                self._thread = threading.Thread(target=self._play, name="simulated MIDI surface", daemon=True)
                self._thread.start()
        return wire

    def disconnect(self, wire: queue.Queue) -> None:
        with self._lock:
            if wire in self._wires:
                self._wires.remove(wire)

    def _watch_cable(self, elapsed: float) -> None:
        unplugged = self.scenario.unplugged(elapsed)
        passed = self.scenario.unplug_passed(self._watched, elapsed)   # a pull this thread slept through
        self._watched = elapsed
        if (unplugged or passed) and self._plugged:
            self._broadcast(None)  # the cable is out: connected ports see it go
        self._plugged = not unplugged

    def _play(self) -> None:
        timeline = midi_wire(self.scenario, self.profile, self.rate)
        for _, data in paced(timeline, self._stop, start=self._start, tick=0.01, waiting=self._watch_cable):
            if self.din:
                start = max(_time.monotonic(), self._wire_free_at)
                self._wire_free_at = start + len(data) * 10 / DIN_BAUD
                self._stop.wait(self._wire_free_at - _time.monotonic())  # the last byte arrives
                self._broadcast(data, sent_at=start)
            else:
                self._broadcast(data)
        # the performance lasts its whole duration, the cable watched to the end
        for _ in paced([(self.scenario.duration, None)], self._stop, start=self._start, tick=0.01,
                       waiting=self._watch_cable):
            self.finished.set()

    def _broadcast(self, data: bytes | None, sent_at: float | None = None) -> None:
        with self._lock:
            wires = list(self._wires)
            if data is None:
                self._wires.clear()
        if data is not None:
            self.sent.append((_time.monotonic() if sent_at is None else sent_at, data))
        for wire in wires:
            wire.put(data)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


class SimulatedMidiInput(mido.ports.BaseInput):
    """A mido input port fed by a simulated surface's bytes through mido's parser.

    Without a callback, use it like any mido port (``receive``, ``poll``,
    ``iter_pending``); with ``callback=``, a thread delivers each message to it.
    """

    def __init__(self, surface: SimulatedSurface, callback: Callable[[mido.Message], None] | None = None):
        self._surface = surface
        self._framer = RunningStatusFramer()
        self._stopping = threading.Event()
        self.gone = False
        super().__init__("faces simulated MIDI surface")  # opens: connects to the surface
        self._callback = callback
        self._pump: threading.Thread | None = None
        if callback is not None:
            self._pump = threading.Thread(target=self._deliver, name="simulated MIDI port", daemon=True)
            self._pump.start()

    def _open(self, **kwargs) -> None:
        self._wire = self._surface.connect()

    def _receive(self, block: bool = True) -> None:
        try:
            chunk = self._wire.get(timeout=0.05) if block else self._wire.get_nowait()
        except queue.Empty:
            return
        if chunk is None:
            self.gone = True
            return
        for message in self._framer.feed(chunk):
            self._parser.feed(message)

    def _deliver(self) -> None:
        while not self._stopping.is_set() and not self.gone:
            self._receive(block=True)
            for message in self._parser:
                self._callback(message)

    def _close(self) -> None:
        self._stopping.set()
        self._surface.disconnect(self._wire)
        self._wire.put(None)
        if self._pump is not None and self._pump is not threading.current_thread():
            self._pump.join()


class SimulatedMidiOutput(mido.ports.BaseOutput):
    """The simulated surface's output port: what the rig sends is kept as raw bytes."""

    def __init__(self, surface: SimulatedSurface):
        self._surface = surface
        super().__init__("faces simulated MIDI surface")

    def _send(self, message: mido.Message) -> None:
        self._surface.receive(bytes(message.bytes()))


def open_url(url: DeviceURL) -> MidiDevice:
    """``sim+midi://?scenario=FILE&profile=generic&rate=100&din=0&log=FILE``."""
    url.check_options(["scenario", "profile", "rate", "din", "log"])
    scenario = scenario_for(url)
    profile = load_midi_profile(url.get_str("profile", "generic"))
    rate = url.get_float("rate", DEFAULT_RATE, minimum=1.0, maximum=2000.0)
    surface = SimulatedSurface(scenario, profile, rate, din=bool(url.get_bool("din", False)))
    ports: list[SimulatedMidiInput] = []

    def open_port(callback: Callable[[mido.Message], None]) -> SimulatedMidiInput:
        port = SimulatedMidiInput(surface, callback=callback)
        ports[:] = [port]
        return port

    def is_present() -> bool:
        return bool(ports) and not ports[0].gone and surface.plugged_in()

    def open_output() -> SimulatedMidiOutput:
        if not surface.plugged_in():
            raise OSError("simulated MIDI surface is unplugged")
        return SimulatedMidiOutput(surface)

    device = MidiDevice(url.text, open_port, is_present, profile=profile, raw_log=url.get_str("log"),
                        open_output=open_output)
    device.presence_interval = 0.0  # the simulated cable is checked on every read
    attach_simulator(device, surface)
    return device
