"""The mandible and the head on the neck [SPEC 5, thesis 6.6.7].

The jaw rotates the mandible about the temporomandibular axis (through the anchors
jaw_pivot_l and jaw_pivot_r); each vertex turns by the opening angle times its `jaw`
weight, so the skin between chin and cheek follows smoothly. The head turns, nods and
tilts about the anchor neck_pivot, each vertex by its `neck` weight: the lower neck row
(weight 0) stays put, the head (weight 1) moves rigidly, the neck in between bends.
"""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine import compiled
from faces_core.geometry import rotation_matrix
from faces_core.head.head import Head
from faces_base.errors import UserError


def rotate_weighted(p: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Points p (n, 3) rotated about the line (pivot, unit axis), each by its own angle."""
    v = p - pivot
    c = np.cos(angles)[:, None]
    s = np.sin(angles)[:, None]
    k_dot_v = v @ axis
    k_cross_v = np.cross(axis, v)
    return pivot + v * c + k_cross_v * s + np.outer(k_dot_v, axis) * (1.0 - c)


def rotate_in_place(positions: np.ndarray, idx: np.ndarray, pivot: np.ndarray, axis: np.ndarray,
                    angles: np.ndarray) -> None:
    """positions[idx] rotated about (pivot, unit axis) by per-vertex angles, in place."""
    if compiled.AVAILABLE and positions.dtype == np.float64 and positions.flags.c_contiguous:
        compiled.rotate_weighted_into(positions, idx, pivot, axis, angles)
    else:
        positions[idx] = rotate_weighted(positions[idx], pivot, axis, angles)


def _weights(head: Head, name: str) -> np.ndarray:
    weights = head.weights.get(name)
    if weights is None:
        raise UserError(f"head {head.name!r} has no {name!r} weights: rig it "
                        "(faces_core.head.rigging.rig_head) before driving it")
    return np.asarray(weights, dtype=np.float64)


def _anchor(head: Head, name: str) -> np.ndarray:
    if name not in head.anchors:
        raise UserError(f"head {head.name!r} has no anchor {name!r}")
    return np.asarray(head.anchors[name], dtype=np.float64).reshape(3)


class Jaw:
    """The mandible: rotation about the temporomandibular axis, weighted per vertex."""

    def __init__(self, head: Head):
        left, right = _anchor(head, "jaw_pivot_l"), _anchor(head, "jaw_pivot_r")
        self.pivot = 0.5 * (left + right)
        axis = left - right                     # towards +x: opening is a positive turn
        self.axis = axis / np.linalg.norm(axis)
        # forward: the face's +z, made square to the hinge
        forward = np.array([0.0, 0.0, 1.0]) - self.axis[2] * self.axis
        self.forward = forward / np.linalg.norm(forward)
        w = _weights(head, "jaw")
        self.indices = np.flatnonzero(w > 0)
        self.weights = w[self.indices]
        # each vertex's share of a unit slide forward and sideways, made once
        self._thrust = np.ascontiguousarray(np.outer(self.weights, self.forward))
        self._sideways = np.ascontiguousarray(np.outer(self.weights, self.axis))
        self._turns = np.zeros((5, len(self.indices)))    # the compiled pass's cosines, sines and working rows

    def apply(self, positions: np.ndarray, opening: float, thrust: float = 0.0, sideways: float = 0.0) -> None:
        """Open the jaw by `opening` radians (chin down and back), then slide it `thrust` head
        units forward (+z, AU29) and `sideways` towards the subject's left (+x, AU30L; < 0
        right), each vertex by its jaw weight, in place."""
        if not len(self.indices):
            return
        if compiled.AVAILABLE and positions.dtype == np.float64 and positions.flags.c_contiguous:
            # the same steps as below, vertex by vertex, in one pass
            compiled.jaw_into(positions, self.indices, self.pivot, self.axis, self.weights, float(opening),
                              self._thrust, float(thrust), self._sideways, float(sideways), self._turns)
            return
        if opening != 0.0:
            rotate_in_place(positions, self.indices, self.pivot, self.axis, opening * self.weights)
        for amount, offsets in ((thrust, self._thrust), (sideways, self._sideways)):
            if amount != 0.0:
                positions[self.indices] += amount * offsets


class HeadPose:
    """Turn, nod, tilt and shift of the head about the neck pivot, weighted per vertex."""

    def __init__(self, head: Head):
        self.pivot = _anchor(head, "neck_pivot")
        w = _weights(head, "neck")
        self.fixed = np.flatnonzero(w <= 0.0)              # the lower neck row
        self.bending = np.flatnonzero((w > 0.0) & (w < 1.0))
        self.bending_weights = w[self.bending]
        # per vertex for the compiled pose: 0 kept, 1 rigid, 2 bending (by its weight)
        self._kind = np.ones(len(w), dtype=np.int8)
        self._kind[self.fixed] = 0
        self._kind[self.bending] = 2
        self._weight = np.ascontiguousarray(w)
        # (rotation vector as bytes, its matrix, the matrix times the pivot): a frame asks up to three times
        self._last_rotation: tuple[bytes, np.ndarray, np.ndarray] = (b"", np.eye(3), self.pivot.copy())

    @staticmethod
    def rotation(rotation_vector: np.ndarray) -> np.ndarray:
        """3x3 matrix of a rotation vector (axis times angle, radians)."""
        angle = float(np.linalg.norm(rotation_vector))
        if angle < 1e-12:
            return np.eye(3)
        return rotation_matrix(rotation_vector / angle, angle)

    def _rotation(self, rotation_vector: np.ndarray) -> np.ndarray:
        """rotation(), remembered for the last rotation vector (both eyes' targets and the
        pose of one frame use the same one)."""
        return self._turned(rotation_vector)[1]

    def _turned(self, rotation_vector: np.ndarray) -> tuple[bytes, np.ndarray, np.ndarray]:
        """(key, rotation(), rotation() @ pivot), remembered for the last rotation vector."""
        key = np.asarray(rotation_vector, dtype=np.float64).tobytes()
        if self._last_rotation[0] != key:
            r = self.rotation(rotation_vector)
            self._last_rotation = (key, r, r @ self.pivot)
        return self._last_rotation

    def to_head(self, point: np.ndarray, rotation_vector: np.ndarray, shift: np.ndarray) -> np.ndarray:
        """A world point expressed in the posed head's rest frame (for gaze targets)."""
        r = self._rotation(rotation_vector)
        return r.T @ (np.asarray(point, dtype=np.float64) - self.pivot - shift) + self.pivot

    def compiled_arguments(self, rotation_vector: np.ndarray, shift: np.ndarray) -> tuple | None:
        """The arguments of compiled.pose_into after the positions for this pose, or None
        for no pose (no turn, no shift)."""
        rotation_vector = np.asarray(rotation_vector, dtype=np.float64)
        shift = np.asarray(shift, dtype=np.float64)
        angle = math.sqrt(float(rotation_vector @ rotation_vector))   # its norm, as np.linalg.norm makes it
        if angle < 1e-12 and not np.count_nonzero(shift):
            return None
        _, r, turned_pivot = self._turned(rotation_vector)
        offset = self.pivot - turned_pivot + shift
        axis = rotation_vector / angle if angle >= 1e-12 else np.zeros(3)
        # r and axis are new C-ordered float64 arrays; the shift may be a caller's view
        return (self._kind, self._weight, r, offset, self.pivot, axis, angle if angle >= 1e-12 else 0.0,
                np.ascontiguousarray(shift, dtype=np.float64))

    def apply(self, positions: np.ndarray, rotation_vector: np.ndarray, shift: np.ndarray) -> None:
        """Pose the head in place: rotation (axis * angle) about the pivot, then shift."""
        if compiled.AVAILABLE and positions.dtype == np.float64 and positions.flags.c_contiguous:
            # one pass: the head turned rigidly, the neck bending by its weights, its lowest row kept
            arguments = self.compiled_arguments(rotation_vector, shift)
            if arguments is not None:
                compiled.pose_into(positions, *arguments)
            return
        rotation_vector = np.asarray(rotation_vector, dtype=np.float64)
        shift = np.asarray(shift, dtype=np.float64)
        angle = math.sqrt(float(rotation_vector @ rotation_vector))   # its norm, as np.linalg.norm makes it
        if angle < 1e-12 and not shift.any():
            return
        r = self._rotation(rotation_vector)
        offset = self.pivot - r @ self.pivot + shift
        fixed = positions[self.fixed]
        bending = positions[self.bending]
        positions[:] = positions @ r.T + offset
        if angle >= 1e-12 and len(self.bending):
            bending = rotate_weighted(bending, self.pivot, rotation_vector / angle, angle * self.bending_weights)
        positions[self.fixed] = fixed
        if len(self.bending):
            positions[self.bending] = bending + np.outer(self.bending_weights, shift)
