"""Facial animation sequences: actions over frames, and the state they give at any frame.

A `FacialSequence` holds actions [SPEC 6, thesis 6.6]. Each `Action` has a kind and a
`Curve` (start/end frame, start/end value and a law of motion, or keys joined by a
Kochanek-Bartels spline or by a law from key to key):

  kind          name                       value                      combines as
  "au"          "AU12", "AU12L", "AU12R"   intensity in [0, 1]        add, clamp to [0, 1]
  "expression"  "happiness", ...           intensity in [0, 1]        add, clamp to [0, 1]
  "tint"        "blush", "pallor"          amount in [0, 1]           add, clamp to [0, 1]
  "gaze"        "both", "l", "r"           eye target (x, y, z)       latest wins, holds
  "pupil"       "pupil"                    pupil size in [0, 1]       latest wins, holds

How actions blend, and what they do outside their frames:
- Intensities (AUs, expressions) and tints are activations that rest at zero. An action
  contributes only from its start frame to its end frame, both inclusive; before and after
  it contributes nothing (as in FACES, where a later action takes over from an earlier
  one). Actions with the same name add and the sum is clamped to [0, 1]; different names
  ("AU12" and "AU12L", or "happiness" and "AU12") are passed on separately and combine in
  the Engine. Head pose is the AU51-AU58 actions.
- Automatic blinking (`auto_blink` = a seed, None = off) adds AU45 from a seeded blink
  generator (every 2-10 s for about 0.15 s, faces_core.engine.eyes.BlinkGenerator) at time
  t / fps, like another AU45 action: it keeps a scripted face alive.
- Gaze and pupil are states the face always has, so they hold: at frame t the track's
  value is the one of the most recently started action still running; when none runs, the
  end value of the one that finished last; before the first, None (the head's rest gaze or
  pupil). A "both" gaze action drives both eyes; "l"/"r" drive one. An eye with no gaze
  of its own looks at the other eye's target.
The result never depends on the order the actions were added in: the sequence keeps them
in a canonical order (by start frame, end frame, kind, name, values).
"""
from __future__ import annotations

import math
import re
from bisect import bisect_right, insort
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

from faces_core.animate import laws
from faces_core.animate.splines import KochanekBartels
from faces_base.errors import UserError
from faces_base.fields import is_whole

if TYPE_CHECKING:
    from faces_core.engine.expressions import ExpressionLibrary

DEFAULT_FPS = 25.0
KINDS = ("au", "expression", "gaze", "pupil", "tint")
TINTS = ("blush", "pallor")
EYES = ("both", "l", "r")
SIDES = {"both": "", "left": "L", "right": "R", "b": "", "l": "L", "r": "R"}
SIDE_WORDS = {"": "both", "L": "left", "R": "right"}
SPLINE = "spline"

Value = tuple[float, ...]


def _frame(value: float, what: str) -> int:
    if isinstance(value, bool) or not float(value).is_integer() or value < 0:
        raise UserError(f"{what} must be a whole frame number >= 0, got {value}")
    return int(value)


@dataclass(frozen=True)
class Curve:
    """How one value moves over frames.

    Without keys: from `start` at start_frame to `end` at end_frame under `law`.
    With keys ((frame, value), ...): through every key, either a Kochanek-Bartels spline
    (law "spline", shaped by tension, continuity and bias) or key to key under one of the
    four laws (law "linear" through keys is a polyline, as a recorded take needs)."""

    start_frame: int
    end_frame: int
    start: Value
    end: Value
    law: str = "linear"
    keys: tuple[tuple[int, Value], ...] = ()
    tension: float = 0.0
    continuity: float = 0.0
    bias: float = 0.0

    @classmethod
    def between(cls, start_frame: float, end_frame: float, start: float | Sequence[float],
                end: float | Sequence[float], law: str = "linear") -> Curve:
        """A law-of-motion curve; frames are whole numbers and end_frame >= start_frame."""
        s, e = _frame(start_frame, "start frame"), _frame(end_frame, "end frame")
        if e < s:
            raise UserError(f"end frame {e} is before start frame {s}")
        if law.strip().lower() == SPLINE:
            raise UserError("law 'spline' needs keys (frame, value), not just start and end")
        return cls(s, e, _value(start), _value(end), laws.canonical_law(law))

    @classmethod
    def through(cls, keys: Iterable[tuple[float, float | Sequence[float]]], law: str = SPLINE,
                tension: float = 0.0, continuity: float = 0.0, bias: float = 0.0) -> Curve:
        """A curve through at least two keys with distinct frames (given in any order)."""
        ks = sorted(((_frame(f, "key frame"), _value(v)) for f, v in keys), key=lambda k: k[0])
        if len(ks) < 2:
            raise UserError(f"a curve through keys needs at least two keys, got {len(ks)}")
        for (f0, _), (f1, _) in zip(ks, ks[1:]):
            if f0 == f1:
                raise UserError(f"keys need distinct frames; frame {f0} appears twice")
        law = SPLINE if law.strip().lower() == SPLINE else laws.canonical_law(law)
        if law != SPLINE and (tension, continuity, bias) != (0.0, 0.0, 0.0):
            raise UserError("tension, continuity and bias shape law 'spline' only")
        curve = cls(ks[0][0], ks[-1][0], ks[0][1], ks[-1][1], law, tuple(ks),
                    float(tension), float(continuity), float(bias))
        if law == SPLINE:
            _ = curve._spline  # checks the spline's parameter ranges now
        return curve

    @cached_property
    def _spline(self) -> KochanekBartels:
        return KochanekBartels([(f, v) for f, v in self.keys], self.tension, self.continuity, self.bias)

    @cached_property
    def _key_frames(self) -> list[int]:
        return [f for f, _ in self.keys]

    @property
    def is_keyed(self) -> bool:
        return bool(self.keys)

    @property
    def dimension(self) -> int:
        return len(self.start)

    def covers(self, t: float) -> bool:
        """True from the start frame to the end frame, both inclusive."""
        return self.start_frame <= t <= self.end_frame

    def value(self, t: float) -> Value:
        """The value at frame t (held at the end values outside the curve's frames)."""
        if self.law == SPLINE:
            v = self._spline(t)
            return (v,) if isinstance(v, float) else tuple(float(x) for x in v)
        if self.keys:
            frames = self._key_frames
            i = max(0, min(len(frames) - 2, bisect_right(frames, t) - 1))
            (s, a), (e, b) = self.keys[i], self.keys[i + 1]
        else:
            s, e, a, b = self.start_frame, self.end_frame, self.start, self.end
        f = laws.fraction(laws.progress(t, s, e), self.law)
        if f == 1.0:
            return b
        return tuple(x + (y - x) * f for x, y in zip(a, b))

    def values(self) -> list[Value]:
        """Every value the curve is given (start and end, or the keys)."""
        return [v for _, v in self.keys] if self.keys else [self.start, self.end]


def _value(v: float | Sequence[float]) -> Value:
    if isinstance(v, (int, float)):
        return (float(v),)
    return tuple(float(x) for x in v)


@dataclass(frozen=True)
class Action:
    """One action of a facial sequence; see the module docstring for kinds and names.

    `label` (an AU's descriptive name as written in a script) and `index` (an
    expression's library index) are carried for scripts and do not make actions differ."""

    kind: str
    name: str
    curve: Curve
    label: str = field(default="", compare=False)
    index: int | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise UserError(f"unknown action kind {self.kind!r}; expected one of: {', '.join(KINDS)}")
        dim = 3 if self.kind == "gaze" else 1
        if self.curve.dimension != dim:
            raise UserError(f"{self.kind} action {self.name!r} needs {dim} value(s) per key")
        for v in self.curve.values():
            check_value(self.kind, v)
        if self.kind == "au" and not re.fullmatch(r"AU(0|[1-9]\d*)[LR]?", self.name):
            raise UserError(f"an AU action's name is like 'AU12', 'AU12L' or 'AU12R', got {self.name!r}")
        if self.kind == "expression" and not re.fullmatch(r"[a-z][a-z0-9_\-]*", self.name):
            raise UserError(f"an expression's name is a lowercase word like 'happiness', got {self.name!r}")
        if self.kind == "pupil" and self.name != "pupil":
            raise UserError(f"the pupil track is called 'pupil', got {self.name!r}")
        if self.kind == "gaze" and self.name not in EYES:
            raise UserError(f"gaze applies to one of: {', '.join(EYES)}; got {self.name!r}")
        if self.kind == "tint" and self.name not in TINTS:
            raise UserError(f"colour track {self.name!r} unknown; expected one of: {', '.join(TINTS)}")

    @property
    def start_frame(self) -> int:
        return self.curve.start_frame

    @property
    def end_frame(self) -> int:
        return self.curve.end_frame

    @property
    def au_number(self) -> int:
        """The FACS number of an AU action."""
        return int(self.name[2:].rstrip("LR"))

    @property
    def side(self) -> str:
        """'both', 'left' or 'right' for an AU action."""
        return SIDE_WORDS[self.name[-1] if self.name[-1] in "LR" else ""]

    def value(self, t: float) -> float | Value:
        """The action's value at frame t: a float, or a target (x, y, z) for gaze."""
        v = self.curve.value(t)
        return v if self.kind == "gaze" else v[0]

    def _order(self) -> tuple:
        c = self.curve
        return (c.start_frame, c.end_frame, KINDS.index(self.kind), self.name, c.law,
                c.start, c.end, c.keys, c.tension, c.continuity, c.bias)


def check_value(kind: str, v: Value) -> None:
    """Raise UserError when a value is outside the range its kind allows."""
    if any(not math.isfinite(x) for x in v):
        raise UserError(f"{kind} values must be finite numbers, got {v}")
    if kind == "gaze":
        x, y, z = v
        if not (-1.0 < x < 1.0 and -1.0 < y < 1.0 and z > 0.0):
            raise UserError(f"an eye target needs -1 < x < 1, -1 < y < 1 and z > 0 (in front of "
                            f"the face), got ({x:g}, {y:g}, {z:g})")
    elif not 0.0 <= v[0] <= 1.0:
        what = {"au": "an intensity", "expression": "an intensity", "pupil": "a pupil size",
                "tint": "a colour amount"}[kind]
        raise UserError(f"{what} must be in [0, 1], got {v[0]:g}")


def au_name(number: int, side: str = "both") -> str:
    """The Engine's name for an AU on a side: au_name(12, 'left') == 'AU12L'."""
    try:
        suffix = SIDES[side.strip().lower()]
    except KeyError:
        raise UserError(f"unknown side {side!r}; expected one of: both, left, right") from None
    if isinstance(number, bool) or int(number) != number or number < 0:
        raise UserError(f"an AU number is a FACS number (0 is the neutral face), got {number}")
    return f"AU{int(number)}{suffix}"


def make_curve(start_frame: float | None, end_frame: float | None, start: float | Sequence[float] | None,
               end: float | Sequence[float] | None, law: str,
               keys: Iterable[tuple[float, float | Sequence[float]]] | None, tension: float,
               continuity: float, bias: float) -> Curve:
    """A law curve, or a spline curve when `keys` are given (then frames/values come from them)."""
    if keys:
        return Curve.through(keys, law, tension, continuity, bias)
    if None in (start_frame, end_frame, start, end):
        raise UserError("an action needs start and end frames and values, or spline keys")
    return Curve.between(start_frame, end_frame, start, end, law)


@dataclass
class FrameState:
    """Everything a sequence asks of the face at one frame, as the Engine and renderer take it."""

    frame: float
    intensities: dict[str, float] = field(default_factory=dict)
    gaze: tuple[float, float, float] | dict[str, tuple[float, float, float]] | None = None
    pupil: float | None = None
    tint: dict[str, float] = field(default_factory=lambda: {name: 0.0 for name in TINTS})


class FacialSequence:
    """A facial animation sequence: actions, a frame rate, and the state at any frame."""

    def __init__(self, actions: Iterable[Action] = (), fps: float = DEFAULT_FPS,
                 auto_blink: int | None = None):
        self.fps = check_fps(fps)
        self.auto_blink = auto_blink
        self._blink = None
        self._actions: list[Action] = []
        for action in actions:
            self.add(action)

    # -- building ---------------------------------------------------------------------
    def add(self, action: Action) -> Action:
        """Insert an action (any time order); returns it."""
        insort(self._actions, action, key=Action._order)
        return action

    def add_au(self, number: int, start_frame: int, end_frame: int, start: float, end: float,
               law: str = "linear", side: str = "both", label: str = "") -> Action:
        """An AU from `start` to `end` intensity between two frames."""
        curve = Curve.between(start_frame, end_frame, start, end, law)
        return self.add(Action("au", au_name(number, side), curve, label=label))

    def add_expression(self, expression: str | int, start_frame: int, end_frame: int, start: float,
                       end: float, law: str = "linear", library: ExpressionLibrary | None = None) -> Action:
        """An expression by library name or index (the index is looked up in `library`,
        default ExpressionLibrary.default())."""
        name, index = resolve_expression(expression, library)
        curve = Curve.between(start_frame, end_frame, start, end, law)
        return self.add(Action("expression", name, curve, index=index))

    def add_keys(self, kind: str, name: str, keys: Iterable[tuple[int, float | Sequence[float]]],
                 law: str = SPLINE, tension: float = 0.0, continuity: float = 0.0,
                 bias: float = 0.0) -> Action:
        """Any action through keys, as a Kochanek-Bartels spline (law 'spline') or key to key
        under a law, e.g. add_keys("au", "AU12L", [(0, 0.0), (6, 0.9), (12, 0.4)])."""
        return self.add(Action(kind, name, Curve.through(keys, law, tension, continuity, bias)))

    def add_gaze(self, start_frame: int, end_frame: int, start_target: Sequence[float],
                 end_target: Sequence[float], law: str = "linear", eye: str = "both") -> Action:
        """Move an eye target (x, y, z) in front of the face; eye is 'both', 'l' or 'r'."""
        curve = Curve.between(start_frame, end_frame, start_target, end_target, law)
        return self.add(Action("gaze", eye.lower(), curve))

    def add_pupil(self, start_frame: int, end_frame: int, start: float, end: float,
                  law: str = "linear") -> Action:
        """Change the pupil size (0 = smallest, 1 = largest) between two frames."""
        return self.add(Action("pupil", "pupil", Curve.between(start_frame, end_frame, start, end, law)))

    def add_tint(self, name: str, start_frame: int, end_frame: int, start: float, end: float,
                 law: str = "linear") -> Action:
        """A colour track: 'blush' (cheeks redden) or 'pallor' (the face pales), amounts in [0, 1]."""
        return self.add(Action("tint", name.lower(), Curve.between(start_frame, end_frame, start, end, law)))

    @property
    def auto_blink(self) -> int | None:
        """Seed of the automatic blink, or None when the face blinks only as scripted."""
        return self._auto_blink

    @auto_blink.setter
    def auto_blink(self, seed: int | None) -> None:
        if seed is not None and (not is_whole(seed) or seed < 0):
            raise UserError(f"an automatic blink seed is a whole number >= 0, got {seed!r}")
        self._auto_blink = seed
        self._blink = None

    def merge(self, other: FacialSequence) -> None:
        """Add every action of `other` to this sequence (and its automatic blink, if set)."""
        if other.auto_blink is not None:
            self.auto_blink = other.auto_blink
        for action in other.actions:
            self.add(action)

    def clear(self) -> None:
        """Remove every action and the automatic blink (the frame rate stays)."""
        self._actions.clear()
        self.auto_blink = None

    # -- reading ----------------------------------------------------------------------
    @property
    def actions(self) -> tuple[Action, ...]:
        """The actions in canonical order."""
        return tuple(self._actions)

    def __len__(self) -> int:
        return len(self._actions)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FacialSequence):
            return NotImplemented
        return (self.fps == other.fps and self.auto_blink == other.auto_blink
                and self._actions == other._actions)

    def __repr__(self) -> str:
        return f"FacialSequence({len(self)} actions, frames {self.first_frame}-{self.last_frame}, {self.fps:g} fps)"

    @property
    def first_frame(self) -> int:
        """The first frame any action covers (0 for an empty sequence)."""
        return min((a.start_frame for a in self._actions), default=0)

    @property
    def last_frame(self) -> int:
        """The last frame any action covers (0 for an empty sequence)."""
        return max((a.end_frame for a in self._actions), default=0)

    def state(self, t: float) -> FrameState:
        """What the sequence asks of the face at frame t (see the module docstring)."""
        sums: dict[str, float] = {}
        tint = {name: 0.0 for name in TINTS}
        for action in self._actions:
            if action.kind in ("au", "expression") and action.curve.covers(t):
                sums[action.name] = sums.get(action.name, 0.0) + action.value(t)
            elif action.kind == "tint" and action.curve.covers(t):
                tint[action.name] += action.value(t)
        if self._auto_blink is not None:
            if self._blink is None:
                from faces_core.engine.eyes import BlinkGenerator
                self._blink = BlinkGenerator(seed=self._auto_blink)
            blink = self._blink(t / self.fps)
            if blink > 0.0:
                sums["AU45"] = sums.get("AU45", 0.0) + blink
        intensities = {name: min(1.0, max(0.0, v)) for name, v in sums.items()}
        tint = {name: min(1.0, max(0.0, v)) for name, v in tint.items()}
        pupil = self._held(t, lambda a: a.kind == "pupil")
        left = self._held(t, lambda a: a.kind == "gaze" and a.name in ("both", "l"))
        right = self._held(t, lambda a: a.kind == "gaze" and a.name in ("both", "r"))
        left, right = left or right, right or left
        gaze = left if left == right else {"l": left, "r": right}
        return FrameState(float(t), intensities, gaze, pupil, tint)

    def _held(self, t: float, wanted) -> float | Value | None:
        running = finished = None
        for action in self._actions:  # canonical order: later entries win ties
            if not wanted(action) or action.start_frame > t:
                continue
            if t <= action.end_frame:
                if running is None or action.start_frame >= running.start_frame:
                    running = action
            elif finished is None or action.end_frame >= finished.end_frame:
                finished = action
        chosen = running or finished
        return None if chosen is None else chosen.value(t)


def check_fps(fps: float) -> float:
    """A frame rate must be a positive finite number."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise UserError(f"a frame rate must be a number, got {fps!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise UserError(f"a frame rate must be positive, got {fps!r}")
    return value


def resolve_expression(expression: str | int,
                       library: ExpressionLibrary | None = None) -> tuple[str, int | None]:
    """(name, library index) of an expression given by name or index."""
    if library is None:
        from faces_core.engine.expressions import ExpressionLibrary
        library = ExpressionLibrary.default()
    if is_whole(expression):
        return expression_name(library, expression), expression
    name = str(expression).strip().lower()
    return name, expression_index(library, name)


def expression_name(library: ExpressionLibrary, index: int) -> str:
    """The name of the expression at `index` in the library, or a UserError listing them."""
    return library.by_index(index).name


def expression_index(library: ExpressionLibrary, name: str) -> int:
    """The library index of expression `name`, or a UserError naming the nearest ones."""
    return library.get(name).index
