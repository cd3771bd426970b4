"""Vertex normals of a fixed mesh, recomputed every frame with the set-up done once.

Same result as faces_core.geometry.vertex_normals (area-weighted, unit length, +z for
isolated vertices): compiled (faces_core.engine.compiled) where numba is installed,
otherwise with the triangle-to-vertex bookkeeping precomputed, so a frame costs three
gathers, a cross product and one segmented sum. With `threads` > 1 on a dense head
(THREADED_VERTICES or more) the compiled normals and the float32 store run split over
threads: the mesh cut into parts across x (given its rest positions), each part's vertices
summed by a thread over the facets that touch them, in their order, so each sum has the
same terms in the same order as the one-thread loop adds them (the same bits).
"""
from __future__ import annotations

import numpy as np

from faces_core.engine import compiled
from faces_core.engine.kernels.jit import THREADED_VERTICES
from faces_core.engine.parts import parts_across, threads_to_use, touching
from faces_core.engine.kernels.surface import stored_threaded_into, vertex_normals_threaded_into


class SurfaceNormals:
    """Area-weighted unit vertex normals for one triangle list and vertex count."""

    def __init__(self, triangles: np.ndarray, vertex_count: int, threads: int = 1,
                 positions: np.ndarray | None = None):
        """`threads` > 1: see use_threads; `positions` (the rest shape) say where to cut the
        mesh into parts for them (by vertex number without them: the same normals, more
        facets shared between the parts)."""
        self._where = None if positions is None else np.asarray(positions, dtype=np.float64).reshape(-1, 3)[:, 0]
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
        self.threads = 1
        self.use_threads(threads)

    def use_threads(self, threads: int) -> None:
        """Compute on up to `threads` threads (numba's at most) where the mesh is dense
        (THREADED_VERTICES vertices or more): on a smaller one waking a second thread costs
        more than it saves. The mesh is cut into that many parts the first time."""
        self.threads = threads_to_use(threads, compiled.AVAILABLE and self.count >= THREADED_VERTICES
                                      and len(self.used) > 0)
        if self.threads > 1 and getattr(self, "_parts", 0) != self.threads:
            self._cut_in_parts(self.threads)

    def _cut_in_parts(self, parts: int) -> None:
        """Parts of equal vertex count by rest x (the face's left and right for two; by
        vertex number without positions): each one's vertices and, in ascending order, the
        facets with a corner among them."""
        where = self._where if self._where is not None else np.arange(self.count, dtype=np.float64)
        part = parts_across(where, parts).astype(np.int32)
        self._part_of = part
        self._facet_first, self._part_facets = touching(part[self._triangles], parts)
        self._row_first, self._part_rows = touching(part[:, None], parts)
        self._parts = parts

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
            if self.threads > 1:
                if pose is None:
                    stored_threaded_into(positions, False, *_NO_POSE, stored, self.threads)
                else:
                    stored_threaded_into(positions, True, *pose, stored, self.threads)
                self._threaded_normals(stored, out)
            elif pose is None:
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
            if self.threads > 1:
                self._threaded_normals(np.ascontiguousarray(p), out)
            else:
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

    def _threaded_normals(self, positions: np.ndarray, out: np.ndarray) -> None:
        vertex_normals_threaded_into(positions, self._triangles, self._part_of, self._facet_first, self._part_facets,
                                     self._row_first, self._part_rows, out)


# stand-ins for the pose's arguments when the positions are stored unposed
_NO_POSE = (np.zeros(0, dtype=np.int8), np.zeros(0), np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), 0.0,
            np.zeros(3))
