"""Controllers behind one interface: open a device by URL, read `ControlEvent`s.

    from devices import open_device
    with open_device("summa:///dev/ttyUSB0?lpi=500") as puck:
        for event in puck.events(timeout=None):
            ...

Simulated devices (``sim+summa://?scenario=...``) are schemes the `sim` package registers
when it is imported; docs/devices.md describes the interface, the schemes and the errors.
"""
from devices.base import ControlEvent, Device, TransportLost
from devices.registry import decoder_for, open_device, register_scheme, schemes
from devices.url import DeviceURL, parse_url

__all__ = ["ControlEvent", "Device", "DeviceURL", "TransportLost", "decoder_for", "open_device", "parse_url",
           "register_scheme", "schemes"]
