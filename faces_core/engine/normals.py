"""Vertex normals of a fixed mesh, recomputed every frame with the set-up done once.

Same result as faces_core.geometry.vertex_normals (area-weighted, unit length, +z for
isolated vertices): compiled (faces_core.engine.compiled) where numba is installed,
otherwise with the triangle-to-vertex bookkeeping precomputed, so a frame costs three
gathers, a cross product and one segmented sum.
"""
from __future__ import annotations

import numpy as np

from faces_core.engine import compiled
class SurfaceNormals:
    """Area-weighted unit vertex normals for one triangle list and vertex count."""

    def __init__(self, triangles: np.ndarray, vertex_count: int):
        tri = np.asarray(triangles, dtype=np.intp).reshape(-1, 3)
        self.count = int(vertex_count)
        self.corners = [np.ascontiguousarray(tri[:, k]) for k in range(3)]
        corner_vertex = np.concatenate(self.corners)
        order = np.argsort(corner_vertex, kind="stable")
        sorted_vertex = corner_vertex[order]
        self.corner_face = (order % max(len(tri), 1)).astype(np.intp)
        if len(sorted_vertex):
            self.starts = np.flatnonzero(np.r_[True, sorted_vertex[1:] != sorted_vertex[:-1]])
            self.used = sorted_vertex[self.starts]
        else:
            self.starts = np.zeros(0, dtype=np.intp)
            self.used = np.zeros(0, dtype=np.intp)
        self._out = np.zeros((self.count, 3), dtype=np.float32)
        self._out[:, 2] = 1.0
        self._triangles = np.ascontiguousarray(tri)

    def stored_and_normals(self, positions: np.ndarray, pose: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
        """`positions` (float64) as float32 and their unit normals: new arrays, in one
        compiled call where it can (the same numbers as astype then compute). With `pose`
        (the arguments of compiled.pose_into after the positions: HeadPose.compiled_arguments),
        the positions are stored posed, as pose_into would leave them, in the same pass
        (`positions` itself is not changed); it needs numba."""
        if compiled.AVAILABLE and len(self.used) and positions.dtype == np.float64 \
                and positions.flags.c_contiguous:
            stored = np.empty((self.count, 3), dtype=np.float32)
            out = np.empty((self.count, 3), dtype=np.float32)   # the kernel writes every row
            if pose is None:
                compiled.positions_and_normals_into(positions, self._triangles, stored, out)
            else:
                compiled.posed_positions_and_normals_into(positions, *pose, self._triangles, stored, out)
            return stored, out
        if pose is not None:
            positions = positions.copy()
            compiled.pose_into(positions, *pose)
        stored = positions.astype(np.float32)
        return stored, self.compute(stored)

    def compute(self, positions: np.ndarray) -> np.ndarray:
        """Unit normals (N, 3) float32 for `positions`; a new array each call."""
        p = np.asarray(positions, dtype=np.float32)
        if compiled.AVAILABLE and len(self.used):
            out = np.empty((self.count, 3), dtype=np.float32)  # the kernel writes every row
            compiled.vertex_normals_into(np.ascontiguousarray(p), self._triangles, out)
            return out
        out = self._out.copy()
        if not len(self.used):
            return out
        a = np.take(p, self.corners[0], axis=0)
        b = np.take(p, self.corners[1], axis=0)
        c = np.take(p, self.corners[2], axis=0)
        b -= a
        c -= a
        face = np.empty_like(a)
        face[:, 0] = b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1]
        face[:, 1] = b[:, 2] * c[:, 0] - b[:, 0] * c[:, 2]
        face[:, 2] = b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]
        summed = np.add.reduceat(np.take(face, self.corner_face, axis=0), self.starts, axis=0)
        length = np.sqrt(np.einsum("ij,ij->i", summed, summed))
        good = length >= 1e-12
        summed[good] /= length[good, None]
        summed[~good] = (0.0, 0.0, 1.0)
        out[self.used] = summed
        return out
