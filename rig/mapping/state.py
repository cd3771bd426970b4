"""Running a mapping: a pure function from the devices' events to every target's value.

`MappingState` runs a loaded mapping (rig.mapping.file reads one; rig.mapping.entries
holds its entries): `feed` it the devices' events in order, ask `values(t)` for every
target at time t. It depends only on the events fed and the times asked, never on a
clock, so the same events replayed give the same values, bit for bit. Several controls
on one target: the one moved last drives it (tracker channels that share a target,
`Mapping.combined`: the larger); buttons add on top.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass

from devices.base import CONNECTION, PROXIMITY
from faces_core.animate import laws
from rig.mapping import targets as tg
from rig.mapping.entries import ButtonEntry, ControlEntry, Mapping
from rig.mapping.file import load_mapping, parse_mapping, resolve_device_url, resolved_devices
from rig.mapping.schema import COMMAND_ACTIONS

#: names the rest of the rig imports from here, read from the file by rig.mapping.file
__all__ = ["ButtonEntry", "Command", "ControlEntry", "Mapping", "MappingState", "controls_of",
           "load_mapping", "parse_mapping", "resolve_device_url", "resolved_devices"]

PICKUP_TOLERANCE = 0.01   # fraction of the output range: near enough counts as crossing


@dataclass(frozen=True)
class Command:
    """What a record, marker or punch button asks of the loop (record and marker buttons
    give one on press; a punch button gives pressed=True on press (punch in) and
    pressed=False on release (punch out))."""

    kind: str
    time: float
    device: str
    control: str
    pressed: bool


# ------------------------------------------------------------------ running
def _ease(start: float, end: float, since: float, seconds: float, law: str) -> float:
    if seconds <= 0.0:
        return end
    return laws.interpolate(start, end, since / seconds, law)


class _ControlState:
    def __init__(self, entry: ControlEntry):
        self.entry = entry
        self.filter = entry.make_filter()
        self.last_event: float | None = None
        self.moved: float | None = None
        self.raw_prev: float | None = None
        self.touched = False
        self.out_prev: dict[str, float] = {}       # outputs at the last event (soft takeover)
        self.diff_prev: dict[str, float | None] = {}
        self.engaged = {t: True for t in entry.targets}
        self.away_since: float | None = None       # device lost / puck out of proximity
        self.away_from: dict[str, float] = {}

    def outputs_at(self, t: float, rest_seconds: float) -> dict[str, float]:
        """Every target's value from this control at time t (easing to rest while away)."""
        if self.away_since is not None:
            return {tgt: _ease(self.away_from.get(tgt, tg.rest_value(tgt)), tg.rest_value(tgt),
                               t - self.away_since, rest_seconds, "accelerate-decelerate")
                    for tgt in self.entry.targets}
        n = self.filter.at(t)
        if n is None:
            return {tgt: tg.rest_value(tgt) for tgt in self.entry.targets}
        return self.entry.outputs(n)

    def output(self, target: str, t: float, rest_seconds: float) -> float:
        return self.outputs_at(t, rest_seconds)[target]


class _ButtonState:
    def __init__(self, entry: ButtonEntry):
        self.entry = entry
        self.pressed_at: float | None = None      # trigger
        self.on = False                            # hold / toggle
        self.ramp = (-math.inf, 0.0, 0.0)          # (since, from, to) of hold/toggle level

    def level(self, t: float) -> float:
        e = self.entry
        if e.action == "trigger":
            if self.pressed_at is None or t < self.pressed_at:
                return 0.0
            u = (t - self.pressed_at) / e.duration
            if u >= 1.0:
                return 0.0
            return e.value * laws.fraction(2.0 * u if u < 0.5 else 2.0 * (1.0 - u), e.law)
        since, start, goal = self.ramp
        return _ease(start, goal, t - since, e.duration, e.law)

    def set(self, on: bool, t: float) -> None:
        self.ramp = (t, self.level(t), self.entry.value if on else 0.0)
        self.on = on


class MappingState:
    """A mapping running: events in (in order), target values out at any time t."""

    def __init__(self, mapping: Mapping):
        self.mapping = mapping
        self.targets: list[str] = mapping.targets
        self._controls = [_ControlState(e) for e in mapping.controls]
        self._buttons = [_ButtonState(b) for b in mapping.buttons]
        self._by_input: dict[tuple[str, str], list[_ControlState]] = {}
        self._by_touch: dict[tuple[str, str], list[_ControlState]] = {}
        self._buttons_by_input: dict[tuple[str, str], list[_ButtonState]] = {}
        self._by_target: dict[str, list[_ControlState]] = {}
        self._by_device: dict[str, list[_ControlState]] = {}
        for c in self._controls:
            self._by_input.setdefault((c.entry.device, c.entry.control), []).append(c)
            self._by_device.setdefault(c.entry.device, []).append(c)
            for tgt in c.entry.targets:
                self._by_target.setdefault(tgt, []).append(c)
            if c.entry.touch:
                self._by_touch.setdefault((c.entry.device, c.entry.touch), []).append(c)
        for b in self._buttons:
            self._buttons_by_input.setdefault((b.entry.device, b.entry.control), []).append(b)
        self._source: dict[str, _ControlState | None] = {t: None for t in self.targets}
        self._held: dict[str, float] = {t: tg.rest_value(t) for t in self.targets}
        self._limits = {t: tg.limits(t) for t in self.targets}
        self._lost: set[str] = set()
        self._button_moved: dict[str, float] = {}
        combined = getattr(mapping, "combined", frozenset())
        self._combined = {tgt: self._by_target.get(tgt, []) for tgt in combined}

    # -- events -----------------------------------------------------------------------
    def feed(self, event) -> list[Command]:
        """Take one ControlEvent (event.device is the mapping's device name); returns the
        Commands a record, marker or punch button gives."""
        device, control, t = event.device, event.control, float(event.time)
        if control == CONNECTION:
            self._away(device, t, lost=event.value < 0.5, reason=CONNECTION)
            return []
        if control == PROXIMITY:
            self._away(device, t, lost=event.value < 0.5, reason=PROXIMITY)
            return []
        commands: list[Command] = []
        for c in self._by_input.get((device, control), ()):
            self._control_event(c, float(event.value), t)
        for c in self._by_touch.get((device, control), ()):
            c.touched = bool(event.pressed) if event.pressed is not None else event.value >= 0.5
            c.moved = t
        for b in self._buttons_by_input.get((device, control), ()):
            pressed = bool(event.pressed) if event.pressed is not None else event.value >= 0.5
            commands += self._button_event(b, pressed, t, control)
        return commands

    def _away(self, device: str, t: float, lost: bool, reason: str) -> None:
        if reason == CONNECTION:
            if lost:
                self._lost.add(device)
            else:
                self._lost.discard(device)
        if not lost:
            return   # back: each control resumes with its next event
        for c in self._by_device.get(device, ()):
            if c.away_since is not None:
                continue
            if reason == PROXIMITY and c.entry.proximity != "rest":
                continue
            c.away_from = {tgt: c.output(tgt, t, self.mapping.rest_seconds) for tgt in c.entry.targets}
            c.away_since = t
            c.filter.reset()
            c.raw_prev = None
            c.touched = False
        if reason == CONNECTION:
            for b in self._buttons:
                if b.entry.device == device and b.entry.action in ("hold", "toggle") and b.on:
                    b.set(False, t)

    def _control_event(self, c: _ControlState, value: float, t: float) -> None:
        e = c.entry
        resumed = c.away_since is not None
        if resumed:
            c.away_since = None
            c.engaged = {tgt: True for tgt in e.targets}   # back from a gap: the control leads again
        n = c.filter(e.normalise(value), t)
        outs = e.outputs(n)
        if value != c.raw_prev:   # the control itself moved (not its filter settling)
            c.moved = t
        c.raw_prev = value
        c.last_event = t
        for tgt, y in outs.items():
            if not c.engaged[tgt]:
                self._take_over(c, tgt, y, t)
            if c.engaged[tgt] and (c.moved == t or resumed or self._source[tgt] is None):
                self._source[tgt] = c
        c.out_prev = outs

    def _take_over(self, c: _ControlState, tgt: str, y: float, t: float) -> None:
        e = c.entry
        lo, hi = e.output
        tol = PICKUP_TOLERANCE * (hi - lo)
        current = self._base(tgt, t)
        if e.takeover == "jump" or e.motorised:   # a motorised fader was moved to the value
            c.engaged[tgt] = True
            return
        if e.takeover == "scale":
            yp = c.out_prev.get(tgt)
            if yp is not None and y != yp:
                bound = hi if y > yp else lo
                current = y if bound == yp else current + (y - yp) * (bound - current) / (bound - yp)
                self._held[tgt] = current
                self._source[tgt] = None
        diff = y - current
        before = c.diff_prev.get(tgt)
        if abs(diff) <= tol or (before is not None and before * diff < 0.0):
            c.engaged[tgt] = True
            c.diff_prev[tgt] = None
        else:
            c.diff_prev[tgt] = diff

    def _button_event(self, b: _ButtonState, pressed: bool, t: float, control: str) -> list[Command]:
        e = b.entry
        for tgt in e.targets:
            self._button_moved[tgt] = t
        if e.action in COMMAND_ACTIONS:
            if pressed or e.action == "punch":
                return [Command(e.action, t, e.device, control, pressed)]
            return []
        if e.action == "trigger":
            if pressed:
                b.pressed_at = t
        elif e.action == "hold":
            if pressed != b.on:
                b.set(pressed, t)
        elif e.action == "toggle" and pressed:
            b.set(not b.on, t)
        return []

    # -- values -----------------------------------------------------------------------
    def _base(self, target: str, t: float) -> float:
        source = self._source.get(target)
        if source is None:
            return self._held[target]
        return source.output(target, t, self.mapping.rest_seconds)

    def values(self, t: float) -> dict[str, float]:
        """Every target's value at time t (clamped to the target's range)."""
        rest_seconds = self.mapping.rest_seconds
        from_control: dict[int, dict[str, float]] = {}
        out: dict[str, float] = {}
        for tgt in self.targets:
            source = self._source[tgt]
            if source is None:
                out[tgt] = self._held[tgt]
                continue
            outs = from_control.get(id(source))
            if outs is None:
                outs = from_control[id(source)] = source.outputs_at(t, rest_seconds)
            out[tgt] = outs[tgt]
        for tgt, states in self._combined.items():
            out[tgt] = max(c.output(tgt, t, rest_seconds) for c in states)
        for b in self._buttons:
            if b.entry.targets:
                level = b.level(t)
                if level:
                    for tgt in b.entry.targets:
                        out[tgt] += level
        limits = self._limits
        for tgt, v in out.items():
            lo, hi = limits[tgt]
            if v < lo:
                out[tgt] = lo
            elif v > hi:
                out[tgt] = hi
        return out

    def set_values(self, values: MappingABC[str, float]) -> None:
        """Targets take these values from elsewhere (a script being overdubbed, the previous
        mapping); absolute controls then take over by their `takeover` mode (pickup: once
        the control crosses the value; scale: converging; jump: on their next move)."""
        for name, value in values.items():
            if name not in self._held:
                continue
            v = float(value)
            self._held[name] = v
            self._source[name] = None
            for c in self._by_target.get(name, ()):
                if name in c.engaged:
                    y = c.out_prev.get(name)
                    lo, hi = c.entry.output
                    near = y is not None and abs(y - v) <= PICKUP_TOLERANCE * (hi - lo)
                    c.engaged[name] = near or c.entry.motorised   # its motor takes the fader there
                    c.diff_prev[name] = None
                    if near and c.last_event is not None and not c.entry.motorised:
                        self._source[name] = c

    def last_moved(self, target: str) -> float | None:
        """The time a control of the target last moved or was touched/released (None: never)."""
        times = [c.moved for c in self._by_target.get(target, ()) if c.moved is not None]
        if target in self._button_moved:
            times.append(self._button_moved[target])
        return max(times) if times else None

    def touched(self, target: str) -> bool:
        """True while a touch-sensitive control of the target is being touched."""
        return any(c.touched for c in self._by_target.get(target, ()))

    def engaged(self, target: str) -> bool:
        """True when a control drives the target (False while a soft takeover waits)."""
        return self._source.get(target) is not None

    @property
    def lost_devices(self) -> set[str]:
        """The mapping's devices whose connection is gone."""
        return set(self._lost)


def controls_of(mapping: Mapping) -> Iterable[tuple[str, str]]:
    """(device, control) of every entry of a mapping, touch controls included."""
    for c in mapping.controls:
        yield c.device, c.control
        if c.touch:
            yield c.device, c.touch
    for b in mapping.buttons:
        yield b.device, b.control
