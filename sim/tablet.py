"""A simulated serial tablet on a pseudo-terminal, played from a scenario.

The simulator holds the master side of a pty; the driver opens the slave side as an
ordinary serial port, through a stable symlink (``/tmp/faces-sim-XXXX/tty``) so that
an unplug (pty closed, symlink removed) and replug (a new pty, the symlink re-pointed)
look to the driver like a USB serial adapter going away and coming back.

It answers the initialisation like the firmware (Summagraphics MM: firmware id,
configuration packet, mode, format and resolution commands; Wacom IV: model,
settings and max coordinates replies, stop/start), and streams binary reports at a
configurable rate, capped by what the serial line allows (Summagraphics 5 bytes x 11
bits at 9600 baud: 174 reports/s; Wacom 7 bytes x 10 bits: 137 reports/s). The
scenario gives the puck position (``x``, ``y`` in [0, 1] of the active area),
``pressure`` (Wacom stylus), ``button:1`` .. ``button:4``, and faults.

A pty ignores baud and parity, but records what the driver asked for: `line_settings`
reads the slave's termios (Linux keeps PARODD but clears PARENB on a pty, so odd
parity shows as ``parity_odd``).

The scenario clock starts when the driver starts the stream (the first stream-mode
command or report request), so the same scenario gives the same reports however long
the handshake took. Every command received is kept, in order, in `commands`.
"""
from __future__ import annotations

import os
import random
import select
import shutil
import tempfile
import termios
import threading
import time
import tty
from pathlib import Path

from devices import summagraphics, wacom
from devices.base import Device
from devices.url import DeviceURL
from faces_base.errors import UserError
from sim.scenario import Sample, Scenario, scenario_for
from sim.simulator import attach_simulator

SIM_OPTIONS = ("scenario", "rate", "loop", "tool", "firmware")
SUMMA_FIRMWARE = "SUMMAGRAPHICS MM1201 REV 2.1"
WACOM_MODEL = "UD-1212-R00 V1.4"
WACOM_RESOLUTION = 1270

_BAUD_BY_CODE = {getattr(termios, f"B{b}"): b for b in (300, 1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200)
                 if hasattr(termios, f"B{b}")}


def max_report_rate(protocol: str, baud: int = 9600) -> float:
    """Reports per second the serial line can carry."""
    if protocol == "summa":
        return baud / (summagraphics.PACKET_LENGTH * summagraphics.BITS_PER_BYTE)
    return baud / (wacom.PACKET_LENGTH * wacom.BITS_PER_BYTE)


class TabletSimulator:
    """Plays a scenario as a Summagraphics MM (``protocol="summa"``) or Wacom IV tablet on a pty."""

    def __init__(self, scenario: Scenario, *, protocol: str = "summa", rate: float = 100.0,
                 loop: bool = False, tool: str = "puck", baud: int = 9600, firmware: str | None = None):
        if protocol not in ("summa", "wacom4"):
            raise UserError(f"no simulated tablet for protocol {protocol!r}; expected summa or wacom4")
        if tool not in ("puck", "stylus"):
            raise UserError(f"simulated tablet tool must be puck or stylus, not {tool!r}")
        if not rate > 0:
            raise UserError(f"simulated tablet rate must be positive, not {rate}")
        self.scenario = scenario
        self.protocol = protocol
        self.cap = max_report_rate(protocol, baud)
        self.rate = min(float(rate), self.cap)
        self.loop = loop
        self.stylus = tool == "stylus"
        self.baud = baud
        self.firmware = firmware or (SUMMA_FIRMWARE if protocol == "summa" else WACOM_MODEL)
        self._dir = Path(tempfile.mkdtemp(prefix="faces-sim-"))
        #: the stable path the driver opens; it follows the current pty
        self.path = str(self._dir / "tty")
        #: every command received, in order, as text ("NUL", "z?", "h", "I!", "~#", "SP" ...)
        self.commands: list[str] = []
        #: the serial settings the driver set on the port, read from the pty's termios
        self.line_settings: dict[str, object] = {}
        #: how many reports were written, and how many times the tablet was plugged in
        self.reports_sent = 0
        self.plug_count = 0
        #: writes lost because the driver was not reading (the pty's buffer was full)
        self.overruns = 0
        self.finished = threading.Event()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self._pending = bytearray()
        self._wire_free_at = 0.0
        self._drop = 0
        self._current: tuple[Sample, set[int], bool] | None = None
        self._reset_state()

    # -- tablet state ---------------------------------------------------------------
    def _reset_state(self) -> None:
        self.streaming = False
        self.prompt_mode = False
        self.lpi = 500
        self.increment = 0
        self._triggers = 0
        self._last_sent: tuple | None = None

    @property
    def playable(self) -> set[str]:
        """The scenario controls this tablet sends: the puck's position and buttons (a stylus: pressure)."""
        return {"x", "y", "button:1", "button:2", "button:3", "button:4"} | ({"pressure"} if self.stylus else set())

    @property
    def extent(self) -> int:
        """Counts across the active area (Summagraphics: at the resolution set by the driver)."""
        if self.protocol == "summa":
            return summagraphics.active_counts(self.lpi)
        return wacom.DEFAULT_MAX

    # -- life cycle ---------------------------------------------------------------------
    def start(self) -> TabletSimulator:
        self._plug()
        self._thread = threading.Thread(target=self._run, name=f"simulated {self.protocol} tablet", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self._unplug()
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> TabletSimulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        # a serial line never blocks the tablet: bytes nobody reads are lost (an overrun)
        os.set_blocking(master, False)
        tmp = self._dir / "tty.new"
        if tmp.is_symlink():
            tmp.unlink()
        os.symlink(os.ttyname(slave), tmp)
        os.replace(tmp, self.path)
        self._master, self._slave = master, slave
        self._pending.clear()
        self._reset_state()
        self.plug_count += 1

    def _unplug(self) -> None:
        for fd in (self._master, self._slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = None
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        self.streaming = False

    @property
    def plugged(self) -> bool:
        return self._master is not None

    # -- the simulator's thread ---------------------------------------------------------
    def _run(self) -> None:
        """The tablet's life: answer commands; once the driver starts the stream, play the
        scenario tick by tick (buttons, faults, one report per tick, or one per ``P`` in
        prompt mode); an unplug closes the pty until its end, then a new pty is plugged in
        and the scenario clock runs on (reports are sent again once the driver restarts the
        stream)."""
        samples = None
        t0 = 0.0
        unplugged_until: float | None = None
        out_until = -1.0
        down: set[int] = set()
        while not self._stop.is_set():
            now = time.monotonic()
            if unplugged_until is not None:
                if now < unplugged_until:
                    self._stop.wait(min(0.02, unplugged_until - now))
                    continue
                unplugged_until = None
                self._plug()
            if samples is None and self.streaming:
                samples = self.scenario.sample(self.rate)
                t0 = now
                next_sample = next(samples, None)
            wait = 0.05
            if samples is not None and next_sample is not None:
                wait = max(0.0, min(wait, t0 + next_sample.t - now))
            self._service_commands(wait)
            if samples is None:
                continue
            now = time.monotonic()
            while next_sample is not None and t0 + next_sample.t <= now and not self._stop.is_set():
                sample = next_sample
                next_sample = next(samples, None)
                for event in sample.buttons:
                    number = _button_number(event.control)
                    if number is not None:
                        (down.add if event.pressed else down.discard)(number)
                unplug = None
                for fault in sample.faults:
                    if fault.kind == "proximity":
                        out_until = t0 + (fault.end or fault.start)
                    elif fault.kind == "unplug":
                        unplug = fault
                    elif self.plugged and fault.kind == "noise":
                        rng = random.Random(fault.seed)
                        self._write(bytes(rng.randrange(256) for _ in range(fault.count)))
                    elif fault.kind == "drop":
                        self._drop += fault.count
                if unplug is not None:
                    self._unplug()
                    unplugged_until = t0 + (unplug.end or unplug.start)
                    break
                self._current = (sample, set(down), t0 + sample.t >= out_until)
                if self.plugged and self.streaming and not self.prompt_mode:
                    self._send_report(*self._current)
            if self._triggers and self._current is not None and self.plugged:
                for _ in range(self._triggers):
                    self._send_report(*self._current)
                self._triggers = 0
            if next_sample is None and unplugged_until is None:
                if self.loop:
                    samples = self.scenario.sample(self.rate)
                    t0 = t0 + self.scenario.duration + 1.0 / self.rate
                    next_sample = next(samples, None)
                    out_until = -1.0
                    down.clear()
                else:
                    self.finished.set()

    def _service_commands(self, wait: float) -> None:
        """Read what the driver sent within `wait` seconds and answer it."""
        master = self._master
        if master is None:
            self._stop.wait(wait)
            return
        try:
            readable, _, _ = select.select([master], [], [], wait)
        except (OSError, ValueError):
            return
        if not readable:
            return
        try:
            data = os.read(master, 1024)
        except OSError:
            return
        self._read_line_settings()
        self._pending += data
        if self.protocol == "summa":
            self._summa_commands()
        else:
            self._wacom_commands()

    def _read_line_settings(self) -> None:
        if self._slave is None:
            return
        try:
            attrs = termios.tcgetattr(self._slave)
        except termios.error:
            return
        cflag = attrs[2]
        size = {termios.CS5: 5, termios.CS6: 6, termios.CS7: 7, termios.CS8: 8}[cflag & termios.CSIZE]
        self.line_settings = {
            "baudrate": _BAUD_BY_CODE.get(attrs[5], attrs[5]),
            "bytesize": size,
            "parity_odd": bool(cflag & termios.PARODD),
            "stopbits": 2 if cflag & termios.CSTOPB else 1,
        }

    def _record(self, command: str) -> None:
        with self._lock:
            self.commands.append(command)

    # -- Summagraphics MM firmware ------------------------------------------------------
    def _summa_commands(self) -> None:
        buf = self._pending
        while buf:
            c = buf[0]
            if c in (ord("I"), ord("z")):
                if len(buf) < 2:
                    return
                arg = buf[1]
                del buf[:2]
                self._summa_command(bytes([c, arg]))
            else:
                del buf[:1]
                self._summa_command(bytes([c]))

    def _summa_command(self, cmd: bytes) -> None:
        c = cmd[0]
        self._record("NUL" if cmd == summagraphics.RESET else cmd.decode("latin-1"))
        if cmd == summagraphics.RESET:
            self._reset_state()
        elif cmd == summagraphics.PROMPT_MODE:
            self.prompt_mode = True
        elif cmd == summagraphics.STREAM_MODE:
            self.prompt_mode = False
            self.streaming = True
        elif cmd == summagraphics.TRIGGER:
            self.streaming = True
            self._triggers += 1
        elif cmd == summagraphics.FIRMWARE_ID:
            self._write(self.firmware.encode("ascii") + b"\r")
        elif cmd == summagraphics.CONFIGURATION:
            self._write(summagraphics.encode_report(self.extent, self.extent))
        elif c == ord("I"):
            self.increment = max(0, cmd[1] - 32)
        elif (lpi := summagraphics.lpi_for_letter(c)) is not None:
            self.lpi = lpi

    # -- Wacom IV firmware ----------------------------------------------------------------
    def _wacom_commands(self) -> None:
        buf = self._pending
        while b"\r" in buf:
            end = buf.index(b"\r")
            text = bytes(buf[:end]).decode("latin-1")
            del buf[:end + 1]
            if text.startswith("#") or text == "":
                self._record("#" if text.startswith("#") else "CR")
                text = text[1:] if text.startswith("#") else ""
                if not text:
                    continue
            self._wacom_command(text)

    def _wacom_command(self, text: str) -> None:
        self._record(text)
        if text == "~#":
            self._write(f"~#{self.firmware}\r".encode("ascii"))
        elif text == "~R":
            self._write(f"~RE202C900,000,00,{WACOM_RESOLUTION},{WACOM_RESOLUTION}\r".encode("ascii"))
        elif text == "~C":
            self._write(f"~C{wacom.DEFAULT_MAX},{wacom.DEFAULT_MAX}\r".encode("ascii"))
        elif text == "SP":
            self.streaming = False
        elif text == "ST":
            self.streaming = True

    # -- reports ----------------------------------------------------------------------
    def _send_report(self, sample: Sample, down: set[int], in_proximity: bool) -> None:
        values = sample.values
        x = round(_clamp(values.get("x", 0.5)) * self.extent)
        y = round(_clamp(values.get("y", 0.5)) * self.extent)
        if self.protocol == "summa":
            code = summagraphics.button_code(down) if in_proximity else 0
            state = (x, y, code, in_proximity)
            if self.increment and self._last_sent is not None:
                lx, ly, lcode, lprox = self._last_sent
                if (abs(x - lx) < self.increment and abs(y - ly) < self.increment
                        and (code, in_proximity) == (lcode, lprox)):
                    return
            packet = summagraphics.encode_report(x, y, code=code, in_proximity=in_proximity)
        else:
            mask = 0
            for b in down:
                if 1 <= b <= 4:
                    mask |= 1 << (b - 1)
            pressure = round(_clamp(values.get("pressure", 0.0)) * wacom.PRESSURE_MAX) if self.stylus else None
            state = (x, y, mask, in_proximity)
            packet = wacom.encode_report(x, y, buttons=mask if in_proximity else 0, pressure=pressure,
                                         in_proximity=in_proximity, stylus=self.stylus)
        self._last_sent = state
        self._write(packet)
        self.reports_sent += 1

    def _write(self, data: bytes) -> None:
        """Send bytes down the line, losing those a drop fault eats, paced at the baud rate."""
        if self._drop:
            lost = min(self._drop, len(data))
            self._drop -= lost
            data = data[lost:]
        if not data or self._master is None:
            return
        bits = summagraphics.BITS_PER_BYTE if self.protocol == "summa" else wacom.BITS_PER_BYTE
        now = time.monotonic()
        if self._wire_free_at > now:
            time.sleep(self._wire_free_at - now)
        self._wire_free_at = max(now, self._wire_free_at) + len(data) * bits / self.baud
        try:
            os.write(self._master, data)
        except OSError:  # BlockingIOError: nobody is reading, the bytes are lost
            self.overruns += 1


def _clamp(v: float) -> float:
    return min(1.0, max(0.0, float(v)))


def _button_number(control: str) -> int | None:
    name, _, number = control.partition(":")
    if name != "button" or not number.isdigit():
        return None
    return int(number)


def open_url(url: DeviceURL) -> Device:
    """Registry entry for ``sim+summa://`` and ``sim+wacom4://``: simulator + the real driver on its pty."""
    from devices.serial_tablet import SerialTablet

    scenario = scenario_for(url)
    rate = url.get_float("rate", 100.0, minimum=0.1, maximum=10_000.0)
    simulator = TabletSimulator(
        scenario, protocol=url.protocol, rate=rate, loop=bool(url.get_bool("loop", False)),
        tool=url.get_choice("tool", ["puck", "stylus"], "puck") or "puck",
        baud=url.get_int("baud", 9600, minimum=50, maximum=4_000_000) or 9600,
        firmware=url.get_str("firmware"))
    driver_options = {k: v for k, v in url.options.items() if k not in SIM_OPTIONS}
    if url.protocol == "summa" and "rate" in url.options:
        driver_options["rate"] = url.options["rate"]
    driver_url = DeviceURL(url.text, url.protocol, simulator.path, driver_options)
    simulator.start()
    try:
        device = SerialTablet(driver_url, port=simulator.path, name=url.text)
    except BaseException:
        simulator.close()
        raise
    attach_simulator(device, simulator)
    return device
