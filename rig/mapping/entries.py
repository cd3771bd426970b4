"""A loaded mapping: its [[control]] and [[button]] entries and how a control's value is shaped.

How a control's value becomes a target's: the value is placed in its input range (0..1,
or -1..1 around the range's centre for a bipolar split or a range spanning 0), inverted,
filtered (One Euro on the events' own times, when the entry asks for it), the dead zone
cut off near rest, shaped by the curve and scaled to the output range.
rig.mapping.file reads these from a file; rig.mapping.state runs them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from devices.hid_descriptor import HidLayout
from rig.mapping import targets as tg
from rig.mapping.curves import ResponseCurve
from rig.mapping.filters import NoFilter, OneEuro, OneEuroFilter

DEFAULT_REST_SECONDS = 0.5
DEFAULT_TRIGGER_SECONDS = 0.3
DEFAULT_RAMP_SECONDS = 0.05


@dataclass(frozen=True, kw_only=True)
class ControlEntry:
    """One [[control]] (or one channel of a [[tracker]]): a continuous control driving targets."""

    input: str
    device: str
    control: str
    targets: tuple[str, ...]
    bipolar: bool = False
    range: tuple[float, float] = (0.0, 1.0)
    output: tuple[float, float] = (0.0, 1.0)
    dead_zone: float = 0.0
    invert: bool = False
    curve: ResponseCurve = field(default_factory=ResponseCurve)
    #: None: the control's value as it comes (the default); else its One Euro filter's settings
    smoothing: OneEuro | None = None
    takeover: str = "pickup"
    proximity: str = "rest"
    touch: str | None = None
    line: int | None = None
    #: subtracted from every value first: a calibrated tracker's neutral, for a centred control
    offset: float = 0.0
    #: on a surface the face is sent back to (`feedback = true`): a motorised fader the rig
    #: moves itself, so it never waits to pick a value up (no soft takeover)
    motorised: bool = False

    @property
    def centred(self) -> bool:
        """Read around a centre (-1..1): a bipolar split, or an input range spanning 0."""
        return self.bipolar or self.range[0] < 0.0 < self.range[1]

    def normalise(self, value: float) -> float:
        """The control's value as travel: 0..1, or -1..1 about the centre when centred."""
        a, b = self.range
        value -= self.offset
        if self.centred:
            c = 0.0 if a < 0.0 < b else (a + b) / 2.0
            s = (value - c) / (b - c) if value >= c else (value - c) / (c - a)
            s = -1.0 if s < -1.0 else 1.0 if s > 1.0 else s
            return -s if self.invert else s
        u = (value - a) / (b - a)
        u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
        return 1.0 - u if self.invert else u

    def _shape(self, m: float) -> float:
        dz = self.dead_zone
        m = 0.0 if m <= dz else (m - dz) / (1.0 - dz)
        return self.curve(m)

    def outputs(self, n: float) -> dict[str, float]:
        """Every target's value for travel n (filtered, from `normalise`)."""
        lo, hi = self.output
        if self.bipolar:
            c = self._shape(abs(n))
            neg, pos = self.targets
            return {neg: lo + (hi - lo) * c if n < 0.0 else lo,
                    pos: lo + (hi - lo) * c if n > 0.0 else lo}
        if self.centred:
            c = self._shape(abs(n))
            y = lo + (hi - lo) * (1.0 + math.copysign(c, n)) / 2.0
        else:
            y = lo + (hi - lo) * self._shape(n)
        return {t: y for t in self.targets}

    def make_filter(self) -> OneEuroFilter | NoFilter:
        return NoFilter() if self.smoothing is None else self.smoothing.make()


@dataclass(frozen=True, kw_only=True)
class ButtonEntry:
    """One [[button]]: a button that triggers, holds or toggles targets, or gives a Command."""

    input: str
    device: str
    control: str
    action: str
    targets: tuple[str, ...] = ()
    duration: float = DEFAULT_TRIGGER_SECONDS
    law: str = "accelerate-decelerate"
    value: float = 1.0
    line: int | None = None


@dataclass
class Mapping:
    """A loaded mapping file."""

    path: Path
    name: str
    fps: float | None
    rest_seconds: float
    devices: dict[str, str]
    controls: list[ControlEntry]
    buttons: list[ButtonEntry]
    text: str = ""
    #: targets several tracker channels drive together (mouthPressLeft and Right -> AU24): the larger leads
    combined: frozenset[str] = frozenset()
    #: device -> {control: (neutral, maximum)} from [calibration.DEVICE]
    calibration: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)
    #: device -> the line of its entry in [devices], for errors about opening it
    device_lines: dict[str, int | None] = field(default_factory=dict)
    #: the devices the face is sent back to (`feedback = true`): motorised faders, LEDs
    feedback: frozenset[str] = frozenset()
    #: a HID feedback device -> the layout of its output reports ([[devices.NAME.output]])
    outputs: dict[str, HidLayout] = field(default_factory=dict)

    @property
    def targets(self) -> list[str]:
        """Every target the mapping drives, canonical order."""
        names = [t for c in self.controls for t in c.targets] + [t for b in self.buttons for t in b.targets]
        return tg.sort_targets(names)

    def drivers_of(self, target: str) -> list[ControlEntry | ButtonEntry]:
        """The entries that drive `target`, in file order."""
        return [e for e in [*self.controls, *self.buttons] if target in e.targets]
