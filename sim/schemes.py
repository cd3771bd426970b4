"""The simulated devices' URL schemes, registered with the device registry.

Importing `sim` registers them (`register`), as a python-can backend or a pyserial URL
handler makes itself known: the device layer below never names the simulators, and a
``sim+`` URL opens through `devices.open_device` like any other. Each module is
imported only when its scheme is first opened.
"""
from __future__ import annotations

from devices.registry import register_scheme

#: scheme -> ("module:function", one-line description for `faces devices`)
SCHEMES: dict[str, tuple[str, str]] = {
    "sim+summa": ("sim.tablet:open_url", "simulated Summagraphics tablet on a pty: sim+summa://?scenario=FILE.scn"),
    "sim+wacom4": ("sim.tablet:open_url", "simulated Wacom IV tablet on a pty: sim+wacom4://?scenario=FILE.scn"),
    "sim+midi": ("sim.midi:open_url", "simulated MIDI surface: sim+midi://?scenario=FILE.scn"),
    "sim+hid": ("sim.hid:open_url", "simulated HID device: sim+hid://?scenario=FILE.scn"),
    "sim+can": ("sim.can:open_url", "simulated CAN slider box: sim+can://?scenario=FILE.scn"),
    "sim+livelink": ("sim.livelink:open_url", "simulated Live Link Face phone: sim+livelink://?scenario=FILE.scn"),
    "sim+osc": ("sim.osc:open_url", "simulated OSC tracker: sim+osc://?scenario=FILE.scn&profile=vmc"),
    "sim+openface": ("sim.openface:open_url", "simulated OpenFace run: sim+openface://?scenario=FILE.scn"),
}


def register() -> None:
    """Make every ``sim+`` scheme known to `devices.open_device` (done when `sim` is imported)."""
    for name, (target, description) in SCHEMES.items():
        register_scheme(name, target, description)
