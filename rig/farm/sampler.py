"""What each dataset sample shows: its action units, expression, head pose, gaze and light,
drawn from a random generator seeded by (seed, k) alone, so sample k is the same however
many workers render and in whatever order.

The action units are made plausible by the expression library: `expressions` plays a
library expression at a random strength; `random` draws a few AUs, the first by how often
the library uses it, the next by how often it appears together with those already drawn
(the library's co-occurrence); `combinations` walks every pair of the chosen AUs.
Intensities come from Beta distributions that favour low and middle values, as in coded
data (DISFA's are mostly 1-3 on the 0-5 scale), and a quarter of the faces are lopsided.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from itertools import combinations

import numpy as np

from faces_base.errors import UserError
from faces_core.engine.actions import ActionTable
from faces_core.engine.expressions import ExpressionLibrary

SAMPLERS = ("expressions", "random", "combinations")
FACIAL_AU_MAX = 46          # AU1..AU46 are facial actions; 51+ turn the head or the eyes
LOPSIDED = 0.25             # share of faces with one side weaker
EXTRA_AU = 0.3              # share of expression faces with one co-occurring AU added
DEFAULT_POSE = {"yaw": (-20.0, 20.0), "pitch": (-12.0, 12.0), "roll": (-6.0, 6.0),
                "x": (0.0, 0.0), "y": (0.0, 0.0), "z": (0.0, 0.0)}
GAZE_RANGE_DEG = (25.0, 15.0)   # yaw, pitch of a jittered gaze
GAZE_DISTANCE = 2.0             # head units in front of the face


def parse_pose(text: str | None) -> dict[str, tuple[float, float]]:
    """'yaw=-30:30,pitch=-10:10,roll=0:0,x=-0.02:0.02' (degrees; x, y, z in head units)
    over the defaults."""
    ranges = dict(DEFAULT_POSE)
    if not text:
        return ranges
    for part in text.split(","):
        name, sep, span = part.partition("=")
        name = name.strip()
        lo, colon, hi = span.partition(":")
        try:
            if name not in ranges or not sep or not colon:
                raise ValueError
            a, b = float(lo), float(hi)
        except ValueError:
            raise UserError(f"--pose: expected NAME=LOW:HIGH with NAME one of {', '.join(DEFAULT_POSE)} "
                            f"(e.g. yaw=-30:30), got {part!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)) or a > b:
            raise UserError(f"--pose: {name} needs finite LOW <= HIGH, got {part!r}")
        ranges[name] = (a, b)
    return ranges


def facial_aus(table: ActionTable | None = None) -> list[str]:
    """The labelled action units: AU1..AU46 of the action table, in number order."""
    table = table or ActionTable.default()
    return [code for code, action in table.actions.items() if 1 <= action.number <= FACIAL_AU_MAX]


def parse_aus(text: str | None) -> list[str] | None:
    """'1,2,AU12,25' -> ['AU1', 'AU2', 'AU12', 'AU25']; an unknown AU is an error."""
    if text is None:
        return None
    known = facial_aus()
    chosen = []
    for item in text.split(","):
        item = item.strip().upper()
        code = item if item.startswith("AU") else f"AU{item}"
        code = "AU" + code[2:].lstrip("0") if code[2:].strip("0") else code
        if code not in known:
            raise UserError(f"--aus: unknown action unit {item!r}; expected facial AUs among "
                            f"{known[0]}..{known[-1]} ({', '.join(known)})")
        if code not in chosen:
            chosen.append(code)
    if not chosen:
        raise UserError("--aus: name at least one action unit, e.g. 1,2,12")
    return chosen


@dataclass(frozen=True)
class SampleSpec:
    """Everything sample k shows."""

    index: int
    head: int                                  # index into the dataset's head list
    actions: dict[str, float]                  # engine names ('AU12', 'AU12L') -> 0..1
    expression: str | None
    expression_strength: float
    rotation_deg: tuple[float, float, float]   # yaw, pitch, roll of the head
    translation: tuple[float, float, float]    # head units
    gaze: tuple[float, float, float] | None    # target point, head coordinates (None: ahead)
    light_direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    light_intensity: float = 1.0
    light_ambient: float = 0.22


@dataclass(frozen=True)
class Sampler:
    """Draws SampleSpecs; see the module docstring."""

    seed: int
    kind: str = "expressions"
    heads: int = 1
    aus: tuple[str, ...] | None = None
    pose: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(DEFAULT_POSE))
    gaze: bool = False
    lights: bool = False

    def __post_init__(self) -> None:
        if self.kind not in SAMPLERS:
            raise UserError(f"--sampler: expected one of {', '.join(SAMPLERS)}, got {self.kind!r}")

    @cached_property
    def _library(self) -> ExpressionLibrary:
        return ExpressionLibrary.default()

    @cached_property
    def _table(self) -> ActionTable:
        return ActionTable.default()

    @cached_property
    def allowed(self) -> list[str]:
        return list(self.aus) if self.aus else facial_aus(self._table)

    @cached_property
    def _cooccurrence(self) -> tuple[np.ndarray, np.ndarray]:
        """How often each allowed AU appears in the library, and with each other, plus one
        (so an AU no expression uses can still be drawn, rarely)."""
        index = {code: i for i, code in enumerate(self.allowed)}
        n = len(index)
        counts = np.ones(n)
        pairs = np.ones((n, n))
        for expression in self._library:
            used = sorted({index[c] for c in (self._base(k) for k in expression.actions) if c in index})
            for i in used:
                counts[i] += 2.0
                for j in used:
                    if i != j:
                        pairs[i, j] += 2.0
        return counts, pairs

    @cached_property
    def _expressions(self) -> list[str]:
        """Library expressions that use at least one allowed AU."""
        allowed = set(self.allowed)
        return [e.name for e in self._library if any(self._base(k) in allowed for k in e.actions)]

    @cached_property
    def _pairs(self) -> list[tuple[str, str]]:
        return list(combinations(self.allowed, 2)) or [(self.allowed[0], self.allowed[0])]

    def _base(self, key: str) -> str:
        """'AU46L' -> 'AU46'."""
        return key[:-1] if key[-1:] in ("L", "R") and key[:-1] in self._table.actions else key

    def sample(self, k: int) -> SampleSpec:
        rng = np.random.default_rng([int(self.seed), int(k)])
        head = int(rng.integers(self.heads)) if self.heads > 1 else 0
        expression, strength = None, 0.0
        if self.kind == "expressions" and self._expressions:
            expression = self._expressions[int(rng.integers(len(self._expressions)))]
            strength = float(0.15 + 0.85 * rng.beta(2.0, 1.6))
            levels = {key: strength * scale
                      for key, scale in self._library.get(expression).actions.items()
                      if self._base(key) in self.allowed}
            if rng.random() < EXTRA_AU:
                extra = self._next_au(rng, [self._base(key) for key in levels])
                levels[extra] = max(levels.get(extra, 0.0), float(rng.beta(1.5, 3.0)))
        elif self.kind == "combinations":
            pair = self._pairs[int(k) % len(self._pairs)]
            levels = {code: float(0.1 + 0.9 * rng.beta(2.0, 2.0)) for code in pair}
        else:
            levels = {}
            for _ in range(min(1 + int(rng.poisson(1.5)), len(self.allowed))):
                code = self._next_au(rng, list(levels))
                levels[code] = float(0.05 + 0.95 * rng.beta(1.6, 2.6))
        actions = self._sided(rng, levels)
        yaw, pitch, roll, x, y, z = (float(rng.uniform(*self.pose[name]))
                                     for name in ("yaw", "pitch", "roll", "x", "y", "z"))
        gaze = None
        if self.gaze:
            gyaw, gpitch = (math.radians(float(rng.uniform(-r, r))) for r in GAZE_RANGE_DEG)
            gaze = (GAZE_DISTANCE * math.sin(gyaw) * math.cos(gpitch), GAZE_DISTANCE * math.sin(gpitch),
                    GAZE_DISTANCE * math.cos(gyaw) * math.cos(gpitch))
        light = {}
        if self.lights:
            lyaw, lpitch = (math.radians(float(rng.uniform(-35.0, 35.0))) for _ in range(2))
            light = {"light_direction": (-math.sin(lyaw) * math.cos(lpitch), -math.sin(lpitch),
                                         -math.cos(lyaw) * math.cos(lpitch)),
                     "light_intensity": float(rng.uniform(0.75, 1.2)),
                     "light_ambient": float(rng.uniform(0.12, 0.32))}
        return SampleSpec(int(k), head, actions, expression, strength, (yaw, pitch, roll), (x, y, z), gaze,
                          **light)

    def _next_au(self, rng: np.random.Generator, chosen: list[str]) -> str:
        """An AU not yet chosen, by library frequency, or co-occurrence with those chosen."""
        counts, pairs = self._cooccurrence
        index = {code: i for i, code in enumerate(self.allowed)}
        weights = counts.copy()
        for code in chosen:
            if code in index:
                weights = weights * pairs[index[code]]
        for code in chosen:
            if code in index:
                weights[index[code]] = 0.0
        if not weights.any():
            weights = np.ones(len(self.allowed))
        return self.allowed[int(rng.choice(len(weights), p=weights / weights.sum()))]

    def _sided(self, rng: np.random.Generator, levels: dict[str, float]) -> dict[str, float]:
        """Engine names: both sides alike, or (a quarter of the time) one side weaker."""
        lopsided = rng.random() < LOPSIDED
        weaker = "LR"[int(rng.integers(2))]
        factor = float(rng.uniform(0.2, 0.8))
        actions: dict[str, float] = {}
        for code, value in levels.items():
            value = float(min(max(value, 0.0), 1.0))
            if code == self._base(code) and lopsided and self._table.actions[code].bilateral:
                other = "R" if weaker == "L" else "L"
                actions[f"{code}{weaker}"] = value * factor
                actions[f"{code}{other}"] = value
            else:
                actions[code] = value
        return actions
