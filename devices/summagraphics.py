"""Summagraphics MM series tablets (MM 1201, MM 1102 as in the FACES lab): wire protocol.

The puck reports absolute positions as 5-byte binary packets (after ``zb``)::

    byte 1  1  PR  ID  Sx  Sy  B2  B1  B0    PR = 1: puck OUT of proximity; ID: tablet id;
                                             Sx/Sy: sign bits (1 = positive); B: button CODE
    byte 2  0  X6  ..  X0                    x = b2 | b3 << 7   (0 .. 16383)
    byte 3  0  X13 ..  X7
    byte 4  0  Y6  ..  Y0                    y = b4 | b5 << 7
    byte 5  0  Y13 ..  Y7

The button field is a code, not a mask: 1-4 for the single buttons, and chords
collapse (1+2 -> 3, 1+4 -> 5, 2+4 -> 6, three or more -> 7), so code 3 can mean
button 3 or buttons 1 and 2 together: the decoder reports the code as ``button:N``.

This module is pure (no transport): `SummaMMDecoder` turns bytes into events, the
command constants and builders make the host's side of the conversation, and
`run_handshake` drives the initialisation over any `devices.serial_tablet.SerialLink`.
"""
from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from devices.base import PROXIMITY, ControlEvent
from devices.errors import DeviceOpenError
from devices.framing import PHASING_BIT, PhasedDecoder

if TYPE_CHECKING:
    from devices.serial_tablet import SerialLink
from faces_base.errors import UserError

log = logging.getLogger(__name__)

PACKET_LENGTH = 5
PHASING = PHASING_BIT
OUT_OF_PROXIMITY = 0x40
TABLET_ID = 0x20
X_POSITIVE = 0x10
Y_POSITIVE = 0x08
BUTTON_BITS = 0x07
COORD_MAX = 0x3FFF

#: MM 1201 active area, inches (square)
MM1201_AREA_INCHES = 11.7
#: wire format of the MM series after ``z9``: 8 data bits, odd parity, 1 stop bit
SERIAL_DEFAULTS = {"baudrate": 9600, "bytesize": 8, "parity": "O", "stopbits": 1}
#: start + 8 data + parity + stop
BITS_PER_BYTE = 11

# -- commands (ASCII, sent by the host) -----------------------------------------------------
RESET = b"\x00"                 # NUL: reset to power-on defaults; the tablet then needs ~400 ms
RESET_WAIT = 0.4                # seconds to wait after RESET before the next command
QUIET_WAIT = 0.02               # after PROMPT_MODE, long enough for a report in flight (5.2 ms)
PROMPT_MODE = b"B"              # prompt (point) mode: a report only when asked with TRIGGER
STREAM_MODE = b"@"              # stream mode: reports continuously while in proximity
REMOTE_REQUEST = b"D"           # remote request mode (host-polled)
TRIGGER = b"P"                  # send one report now
ABSOLUTE = b"F"                 # absolute coordinates
RELATIVE = b"E"                 # relative coordinates (deltas with sign bits)
ORIGIN_UPPER_LEFT = b"b"        # origin at the upper left corner
BINARY_FORMAT = b"zb"           # binary 5-byte reports (not ASCII)
EIGHT_BITS_ODD = b"z9"          # 8 data bits, odd parity
FIRMWARE_ID = b"z?"             # ask for the firmware id string (CR-terminated reply)
CONFIGURATION = b"a"            # ask for the configuration packet (5 bytes with max X/Y)
SELF_TEST = b"t"                # self test
SELF_TEST_WITH_REPORT = b"w"    # self test, reporting the result

#: lines per inch -> resolution command letter
RESOLUTION_LETTERS = {100: b"d", 200: b"e", 254: b"f", 400: b"g", 500: b"h", 508: b"i", 1000: b"j"}
MAX_INCREMENT = 95


def resolution_command(lpi: int) -> bytes:
    """The letter that sets `lpi` lines per inch."""
    try:
        return RESOLUTION_LETTERS[int(lpi)]
    except (KeyError, ValueError):
        raise UserError(f"Summagraphics resolution {lpi} lpi not available; choose one of "
                        + ", ".join(str(k) for k in RESOLUTION_LETTERS)) from None


def increment_command(counts: int) -> bytes:
    """``I`` + chr(32 + n): in stream mode, report only after moving at least `counts` counts."""
    if not 0 <= counts <= MAX_INCREMENT:
        raise UserError(f"Summagraphics increment must be 0..{MAX_INCREMENT}, not {counts}")
    return b"I" + bytes([32 + counts])


def lpi_for_letter(letter: int) -> int | None:
    """The lines per inch a resolution letter selects, or None if it is not one."""
    for lpi, cmd in RESOLUTION_LETTERS.items():
        if cmd[0] == letter:
            return lpi
    return None


def active_counts(lpi: int, area_inches: float = MM1201_AREA_INCHES) -> int:
    """Counts across the active area at `lpi`: what a normalised value of 1.0 means."""
    return max(1, round(area_inches * lpi))


def init_sequence(*, lpi: int = 500, increment: int = 0, mode: str = "stream") -> list[tuple[bytes, str]]:
    """The commands of the initialisation after the reset, in order, each with its purpose.

    Replies are expected after FIRMWARE_ID (CR-terminated text) and CONFIGURATION
    (5 bytes); `run_handshake` reads them. The resolution is set before the
    configuration is asked for so that max X/Y come in working counts, and the mode
    comes last so that no report is streamed before the format is settled.
    """
    if mode not in ("stream", "point"):
        raise UserError(f"Summagraphics mode must be stream or point, not {mode!r}")
    return [
        (PROMPT_MODE, "quiet: no reports while configuring"),
        (FIRMWARE_ID, "firmware id (reply ends with CR)"),
        (resolution_command(lpi), f"{lpi} lines per inch"),
        (CONFIGURATION, "configuration packet with max X/Y"),
        (BINARY_FORMAT, "binary 5-byte reports"),
        (EIGHT_BITS_ODD, "8 data bits, odd parity"),
        (ORIGIN_UPPER_LEFT, "origin upper left"),
        (increment_command(increment), f"increment {increment}"),
        (ABSOLUTE, "absolute coordinates"),
        (STREAM_MODE if mode == "stream" else PROMPT_MODE, f"{mode} mode"),
    ]


def button_code(buttons: Iterable[int]) -> int:
    """The code the tablet sends for the puck buttons held (numbers 1-4).

    One button gives its number; chords collapse: 1+2 -> 3, 1+4 -> 5, 2+4 -> 6,
    three or more -> 7 (two buttons are OR-ed, the way the codes are built).
    """
    held = {int(b) for b in buttons if int(b) > 0}
    if not held:
        return 0
    if len(held) >= 3:
        return 7
    code = 0
    for b in held:
        code |= b
    return min(code, 7)


def encode_report(x: int, y: int, *, code: int = 0, in_proximity: bool = True, tablet_id: int = 0) -> bytes:
    """One 5-byte absolute report (what the tablet sends; the simulator and tests use it)."""
    header = PHASING | (code & BUTTON_BITS)
    if not in_proximity:
        header |= OUT_OF_PROXIMITY
    if tablet_id:
        header |= TABLET_ID
    if x >= 0:
        header |= X_POSITIVE
    if y >= 0:
        header |= Y_POSITIVE
    ax, ay = min(abs(int(x)), COORD_MAX), min(abs(int(y)), COORD_MAX)
    return bytes([header, ax & 0x7F, ax >> 7, ay & 0x7F, ay >> 7])


def decode_configuration(packet: bytes) -> tuple[int, int]:
    """Max X and Y from the 5-byte configuration packet (laid out like a report)."""
    if len(packet) != PACKET_LENGTH:
        raise ValueError(f"configuration packet must be {PACKET_LENGTH} bytes, got {len(packet)}")
    return packet[1] | packet[2] << 7, packet[3] | packet[4] << 7


@dataclass(frozen=True)
class Report:
    """One decoded packet."""

    x: int
    y: int
    code: int
    in_proximity: bool
    tablet_id: int


def parse_report(packet: bytes) -> Report:
    """Decode one whole 5-byte packet (no framing checks beyond the length)."""
    header = packet[0]
    x = packet[1] | packet[2] << 7
    y = packet[3] | packet[4] << 7
    if not header & X_POSITIVE:
        x = -x
    if not header & Y_POSITIVE:
        y = -y
    return Report(x, y, header & BUTTON_BITS, not header & OUT_OF_PROXIMITY, 1 if header & TABLET_ID else 0)


class SummaMMDecoder(PhasedDecoder):
    """Bytes from a Summagraphics MM tablet -> control events; never raises on bad input.

    Framing (`devices.framing.PhasedDecoder`): bytes are dropped until one with bit 7
    set (the phasing bit) starts a packet; a bit-7 byte arriving mid-packet restarts
    the packet there. Events:
    ``proximity`` (status) when the puck enters or leaves, ``x`` / ``y`` when they
    change (raw = counts, value = counts / active area counts, clamped to [0, 1];
    y grows downwards from the upper left origin), ``button:N`` down/up when the
    button code changes (released when the puck leaves proximity).
    """

    packet_length = PACKET_LENGTH

    def __init__(self, device: str = "summa", *, lpi: int = 500, area_inches: float = MM1201_AREA_INCHES):
        self.device = device
        self.lpi = lpi
        self.extent = active_counts(lpi, area_inches)
        self.reset()

    def forget_state(self) -> None:
        self.in_proximity: bool | None = None
        self.code = 0
        self.x: int | None = None
        self.y: int | None = None

    def packet_events(self, packet: bytes, t: float) -> list[ControlEvent]:
        return self._report(parse_report(packet), t)

    def _value(self, counts: int) -> float:
        return min(1.0, max(0.0, counts / self.extent))

    def _report(self, report: Report, t: float) -> list[ControlEvent]:
        out: list[ControlEvent] = []
        if not report.in_proximity:
            if self.in_proximity is not False:
                if self.code:
                    out.append(ControlEvent.button(self.device, f"button:{self.code}", False, t))
                    self.code = 0
                out.append(ControlEvent(self.device, PROXIMITY, 0, 0.0, t, kind="status"))
                self.in_proximity = False
            return out
        if self.in_proximity is not True:
            out.append(ControlEvent(self.device, PROXIMITY, 1, 1.0, t, kind="status"))
            self.in_proximity = True
        if report.x != self.x:
            out.append(ControlEvent(self.device, "x", report.x, self._value(report.x), t))
            self.x = report.x
        if report.y != self.y:
            out.append(ControlEvent(self.device, "y", report.y, self._value(report.y), t))
            self.y = report.y
        if report.code != self.code:
            if self.code:
                out.append(ControlEvent.button(self.device, f"button:{self.code}", False, t))
            if report.code:
                out.append(ControlEvent.button(self.device, f"button:{report.code}", True, t))
            self.code = report.code
        return out


@dataclass(frozen=True)
class SummaInfo:
    """What the tablet told us during the handshake."""

    firmware: str
    max_x: int
    max_y: int
    lpi: int


def run_handshake(link: SerialLink, *, lpi: int = 500, increment: int = 0, mode: str = "stream",
                  reply_timeout: float = 1.0) -> SummaInfo:
    """Initialise the tablet over `link` (a `devices.serial_tablet.SerialLink`).

    Reset, wait, quieten, read the firmware id (a clear error if nothing answers),
    set the resolution, read the configuration, then format, parity, origin,
    increment, absolute mode and finally the reporting mode.
    """
    sequence = init_sequence(lpi=lpi, increment=increment, mode=mode)
    link.write(RESET)
    link.sleep(RESET_WAIT)
    firmware = ""
    max_x = max_y = 0
    for command, _purpose in sequence:
        if command == FIRMWARE_ID:
            link.sleep(QUIET_WAIT)  # let a report already on the wire finish before discarding
            link.discard_input()
            link.write(command)
            reply = link.read_until(b"\r", reply_timeout)
            if not reply.endswith(b"\r"):
                raise DeviceOpenError(
                    link.name, f"no answer from the tablet to the firmware id request (z?) within {reply_timeout:g} s",
                    f"check that it is switched on, the cable, and the serial settings ({link.settings_text()})")
            firmware = "".join(c for c in reply[:-1].decode("ascii", "replace") if c.isprintable()).strip()
        elif command == CONFIGURATION:
            link.write(command)
            packet = link.read_exact(PACKET_LENGTH, reply_timeout)
            if len(packet) == PACKET_LENGTH and packet[0] & PHASING:
                max_x, max_y = decode_configuration(packet)
            else:  # only informative: positions are normalised by the active area
                log.warning("%s: no configuration packet after 'a' (got %s); max X/Y unknown",
                            link.name, packet.hex(" ") or "nothing")
        else:
            link.write(command)
    return SummaInfo(firmware, max_x, max_y, lpi)
