"""Compiled skin compression and bulges (faces_core.engine.compression) in one pass, on one
thread or split over threads (crease_threaded_into, for a dense head: the same numbers).

The steps shared by both work on a range of vertices per call: a call per vertex would pay
for passing its arrays each time."""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine.kernels.jit import njit, prange


@njit(cache=True)
def _read_vertices(pos: np.ndarray, vertices: np.ndarray, rest: np.ndarray, local: np.ndarray, moved: np.ndarray,
                   acc: np.ndarray, lo: int, hi: int) -> None:
    """Vertices lo..hi-1 of the pass: each one's position into local, whether it left its
    rest into moved, its sums in acc set to 0."""
    for k in range(lo, hi):
        v = vertices[k]
        x, y, z = pos[v, 0], pos[v, 1], pos[v, 2]
        local[k, 0] = x
        local[k, 1] = y
        local[k, 2] = z
        moved[k] = x != rest[k, 0] or y != rest[k, 1] or z != rest[k, 2]
        acc[k, 0] = 0.0
        acc[k, 1] = 0.0
        acc[k, 2] = 0.0
        acc[k, 3] = 0.0


@njit(cache=True)
def _strength(squared: float, onset: float, inverse_length: float, dead_zone: float, scale: float) -> float:
    """An edge's compression strength from its squared length: 0 at or above its onset,
    otherwise what may still be 0 or less (within the dead zone)."""
    if squared >= onset:
        return 0.0
    return (1.0 - math.sqrt(squared) * inverse_length - dead_zone) * scale


@njit(cache=True)
def _write_vertices(pos: np.ndarray, vertices: np.ndarray, inverse_degree: np.ndarray, bulge: np.ndarray,
                    normals: np.ndarray, acc: np.ndarray, out: np.ndarray, lo: int, hi: int) -> None:
    """Vertices lo..hi-1: each one's compression (acc: summed strength, weighted direction)
    into out, its bulge into pos."""
    for k in range(lo, hi):
        if acc[k, 0] <= 0.0:
            continue
        norm = math.sqrt(acc[k, 1] ** 2 + acc[k, 2] ** 2 + acc[k, 3] ** 2)
        if norm <= 1e-12:
            continue
        v = vertices[k]
        s = acc[k, 0] * inverse_degree[k] / norm
        out[v, 0] = s * acc[k, 1]
        out[v, 1] = s * acc[k, 2]
        out[v, 2] = s * acc[k, 3]
        w = bulge[k]
        if w != 0.0:    # the strength as stored (float32), as the numpy bulge reads it
            b = w * min(math.sqrt(float(out[v, 0]) ** 2 + float(out[v, 1]) ** 2 + float(out[v, 2]) ** 2), 1.5)
            pos[v, 0] += b * normals[k, 0]
            pos[v, 1] += b * normals[k, 1]
            pos[v, 2] += b * normals[k, 2]


@njit(cache=True)
def crease_into(pos: np.ndarray, vertices: np.ndarray, rest: np.ndarray, edges: np.ndarray,
                inverse_length: np.ndarray, onset: np.ndarray, direction: np.ndarray,
                inverse_degree: np.ndarray, dead_zone: float, scale: float,
                bulge: np.ndarray, normals: np.ndarray, local: np.ndarray, moved: np.ndarray,
                acc: np.ndarray, out: np.ndarray) -> None:
    """faces_core.engine.compression in one pass: each vertex's compression into the rows
    `vertices` of out (N, 3) float32, and its bulge (bulge[k] * min(|out[v]|, 1.5) along
    normals[k]) added to pos in place.

    `edges` index into `vertices`, and so do rest, inverse_degree, bulge, normals and the
    scratch buffers local (n, 3), moved (n,) and acc (n, 4): the summed strength and
    weighted direction of each vertex. Per edge: 1 / its rest length and the squared
    length below which it counts as compressed (`onset`: no square root for the others).
    An edge's compression goes to those of its ends that moved, edge by edge."""
    _read_vertices(pos, vertices, rest, local, moved, acc, 0, vertices.shape[0])
    for e in range(edges.shape[0]):
        i, j = edges[e, 0], edges[e, 1]
        if not (moved[i] or moved[j]):
            continue
        dx, dy, dz = local[j, 0] - local[i, 0], local[j, 1] - local[i, 1], local[j, 2] - local[i, 2]
        c = _strength(dx * dx + dy * dy + dz * dz, onset[e], inverse_length[e], dead_zone, scale)
        if c <= 0.0:
            continue
        cx, cy, cz = c * direction[e, 0], c * direction[e, 1], c * direction[e, 2]
        if moved[i]:
            acc[i, 0] += c
            acc[i, 1] += cx
            acc[i, 2] += cy
            acc[i, 3] += cz
        if moved[j]:
            acc[j, 0] += c
            acc[j, 1] += cx
            acc[j, 2] += cy
            acc[j, 3] += cz
    _write_vertices(pos, vertices, inverse_degree, bulge, normals, acc, out, 0, vertices.shape[0])


@njit(cache=True)
def _part_sums(edges: np.ndarray, local: np.ndarray, moved: np.ndarray, onset: np.ndarray,
               inverse_length: np.ndarray, direction: np.ndarray, dead_zone: float, scale: float,
               acc: np.ndarray, lo: int, hi: int, part_edges: np.ndarray) -> None:
    """crease_into's edge loop for the vertices lo..hi-1 alone, over `part_edges`: the edges
    that touch them, in ascending order; each edge's compression added to those of its
    ends that moved and are in lo..hi-1. So each of them is summed as crease_into sums it."""
    for f in range(part_edges.shape[0]):
        e = part_edges[f]
        i, j = edges[e, 0], edges[e, 1]
        if not (moved[i] or moved[j]):
            continue
        dx, dy, dz = local[j, 0] - local[i, 0], local[j, 1] - local[i, 1], local[j, 2] - local[i, 2]
        c = _strength(dx * dx + dy * dy + dz * dz, onset[e], inverse_length[e], dead_zone, scale)
        if c <= 0.0:
            continue
        cx, cy, cz = c * direction[e, 0], c * direction[e, 1], c * direction[e, 2]
        if moved[i] and lo <= i < hi:
            acc[i, 0] += c
            acc[i, 1] += cx
            acc[i, 2] += cy
            acc[i, 3] += cz
        if moved[j] and lo <= j < hi:
            acc[j, 0] += c
            acc[j, 1] += cx
            acc[j, 2] += cy
            acc[j, 3] += cz


@njit(cache=True, parallel=True)
def crease_threaded_into(pos: np.ndarray, vertices: np.ndarray, rest: np.ndarray, edges: np.ndarray,
                         inverse_length: np.ndarray, onset: np.ndarray, direction: np.ndarray,
                         inverse_degree: np.ndarray, dead_zone: float, scale: float,
                         bulge: np.ndarray, normals: np.ndarray, local: np.ndarray, moved: np.ndarray,
                         acc: np.ndarray, part_first: np.ndarray, edge_first: np.ndarray, part_edges: np.ndarray,
                         out: np.ndarray) -> None:
    """crease_into split over threads, one part of the skin each, the same numbers bit for
    bit. Part p is the vertices part_first[p]..part_first[p + 1]-1 (the skin numbered part
    by part) and the edges that touch them, part_edges[edge_first[p]:edge_first[p + 1]] in
    ascending order: each part reads its vertices, then runs the edge loop over its edges
    for its own vertices alone (an edge between two parts is measured by both) and writes
    their compression and bulges. A vertex's edges are added in the order crease_into adds
    them, so its sums are the same; parts cut across little skin have few shared edges."""
    for p in prange(part_first.shape[0] - 1):
        _read_vertices(pos, vertices, rest, local, moved, acc, part_first[p], part_first[p + 1])
    for p in prange(part_first.shape[0] - 1):
        lo, hi = part_first[p], part_first[p + 1]
        _part_sums(edges, local, moved, onset, inverse_length, direction, dead_zone, scale, acc, lo, hi,
                   part_edges[edge_first[p]:edge_first[p + 1]])
        _write_vertices(pos, vertices, inverse_degree, bulge, normals, acc, out, lo, hi)
