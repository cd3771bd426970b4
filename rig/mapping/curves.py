"""Response curves of a mapping entry: how a control's travel (0..1) becomes the target's.

  linear        y = u
  gamma         y = u ** gamma            (gamma > 1 is gentle at first, < 1 eager)
  ease-in       the 'accelerate' law      1 - cos(u pi/2)
  ease-out      the 'decelerate' law      sin(u pi/2)
  ease-in-out   the 'accelerate-decelerate' law  (1 - cos(pi u)) / 2
  s-curve       smootherstep 6u^5 - 15u^4 + 10u^3 (flatter at the ends than ease-in-out)
  a table       [[x, y], ...] points, x rising from 0 to 1, joined by straight lines

The laws are those of FACES scripts (faces_core.animate.laws), so a fader eased in feels
like a scripted action eased in. Every curve maps 0 to its first y and 1 to its last.
"""
from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from faces_base.errors import UserError
from faces_base.fields import is_number, nearest
from faces_core.animate import laws

NAMES = ("linear", "gamma", "ease-in", "ease-out", "ease-in-out", "s-curve")
_LAW_OF = {"linear": "linear", "ease-in": "accelerate", "ease-out": "decelerate",
           "ease-in-out": "accelerate-decelerate"}
ALLOWED = "one of linear, gamma, ease-in, ease-out, ease-in-out, s-curve, or a table [[x, y], ...]"


@dataclass(frozen=True)
class ResponseCurve:
    """A named curve (with its gamma) or a table of points; call it with u in [0, 1]."""

    name: str = "linear"
    gamma: float = 2.2
    points: tuple[tuple[float, float], ...] = ()

    def __call__(self, u: float) -> float:
        u = 0.0 if u <= 0.0 else 1.0 if u >= 1.0 else float(u)
        if self.points:
            xs = [p[0] for p in self.points]
            i = max(0, min(len(xs) - 2, bisect_right(xs, u) - 1))
            (x0, y0), (x1, y1) = self.points[i], self.points[i + 1]
            return y0 + (y1 - y0) * (u - x0) / (x1 - x0)
        if self.name == "gamma":
            return u ** self.gamma
        if self.name == "s-curve":
            return u * u * u * (u * (6.0 * u - 15.0) + 10.0)
        return laws.fraction(u, _LAW_OF[self.name])


def make_curve(spec: object, gamma: object = 2.2) -> ResponseCurve:
    """A ResponseCurve from a mapping file's `curve` value; UserError says what is allowed."""
    if isinstance(spec, str):
        if spec not in NAMES:
            hint = nearest(spec, NAMES)
            raise UserError(f"expected {ALLOWED}; got {spec!r}" + (f" (did you mean {hint!r}?)" if hint else ""))
        if not is_number(gamma) or gamma <= 0:
            raise UserError(f"gamma must be a positive number, got {gamma!r}")
        return ResponseCurve(spec, float(gamma))
    if isinstance(spec, Sequence):
        points = []
        for p in spec:
            if (not isinstance(p, Sequence) or isinstance(p, str) or len(p) != 2
                    or not all(is_number(v) for v in p)):
                raise UserError(f"a curve table is a list of [x, y] number pairs, got {p!r}")
            points.append((float(p[0]), float(p[1])))
        if len(points) < 2:
            raise UserError("a curve table needs at least two [x, y] points")
        if points[0][0] != 0.0 or points[-1][0] != 1.0:
            raise UserError("a curve table's x values run from 0 to 1")
        if any(b[0] <= a[0] for a, b in zip(points, points[1:])):
            raise UserError("a curve table's x values must rise from point to point")
        return ResponseCurve("table", points=tuple(points))
    raise UserError(f"expected {ALLOWED}; got {spec!r}")


Curve = Callable[[float], float]
