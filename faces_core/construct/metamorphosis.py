"""Conformation sequences: one head changing shape into another over frames [SPEC 6, thesis 6.5, 6.8].

A `Metamorphosis` turns the head named FROM into the head named TO between a start and an
end frame under a law of motion; the name `current` stands for the head in use. A
`ConformationSequence` is a list of them. The head at frame t is:
  - inside a metamorphosis: the in-between head interpolate_heads(FROM, TO, l(u));
  - before the first one: its FROM head; between or after them: the TO head of the one
    that ended last (the change has happened and stays);
  - where two overlap, the one that started later.
Shape interpolation needs equal topology: the same vertices, triangles, skull and muscles.
"""
from __future__ import annotations

import copy
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from faces_core.animate import laws
from faces_core.head.head import Head, Muscle
from faces_core.animate.sequence import DEFAULT_FPS, check_fps
from faces_base.errors import UserError
from faces_base.fields import is_whole

CURRENT = "current"


@dataclass(frozen=True)
class Metamorphosis:
    """FROM head -> TO head over [start_frame, end_frame] under `law`.
    `line` is where a script gave it (for error messages); it does not make steps differ."""

    from_head: str
    to_head: str
    start_frame: int
    end_frame: int
    law: str = "linear"
    line: int | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for what, value in (("start frame", self.start_frame), ("end frame", self.end_frame)):
            if not is_whole(value) or value < 0:
                raise UserError(f"a metamorphosis {what} must be a whole frame number >= 0, got {value!r}")
        if self.end_frame < self.start_frame:
            raise UserError(f"metamorphosis end frame {self.end_frame} is before its start frame {self.start_frame}")
        for what, name in (("FROM", self.from_head), ("TO", self.to_head)):
            if not name or any(c.isspace() for c in name):
                raise UserError(f"a metamorphosis {what} head is one name without spaces, got {name!r}")
        object.__setattr__(self, "law", laws.canonical_law(self.law))

    def fraction(self, t: float) -> float:
        """How far the shape has changed at frame t: l(u) in [0, 1]."""
        return laws.fraction(laws.progress(t, self.start_frame, self.end_frame), self.law)


class ConformationSequence:
    """A list of metamorphoses; `head_at(t, resolve)` gives the head at a frame."""

    def __init__(self, metamorphoses: Iterable[Metamorphosis] = (), fps: float = DEFAULT_FPS):
        self.fps = check_fps(fps)
        self._steps: list[Metamorphosis] = []
        for step in metamorphoses:
            self.add(step)

    def add(self, step: Metamorphosis) -> Metamorphosis:
        self._steps.append(step)
        self._steps.sort(key=lambda s: (s.start_frame, s.end_frame, s.from_head, s.to_head, s.law))
        return step

    def add_metamorphosis(self, from_head: str, to_head: str, start_frame: int, end_frame: int,
                          law: str = "linear") -> Metamorphosis:
        return self.add(Metamorphosis(from_head, to_head, start_frame, end_frame, law))

    def merge(self, other: ConformationSequence) -> None:
        for step in other.metamorphoses:
            self.add(step)

    def clear(self) -> None:
        self._steps.clear()

    @property
    def metamorphoses(self) -> tuple[Metamorphosis, ...]:
        """The steps ordered by start frame."""
        return tuple(self._steps)

    def __len__(self) -> int:
        return len(self._steps)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ConformationSequence):
            return NotImplemented
        return self.fps == other.fps and self._steps == other._steps

    def __repr__(self) -> str:
        return f"ConformationSequence({len(self)} metamorphoses, frames {self.first_frame}-{self.last_frame})"

    @property
    def first_frame(self) -> int:
        return min((s.start_frame for s in self._steps), default=0)

    @property
    def last_frame(self) -> int:
        return max((s.end_frame for s in self._steps), default=0)

    @property
    def head_names(self) -> tuple[str, ...]:
        """Every head name the steps use (including 'current' if used), in order of first use."""
        names: list[str] = []
        for s in self._steps:
            for n in (s.from_head, s.to_head):
                if n not in names:
                    names.append(n)
        return tuple(names)

    def step_at(self, t: float) -> tuple[str, str, float]:
        """(from name, to name, shape fraction) at frame t; (current, current, 0) when empty."""
        if not self._steps:
            return CURRENT, CURRENT, 0.0
        running = [s for s in self._steps if s.start_frame <= t <= s.end_frame]
        if running:
            s = running[-1]
            return s.from_head, s.to_head, s.fraction(t)
        ended = [s for s in self._steps if s.end_frame < t]
        if ended:
            s = max(ended, key=lambda s: s.end_frame)
            return s.to_head, s.to_head, 0.0
        first = self._steps[0]
        return first.from_head, first.from_head, 0.0

    def head_at(self, t: float, resolve: Callable[[str], Head]) -> Head:
        """The head at frame t; `resolve(name)` gives the head for a name ('current' included)."""
        a, b, u = self.step_at(t)
        if u == 0.0 or a == b:
            return resolve(a)
        if u == 1.0:
            return resolve(b)
        return interpolate_heads(resolve(a), resolve(b), u)


def check_topology(a: Head, b: Head) -> None:
    """Raise UserError unless `a` and `b` can be shape-interpolated; says what differs."""
    def counts(what: str, x: int, y: int) -> None:
        if x != y:
            raise UserError(f"heads {a.name!r} and {b.name!r} differ in topology: {what} {x} vs {y}; "
                            "shape interpolation needs equal topology")

    counts("vertex count", a.vertex_count, b.vertex_count)
    counts("triangle count", len(a.triangles), len(b.triangles))
    if not np.array_equal(a.triangles, b.triangles):
        raise UserError(f"heads {a.name!r} and {b.name!r} have the same counts but different "
                        "triangles (vertex indices differ); shape interpolation needs equal topology")
    sa = 0 if a.skull_positions is None else len(a.skull_positions)
    sb = 0 if b.skull_positions is None else len(b.skull_positions)
    counts("skull vertex count", sa, sb)
    ta = 0 if a.skull_triangles is None else len(a.skull_triangles)
    tb = 0 if b.skull_triangles is None else len(b.skull_triangles)
    counts("skull triangle count", ta, tb)
    counts("muscle count", len(a.muscles), len(b.muscles))
    for ma, mb in zip(a.muscles, b.muscles):
        if (ma.name, ma.kind) != (mb.name, mb.kind):
            raise UserError(f"heads {a.name!r} and {b.name!r} list different muscles: "
                            f"{ma.name} ({ma.kind}) vs {mb.name} ({mb.kind})")
    missing = sorted(set(a.anchors) ^ set(b.anchors))
    if missing:
        raise UserError(f"heads {a.name!r} and {b.name!r} have different anchors: {', '.join(missing)}")


def _mix(x: np.ndarray, y: np.ndarray, u: float) -> np.ndarray:
    x = np.asarray(x)
    out = x + (np.asarray(y) - x) * u
    return out.astype(x.dtype, copy=False) if np.issubdtype(x.dtype, np.floating) else out


def _mix_muscle(ma: Muscle, mb: Muscle, u: float) -> Muscle:
    params: dict = {}
    for key, va in ma.params.items():
        vb = mb.params.get(key, va)
        if isinstance(va, (tuple, list, np.ndarray)):
            mixed = _mix(np.asarray(va, dtype=np.float64), np.asarray(vb, dtype=np.float64), u)
            if key == "axis":  # a direction stays unit length
                n = np.linalg.norm(mixed)
                mixed = mixed / n if n > 1e-12 else np.asarray(va, dtype=np.float64)
            params[key] = tuple(float(v) for v in mixed)
        elif isinstance(va, (int, float)) and isinstance(vb, (int, float)):
            params[key] = float(va) + (float(vb) - float(va)) * u
        else:
            params[key] = va
    return Muscle(name=ma.name, kind=ma.kind, origin=_mix(ma.origin, mb.origin, u),
                  insertion=_mix(ma.insertion, mb.insertion, u), params=params,
                  group=ma.group, side=ma.side)


def interpolate_heads(a: Head, b: Head, u: float) -> Head:
    """The in-between head at fraction u (0 = a, 1 = b) of the change from a to b.

    Interpolates skin positions, skull, anchors, muscle origins, insertions and numeric
    parameters, per-vertex weights, elasticity and jaw scales; groups, landmarks and materials are a's
    (equal topology means they index the same vertices). Raises UserError when the
    topologies differ."""
    check_topology(a, b)
    u = float(u)
    if u <= 0.0:
        return copy.deepcopy(a)
    if u >= 1.0:
        return copy.deepcopy(b)
    weights = {name: _mix(w, b.weights[name], u) if name in b.weights else w.copy()
               for name, w in a.weights.items()}
    weights.update({name: w.copy() for name, w in b.weights.items() if name not in weights})
    return Head(
        name=f"{a.name}~{b.name}@{u:.4f}",
        positions=_mix(a.positions, b.positions, u),
        triangles=a.triangles.copy(),
        groups={k: v.copy() for k, v in a.groups.items()},
        landmarks=dict(a.landmarks),
        anchors={k: _mix(v, b.anchors[k], u) for k, v in a.anchors.items()},
        muscles=[_mix_muscle(ma, mb, u) for ma, mb in zip(a.muscles, b.muscles)],
        vertex_material=None if a.vertex_material is None else a.vertex_material.copy(),
        material_names=a.material_names,
        weights=weights,
        skull_positions=None if a.skull_positions is None else _mix(a.skull_positions, b.skull_positions, u),
        skull_triangles=None if a.skull_triangles is None else a.skull_triangles.copy(),
        elasticity=a.elasticity + (b.elasticity - a.elasticity) * u,
        jaw_scale={k: a.jaw_scale.get(k, 1.0) + (b.jaw_scale.get(k, 1.0) - a.jaw_scale.get(k, 1.0)) * u
                   for k in dict.fromkeys([*a.jaw_scale, *b.jaw_scale])},
    )
