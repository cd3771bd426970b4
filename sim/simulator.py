"""The simulator behind a ``sim+`` device, kept beside the real driver it plays to.

A ``sim+`` URL opens the real driver on the simulator's wire (a pty, a virtual CAN bus,
a loopback socket, a mido port); `attach_simulator` ties the simulator to that device,
which closes it when it closes, and `simulator_of` finds it again for whoever inspects
what it sent or waits for its scenario to end (`faces devices --monitor`, benchmarks,
tests). The device itself knows nothing of simulators.
"""
from __future__ import annotations

import threading
import weakref
from typing import Any, Protocol

from devices.base import Device


class Simulator(Protocol):
    """What every simulator offers (sim/: tablet, MIDI, HID, CAN, Live Link, OSC, OpenFace)."""

    #: the performance it plays (a `sim.scenario.Scenario`)
    scenario: Any
    #: set once the whole scenario has been played
    finished: threading.Event

    @property
    def playable(self) -> set[str]:
        """The scenario control names it can send on its wire."""
        ...

    def close(self) -> None: ...


_simulators: weakref.WeakKeyDictionary[Device, Simulator] = weakref.WeakKeyDictionary()


def attach_simulator(device: Device, simulator: Simulator) -> None:
    """`simulator` plays to `device`: closed with it, and found again by `simulator_of`."""
    _simulators[device] = simulator
    device.attach(simulator)


def simulator_of(device: object) -> Simulator | None:
    """The simulator behind a ``sim+`` device; None for a real device (or any other object)."""
    try:
        return _simulators.get(device)  # type: ignore[call-overload]
    except TypeError:                   # not a Device: no weak reference to it, no simulator
        return None
