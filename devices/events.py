"""What every controller gives: `ControlEvent`s, and the listeners they are handed to.

A tablet puck, a MIDI fader, a HID axis and a CAN slider all become `ControlEvent`s,
so the mapping from controls to action units never cares where a value came from.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

#: the control of the status event a device gives when its transport goes (0.0) and comes back (1.0)
CONNECTION = "connection"
#: the control of a tablet's puck or stylus entering (1.0) and leaving (0.0) the active area
PROXIMITY = "proximity"


@dataclass(frozen=True)
class ControlEvent:
    """One value from one control of one device, normalised, like a mido message.

    `value` is in [0, 1] for unipolar controls and [-1, 1] for bipolar ones; buttons
    are 1.0 / 0.0 with `pressed` True / False. `raw` is the value on the wire, so
    nothing of the device's resolution is lost. `time` is ``time.monotonic()`` at
    arrival (live MIDI has no timestamps of its own).
    """

    device: str
    control: str
    raw: int
    value: float
    time: float
    kind: str = "axis"
    pressed: bool | None = None

    @classmethod
    def connection(cls, device: str, connected: bool, time: float) -> ControlEvent:
        """The status event for the transport going away (False) or coming back (True)."""
        return cls(device, CONNECTION, int(connected), 1.0 if connected else 0.0, time, kind="status")

    @classmethod
    def button(cls, device: str, control: str, pressed: bool, time: float, raw: int | None = None) -> ControlEvent:
        """A button going down (True) or up (False)."""
        return cls(device, control, int(pressed) if raw is None else raw, 1.0 if pressed else 0.0, time,
                   kind="button", pressed=pressed)


#: called with every event of a device, on the thread that delivers it; must be quick
Listener = Callable[[ControlEvent], object]
