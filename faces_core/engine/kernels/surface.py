"""Compiled last steps of a frame: the head pose, the positions stored as float32, their
vertex normals; each on one thread or split over threads (the *_threaded_* loops, for a
dense head: the same numbers, bit for bit).
"""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine.kernels.jit import njit, prange
from faces_core.engine.kernels.series import cos_sin


@njit(cache=True)
def _span(count: int, part: int, parts: int) -> tuple[int, int]:
    """The rows of part `part` of `parts` near-equal consecutive parts of `count` rows."""
    return (count * part) // parts, (count * (part + 1)) // parts


@njit(cache=True)
def _posed_rows(pos: np.ndarray, lo: int, hi: int, kind: np.ndarray, weight: np.ndarray, r: np.ndarray,
                offset: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle: float, shift: np.ndarray,
                out: np.ndarray) -> None:
    """Vertices lo..hi-1 of posed_into (one call per range: a call per vertex would pay
    for passing its arrays each time)."""
    kx, ky, kz = axis[0], axis[1], axis[2]
    for j in range(lo, hi):
        x, y, z = pos[j, 0], pos[j, 1], pos[j, 2]
        if kind[j] == 1:
            out[j, 0] = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + offset[0]
            out[j, 1] = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + offset[1]
            out[j, 2] = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + offset[2]
        elif kind[j] == 2:
            w = weight[j]
            if angle != 0.0:
                vx, vy, vz = x - pivot[0], y - pivot[1], z - pivot[2]
                c, s = cos_sin(angle * w)
                d = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
                x = pivot[0] + vx * c + (ky * vz - kz * vy) * s + kx * d
                y = pivot[1] + vy * c + (kz * vx - kx * vz) * s + ky * d
                z = pivot[2] + vz * c + (kx * vy - ky * vx) * s + kz * d
            out[j, 0] = x + w * shift[0]
            out[j, 1] = y + w * shift[1]
            out[j, 2] = z + w * shift[2]
        else:
            out[j, 0] = x
            out[j, 1] = y
            out[j, 2] = z


@njit(cache=True)
def posed_into(pos: np.ndarray, kind: np.ndarray, weight: np.ndarray, r: np.ndarray, offset: np.ndarray,
               pivot: np.ndarray, axis: np.ndarray, angle: float, shift: np.ndarray, out: np.ndarray) -> None:
    """faces_core.engine.pose.HeadPose.apply in one pass, into out (pos itself, or the
    float32 store): vertices of kind 1 turned by r and moved by offset (the head), of kind 2
    turned about (pivot, unit axis) by angle times their weight and shifted by that share of
    shift (the neck), of kind 0 kept as they are."""
    _posed_rows(pos, 0, pos.shape[0], kind, weight, r, offset, pivot, axis, angle, shift, out)


@njit(cache=True)
def pose_into(pos: np.ndarray, kind: np.ndarray, weight: np.ndarray, r: np.ndarray, offset: np.ndarray,
              pivot: np.ndarray, axis: np.ndarray, angle: float, shift: np.ndarray) -> None:
    """posed_into in place: pos posed."""
    posed_into(pos, kind, weight, r, offset, pivot, axis, angle, shift, pos)


@njit(cache=True)
def _unit(x: np.float32, y: np.float32, z: np.float32) -> tuple:
    """A vertex's summed facet normals (float32) scaled to unit length; +z where they have none."""
    length = math.sqrt(x ** 2 + y ** 2 + z ** 2)
    if length < 1e-12:
        return 0.0, 0.0, 1.0
    return x / length, y / length, z / length


@njit(cache=True, inline="always")
def _facet_normal(pos: np.ndarray, i: int, j: int, k: int) -> tuple[float, float, float]:
    """Facet (i, j, k)'s normal (b - a) x (c - a), its length twice its area (inlined where
    it is used, so no call per facet)."""
    bx, by, bz = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2]
    cx, cy, cz = pos[k, 0] - pos[i, 0], pos[k, 1] - pos[i, 1], pos[k, 2] - pos[i, 2]
    return by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx


@njit(cache=True)
def vertex_normals_into(pos: np.ndarray, tri: np.ndarray, out: np.ndarray) -> None:
    """Area-weighted unit vertex normals of pos (float32) into out; +z where undefined.
    Each facet's normal (b - a) x (c - a) is added to its corners' rows, facet by facet
    (float32 sums)."""
    out[:, :] = 0.0
    for t in range(tri.shape[0]):
        i, j, k = tri[t, 0], tri[t, 1], tri[t, 2]
        nx, ny, nz = _facet_normal(pos, i, j, k)
        out[i, 0] += nx
        out[i, 1] += ny
        out[i, 2] += nz
        out[j, 0] += nx
        out[j, 1] += ny
        out[j, 2] += nz
        out[k, 0] += nx
        out[k, 1] += ny
        out[k, 2] += nz
    for v in range(out.shape[0]):
        out[v, 0], out[v, 1], out[v, 2] = _unit(out[v, 0], out[v, 1], out[v, 2])


@njit(cache=True)
def _part_normals(pos: np.ndarray, tri: np.ndarray, part_of: np.ndarray, part: int, facets: np.ndarray,
                  rows: np.ndarray, out: np.ndarray) -> None:
    """vertex_normals_into for the vertices `rows` (those of part `part`) alone, over
    `facets`: the facets that have a corner among them, in ascending order; each facet's
    normal added to those of its corners in the part. So each of them is summed as
    vertex_normals_into sums it."""
    for f in range(rows.shape[0]):
        v = rows[f]
        out[v, 0] = 0.0
        out[v, 1] = 0.0
        out[v, 2] = 0.0
    for f in range(facets.shape[0]):
        t = facets[f]
        i, j, k = tri[t, 0], tri[t, 1], tri[t, 2]
        nx, ny, nz = _facet_normal(pos, i, j, k)
        if part_of[i] == part:
            out[i, 0] += nx
            out[i, 1] += ny
            out[i, 2] += nz
        if part_of[j] == part:
            out[j, 0] += nx
            out[j, 1] += ny
            out[j, 2] += nz
        if part_of[k] == part:
            out[k, 0] += nx
            out[k, 1] += ny
            out[k, 2] += nz
    for f in range(rows.shape[0]):
        v = rows[f]
        out[v, 0], out[v, 1], out[v, 2] = _unit(out[v, 0], out[v, 1], out[v, 2])


@njit(cache=True, parallel=True)
def vertex_normals_threaded_into(pos: np.ndarray, tri: np.ndarray, part_of: np.ndarray, facet_first: np.ndarray,
                                 part_facets: np.ndarray, row_first: np.ndarray, part_rows: np.ndarray,
                                 out: np.ndarray) -> None:
    """vertex_normals_into split over threads, one part of the mesh each, the same numbers
    bit for bit: part p is the vertices part_rows[row_first[p]:row_first[p + 1]] (part_of
    gives each vertex's part) and the facets with a corner among them,
    part_facets[facet_first[p]:facet_first[p + 1]] in ascending order; a facet across two
    parts is measured by both. Each vertex's facets are added in the order
    vertex_normals_into adds them, from 0, in float32, so its sum is the same."""
    for p in prange(row_first.shape[0] - 1):
        _part_normals(pos, tri, part_of, p, part_facets[facet_first[p]:facet_first[p + 1]],
                      part_rows[row_first[p]:row_first[p + 1]], out)


@njit(cache=True)
def positions_and_normals_into(pos: np.ndarray, tri: np.ndarray, positions: np.ndarray, normals: np.ndarray) -> None:
    """A frame's last step in one call: pos (float64) stored as float32 into positions,
    then their unit normals into normals (as vertex_normals_into of those positions)."""
    for v in range(pos.shape[0]):
        positions[v, 0] = pos[v, 0]
        positions[v, 1] = pos[v, 1]
        positions[v, 2] = pos[v, 2]
    vertex_normals_into(positions, tri, normals)


@njit(cache=True)
def posed_positions_and_normals_into(pos: np.ndarray, kind: np.ndarray, weight: np.ndarray, r: np.ndarray,
                                     offset: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle: float,
                                     shift: np.ndarray, tri: np.ndarray, positions: np.ndarray,
                                     normals: np.ndarray) -> None:
    """pose_into then positions_and_normals_into in one pass over the vertices: each one
    posed (as pose_into makes it) straight into positions (float32), pos left as it is,
    then the normals of positions. The same numbers as the two calls, one pass fewer."""
    posed_into(pos, kind, weight, r, offset, pivot, axis, angle, shift, positions)
    vertex_normals_into(positions, tri, normals)


@njit(cache=True, parallel=True)
def stored_threaded_into(pos: np.ndarray, posed: bool, kind: np.ndarray, weight: np.ndarray, r: np.ndarray,
                         offset: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle: float, shift: np.ndarray,
                         positions: np.ndarray, threads: int) -> None:
    """pos (float64) stored as float32 into positions, posed first (as posed_into) where
    `posed`, a share of the vertices per thread: each row is its own vertex's alone."""
    for part in prange(threads):
        lo, hi = _span(pos.shape[0], part, threads)
        if posed:
            _posed_rows(pos, lo, hi, kind, weight, r, offset, pivot, axis, angle, shift, positions)
        else:
            for j in range(lo, hi):
                positions[j, 0] = pos[j, 0]
                positions[j, 1] = pos[j, 1]
                positions[j, 2] = pos[j, 2]
