"""A simulated HID device: a scenario played as input reports behind hidapi's device API.

`SimulatedHidDevice` has the methods the HID driver uses of ``hid.device()`` — ``open``,
``open_path``, ``read(size, timeout_ms)``, ``get_report_descriptor``, ``close`` — and holds
a profile's report descriptor. Each tick (``rate`` per second) it builds every input report
from the scenario's values (control names are the decoder's: ``axis:x`` .. ``axis:rz``,
``slider:N``, ``button:N``, ``key:N`` for keys an array input lists) and delivers the
reports that changed, as a device does on its interrupt endpoint. Faults: ``noise`` delivers
a report of random bytes, ``drop`` loses the next reports, ``unplug`` makes reads and opens
fail until the fault ends. On every (re)open the device sends its whole state once.
Output reports the rig writes (``write``: motorised faders, LEDs) are kept as raw bytes,
report ID first (`written_reports`), for tests to check.

``sim+hid://?scenario=FILE&profile=spacenavigator&rate=100`` opens the real HID driver
on it.
"""
from __future__ import annotations

import math
import random
import threading
import time as _time
from collections import deque

from devices.hid import HidDevice
from devices.hid_descriptor import HidLayout, parse_report_descriptor
from devices.hid_profiles import load_hid_profile
from devices.hid_reports import encode_report, raw_for
from devices.url import DeviceURL
from sim.scenario import Sample, Scenario, scenario_for
from sim.simulator import attach_simulator

DEFAULT_RATE = 125.0  # a full-speed USB HID device polled every 8 ms


def reports_for(layout: HidLayout, sample: Sample, down: set[str]) -> dict[int, bytes]:
    """Every input report of `layout` for one tick of a scenario."""
    out: dict[int, bytes] = {}
    for report_id in layout.report_lengths:
        raw: dict[str, int] = {}
        for f in layout.report_fields(report_id):
            if f.kind == "button":
                raw[f.control] = 1 if f.control in down else 0
            else:
                raw[f.control] = raw_for(f, sample.values.get(f.control, 0.0))
        held = [c for array in layout.report_arrays(report_id) for c in array.controls if c in down]
        out[report_id] = encode_report(layout, report_id, raw, held)
    return out


class SimulatedHidDevice:
    """Stands in for ``hid.device()``, playing a scenario in real time from the first open."""

    def __init__(self, scenario: Scenario, descriptor: bytes, rate: float = DEFAULT_RATE):
        self.scenario = scenario
        self.descriptor = bytes(descriptor)
        self.layout = parse_report_descriptor(descriptor)
        self.rate = rate
        self._samples = scenario.sample(rate)
        self._next: Sample | None = next(self._samples, None)
        self._pending: deque[bytes] = deque()
        self._last: dict[int, bytes] = {}
        self._drop = 0
        self._start: float | None = None
        self._open = False
        self._opened_before = False
        self._looked = -math.inf    # when a read last looked at the cable (seconds into the scenario)
        self._lock = threading.Lock()
        #: set once every tick of the scenario has been played
        self.finished = threading.Event()
        #: (time.monotonic() written, the report's bytes, its ID first) for each output report the rig wrote
        self.written: deque[tuple[float, bytes]] = deque(maxlen=100_000)

    @property
    def playable(self) -> set[str]:
        """The scenario controls this device reports: the fields and keys of its descriptor."""
        return set(self.layout.controls)

    # -- hid.device's methods ----------------------------------------------------------
    def open(self, vendor_id: int = 0, product_id: int = 0, serial_number: str | None = None) -> None:
        if self._start is None:
            self._start = _time.monotonic()
        if self.scenario.unplugged(self._elapsed()):
            raise OSError("open failed")
        with self._lock:
            if self._opened_before:
                self._advance(deliver=False)  # what happened while closed is lost
            self._opened_before = True
            self._pending.clear()
            self._last.clear()            # the first reads give the whole state
            self._open = True

    def open_path(self, path: bytes) -> None:
        self.open()

    def get_manufacturer_string(self) -> str:
        return "faces-rig"

    def get_product_string(self) -> str:
        return "simulated HID device"

    def get_report_descriptor(self, max_length: int = 4096) -> list[int]:
        return list(self.descriptor[:max_length])

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]:
        if not self._open:
            raise ValueError("not open")
        deadline = _time.monotonic() + timeout_ms / 1000
        while True:
            now = self._elapsed()
            passed = self.scenario.unplug_passed(self._looked, now)   # a pull no read was there to see
            self._looked = now
            if passed or self.scenario.unplugged(now):
                raise OSError("read error")
            with self._lock:
                self._advance(deliver=True)
                if self._pending:
                    return list(self._pending.popleft()[:max_length])
                wait_for = None if self._next is None else self._start + self._next.t
            now = _time.monotonic()
            if now >= deadline:
                return []
            _time.sleep(max(0.0, min(deadline, wait_for if wait_for is not None else deadline) - now))

    def write(self, buffer: list[int]) -> int:
        """The rig writes an output report (its ID first, 0 when unnumbered); kept as bytes."""
        if not self._open:
            raise ValueError("not open")
        if self.scenario.unplugged(self._elapsed()):
            return -1
        data = bytes(buffer)
        self.written.append((_time.monotonic(), data))
        return len(data)

    def written_reports(self) -> list[bytes]:
        """The output reports the rig wrote, in order, as raw bytes (report ID first)."""
        return [data for _, data in list(self.written)]

    def close(self) -> None:
        self._open = False

    # -- the performance -----------------------------------------------------------------
    def _elapsed(self) -> float:
        return 0.0 if self._start is None else _time.monotonic() - self._start

    def _advance(self, deliver: bool) -> None:
        now = self._elapsed()
        while self._next is not None and self._next.t <= now:
            sample = self._next
            self._next = next(self._samples, None)
            for fault in sample.faults:
                if fault.kind == "noise" and deliver:
                    rng = random.Random(fault.seed)
                    self._pending.append(rng.randbytes(max(1, fault.count)))
                elif fault.kind == "drop":
                    self._drop += fault.count
            if self.scenario.unplugged(sample.t):
                self._last.clear()
                continue
            down = self.scenario.buttons_down(sample.t)
            for report_id, report in reports_for(self.layout, sample, down).items():
                if self._last.get(report_id) == report:
                    continue
                self._last[report_id] = report
                if self._drop:
                    self._drop -= 1
                elif deliver:
                    self._pending.append(report)
        if self._next is None:
            self.finished.set()


def open_url(url: DeviceURL) -> HidDevice:
    """``sim+hid://?scenario=FILE&profile=spacenavigator&rate=125&log=FILE``."""
    url.check_options(["scenario", "profile", "rate", "log"])
    scenario = scenario_for(url)
    profile = load_hid_profile(url.get_str("profile", "spacenavigator"))
    rate = url.get_float("rate", DEFAULT_RATE, minimum=1.0, maximum=1000.0)
    simulated = SimulatedHidDevice(scenario, profile.descriptor, rate)

    def open_handle() -> SimulatedHidDevice:
        simulated.open(profile.vendor_id, profile.product_id)
        return simulated

    device = HidDevice(url.text, open_handle, profile=profile, raw_log=url.get_str("log"))
    attach_simulator(device, simulated)
    return device
