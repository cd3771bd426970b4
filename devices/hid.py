"""HID devices (six-axis pucks, slider boxes, joysticks) opened with hidapi.

Devices open by vendor:product (``hid://046d:c626``) or by path (``hid:///dev/hidraw0``),
with hidapi (PyPI ``hidapi``, imported as ``hid``; reads with ``read(size, timeout_ms)``).
The report descriptor the device gives (devices.hid_descriptor) says how its reports
decode (devices.hid_reports). When the operating system gives hidapi no descriptor, a
profile (devices.hid_profiles) supplies it (``?profile=spacenavigator``, or matched by ID).
Output reports (motorised faders, LEDs) are written with hidapi's ``write`` (`write_report`),
in a layout the mapping declares (rig.show.feedback).
"""
from __future__ import annotations

import logging
import time as _time
from collections.abc import Callable
from typing import Protocol

from devices.base import ControlEvent, Device, TransportLost, close_quietly
from devices.errors import HID_PERMISSION, PLUGGED_IN, DeviceOpenError
from devices.hid_descriptor import DescriptorError, HidLayout, parse_report_descriptor
from devices.hid_profiles import HidProfile, hid_profile_names, load_hid_profile, profile_for_ids
from devices.hid_reports import HidDecoder
from devices.url import DeviceURL
from faces_base.errors import UserError


class HidHandle(Protocol):
    """What the driver uses of ``hid.device()`` (and what the simulator provides)."""

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]: ...
    def write(self, buffer: list[int]) -> int: ...
    def get_report_descriptor(self, max_length: int = 4096) -> list[int]: ...
    def close(self) -> None: ...


HandleOpener = Callable[[], HidHandle]

log = logging.getLogger(__name__)


#: how many of a device's controls `describe` names (a keyboard has a hundred)
DESCRIBED_CONTROLS = 16


class HidDevice(Device):
    """A HID device read report by report, decoded through its report descriptor."""

    framing = "packet"

    def __init__(self, url: str, open_handle: HandleOpener, *, profile: HidProfile | None = None,
                 raw_log: str | None = None):
        super().__init__(url, raw_log=raw_log)
        self._open_handle = open_handle
        self._profile = profile
        self._handle: HidHandle | None = None
        self.layout: HidLayout | None = None
        self.decoder: HidDecoder | None = None
        self._read_size = 64
        self._product = ""
        self._descriptor_source = ""
        self._write_warned = False

    def describe(self) -> str:
        if self.layout is None:
            return ""
        names = [f"{self._product}" if self._product else "", f"descriptor from {self._descriptor_source}"]
        reports = ", ".join(f"report {rid}: {len(self.layout.report_fields(rid))} fields"
                            for rid in sorted(self.layout.report_lengths))
        controls = self.layout.controls
        shown = ", ".join(controls[:DESCRIBED_CONTROLS]) + (
            f" ... ({len(controls)} in all)" if len(controls) > DESCRIBED_CONTROLS else "")
        return "; ".join(n for n in names if n) + f"; {reports}; controls {shown}"

    def _open(self) -> None:
        handle = self._open_handle()
        self._handle = handle
        self._product = " ".join(filter(None, (_string(handle, "get_manufacturer_string"),
                                               _string(handle, "get_product_string"))))
        descriptor, layout = _device_layout(handle)
        self._descriptor_source = "the device"
        if layout is None:
            if self._profile is None:
                raise UserError(f"{self.name}: the device gives no usable report descriptor; "
                                f"name a profile with ?profile= ({', '.join(hid_profile_names())})")
            descriptor = self._profile.descriptor
            layout = parse_report_descriptor(descriptor)
            self._descriptor_source = f"profile {self._profile.name}"
        self.layout = layout
        self._note_raw("descriptor", descriptor.hex())  # so a raw log decodes without the device
        if self.decoder is None or self.decoder.layout != layout:
            self.decoder = HidDecoder(layout, self.name)
        self.decoder.reset()
        self._read_size = max(layout.report_lengths.values(), default=63) + 1

    def _read(self, timeout: float) -> list[ControlEvent]:
        handle = self._handle
        if handle is None:
            raise TransportLost(f"{self.name}: the HID device is not open")
        data = handle.read(self._read_size, max(1, int(timeout * 1000)))
        if not data:
            return []
        return self._decode_raw(bytes(data), _time.monotonic())

    def write_report(self, report: bytes) -> bool:
        """Write one output report, its report ID first (0 when the device numbers none), as
        hidapi's ``write`` takes it; False when it was not written (the device not open, lost
        and not yet back, or refusing the report: said once in the log until a write succeeds)."""
        if self.closed:
            return False
        handle = self._handle
        if handle is None:
            return False                # not open, or lost: the reader opens it again
        try:
            written = handle.write(list(report))
            reason = "hidapi wrote nothing"
        except (OSError, ValueError) as exc:
            written, reason = -1, str(exc)
        if written is None or written < 0:
            if not self._write_warned:
                self._write_warned = True
                log.warning("%s: an output report was not written (%s): its faders and LEDs may not follow",
                            self.name, reason)
            return False
        self._write_warned = False
        return True

    def _close(self) -> None:
        handle, self._handle = self._handle, None
        close_quietly(handle)



def _string(handle: HidHandle, method: str) -> str:
    """A hidapi string (manufacturer, product) or "" when the device or platform has none."""
    try:
        return str(getattr(handle, method)() or "")
    except (OSError, ValueError, AttributeError):
        return ""


def _device_layout(handle: HidHandle) -> tuple[bytes, HidLayout | None]:
    """The descriptor the device itself gives and its layout, or (b"", None) when it gives none usable."""
    try:
        descriptor = bytes(handle.get_report_descriptor())
    except (OSError, ValueError, AttributeError):
        return b"", None
    try:
        layout = parse_report_descriptor(descriptor)
    except DescriptorError:
        return b"", None
    return (descriptor, layout) if layout.fields else (b"", None)


def decoder_for(url: DeviceURL, notes: dict[str, str] | None = None) -> HidDecoder:
    """The decoder a raw log of this HID device replays through: the descriptor noted in the log,
    else the URL's profile (or the one matching its VID:PID)."""
    notes = notes or {}
    if "descriptor" in notes:
        try:
            return HidDecoder(parse_report_descriptor(bytes.fromhex(notes["descriptor"])), url.text)
        except (ValueError, DescriptorError) as exc:
            raise UserError(f"raw log note 'descriptor': not a usable report descriptor ({exc})") from None
    profile = url_profile(url)
    if profile is None:
        raise UserError(f"cannot decode a raw log of {url.text}: it notes no descriptor; name a profile with ?profile=")
    return HidDecoder(parse_report_descriptor(profile.descriptor), url.text)


def url_profile(url: DeviceURL) -> HidProfile | None:
    """The profile a HID URL names (``?profile=``), else the one matching its VID:PID, else None."""
    if url.has("profile"):
        return load_hid_profile(url.get_str("profile"))
    ids = _parse_ids(url.target.strip())
    return profile_for_ids(*ids) if ids else None


def _parse_ids(target: str) -> tuple[int, int] | None:
    vid, sep, pid = target.partition(":")
    if not sep or not vid or not pid:
        return None
    try:
        return int(vid, 16), int(pid, 16)
    except ValueError:
        return None


def open_url(url: DeviceURL) -> HidDevice:
    """``hid://VID:PID?profile=NAME&log=FILE`` or ``hid:///dev/hidraw0`` (a hidapi path)."""
    url.check_options(["profile", "log", "serial"])
    try:
        import hid  # PyPI "hidapi"
    except ImportError as exc:
        raise UserError(f"cannot open {url.text}: hidapi is not installed (pip install hidapi): {exc}") from None
    if not hasattr(hid, "device"):
        raise UserError(f"cannot open {url.text}: the 'hid' module here is not hidapi's "
                        "(uninstall the PyPI package 'hid' and install 'hidapi')")
    target = url.target.strip()
    ids = _parse_ids(target)
    if ids is None and (not target or (":" in target and not target.startswith("/"))):
        raise UserError(f"device URL {url.text!r}: expected hid://VID:PID (hex, e.g. 046d:c626) or hid://PATH")
    profile = url_profile(url)
    serial = url.get_str("serial")

    def open_handle() -> HidHandle:
        handle = hid.device()
        try:
            if ids is not None:
                handle.open(ids[0], ids[1], serial)
            else:
                handle.open_path(target.encode())
        except OSError as exc:
            raise DeviceOpenError(url.text, f"no HID device {target} would open ({exc})",
                                  f"{PLUGGED_IN}; {HID_PERMISSION}") from None
        return handle

    return HidDevice(url.text, open_handle, profile=profile, raw_log=url.get_str("log"))
