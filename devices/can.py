"""CAN-bus slider boxes: frames decoded with a DBC file into control events, on any python-can bus.

A DBC file (cantools) says which frame carries which signal. Each signal becomes a
control named from the signal's name: ``Slider3`` -> ``slider:3``, ``Button2`` ->
``button:2`` (a name ending in a number N gives ``prefix:N``; others are lowercased).
One-bit signals are buttons (down/up on change); the others are axes normalised by
the signal's range in the DBC: unipolar [0, 1], bipolar [-1, 1] when the minimum is
negative. `decode_frame` decodes one frame completely; `CanDecoder` keeps only changes,
since a box repeats every frame at its cycle time (configs/sliderbox.dbc: 100 Hz).

``can://INTERFACE/CHANNEL?dbc=FILE&bitrate=500000&log=take.asc`` opens any python-can
interface (``virtual``, ``socketcan``, ``slcan``, ``pcan`` ...), filtered by id/mask to the
DBC's frames, read by a python-can Notifier into a Listener. ``log=`` records every
raw frame with python-can's loggers (format by suffix: .asc .blf .csv .log .trc);
`replay_log` reads such a log back (can.LogReader, can.MessageSync for real time)
through the same decoder. When the box falls silent for ``timeout`` seconds (default
0.25, 25 cycles), a ``connection`` status event 0.0 says so; 1.0 when frames return. A
reader that was itself held back (the whole rig stalled on a loaded machine) looks once more
before saying so, once the frames that came meanwhile have been handed over.
"""
from __future__ import annotations

import logging
import re
import threading
import time as _time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import cantools

from devices.base import ControlEvent, TransportLost
from devices.errors import DeviceFileNotFound, DeviceOpenError
from devices.push import PushDevice
from devices.url import DeviceURL
from faces_base.errors import FileFormatError, UserError
from faces_base.shipped import local_or_shipped, shipped_path

log = logging.getLogger(__name__)

DEFAULT_DBC = shipped_path("configs/sliderbox.dbc")
LOG_SUFFIXES = (".asc", ".blf", ".csv", ".log", ".trc")
RAW_SUFFIX = ".raw"   # log=FILE.raw: a faces raw log (devices.rawlog) instead of a python-can log
#: a reader looking for a silent box this much later than its read timeout has been held back
HELD_BACK_S = 0.1
_NUMBERED = re.compile(r"^([A-Za-z]+?)_?(\d+)$")


def control_name(signal_name: str) -> str:
    """``Slider3`` -> ``slider:3``; ``Fader_10`` -> ``fader:10``; ``Pedal`` -> ``pedal``."""
    match = _NUMBERED.match(signal_name)
    if match:
        return f"{match.group(1).lower()}:{int(match.group(2))}"
    return signal_name.lower()


@dataclass(frozen=True)
class CanSignal:
    """One signal of one frame, as a control."""

    name: str        # the DBC signal name
    control: str
    button: bool
    scale: float
    offset: float
    minimum: float
    maximum: float

    def normalise(self, raw: int) -> float:
        physical = min(max(raw * self.scale + self.offset, self.minimum), self.maximum)
        lo, hi = self.minimum, self.maximum
        if lo < 0:
            return physical / hi if physical > 0 else (-physical / lo if physical < 0 else 0.0)
        return (physical - lo) / (hi - lo) if hi > lo else 0.0


class CanDatabase:
    """A DBC file loaded for decoding: frames by id, their signals as controls."""

    def __init__(self, db: cantools.database.can.Database, source: str = "<dbc>"):
        self.db = db
        self.source = source
        self.frames: dict[tuple[int, bool], tuple[cantools.database.can.Message, tuple[CanSignal, ...]]] = {}
        for message in db.messages:
            signals = []
            for s in message.signals:
                lo = s.minimum if s.minimum is not None else _natural_min(s)
                hi = s.maximum if s.maximum is not None else _natural_max(s)
                signals.append(CanSignal(s.name, control_name(s.name), s.length == 1, float(s.scale),
                                         float(s.offset), float(lo), float(hi)))
            self.frames[(message.frame_id, message.is_extended_frame)] = (message, tuple(signals))

    @property
    def controls(self) -> list[str]:
        return [s.control for _, signals in self.frames.values() for s in signals]

    def filters(self) -> list[dict]:
        """python-can filters passing only this DBC's frames (exact id, full mask)."""
        return [{"can_id": m.frame_id, "can_mask": 0x1FFFFFFF if m.is_extended_frame else 0x7FF,
                 "extended": m.is_extended_frame} for m in self.db.messages]


def _natural_min(signal) -> float:
    raw = -(1 << (signal.length - 1)) if signal.is_signed else 0
    return raw * signal.scale + signal.offset


def _natural_max(signal) -> float:
    raw = (1 << (signal.length - 1)) - 1 if signal.is_signed else (1 << signal.length) - 1
    return raw * signal.scale + signal.offset


def load_dbc(path: str | Path) -> CanDatabase:
    """Read a DBC file (configs/sliderbox.dbc is found from any folder); a missing or
    malformed file is a UserError naming it."""
    path = local_or_shipped(path)
    if not path.is_file():
        raise DeviceFileNotFound("DBC file", path)
    try:
        db = cantools.database.load_file(str(path), database_format="dbc")
    except Exception as exc:  # noqa: BLE001 - cantools raises several parse error types
        raise UserError(f"{path}: not a readable DBC file: {' '.join(str(exc).split())}") from None
    if not db.messages:
        raise UserError(f"{path}: the DBC file describes no frames")
    return CanDatabase(db, str(path))


class MalformedFrame(ValueError):
    """A frame the DBC describes that does not decode: cut short, or its signals do not fit."""


def decode_frame(message: can.Message, db: CanDatabase, device: str = "can",
                 time: float | None = None) -> list[ControlEvent]:
    """Events for every signal of one frame; frames not in the DBC, remote and error frames give
    none. A frame of the DBC that is cut short or does not decode raises MalformedFrame."""
    if message.is_error_frame or message.is_remote_frame:
        return []
    entry = db.frames.get((message.arbitration_id, bool(message.is_extended_id)))
    if entry is None:
        return []
    definition, signals = entry
    if len(message.data) < definition.length:
        raise MalformedFrame(f"frame 0x{message.arbitration_id:X} {definition.name}: {len(message.data)} "
                             f"data bytes, the DBC says {definition.length}")
    try:
        raw_values = definition.decode(bytes(message.data[:definition.length]), decode_choices=False, scaling=False)
    except cantools.database.DecodeError as exc:
        raise MalformedFrame(f"frame 0x{message.arbitration_id:X} {definition.name}: {exc}") from None
    stamp = message.timestamp if time is None else time
    events = []
    for signal in signals:
        raw = int(raw_values[signal.name])
        if signal.button:
            events.append(ControlEvent(device, signal.control, raw, 1.0 if raw else 0.0, stamp,
                                       kind="button", pressed=bool(raw)))
        else:
            events.append(ControlEvent(device, signal.control, raw, signal.normalise(raw), stamp))
    return events


class CanDecoder:
    """Decodes frames, keeping only signals whose value changed (a box repeats its frames).

    A malformed frame (cut short, not decoding) is logged, skipped and counted as
    "malformed frames" (`take_dropped`, see devices.base): noise on a bus is not fatal.
    """

    def __init__(self, db: CanDatabase, device: str = "can"):
        self.db = db
        self.device = device
        self._malformed = 0
        self.reset()

    def reset(self) -> None:
        self._last: dict[str, int] = {}

    def take_dropped(self) -> dict[str, int]:
        """Frames thrown away since the last call."""
        count, self._malformed = self._malformed, 0
        return {"malformed frames": count} if count else {}

    def feed(self, message: can.Message, time: float | None = None) -> list[ControlEvent]:
        try:
            decoded = decode_frame(message, self.db, self.device, time)
        except MalformedFrame as exc:
            self._malformed += 1
            log.debug("%s: %s", self.device, exc)
            return []
        events = []
        for event in decoded:
            if self._last.get(event.control) != event.raw:
                self._last[event.control] = event.raw
                events.append(event)
        return events


def encode_raw_frame(message: can.Message) -> bytes:
    """A frame as one raw-log chunk: 4 bytes of identifier (bit 31: extended), then its data."""
    ident = (message.arbitration_id & 0x1FFFFFFF) | (0x80000000 if message.is_extended_id else 0)
    return ident.to_bytes(4, "big") + bytes(message.data)


def decode_raw_frame(chunk: bytes) -> can.Message:
    """The frame `encode_raw_frame` wrote."""
    ident = int.from_bytes(chunk[:4], "big")
    return can.Message(arbitration_id=ident & 0x1FFFFFFF, is_extended_id=bool(ident & 0x80000000),
                       data=chunk[4:], is_rx=True)


class RawFrameDecoder:
    """Raw-log chunks back to events through the DBC, as `CanDevice` decoded them live."""

    def __init__(self, db: CanDatabase, device: str = "can"):
        self.decoder = CanDecoder(db, device)

    def reset(self) -> None:
        self.decoder.reset()

    def feed(self, data: bytes, time: float | None = None) -> list[ControlEvent]:
        if len(data) < 4:
            return []
        return self.decoder.feed(decode_raw_frame(data), time)


def decoder_for(url: DeviceURL, notes: dict[str, str] | None = None) -> RawFrameDecoder:
    """The decoder of a CAN device's faces raw log (the DBC the log notes, else the URL's)."""
    notes = notes or {}
    dbc = notes.get("dbc") or url.get_str("dbc", str(DEFAULT_DBC))
    return RawFrameDecoder(load_dbc(dbc), url.text)


def replay_log(path: str | Path, db: CanDatabase, device: str = "can", *, realtime: bool = False,
               node_timeout: float | None = 0.25, status: bool = False) -> list[ControlEvent]:
    """Decode a python-can log (any format LogReader reads) as the live device decoded it.

    Events carry the frames' logged timestamps; with `realtime` the frames are paced as
    recorded (can.MessageSync). A gap longer than `node_timeout` is the box falling
    silent, handled as live (the decoder starts afresh; with `status`, connection
    events 0.0 and 1.0 are included).
    """
    return list(iter_log(path, db, device, realtime=realtime, node_timeout=node_timeout, status=status))


def iter_log(path: str | Path, db: CanDatabase, device: str = "can", *, realtime: bool = False,
             node_timeout: float | None = 0.25, status: bool = False) -> Iterator[ControlEvent]:
    """`replay_log`, one event at a time (for a real-time replay driving the rig)."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"CAN log {path} not found")
    if not any(s.lower() in LOG_SUFFIXES for s in path.suffixes):
        raise UserError(f"{path}: the format of a CAN log comes from its suffix: {', '.join(LOG_SUFFIXES)}")
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:  # noqa: BLE001 - a reader may fail on the file's header already
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise FileFormatError(path, None, f"not a readable {path.suffix.lower()} CAN log: {why}") from None
    decoder = CanDecoder(db, device)
    frames = iter(can.MessageSync(reader) if realtime else reader)
    wanted = set(db.frames)
    last: float | None = None
    count = 0
    try:
        while True:
            try:
                frame = next(frames)
            except StopIteration:
                return
            except Exception as exc:  # noqa: BLE001 - each reader fails in its own way on a damaged file
                why = " ".join(str(exc).split()) or type(exc).__name__
                raise FileFormatError(path, None, f"not a readable {path.suffix.lower()} CAN log: after "
                                                  f"{count} frames, {why}") from None
            count += 1
            if (frame.arbitration_id, bool(frame.is_extended_id)) not in wanted:
                continue  # the live bus filters pass only the DBC's frames
            stamp = frame.timestamp
            if node_timeout is not None and last is not None and stamp - last > node_timeout:
                decoder.reset()
                if status:
                    yield ControlEvent.connection(device, False, last + node_timeout)
                    yield ControlEvent.connection(device, True, stamp)
            last = stamp
            yield from decoder.feed(frame, stamp)
    finally:
        reader.stop()


class _FrameListener(can.Listener):
    """Hands each received frame to the device (runs on the Notifier's thread)."""

    def __init__(self, device: CanDevice):
        self.device = device

    def on_message_received(self, msg: can.Message) -> None:
        self.device._frame_arrived(msg, _time.monotonic())

    def on_error(self, exc: Exception) -> None:
        log.warning("%s: the CAN bus failed: %s", self.device.name, exc)
        self.device._lost.set()


class CanDevice(PushDevice):
    """A CAN bus read through a Notifier; frames decoded with a DBC file.

    The Notifier's thread decodes each frame straight into the device's queue
    (devices.push); the reader thread watches for the box falling silent.
    ``log=FILE.raw`` writes a faces raw log instead of a python-can log: every frame
    with its arrival time and the box falling silent / speaking again, so the log
    replays to the very events the device gave (`decoder_for`)."""

    framing = "packet"

    def __init__(self, url: str, open_bus: Callable[[], can.BusABC], db: CanDatabase, *,
                 log_path: str | None = None, node_timeout: float = 0.25,
                 after_open: Callable[[], None] | None = None):
        raw = log_path is not None and Path(log_path).suffix.lower() == RAW_SUFFIX
        super().__init__(url, raw_log=log_path if raw else None)
        if raw:
            log_path = None
        self.db = db
        self.decoder = CanDecoder(db, self.name)
        self._open_bus = open_bus
        self._bus: can.BusABC | None = None
        self._notifier: can.Notifier | None = None
        self._lost = threading.Event()
        self._logger = _open_logger(log_path) if log_path else None
        if self._logger is not None:
            self.attach(_Stopper(self._logger))
        self.node_timeout = node_timeout
        self._last_frame: float | None = None
        self._node_present = False
        self._seen_once = False
        self._looked: float | None = None   # when `_read` last looked for a silent box
        self._looked_again = False          # ... and put its verdict off to the next look
        self._after_open = after_open

    def describe(self) -> str:
        frames = ", ".join(f"0x{m.frame_id:X} {m.name}" + (f" every {m.cycle_time} ms" if m.cycle_time else "")
                           for m, _ in self.db.frames.values())
        bus = self._bus.channel_info if self._bus is not None else "(not open)"
        return f"CAN {bus}; DBC {self.db.source}: {frames}"

    def _frame_arrived(self, msg: can.Message, stamp: float) -> None:
        # one frame is logged and delivered, or the box found silent, never half of one during
        # the other: the raw log then holds frames and silences in the order they were given
        self._arrived(msg, stamp)

    def _take(self, msg: can.Message, stamp: float) -> None:
        if self._logger is not None:
            self._logger.on_message_received(msg)
        self._last_frame = stamp
        if not self._node_present:
            self._node_present = True
            if self._seen_once:  # the box speaks again after falling silent: its whole state follows
                self.decoder.reset()
                self._mark_raw_connection(True, stamp)
                self._emit(ControlEvent.connection(self.name, True, stamp))
            self._seen_once = True
        self._log_raw(encode_raw_frame(msg), stamp)
        for event in self._feed_decoder(msg, stamp):
            self._emit(event)

    def _open(self) -> None:
        self._lost.clear()
        self.decoder.reset()
        self._note_raw("dbc", str(Path(self.db.source).resolve()))
        try:
            self._bus = self._open_bus()
        except (can.CanError, OSError, ValueError) as exc:
            raise DeviceOpenError(self.name, f"cannot open the CAN bus ({' '.join(str(exc).split())})",
                                  "check that the interface exists and is up (Linux: sudo ip link set can0 up "
                                  "type can bitrate 500000) and that the box is plugged in") from None
        self._notifier = can.Notifier(self._bus, [_FrameListener(self)], timeout=0.05)
        if self._after_open is not None:
            self._after_open()

    def _read(self, timeout: float) -> list[ControlEvent]:
        if self._lost.is_set():
            raise TransportLost(f"{self.name}: CAN bus error")
        return super()._read(timeout)

    def _watch(self) -> None:
        now = _time.monotonic()
        last = self._last_frame
        # a reader that was itself held back (the whole process stalled on a loaded machine)
        # looks once more, after the Notifier has had its turn to hand over the frames that
        # came meanwhile, rather than taking its own pause for the box's silence
        held_back = (self._looked is not None and now - self._looked > self.read_timeout + HELD_BACK_S
                     and not self._looked_again)
        self._looked, self._looked_again = now, held_back
        if not held_back and self._node_present and last is not None and now - last > self.node_timeout:
            self._node_present = False
            self._mark_raw_connection(False, now)
            self._emit(ControlEvent.connection(self.name, False, now))

    def _close(self) -> None:
        notifier, self._notifier = self._notifier, None
        bus, self._bus = self._bus, None
        if notifier is not None:
            notifier.stop()   # frames it hands over meanwhile are delivered too: the raw log has them
        if bus is not None:
            try:
                bus.shutdown()
            except (can.CanError, OSError) as exc:  # a bus that has gone fails to shut down: closing goes on
                log.debug("%s: shutting the CAN bus down: %s", self.name, exc)


class _Stopper:
    """Closes a python-can writer (which stops rather than closes) with the device."""

    def __init__(self, listener: can.Listener):
        self.listener = listener

    def close(self) -> None:
        self.listener.stop()


def _open_logger(path: str) -> can.Listener:
    suffix = Path(path).suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise UserError(f"CAN log {path}: the format comes from the suffix; use one of {', '.join(LOG_SUFFIXES)}")
    try:
        return can.Logger(path)
    except OSError as exc:
        raise UserError(f"cannot write CAN log {path}: {exc.strerror or exc}") from None


def split_target(url: DeviceURL) -> tuple[str, str]:
    """``virtual/sliders`` -> (virtual, sliders); ``slcan//dev/ttyACM0`` -> (slcan, /dev/ttyACM0)."""
    interface, sep, channel = url.target.partition("/")
    if not interface or not sep or not channel:
        raise UserError(f"device URL {url.text!r}: expected can://INTERFACE/CHANNEL, "
                        f"e.g. can://virtual/sliders or can://socketcan/can0")
    return interface.strip().lower(), channel


def open_url(url: DeviceURL) -> CanDevice:
    """``can://INTERFACE/CHANNEL?dbc=FILE&bitrate=N&log=FILE&timeout=S``."""
    url.check_options(["dbc", "bitrate", "log", "timeout", "fd", "data_bitrate"])
    interface, channel = split_target(url)
    if interface not in can.VALID_INTERFACES:
        raise UserError(f"device URL {url.text!r}: unknown python-can interface {interface!r}; known: "
                        + ", ".join(sorted(can.VALID_INTERFACES)))
    db = load_dbc(url.get_str("dbc", str(DEFAULT_DBC)))
    kwargs: dict[str, object] = {}
    if url.has("bitrate"):
        kwargs["bitrate"] = url.get_int("bitrate", minimum=1000, maximum=8_000_000)
    if url.get_bool("fd", False):
        kwargs["fd"] = True
        if url.has("data_bitrate"):
            kwargs["data_bitrate"] = url.get_int("data_bitrate", minimum=1000, maximum=16_000_000)
    timeout = url.get_float("timeout", 0.25, minimum=0.01, maximum=60.0)

    def open_bus() -> can.BusABC:
        return can.Bus(interface=interface, channel=channel, can_filters=db.filters(), **kwargs)

    return CanDevice(url.text, open_bus, db, log_path=url.get_str("log"), node_timeout=timeout)
