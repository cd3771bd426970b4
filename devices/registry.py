"""Device schemes: which driver opens which URL, imported only when first used.

Like python-can's interface registry: a scheme name maps to ``"module:function"``,
and the module is imported when a URL with that scheme is opened, so a missing
optional backend (no MIDI library, say) only matters to those who use it. The
function is called as ``function(url: DeviceURL) -> Device``; `open_device` then
opens the device (first connection, reader thread) and returns it.

Like pyserial's ``serial_for_url``, a simulator is just another scheme: the `sim` package
registers its ``sim+summa``, ``sim+midi`` ... schemes here when it is imported (the rig
imports it), so this layer never names the simulators. ``sim+summa://?scenario=take.scn``
then starts the simulated tablet and opens the real Summagraphics driver on its port.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable

from devices.base import Device
from devices.url import DeviceURL, parse_url
from devices.errors import UnknownScheme
from faces_base.errors import UserError

Factory = Callable[[DeviceURL], Device]

# scheme -> (target "module:function", one-line description for `faces devices`)
_SCHEMES: dict[str, tuple[str | Factory, str]] = {
    "summa": ("devices.serial_tablet:open_url", "Summagraphics MM tablet on a serial port: summa:///dev/ttyUSB0?lpi=500"),
    "wacom4": ("devices.serial_tablet:open_url", "Wacom Protocol IV tablet on a serial port: wacom4:///dev/ttyS0"),
    "midi": ("devices.midi:open_url", "MIDI input port by name: midi://nanoKONTROL2"),
    "hid": ("devices.hid:open_url", "HID device by vendor:product: hid://046D:C626"),
    "can": ("devices.can:open_url", "CAN bus slider box: can://virtual/vcan0?dbc=configs/sliderbox.dbc"),
    "studio": ("devices.studio:open_url", "the faces studio page's sliders: studio://127.0.0.1:8765"),
    "livelink": ("devices.livelink:open_url", "Live Link Face (iPhone ARKit) on UDP: livelink://127.0.0.1:11111?subject=iPhone"),
    "osc": ("devices.osc:open_url", "OSC face data on UDP: osc://127.0.0.1:39539?profile=vmc|faceosc|faces"),
    "openface": ("devices.openface:open_url", "OpenFace 2.x CSV: openface://take.csv?follow=1&realtime=1"),
}


def register_scheme(name: str, target: str | Factory, description: str = "") -> None:
    """Add or replace a scheme; `target` is ``"module:function"`` or the factory itself."""
    _SCHEMES[name.lower()] = (target, description)


def schemes() -> dict[str, str]:
    """Known scheme names and their descriptions."""
    return {name: description for name, (_, description) in sorted(_SCHEMES.items())}


def _factory(url: DeviceURL) -> Factory:
    entry = _SCHEMES.get(url.scheme)
    if entry is None:
        raise UnknownScheme(url.text, url.scheme, _SCHEMES)
    target = entry[0]
    if callable(target):
        return target
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise UserError(f"device URL {url.text!r}: the {url.scheme} driver is not available ({exc})") from None
    try:
        return getattr(module, attr or "open_url")
    except AttributeError:
        raise UserError(f"device URL {url.text!r}: {module_name} has no {attr or 'open_url'}") from None


def decoder_for(url: str | DeviceURL, notes: dict[str, str] | None = None) -> object:
    """The decoder that replays a raw log of the device at `url` (sim+ logs decode like real ones).

    The scheme's module provides ``decoder_for(url, notes)``; `notes` are the log's notes.
    """
    parsed = parse_url(url) if isinstance(url, str) else url
    real = DeviceURL(parsed.text, parsed.protocol, parsed.target, parsed.options)
    entry = _SCHEMES.get(real.scheme)
    if entry is None or callable(entry[0]):
        raise UserError(f"cannot replay a raw log of {parsed.text!r}: no decoder known for {real.scheme!r}")
    module_name = entry[0].partition(":")[0]
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise UserError(f"cannot replay a raw log of {parsed.text!r}: {exc}") from None
    factory = getattr(module, "decoder_for", None)
    if factory is None:
        raise UserError(f"cannot replay a raw log of {parsed.text!r}: {real.scheme} devices write no faces raw "
                        f"log ({module_name} has no decoder_for)")
    return factory(real, notes or {})


def open_device(url: str | DeviceURL, **options: object) -> Device:
    """Open the device a URL names; keyword options add to (and override) the URL's options.

    >>> with open_device("sim+summa://?scenario=sim/scenarios/brows.scn") as tablet:  # doctest: +SKIP
    ...     for event in tablet.events(timeout=2.0):
    ...         print(event.control, event.value)
    """
    parsed = parse_url(url) if isinstance(url, str) else url
    if options:
        parsed = parsed.with_options(**options)
    device = _factory(parsed)(parsed)
    return device.open()
