"""The skin's compression smoothed over the surface, for the natural look's folds.

The engine's compression is per vertex: strength times the unit direction the skin is
squeezed in. On a dense mesh it wavers from vertex to vertex in both strength and
direction, and furrows drawn straight from it (fold.glsl) cross-hatch in a fine,
mesh-aligned grid. Real skin folds as a few soft ridges across the squeeze, so the field
is smoothed first: the direction as a doubled angle in the face's plane (a squeeze along
d and along -d are one), averaged with the strength over the mesh's edges for a few
rounds reaching about `radius` (head units). Where the directions agree the average
keeps its strength; where they disagree it shrinks, so no fold shows there.

Per frame only the vertices within that many rounds of skin that has been compressed are
smoothed (the rest stay zero), and a frame with the same compression as the last gets
the last result back: a held face costs nothing.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix, diags, identity, kron

from faces_core.head.head import Head
from faces_core.render.regions import edge_matrix


FAINT = 0.03     # smoothed strength below which no fold is drawn (full at twice this)


def _per_component(step: csr_matrix) -> csr_matrix:
    """`step` acting on each of three components of a flattened (M, 3) field: one sparse
    product of a vector, which scipy does faster than one of a three-column matrix."""
    return kron(step, identity(3, dtype=np.float32), format="csr").astype(np.float32)


class FoldField:
    """Smooths one head's compression fields; `smooth(compression)` each frame."""

    def __init__(self, head: Head, radius: float):
        pos = np.asarray(head.positions, dtype=np.float64)
        adjacency = edge_matrix(head)
        a = adjacency.tocoo()
        edge = float(np.median(np.linalg.norm(pos[a.row] - pos[a.col], axis=1))) if a.nnz else radius
        # averaging over the neighbours (and the vertex itself) spreads about one edge a
        # round, growing as the square root of the rounds
        self.rounds = int(np.clip(round((radius / max(edge, 1e-9)) ** 2), 1, 24))
        step = adjacency + identity(head.vertex_count, format="csr")
        step = diags(1.0 / np.asarray(step.sum(axis=1)).ravel()) @ step
        self.step: csr_matrix = step.astype(np.float32).tocsr()
        self._compressed = np.zeros(head.vertex_count, dtype=bool)   # ever compressed so far
        self._reach = np.zeros(head.vertex_count, dtype=bool)        # within `rounds` of those
        self._reached = np.flatnonzero(self._reach)                  # their indices
        self._sub: csr_matrix = _per_component(self.step[self._reach][:, self._reach])
        self._out = np.zeros((head.vertex_count, 3), dtype=np.float32)
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def _grow(self, compressed: np.ndarray) -> None:
        """Widen the smoothed vertices to cover newly compressed skin."""
        self._compressed |= compressed
        reach = self._compressed.astype(np.float32)
        for _ in range(self.rounds):
            reach = self.step @ reach
        self._reach = reach > 0
        self._reached = np.flatnonzero(self._reach)
        self._sub = _per_component(self.step[self._reach][:, self._reach])

    @classmethod
    def of_look(cls, head: Head) -> FoldField:
        """The head's smoothing at the natural look's radius (look.toml [fold] smooth)."""
        from faces_core.render.lighting import look_settings

        return cls(head, float(look_settings()["fold"]["smooth"]))

    def smooth(self, compression: np.ndarray) -> np.ndarray:
        """(N, 3) float32 smoothed compression: strength times a direction in the x-y
        plane, weakened where the neighbourhood's directions disagree. (In float32 on
        the reached vertices only: the few thousand of a face cost numpy's per-call
        overhead more than arithmetic, so the steps are few and whole-array.)"""
        full = np.asarray(compression, dtype=np.float32)
        if self._last is not None and np.array_equal(full, self._last[0]):
            return self._last[1].copy()           # (the last result is self._out, untouched since)
        squared = np.einsum("ij,ij->i", full, full)
        if (squared[~self._compressed] > 0).any():
            self._grow(squared > 0)
        reached = self._reached
        c = full.take(reached, axis=0)
        strength = np.sqrt(squared.take(reached))
        inverse = 1.0 / np.maximum(strength, 1e-12)
        x, y = c[:, 0], c[:, 1]
        field = np.empty((len(reached), 3), dtype=np.float32)
        np.multiply((x - y) * (x + y), inverse, out=field[:, 0])
        np.multiply(2.0 * x * y, inverse, out=field[:, 1])
        field[:, 2] = strength
        flat = field.reshape(-1)
        for _ in range(self.rounds):
            flat = self._sub @ flat
        field = flat.reshape(-1, 3)
        doubled = np.maximum(np.hypot(field[:, 0], field[:, 1]), 1e-12)
        amount = np.minimum(doubled, field[:, 2])            # strength times agreement
        # the faint tails smoothing spreads would show no fold: they fade out before
        # `FAINT`, so the renderer draws those facets with the plain programs
        amount *= np.clip(amount / FAINT - 1.0, 0.0, 1.0)
        # the direction from its doubled angle, by the half-angle formulas:
        # cos = sqrt((1 + cos2) / 2), sin = sign(sin2) sqrt((1 - cos2) / 2), times the amount
        half = amount * amount * 0.5 / doubled
        out = self._out
        out[reached, 0] = np.sqrt(np.maximum(half * (doubled + field[:, 0]), 0.0))
        out[reached, 1] = np.copysign(np.sqrt(np.maximum(half * (doubled - field[:, 0]), 0.0)), field[:, 1])
        self._last = (full.copy(), out)
        return out.copy()
