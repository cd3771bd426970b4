"""Live Link Face: ARKit face capture from an iPhone, as UDP packets (default port 11111).

``livelink://127.0.0.1:11111?subject=NAME`` listens for the Live Link Face app (or any
sender of its packets). Every field is big-endian, as Unreal's ``FNboSerialize`` writes it
(``AppleARKitLiveLinkSource.cpp``; PyLiveLinkFace):

    u8  packet version (6)
    u32 length + UTF-8   device id
    u32 length + UTF-8   subject name
    i32 frame number, f32 subframe, i32 fps numerator, i32 fps denominator
    u8  count (61), then count x f32: the 52 blendshapes in Apple's order, then head
        yaw/pitch/roll and each eye's yaw/pitch/roll (devices.arkit.CHANNELS)

so a packet is 270 + len(id) + len(name) bytes. A packet of another version, cut short,
with a count other than the values present, or with values that are not numbers is
counted (``device.dropped``) and dropped, never fatal. Controls are the channel names,
``arkit:mouthSmileLeft``; a control's event comes when its value changes.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from devices.arkit import BLENDSHAPES, CHANNELS, control
from devices.base import ControlEvent
from devices.udp import UdpDevice, listen_address
from devices.url import DeviceURL

VERSION = 6
DEFAULT_PORT = 11111
#: a packet is 270 bytes plus its two strings; ids are 36-character UUIDs, names short
MAX_PACKET = 1024

WRONG_VERSION = "wrong version packets"
TRUNCATED = "truncated packets"
WRONG_COUNT = "wrong count packets"
MALFORMED = "malformed packets"
OTHER_SUBJECT = "other subject packets"


class MalformedPacket(ValueError):
    """A packet that does not follow the layout; `kind` says how (a drop-counter kind)."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class LiveLinkFrame:
    """One decoded packet."""

    device_id: str
    subject: str
    frame: int
    subframe: float
    fps: tuple[int, int]
    values: tuple[float, ...]          # in CHANNELS order, as many as the packet carried

    def channels(self) -> dict[str, float]:
        return dict(zip(CHANNELS, self.values))


def _string(data: bytes, at: int, what: str) -> tuple[str, int]:
    if at + 4 > len(data):
        raise MalformedPacket(TRUNCATED, f"cut short before the {what} length")
    (length,) = struct.unpack_from(">I", data, at)
    at += 4
    if at + length > len(data):
        raise MalformedPacket(TRUNCATED, f"{what} of {length} bytes runs past the packet's end")
    try:
        return data[at:at + length].decode("utf-8"), at + length
    except UnicodeDecodeError:
        raise MalformedPacket(MALFORMED, f"{what} is not UTF-8") from None


def decode_packet(data: bytes) -> LiveLinkFrame:
    """Decode one Live Link Face packet; raise `MalformedPacket` when it breaks the layout."""
    if not data:
        raise MalformedPacket(TRUNCATED, "empty packet")
    if data[0] != VERSION:
        raise MalformedPacket(WRONG_VERSION, f"packet version {data[0]}, expected {VERSION}")
    device_id, at = _string(data, 1, "device id")
    subject, at = _string(data, at, "subject name")
    if at + 17 > len(data):
        raise MalformedPacket(TRUNCATED, "cut short before the frame time and count")
    frame, subframe, numerator, denominator, count = struct.unpack_from(">ifiiB", data, at)
    at += 17
    present, extra = divmod(len(data) - at, 4)
    if extra or count != present:
        raise MalformedPacket(WRONG_COUNT, f"count {count} but {len(data) - at} bytes of values")
    if count > len(CHANNELS):
        raise MalformedPacket(WRONG_COUNT, f"count {count}, at most {len(CHANNELS)} channels exist")
    values = struct.unpack_from(f">{count}f", data, at)
    if not all(math.isfinite(v) for v in values):
        raise MalformedPacket(MALFORMED, "a value is not a finite number")
    return LiveLinkFrame(device_id, subject, frame, subframe, (numerator, denominator), values)


def encode_packet(frame: LiveLinkFrame, *, version: int = VERSION) -> bytes:
    """The packet Live Link Face sends for `frame`: `decode_packet` read backwards (the simulated
    phone and the rig's Live Link output send it)."""
    ident, subject = frame.device_id.encode("utf-8"), frame.subject.encode("utf-8")
    return (struct.pack(">BI", version, len(ident)) + ident + struct.pack(">I", len(subject)) + subject
            + struct.pack(">ifiiB", frame.frame, frame.subframe, frame.fps[0], frame.fps[1], len(frame.values))
            + struct.pack(f">{len(frame.values)}f", *frame.values))


class LiveLinkDecoder:
    """Packets to events: one per channel whose value changed; bad packets counted, dropped."""

    def __init__(self, device: str = "livelink", subject: str | None = None):
        self.device = device
        self.subject = subject
        self.last: LiveLinkFrame | None = None
        self._values: dict[str, float] = {}
        self._dropped: dict[str, int] = {}

    def reset(self) -> None:
        self._values.clear()

    def take_dropped(self) -> dict[str, int]:
        dropped, self._dropped = self._dropped, {}
        return dropped

    def feed(self, data: bytes, time: float | None = None) -> list[ControlEvent]:
        t = 0.0 if time is None else time
        try:
            frame = decode_packet(bytes(data))
        except MalformedPacket as exc:
            self._dropped[exc.kind] = self._dropped.get(exc.kind, 0) + 1
            return []
        if self.subject is not None and frame.subject != self.subject:
            self._dropped[OTHER_SUBJECT] = self._dropped.get(OTHER_SUBJECT, 0) + 1
            return []
        self.last = frame
        events = []
        for i, (name, value) in enumerate(zip(CHANNELS, frame.values)):
            if self._values.get(name) == value:
                continue
            self._values[name] = value
            low = 0.0 if i < len(BLENDSHAPES) else -1.0
            raw = struct.unpack(">I", struct.pack(">f", value))[0]     # the f32 on the wire, bit for bit
            events.append(ControlEvent(self.device, control(name), raw, min(max(value, low), 1.0), t))
        return events


class LiveLinkDevice(UdpDevice):
    def describe(self) -> str:
        last = getattr(self.decoder, "last", None)
        where = super().describe()
        if last is None:
            return where
        return f"{where}; subject {last.subject!r} at {last.fps[0]}/{last.fps[1]} fps"


OPTIONS = ("subject", "allow_remote", "log")


def decoder_for(url: DeviceURL, notes: dict[str, str]) -> LiveLinkDecoder:
    """The decoder replaying a raw log of `url`."""
    return LiveLinkDecoder(url.text, url.get_str("subject"))


def open_url(url: DeviceURL, *, after_open=None, default_port: int = DEFAULT_PORT) -> LiveLinkDevice:
    """``livelink://[HOST:PORT][?subject=NAME][&allow_remote=1][&log=FILE]``."""
    url.check_options(OPTIONS if after_open is None else (*OPTIONS, "scenario", "rate", "loop"))
    host, port = listen_address(url, default_port)
    return LiveLinkDevice(url.text, host, port, LiveLinkDecoder(url.text, url.get_str("subject")),
                          max_size=MAX_PACKET, raw_log=url.raw_log, after_open=after_open)
