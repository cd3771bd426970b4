"""Why a device did not open, each with the hint that fits it.

Every one is a `UserError` (one line, no traceback), and only one kind tells the user to
look at the hardware:

- `UnknownScheme`: the URL's scheme names no driver (a typo, ``sim+midl://``); it lists
  the known schemes and suggests the nearest;
- `DeviceFileNotFound`: a file the URL names (a scenario, a DBC, an OpenFace CSV) is not
  there; it names the file;
- `DeviceOpenError`: a real device that the URL names well would not open: not plugged
  in, switched off, no permission. Its hint says what to check (the cable; for serial
  ports the 'dialout' group, for HID a udev rule).

Other mistakes in a URL (a bad option value, an unknown option) stay plain `UserError`s
that name the option and what was expected.
"""
from __future__ import annotations

import difflib
from collections.abc import Iterable

from devices.url import SIM_PREFIX
from faces_base.errors import UserError

#: the hint of a real device that would not open, when the backend knows no better one
PLUGGED_IN = "check that it is plugged in and switched on; `faces devices` lists what is connected"
SERIAL_PERMISSION = ("on Linux, serial ports belong to the 'dialout' group: sudo usermod -aG dialout $USER, "
                     "then log in again")
HID_PERMISSION = ("on Linux, reading a HID device needs a udev rule giving you its hidraw node "
                  "(docs/devices.md shows one)")


class UnknownScheme(UserError):
    """A device URL whose scheme no driver registered."""

    def __init__(self, url: str, scheme: str, known: Iterable[str]):
        self.scheme = scheme
        self.known = sorted(known)
        near = difflib.get_close_matches(scheme, self.known, n=1, cutoff=0.7)
        self.suggestion = near[0] if near else None
        guess = f" (did you mean {self.suggestion!r}?)" if self.suggestion else ""
        message = f"device URL {url!r}: unknown scheme {scheme!r}{guess}; known schemes: {', '.join(self.known)}"
        if scheme.startswith("sim+") and not any(k.startswith("sim+") for k in self.known):
            message += "; the simulated schemes (sim+...) are registered by importing the sim package"
        super().__init__(message)


class DeviceFileNotFound(UserError):
    """A file a device URL names (scenario, DBC, CSV) does not exist."""

    def __init__(self, what: str, path: object, hint: str = ""):
        self.path = str(path)
        super().__init__(f"{what} {self.path} not found" + (f" ({hint})" if hint else ""))


class DeviceOpenError(UserError):
    """A real device the URL names well would not open; the message ends with what to check."""

    def __init__(self, device: str, problem: str, hint: str = PLUGGED_IN):
        if device.lower().startswith(SIM_PREFIX):   # nothing to plug in: the simulator failed
            hint = "a simulated device, so nothing to plug in: its simulator did not provide it"
        self.device = device
        self.problem = problem
        self.hint = hint
        super().__init__(f"{device}: {problem}" + (f": {hint}" if hint else ""))
