"""The serial tablet driver: a Summagraphics MM or Wacom IV tablet on a pyserial port.

URLs::

    summa:///dev/ttyUSB0?lpi=500&mode=stream        Summagraphics MM (9600 8O1)
    summa:///dev/ttyS0?baud=19200&parity=O&increment=2
    wacom4:///dev/ttyS0                             Wacom Protocol IV (9600 8N1)
    summa://loop://                                 any pyserial URL works as the target

Options: ``baud``, ``bytesize`` (7/8), ``parity`` (N/E/O), ``stopbits`` (1/2),
``timeout`` (seconds to wait for each handshake reply, default 1), ``log`` (raw log
path); Summagraphics only: ``lpi`` (100 200 254 400 500 508 1000; default 500),
``mode`` (stream, or point: the driver asks for a report ``rate`` times a second),
``increment`` (0..95 counts), ``area`` (active area in inches, default 11.7 for the
MM 1201), ``rate`` (point-mode polls per second, default 100).

Opening runs the tablet's handshake; if the tablet does not answer, the error says
what to check. When the port fails (cable pulled, USB adapter gone) the device emits
a connection status event and keeps reopening the same path, re-running the handshake
once it is back.
"""
from __future__ import annotations

import os
import time as _time
from typing import Any

import serial

from devices import summagraphics, wacom
from devices.base import ControlEvent, Device, close_quietly
from devices.errors import SERIAL_PERMISSION, DeviceOpenError
from devices.url import DeviceURL
from faces_base.errors import UserError

COMMON_OPTIONS = ("baud", "bytesize", "parity", "stopbits", "timeout", "log")
SUMMA_OPTIONS = ("lpi", "mode", "increment", "area", "rate")


#: the port's read timeout, fixed at open: changing a pyserial timeout reconfigures the
#: line (tcsetattr), which some ports (a pty with odd parity) refuse
READ_TIMEOUT = 0.05


class SerialLink:
    """The few operations a tablet handshake needs, on an open pyserial port (read timeout fixed)."""

    def __init__(self, port: serial.SerialBase, name: str):
        self.port = port
        self.name = name

    def write(self, data: bytes) -> None:
        self.port.write(data)
        self.port.flush()

    def sleep(self, seconds: float) -> None:
        _time.sleep(seconds)

    def discard_input(self) -> None:
        """Drop whatever the tablet sent so far (reports streamed before it was quietened)."""
        self.port.reset_input_buffer()

    def read_until(self, terminator: bytes, timeout: float) -> bytes:
        """Bytes up to and including `terminator`, or what came before `timeout` ran out."""
        deadline = _time.monotonic() + timeout
        data = bytearray()
        while _time.monotonic() < deadline:
            chunk = self.port.read(1)
            if chunk:
                data += chunk
                if data.endswith(terminator):
                    break
        return bytes(data)

    def read_exact(self, count: int, timeout: float) -> bytes:
        """`count` bytes, or fewer if `timeout` ran out."""
        deadline = _time.monotonic() + timeout
        data = bytearray()
        while len(data) < count and _time.monotonic() < deadline:
            data += self.port.read(count - len(data))
        return bytes(data)

    def settings_text(self) -> str:
        p = self.port
        return f"{p.baudrate} baud, {p.bytesize}{p.parity}{int(p.stopbits)}"


def serial_settings(url: DeviceURL, defaults: dict[str, Any]) -> dict[str, Any]:
    """pyserial settings from the URL options over the protocol's defaults."""
    parity = url.get_choice("parity", ["n", "e", "o"], defaults["parity"].lower()) or "n"
    stopbits = url.get_int("stopbits", defaults["stopbits"])
    if stopbits not in (1, 2):
        raise UserError(f"device URL {url.text!r}: option stopbits={stopbits}: expected 1 or 2")
    bytesize = url.get_int("bytesize", defaults["bytesize"])
    if bytesize not in (7, 8):
        raise UserError(f"device URL {url.text!r}: option bytesize={bytesize}: expected 7 or 8")
    return {
        "baudrate": url.get_int("baud", defaults["baudrate"], minimum=50, maximum=4_000_000),
        "bytesize": bytesize,
        "parity": parity.upper(),
        "stopbits": stopbits,
    }


def port_problem(device: str, port: str, exc: Exception) -> UserError:
    """What is wrong with a serial port that would not open, said for people: a port that is
    not there or refuses us is the tablet's open failure; a file that is no port, the URL's."""
    if "://" not in port and not os.path.exists(port):
        return DeviceOpenError(device, f"serial port {port} does not exist",
                               "check that the tablet (or its USB serial adapter) is plugged in; "
                               "`faces devices` lists the serial ports here")
    if "ioctl" in str(exc):
        return UserError(f"{device}: {port} is not a serial port (it takes no serial settings); "
                         "name the tablet's port, e.g. /dev/ttyUSB0")
    if isinstance(exc.__context__, PermissionError) or "Permission denied" in str(exc):
        return DeviceOpenError(device, f"no permission to open serial port {port}", SERIAL_PERMISSION)
    return DeviceOpenError(device, f"cannot open serial port {port} ({exc})",
                           "check that the tablet is plugged in and that no other program has the port open")


def summa_lpi(url: DeviceURL) -> int:
    """The ``lpi`` option: one of the resolutions a Summagraphics MM can be set to (default 500)."""
    lpi = url.get_int("lpi", 500)
    if lpi not in summagraphics.RESOLUTION_LETTERS:
        raise UserError(f"device URL {url.text!r}: option lpi={lpi}: expected one of "
                        + ", ".join(str(k) for k in summagraphics.RESOLUTION_LETTERS) + " lines per inch")
    return lpi


class SerialTablet(Device):
    """A digitising tablet on a serial port, speaking Summagraphics MM or Wacom IV."""

    def __init__(self, url: DeviceURL, *, port: str | None = None, name: str | None = None):
        protocol = url.protocol
        if protocol not in ("summa", "wacom4"):
            raise UserError(f"device URL {url.text!r}: not a serial tablet scheme")
        allowed = COMMON_OPTIONS + (SUMMA_OPTIONS if protocol == "summa" else ())
        url.check_options(allowed)
        self.protocol = protocol
        self.port_name = port or url.target
        if not self.port_name:
            raise UserError(f"device URL {url.text!r}: name the serial port, e.g. {protocol}:///dev/ttyUSB0")
        defaults = summagraphics.SERIAL_DEFAULTS if protocol == "summa" else wacom.SERIAL_DEFAULTS
        self.settings = serial_settings(url, defaults)
        self.reply_timeout = url.get_float("timeout", 1.0, minimum=0.01, maximum=60.0)
        if protocol == "summa":
            self.lpi = summa_lpi(url)
            self.mode = url.get_choice("mode", ["stream", "point"], "stream")
            self.increment = url.get_int("increment", 0, minimum=0, maximum=summagraphics.MAX_INCREMENT)
            self.area = url.get_float("area", summagraphics.MM1201_AREA_INCHES, minimum=0.1, maximum=100.0)
            self.poll_interval = 1.0 / url.get_float("rate", 100.0, minimum=0.1, maximum=1000.0)
        else:
            self.mode = "stream"
        # in point mode a read must not outlast the next poll, or the polls come too seldom
        self.port_timeout = min(READ_TIMEOUT, self.poll_interval / 2) if self.mode == "point" else READ_TIMEOUT
        self.port: serial.SerialBase | None = None
        self.info: summagraphics.SummaInfo | wacom.WacomInfo | None = None
        self._last_poll = 0.0
        super().__init__(url.text, raw_log=url.raw_log, name=name)
        self.decoder = self._new_decoder()

    def _new_decoder(self) -> summagraphics.SummaMMDecoder | wacom.WacomIVDecoder:
        if self.protocol == "summa":
            return summagraphics.SummaMMDecoder(self.name, lpi=self.lpi, area_inches=self.area)
        info = self.info
        if isinstance(info, wacom.WacomInfo):
            return wacom.WacomIVDecoder(self.name, max_x=info.max_x, max_y=info.max_y)
        return wacom.WacomIVDecoder(self.name)

    def describe(self) -> str:
        info = self.info
        if isinstance(info, summagraphics.SummaInfo):
            return (f"Summagraphics MM, firmware {info.firmware!r}, {info.max_x} x {info.max_y} counts at "
                    f"{info.lpi} lpi, {self.mode} mode, {self.settings['baudrate']} baud "
                    f"{self.settings['bytesize']}{self.settings['parity']}{self.settings['stopbits']}")
        if isinstance(info, wacom.WacomInfo):
            return (f"Wacom {info.model} V{info.version}, {info.max_x} x {info.max_y} counts at "
                    f"{info.resolution_x} lpi, {self.settings['baudrate']} baud "
                    f"{self.settings['bytesize']}{self.settings['parity']}{self.settings['stopbits']}")
        return ""

    @property
    def link(self) -> SerialLink:
        if self.port is None:
            raise ValueError(f"{self.name}: the serial port is not open")
        return SerialLink(self.port, self.name)

    def _open(self) -> None:
        try:
            self.port = serial.serial_for_url(self.port_name, timeout=self.port_timeout, **self.settings)
        except (serial.SerialException, ValueError) as exc:
            raise port_problem(self.name, self.port_name, exc) from None
        try:
            if self.protocol == "summa":
                self.info = summagraphics.run_handshake(
                    self.link, lpi=self.lpi, increment=self.increment, mode=self.mode,
                    reply_timeout=self.reply_timeout)
            else:
                self.info = wacom.run_handshake(self.link, reply_timeout=self.reply_timeout)
        except serial.SerialException as exc:
            self._close()
            raise UserError(f"{self.name}: serial port {self.port_name} failed during the handshake: {exc}") from None
        except BaseException:
            self._close()
            raise
        self.decoder = self._new_decoder()
        if isinstance(self.info, wacom.WacomInfo):
            self._note_raw("model", f"{self.info.model} V{self.info.version}")
            self._note_raw("max", f"{self.info.max_x} {self.info.max_y}")
        else:
            self._note_raw("firmware", self.info.firmware)

    def _read(self, timeout: float) -> list[ControlEvent]:
        # waits at most the port's fixed timeout (`port_timeout`), which is what `timeout` asks
        port = self.port
        if port is None:
            raise OSError("serial port not open")
        if self.mode == "point":
            now = _time.monotonic()
            if now - self._last_poll >= self.poll_interval:
                port.write(summagraphics.TRIGGER)
                self._last_poll = now
        data = port.read(1)
        if not data:
            return []
        waiting = port.in_waiting
        if waiting:
            data += port.read(waiting)
        return self._decode_raw(data, _time.monotonic())

    def _close(self) -> None:
        port, self.port = self.port, None
        close_quietly(port)


def decoder_for(url: DeviceURL, notes: dict[str, str] | None = None
                ) -> summagraphics.SummaMMDecoder | wacom.WacomIVDecoder:
    """The decoder a raw log of this tablet replays through (`notes` from the log's header)."""
    notes = notes or {}
    if url.protocol == "summa":
        lpi = summa_lpi(url)
        area = url.get_float("area", summagraphics.MM1201_AREA_INCHES, minimum=0.1, maximum=100.0)
        return summagraphics.SummaMMDecoder(url.text, lpi=lpi, area_inches=area)
    max_x = max_y = wacom.DEFAULT_MAX
    if "max" in notes:
        try:
            max_x, max_y = (int(v) for v in notes["max"].split())
        except ValueError:
            raise UserError(f"raw log note 'max {notes['max']}': expected two whole numbers") from None
    return wacom.WacomIVDecoder(url.text, max_x=max_x, max_y=max_y)


def open_url(url: DeviceURL) -> SerialTablet:
    """Registry entry for ``summa://`` and ``wacom4://``."""
    return SerialTablet(url)
