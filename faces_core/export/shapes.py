"""Named-shape exports: one morph target per blendshape (or action unit) and weight curves.

Facial animation travels between tools as named shapes with weights. A shape's target is
what the muscle engine makes of its action units at full intensity; the weights of each
frame are given by the caller (the rig reads them off the ARKit -> FACS table). A viewer
adds the targets up linearly, the engine is not linear (muscles act one after another, the
jaw and lids rotate), so the export measures how far the sum lands from the engine's frames,
and can add corrective targets: the main components (SVD) of what is left, on the vertices
where it is large, so they stay sparse.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from faces_core.export.baked import METRES_PER_UNIT, BakedFrames
from faces_core.head.head import Head

MM_PER_UNIT = METRES_PER_UNIT * 1000.0
#: a corrective covers the vertices whose residual somewhere in the take exceeds this (mm)
CORRECTIVE_THRESHOLD_MM = 0.2


@dataclass
class MorphAnimation:
    """Morph targets and their weights per frame, as a glTF or USD file carries them."""

    head: Head
    names: list[str]                # one per target
    deltas: np.ndarray              # (T, N, 3) float32 position deltas from the rest head
    weights: np.ndarray             # (F, T) float32 weight of each target at each frame
    times: np.ndarray               # (F,) seconds from the first frame
    frames: list[int]
    fps: float
    interpolation: str = "LINEAR"   # "STEP" for baked frames (one target on at a time)
    rotations: np.ndarray | None = None   # (F, 3) head rotation vectors about `pivot` (radians)
    pivot: np.ndarray | None = None       # (3,) the neck pivot the head turns about
    neck_weights: np.ndarray | None = None  # (N,) how much of the turn each vertex takes (None: all)

    def posed(self, summed: np.ndarray) -> np.ndarray:
        """(F, N, 3) the weighted sums of targets, turned rigidly by each frame's head rotation."""
        if self.rotations is None or self.pivot is None:
            return summed
        from faces_core.engine.pose import HeadPose

        out = np.empty_like(summed)
        w = None if self.neck_weights is None else np.asarray(self.neck_weights, dtype=np.float32)[:, None]
        for i, rv in enumerate(self.rotations):
            r = HeadPose.rotation(rv).astype(np.float32)
            turned = (summed[i] - self.pivot) @ r.T + self.pivot
            out[i] = turned if w is None else (1.0 - w) * summed[i] + w * turned   # as a skin blends it
        return out

    @property
    def positions(self) -> np.ndarray:
        """(T, N, 3) the head at each target's full weight."""
        return np.asarray(self.head.positions, dtype=np.float32)[None] + self.deltas


@dataclass
class ApproximationError:
    """How far the weighted sum of targets lands from the engine's frames (millimetres)."""

    mean_mm: float      # mean over frames and vertices of the distance
    max_mm: float       # the largest distance of any vertex in any frame
    worst_frame: int


def baked_morphs(baked: BakedFrames) -> MorphAnimation:
    """The exact export: one target per frame, switched on one at a time (STEP)."""
    rest = np.asarray(baked.head.positions, dtype=np.float32)
    if baked.positions is None:
        raise ValueError("baked targets need the frames' positions (bake with geometry)")
    f = len(baked.frames)
    return MorphAnimation(baked.head, [f"frame_{t}" for t in baked.frames], baked.positions - rest[None],
                          np.eye(f, dtype=np.float32), baked.times, list(baked.frames), baked.fps, "STEP")


def shape_targets(engine, shapes: Mapping[str, Mapping[str, float]]) -> np.ndarray:
    """(S, N, 3) deltas: what `engine` makes of each shape's action units (name -> intensity)."""
    rest = np.asarray(engine.head.positions, dtype=np.float32)
    out = np.zeros((len(shapes), engine.head.vertex_count, 3), dtype=np.float32)
    for i, aus in enumerate(shapes.values()):
        if aus:
            out[i] = engine.evaluate(dict(aus)).positions - rest
    return out


def resolved_levels(engine, intensities: Mapping[str, float]) -> dict[str, float]:
    """The action units a frame's intensities come to (expressions expanded), named the way
    the AU table names them: 'AU12L'/'AU12R' for a bilateral unit, 'AU26' for the others."""
    level = engine.intensities(intensities)
    out: dict[str, float] = {}
    for a, code in enumerate(engine.codes):
        if engine.table.actions[code].bilateral:
            out[code + "L"], out[code + "R"] = float(level[0, a]), float(level[1, a])
        else:
            out[code] = float(max(level[0, a], level[1, a]))
    return out


def moves_the_head(engine, name: str) -> bool:
    """True for an action unit that turns or shifts the whole head (AU51-AU58): the export
    carries it as the neck's rotation, not as a shape."""
    code = name[:-1] if name[-1:] in ("L", "R") and name[:-1] in engine.table.actions else name
    action = engine.table.actions.get(code)
    return action is not None and (bool(action.pose_angle) or any(action.translate))


def neck_weights(engine) -> np.ndarray:
    """(N,) the share of the head's turn each vertex takes: 0 on the lowest neck row, the
    engine's bending weights on the neck, 1 elsewhere."""
    w = np.ones(engine.head.vertex_count, dtype=np.float32)
    w[engine.pose.fixed] = 0.0
    w[engine.pose.bending] = engine.pose.bending_weights
    return w


def head_rotation(engine, intensities: Mapping[str, float]) -> np.ndarray:
    """The head pose's rotation vector (radians, head axes) the frame's action units ask."""
    level = engine.intensities(intensities)
    return np.asarray(engine._whole[2:5] @ np.maximum(level[0], level[1]), dtype=np.float64)


def named_morphs(baked: BakedFrames, names: Sequence[str], deltas: np.ndarray,
                 weights: np.ndarray, rotations: np.ndarray | None = None,
                 pivot: np.ndarray | None = None, neck: np.ndarray | None = None) -> MorphAnimation:
    """Named targets with LINEAR weight curves over the baked frames' times; the head pose
    (rotation vectors about `pivot`), when given, turns the head's node, not a target."""
    weights = np.asarray(weights, dtype=np.float32)
    if weights.shape != (len(baked.frames), len(names)) or len(deltas) != len(names):
        raise ValueError("one weight per frame and target, one target per name")
    return MorphAnimation(baked.head, list(names), np.asarray(deltas, dtype=np.float32), weights,
                          baked.times, list(baked.frames), baked.fps, rotations=rotations,
                          pivot=None if pivot is None else np.asarray(pivot, dtype=np.float32),
                          neck_weights=neck)


def residuals(baked: BakedFrames, morphs: MorphAnimation) -> np.ndarray:
    """(F, N, 3) the engine's frames less the weighted sum of the targets (posed)."""
    if baked.positions is None:
        raise ValueError("the approximation error needs the frames' positions (bake with geometry)")
    rest = np.asarray(baked.head.positions, dtype=np.float32)
    summed = np.einsum("ft,tnc->fnc", morphs.weights, morphs.deltas, optimize=True) + rest[None]
    return baked.positions - morphs.posed(summed)


def approximation_error(baked: BakedFrames, morphs: MorphAnimation) -> ApproximationError:
    """Mean and max vertex distance (mm) of the linear sum from the engine, over the take."""
    distance = np.linalg.norm(residuals(baked, morphs), axis=2) * MM_PER_UNIT
    worst = int(np.argmax(distance.max(axis=1)))
    return ApproximationError(float(distance.mean()), float(distance.max()), int(baked.frames[worst]))


def add_correctives(baked: BakedFrames, morphs: MorphAnimation, count: int,
                    threshold_mm: float = CORRECTIVE_THRESHOLD_MM) -> MorphAnimation:
    """`morphs` with up to `count` corrective targets: the residual's main components (SVD)
    on the vertices where it exceeds `threshold_mm` in some frame, weighted per frame by
    least squares. Their weights are not limited to 0..1 (Blender: widen the slider range)."""
    if count <= 0:
        return morphs
    residual = residuals(baked, morphs)
    distance = np.linalg.norm(residual, axis=2) * MM_PER_UNIT
    moved = np.flatnonzero(distance.max(axis=0) > threshold_mm)
    if not len(moved):
        return morphs
    f = len(baked.frames)
    matrix = residual[:, moved, :].reshape(f, -1).astype(np.float64)
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    keep = int(min(count, np.count_nonzero(s > s[0] * 1e-6)))
    n = baked.head.vertex_count
    deltas = np.zeros((keep, n, 3), dtype=np.float32)
    weights = np.zeros((f, keep), dtype=np.float32)
    for k in range(keep):
        scale = float(np.abs(u[:, k]).max()) or 1.0     # weights within -1..1, targets carry the size
        deltas[k, moved] = (vt[k] * s[k] * scale).reshape(-1, 3)
        weights[:, k] = u[:, k] / scale
    names = [f"corrective_{k + 1}" for k in range(keep)]
    return MorphAnimation(morphs.head, morphs.names + names, np.concatenate([morphs.deltas, deltas]),
                          np.concatenate([morphs.weights, weights], axis=1), morphs.times, morphs.frames,
                          morphs.fps, morphs.interpolation, morphs.rotations, morphs.pivot,
                          morphs.neck_weights)
