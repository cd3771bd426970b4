"""Wacom Protocol IV serial tablets (UltraPad / Digitizer II era): wire protocol.

The second tablet protocol behind the same tablet driver. Layout of the 7-byte binary
packet, as documented by the Linux kernel's ``wacom_serial4`` driver (taken there from
linuxwacom 0.9.9)::

    byte 1  1  PRX STY  -  BTN P0  X15 X14   PRX: tool in proximity; STY: stylus (1) / cursor (0);
                                             BTN: a button is pressed; P0: extra pressure bit
    byte 2  0  X13 .. X7
    byte 3  0  X6  .. X0
    byte 4  0  B3  B2  B1  B0  P1  Y15 Y14   B: button bits (stylus: tip, side 1, side 2)
    byte 5  0  Y13 .. Y7
    byte 6  0  Y6  .. Y0
    byte 7  0  PS  P7 .. P2                  pressure, sign-offset (PS flips); cursor: wheel

Pressure here is 8 bits, P7..P1 (the one extra bit the kernel assumes by default):
``z = ((b7 & 0x7f) << 1 | P1) ^ 0x80``, 0..255. Buttons are a mask: ``button:N`` is bit
N-1 of the B field.

Host commands are ASCII, CR-terminated. Replies start with ``~`` and the command letter
and end with CR. Only commands confirmed in public driver sources are used.
"""
from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

from devices.base import PROXIMITY, ControlEvent
from devices.errors import DeviceOpenError
from devices.framing import PHASING_BIT, PhasedDecoder

if TYPE_CHECKING:
    from devices.serial_tablet import SerialLink
from faces_base.errors import UserError

PACKET_LENGTH = 7
SYNC = PHASING_BIT
PROXIMITY_BIT = 0x40
STYLUS_BIT = 0x20
BUTTON_FLAG = 0x08
PRESSURE_MAX = 255

#: Protocol IV tablets talk 9600 baud, 8 data bits, no parity, 1 stop bit
SERIAL_DEFAULTS = {"baudrate": 9600, "bytesize": 8, "parity": "N", "stopbits": 1}
BITS_PER_BYTE = 10

# -- commands ------------------------------------------------------------------------------
REQUEST_MODEL = b"~#\r"          # model and ROM version: reply "~#MODEL V1.4\r"
REQUEST_SETTINGS = b"~R\r"       # settings string: reply "~R<hex>,<inc>,<interval>,<res x>,<res y>\r"
REQUEST_MAX_COORDINATES = b"~C\r"  # reply "~C<max x>,<max y>\r"
RESET_TO_PROTOCOL_IV = b"\r#"    # back to Protocol IV binary packets
STOP = b"SP\r"                   # stop sending packets (quiet while configuring)
START = b"ST\r"                  # start sending packets
MULTI_MODE = b"MU1\r"            # multi-mode input (several tools)
ORIGIN_UPPER_LEFT = b"OC1\r"     # origin in the upper left corner
ALL_MACRO_BUTTONS = b"~M0\r"     # enable every macro button
TRANSMIT_MAX_RATE = b"IT0\r"     # transmit interval 0: as fast as the line allows
INCREMENT_OFF = b"IN0\r"         # incremental mode off: report every sample
STREAM_MODE = b"SR\r"            # continuous (stream) mode
PRESSURE_MODE = b"PH1\r"         # pressure mode (PenPartner)
Z_FILTER = b"ZF1\r"              # pressure (z) filter on

#: the commands sent after the queries, in order
SETUP_SEQUENCE = (MULTI_MODE, ORIGIN_UPPER_LEFT, ALL_MACRO_BUTTONS, TRANSMIT_MAX_RATE,
                  INCREMENT_OFF, STREAM_MODE, Z_FILTER, START)

T = TypeVar("T")
log = logging.getLogger(__name__)

#: UD-1212 (12 x 12 in at 1270 lpi), what the simulator pretends to be
DEFAULT_MAX = 15240
DEFAULT_RESOLUTION = 1270


@dataclass(frozen=True)
class WacomReport:
    x: int
    y: int
    pressure: int | None
    buttons: int
    in_proximity: bool
    stylus: bool


def encode_report(x: int, y: int, *, buttons: int = 0, pressure: int | None = None,
                  in_proximity: bool = True, stylus: bool = False) -> bytes:
    """One 7-byte Protocol IV packet (what the tablet sends; the simulator and tests use it)."""
    x = max(0, min(int(x), 0xFFFF))
    y = max(0, min(int(y), 0xFFFF))
    buttons &= 0x0F
    z = 0 if pressure is None else max(0, min(int(pressure), PRESSURE_MAX))
    zz = z ^ 0x80
    b0 = SYNC | (x >> 14) & 0x03
    if in_proximity:
        b0 |= PROXIMITY_BIT
    if stylus:
        b0 |= STYLUS_BIT
    if buttons:
        b0 |= BUTTON_FLAG
    b3 = buttons << 3 | (zz & 1) << 2 | (y >> 14) & 0x03
    b6 = (zz >> 1) & 0x7F if stylus else 0
    return bytes([b0, (x >> 7) & 0x7F, x & 0x7F, b3, (y >> 7) & 0x7F, y & 0x7F, b6])


def parse_report(packet: bytes) -> WacomReport:
    """Decode one whole 7-byte packet."""
    in_prox = bool(packet[0] & PROXIMITY_BIT)
    stylus = bool(packet[0] & STYLUS_BIT)
    buttons = (packet[3] & 0x78) >> 3
    x = (packet[0] & 0x03) << 14 | packet[1] << 7 | packet[2]
    y = (packet[3] & 0x03) << 14 | packet[4] << 7 | packet[5]
    pressure = None
    if in_prox and stylus:
        pressure = (((packet[6] & 0x7F) << 1) | (packet[3] & 0x04) >> 2) ^ 0x80
    return WacomReport(x, y, pressure, buttons, in_prox, stylus)


class WacomIVDecoder(PhasedDecoder):
    """Bytes from a Protocol IV tablet -> control events; never raises on bad input.

    Framing as for the Summagraphics (`devices.framing.PhasedDecoder`): drop bytes until
    the sync bit, restart on a sync bit mid-packet (ASCII replies have no bit 7 and fall
    away). Events: ``proximity`` (status), ``x`` / ``y`` when they change (value =
    counts / max counts from ``~C``), ``pressure`` for a stylus (0..1), ``button:N``
    down/up from the button mask.
    """

    packet_length = PACKET_LENGTH

    def __init__(self, device: str = "wacom4", *, max_x: int = DEFAULT_MAX, max_y: int = DEFAULT_MAX):
        self.device = device
        self.max_x = max(1, int(max_x))
        self.max_y = max(1, int(max_y))
        self.reset()

    def forget_state(self) -> None:
        self.in_proximity: bool | None = None
        self.buttons = 0
        self.x: int | None = None
        self.y: int | None = None
        self.pressure: int | None = None
        self.stylus: bool | None = None

    def packet_events(self, packet: bytes, t: float) -> list[ControlEvent]:
        return self._report(parse_report(packet), t)

    def _buttons(self, new: int, t: float) -> list[ControlEvent]:
        out = []
        for bit in range(4):
            mask = 1 << bit
            if (self.buttons ^ new) & mask:
                out.append(ControlEvent.button(self.device, f"button:{bit + 1}", bool(new & mask), t))
        self.buttons = new
        return out

    def _report(self, report: WacomReport, t: float) -> list[ControlEvent]:
        out: list[ControlEvent] = []
        self.stylus = report.stylus
        if not report.in_proximity:
            if self.in_proximity is not False:
                out.extend(self._buttons(0, t))
                out.append(ControlEvent(self.device, PROXIMITY, 0, 0.0, t, kind="status"))
                self.in_proximity = False
                self.pressure = None
            return out
        if self.in_proximity is not True:
            out.append(ControlEvent(self.device, PROXIMITY, 1, 1.0, t, kind="status"))
            self.in_proximity = True
        if report.x != self.x:
            out.append(ControlEvent(self.device, "x", report.x, min(1.0, report.x / self.max_x), t))
            self.x = report.x
        if report.y != self.y:
            out.append(ControlEvent(self.device, "y", report.y, min(1.0, report.y / self.max_y), t))
            self.y = report.y
        if report.pressure is not None and report.pressure != self.pressure:
            out.append(ControlEvent(self.device, "pressure", report.pressure, report.pressure / PRESSURE_MAX, t))
            self.pressure = report.pressure
        if report.buttons != self.buttons:
            out.extend(self._buttons(report.buttons, t))
        return out


@dataclass(frozen=True)
class WacomInfo:
    """What the tablet told us during the handshake."""

    model: str
    version: str
    max_x: int
    max_y: int
    resolution_x: int
    resolution_y: int


_MODEL = re.compile(r"^~#(?P<model>.*?)\s*V(?P<version>\d+\.\d+)")
_SETTINGS = re.compile(r"^~R([0-9A-Fa-f]+),(\d+),(\d+),(\d+),(\d+)")
_COORDS = re.compile(r"^~C(\d+),(\d+)")


def parse_model(reply: str) -> tuple[str, str]:
    """("UD-1212", "1.4") from "~#UD-1212 V1.4"."""
    m = _MODEL.match(reply.strip())
    if not m:
        raise ValueError(f"not a model reply: {reply!r}")
    return m["model"].strip(" ,"), m["version"]


def parse_settings(reply: str) -> tuple[int, int]:
    """The x and y resolution (lpi) from a "~R..." settings reply."""
    m = _SETTINGS.match(reply.strip())
    if not m:
        raise ValueError(f"not a settings reply: {reply!r}")
    return int(m[4]), int(m[5])


def parse_max_coordinates(reply: str) -> tuple[int, int]:
    """Max x and y from a "~C..." reply."""
    m = _COORDS.match(reply.strip())
    if not m:
        raise ValueError(f"not a coordinates reply: {reply!r}")
    return int(m[1]), int(m[2])


def _ask(link: SerialLink, command: bytes, timeout: float, parse: Callable[[str], T], what: str) -> T:
    """Send a query and parse its reply. Some tablets (the PenPartner) end a reply without
    a CR: what came before the timeout is taken then, as long as it starts with '~'."""
    link.write(command)
    reply = link.read_until(b"\r", timeout)
    text = reply.decode("ascii", "replace")
    # a packet already in flight may precede the reply: take the text from its '~'
    start = text.find("~")
    if start < 0:
        raise DeviceOpenError(
            link.name, f"no answer from the tablet to {command.strip().decode()} ({what}) within {timeout:g} s",
            f"check that it is switched on, the cable, and the serial settings ({link.settings_text()})")
    try:
        return parse(text[start:])
    except ValueError:
        raise UserError(f"{link.name}: unexpected answer to {command.strip().decode()} ({what}): "
                        f"{text[start:].strip()!r}") from None


def run_handshake(link: SerialLink, *, reply_timeout: float = 1.0) -> WacomInfo:
    """Stop the stream, ask model, settings and max coordinates, then configure and start.

    The model must answer (it proves a Protocol IV tablet is there); a tablet that does not
    answer the settings or coordinates queries gets the UD-1212's values, with a warning.
    """
    link.write(STOP)
    link.sleep(0.05)
    link.discard_input()
    model, version = _ask(link, REQUEST_MODEL, reply_timeout, parse_model, "model and ROM version")
    try:
        res_x, res_y = _ask(link, REQUEST_SETTINGS, reply_timeout, parse_settings, "settings")
    except UserError as exc:
        log.warning("%s; assuming %d lpi", exc, DEFAULT_RESOLUTION)
        res_x = res_y = DEFAULT_RESOLUTION
    try:
        max_x, max_y = _ask(link, REQUEST_MAX_COORDINATES, reply_timeout, parse_max_coordinates,
                            "max coordinates")
    except UserError as exc:
        log.warning("%s; assuming %d x %d counts", exc, DEFAULT_MAX, DEFAULT_MAX)
        max_x = max_y = DEFAULT_MAX
    for command in SETUP_SEQUENCE:
        link.write(command)
    return WacomInfo(model, version, max_x, max_y, res_x, res_y)
