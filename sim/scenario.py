"""Scenarios: a performance over time, written down, that any simulated device can play.

A scenario says what a puppeteer's hands do (control curves, button presses) and what
goes wrong on the wire (noise, lost bytes, the puck leaving the tablet, the cable
being pulled). The same file drives the simulated tablet, MIDI surface, HID device or
CAN box; each maps the generic control names onto its own wire format.

The format is plain text, one statement per line, ``#`` starts a comment::

    # Raise the brows with the puck, click, then pull the cable.
    duration 6.0                      # seconds (default: the last time mentioned)

    curve x linear                    # control, interpolation; key points follow
      0.0  0.50                       #   time (s)  value
      2.0  0.80
      4.0  0.20
    curve slider:1 accelerate-decelerate 0:0 1.5:1 3:0   # or inline time:value pairs

    press button:1 1.0 1.4            # button down at 1.0 s, up at 1.4 s

    fault noise 2.0 8                 # 8 random bytes on the wire at 2.0 s [seed]
    fault drop 2.5 3                  # the next 3 bytes on the wire are lost at 2.5 s
    fault proximity 3.0 3.5           # the puck is out of proximity from 3.0 to 3.5 s
    fault unplug 4.0 4.6              # cable pulled at 4.0 s, plugged back at 4.6 s

Control names are the generic ones of `devices.base.ControlEvent` (``x``, ``y``,
``pressure``, ``slider:1`` .. ``slider:8``, ``fader:1``, ``cc:1:7``, ``axis:rx`` ...).
Values are normalised: [0, 1] for unipolar controls, [-1, 1] for bipolar ones.
Interpolations: ``step`` (hold each value until the next key), ``linear``,
``accelerate``, ``decelerate``, ``accelerate-decelerate`` (alias ``smooth``): the laws
of motion of FACES animation scripts. Before its first key a curve holds the first
value, after its last key the last value. Every error names the file and the line.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from devices.errors import DeviceFileNotFound
from faces_base.errors import FileFormatError, UserError
from faces_base.shipped import local_or_shipped
from faces_base.textfile import read_text_file

if TYPE_CHECKING:
    from devices.url import DeviceURL

LAWS = {
    "step": None,
    "linear": lambda u: u,
    "accelerate": lambda u: 1.0 - math.cos(u * math.pi / 2),
    "decelerate": lambda u: math.sin(u * math.pi / 2),
    "accelerate-decelerate": lambda u: (1.0 - math.cos(math.pi * u)) / 2,
}
LAW_ALIASES = {"smooth": "accelerate-decelerate", "hold": "step"}
FAULT_KINDS = ("noise", "drop", "proximity", "unplug")


@dataclass(frozen=True)
class Curve:
    """A control's value over time, through key points, by one interpolation law."""

    control: str
    law: str
    times: tuple[float, ...]
    values: tuple[float, ...]

    def value(self, t: float) -> float:
        """The control's value at `t` seconds."""
        if t <= self.times[0]:
            return self.values[0]
        if t >= self.times[-1]:
            return self.values[-1]
        i = bisect_right(self.times, t) - 1
        v0, v1 = self.values[i], self.values[i + 1]
        law = LAWS[self.law]
        if law is None:
            return v0
        u = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        return v0 + (v1 - v0) * law(u)


@dataclass(frozen=True)
class ButtonEvent:
    """A button going down (`pressed` True) or up at `time` seconds."""

    time: float
    control: str
    pressed: bool


@dataclass(frozen=True)
class Fault:
    """Something going wrong on the wire, from `start` (to `end` for lasting faults).

    noise: `count` random bytes (from `seed`) are sent; drop: the next `count` bytes
    are lost; proximity: the puck is out of proximity until `end`; unplug: the
    transport is gone until `end`.
    """

    kind: str
    start: float
    end: float | None = None
    count: int = 0
    seed: int = 0

    def active(self, t: float) -> bool:
        """True while a lasting fault (proximity, unplug) holds at `t`."""
        return self.end is not None and self.start <= t < self.end


class Sample(NamedTuple):
    """One tick of a scenario: time, every control's value, and what happened since the last tick."""

    t: float
    values: dict[str, float]
    buttons: list[ButtonEvent]
    faults: list[Fault]


@dataclass
class Scenario:
    """A loaded scenario; `sample(rate)` plays it tick by tick."""

    curves: dict[str, Curve] = field(default_factory=dict)
    buttons: list[ButtonEvent] = field(default_factory=list)
    faults: list[Fault] = field(default_factory=list)
    duration: float = 0.0
    source: str = "<scenario>"

    @property
    def controls(self) -> list[str]:
        """The names of the controls with curves."""
        return list(self.curves)

    def unplayed(self, playable: set[str]) -> list[str]:
        """The controls this scenario moves or presses that are not among `playable` (what a
        simulator can send): a hint that the device, or its profile, is not the one meant."""
        used = list(self.curves) + [b.control for b in self.buttons]
        return sorted({c for c in used if c not in playable})

    def value(self, control: str, t: float, default: float | None = None) -> float | None:
        """`control`'s value at `t`, or `default` if the scenario has no curve for it."""
        curve = self.curves.get(control)
        return default if curve is None else curve.value(t)

    def values(self, t: float) -> dict[str, float]:
        """Every curve's value at `t`."""
        return {name: curve.value(t) for name, curve in self.curves.items()}

    def buttons_down(self, t: float) -> set[str]:
        """The buttons held down at `t` (after every press and release up to and including `t`)."""
        down: set[str] = set()
        for event in self.buttons:
            if event.time > t:
                break
            (down.add if event.pressed else down.discard)(event.control)
        return down

    def out_of_proximity(self, t: float) -> bool:
        return any(f.kind == "proximity" and f.active(t) for f in self.faults)

    def unplugged(self, t: float) -> bool:
        return any(f.kind == "unplug" and f.active(t) for f in self.faults)

    def unplug_passed(self, since: float, t: float) -> bool:
        """True when a whole unplug began after `since` and was over by `t`: a simulator held
        back that long (a loaded machine) still pulls the cable rather than missing it."""
        return any(f.kind == "unplug" and f.end is not None and since < f.start and f.end <= t for f in self.faults)

    def sample(self, rate: float) -> Iterator[Sample]:
        """Ticks at ``k / rate`` seconds from 0 to the end, each with the button events
        and faults that fell since the previous tick (the first tick takes those at 0)."""
        if not rate > 0:
            raise UserError(f"sample rate must be positive, not {rate}")
        ticks = max(0, math.ceil(self.duration * rate - 1e-9))
        b = f = 0
        for k in range(ticks + 1):
            t = k / rate
            pressed: list[ButtonEvent] = []
            while b < len(self.buttons) and self.buttons[b].time <= t + 1e-12:
                pressed.append(self.buttons[b])
                b += 1
            started: list[Fault] = []
            while f < len(self.faults) and self.faults[f].start <= t + 1e-12:
                started.append(self.faults[f])
                f += 1
            yield Sample(t, self.values(t), pressed, started)


def _number(text: str, path: str, line: int, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FileFormatError(path, line, f"expected {what} (a number), found {text!r}") from None
    if not math.isfinite(value):
        raise FileFormatError(path, line, f"expected {what} (a finite number), found {text!r}")
    return value


def _time(text: str, path: str, line: int) -> float:
    value = _number(text, path, line, "a time in seconds")
    if value < 0:
        raise FileFormatError(path, line, f"times must not be negative, found {text}")
    return value


def _count(text: str, path: str, line: int, what: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        raise FileFormatError(path, line, f"expected {what} (a whole number), found {text!r}") from None
    if value < 0:
        raise FileFormatError(path, line, f"{what} must not be negative")
    return value


class _CurveBuilder:
    def __init__(self, control: str, law: str, line: int):
        self.control, self.law, self.line = control, law, line
        self.times: list[float] = []
        self.values: list[float] = []

    def add(self, t: float, v: float, path: str, line: int) -> None:
        if self.times and t <= self.times[-1]:
            raise FileFormatError(path, line, f"curve {self.control}: key times must increase "
                                              f"({t} after {self.times[-1]})")
        if not -1.0 <= v <= 1.0:
            raise FileFormatError(path, line, f"curve {self.control}: values are normalised to [-1, 1], found {v}")
        self.times.append(t)
        self.values.append(v)

    def build(self, path: str) -> Curve:
        if not self.times:
            raise FileFormatError(path, self.line, f"curve {self.control} has no key points "
                                                   "(add 'TIME VALUE' lines or TIME:VALUE pairs)")
        return Curve(self.control, self.law, tuple(self.times), tuple(self.values))


def parse_scenario(text: str, source: str = "<scenario>") -> Scenario:
    """Parse scenario text; `source` names it in error messages."""
    scenario = Scenario(source=source)
    builders: dict[str, _CurveBuilder] = {}
    current: _CurveBuilder | None = None
    duration: float | None = None
    last_time = 0.0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        words = line.split()
        keyword = words[0].lower()
        if keyword[0].isdigit() or keyword[0] in ".-+":
            if current is None:
                raise FileFormatError(source, number, "a key point 'TIME VALUE' must follow a 'curve' line")
            if len(words) != 2:
                raise FileFormatError(source, number, "expected a key point 'TIME VALUE'")
            t = _time(words[0], source, number)
            current.add(t, _number(words[1], source, number, "a value"), source, number)
            last_time = max(last_time, t)
            continue
        current = None
        if keyword == "duration":
            if len(words) != 2:
                raise FileFormatError(source, number, "expected 'duration SECONDS'")
            duration = _time(words[1], source, number)
        elif keyword == "curve":
            if len(words) < 3:
                raise FileFormatError(source, number, "expected 'curve CONTROL LAW [TIME:VALUE ...]'")
            control, law = words[1], LAW_ALIASES.get(words[2].lower(), words[2].lower())
            if law not in LAWS:
                raise FileFormatError(source, number, f"unknown interpolation {words[2]!r}; expected one of "
                                      + ", ".join([*LAWS, *LAW_ALIASES]))
            if control in builders:
                raise FileFormatError(source, number, f"control {control} already has a curve "
                                      f"(line {builders[control].line})")
            current = builders[control] = _CurveBuilder(control, law, number)
            for pair in words[3:]:
                t_text, sep, v_text = pair.partition(":")
                if not sep:
                    raise FileFormatError(source, number, f"expected TIME:VALUE, found {pair!r}")
                t = _time(t_text, source, number)
                current.add(t, _number(v_text, source, number, "a value"), source, number)
                last_time = max(last_time, t)
        elif keyword == "press":
            if len(words) != 4:
                raise FileFormatError(source, number, "expected 'press BUTTON DOWN_TIME UP_TIME'")
            down, up = _time(words[2], source, number), _time(words[3], source, number)
            if up <= down:
                raise FileFormatError(source, number, f"the release ({up}) must come after the press ({down})")
            scenario.buttons += [ButtonEvent(down, words[1], True), ButtonEvent(up, words[1], False)]
            last_time = max(last_time, up)
        elif keyword == "fault":
            kind = words[1].lower() if len(words) > 1 else ""
            if kind in ("noise", "drop"):
                if len(words) not in (4, 5) or (kind == "drop" and len(words) != 4):
                    usage = "fault noise TIME COUNT [SEED]" if kind == "noise" else "fault drop TIME COUNT"
                    raise FileFormatError(source, number, f"expected '{usage}'")
                start = _time(words[2], source, number)
                count = _count(words[3], source, number, "a byte count")
                seed = _count(words[4], source, number, "a seed") if len(words) == 5 else number
                scenario.faults.append(Fault(kind, start, None, count, seed))
                last_time = max(last_time, start)
            elif kind in ("proximity", "unplug"):
                if len(words) != 4:
                    raise FileFormatError(source, number, f"expected 'fault {kind} FROM_TIME TO_TIME'")
                start, end = _time(words[2], source, number), _time(words[3], source, number)
                if end <= start:
                    raise FileFormatError(source, number, f"the fault must end ({end}) after it starts ({start})")
                scenario.faults.append(Fault(kind, start, end))
                last_time = max(last_time, end)
            else:
                raise FileFormatError(source, number, f"unknown fault {kind!r}; expected one of "
                                      + ", ".join(FAULT_KINDS))
        else:
            raise FileFormatError(source, number, f"unknown statement {words[0]!r}; expected duration, curve, "
                                  "press, fault or a 'TIME VALUE' key point")
    scenario.curves = {name: b.build(source) for name, b in builders.items()}
    scenario.buttons.sort(key=lambda e: e.time)
    scenario.faults.sort(key=lambda f: f.start)
    scenario.duration = duration if duration is not None else last_time
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario file (see the module docstring for the format); the shipped ones
    (sim/scenarios/brows.scn) are found from any folder."""
    path = local_or_shipped(path)
    return parse_scenario(read_text_file(path, "scenario file"), str(path))


def scenario_for(url: DeviceURL) -> Scenario:
    """The scenario a simulator's URL names with ``?scenario=FILE.scn``, which it must."""
    path = url.get_str("scenario")
    if not path:
        raise UserError(f"device URL {url.text!r}: {url.scheme} needs ?scenario=FILE.scn "
                        "(examples in sim/scenarios/)")
    if not local_or_shipped(path).exists():
        raise DeviceFileNotFound("scenario file", path, "a relative path is found from the current folder, "
                                 "beside the mapping, or among the shipped sim/scenarios/")
    return load_scenario(path)
