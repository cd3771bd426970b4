"""Compiled skin compression and bulges (faces_core.engine.compression) in one pass, on one
thread or split over threads (crease_threaded_into, for a dense head: the same numbers)."""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine.kernels.jit import njit, prange
from faces_core.engine.kernels.surface import _span


@njit(cache=True)
def _read_vertex(pos: np.ndarray, vertices: np.ndarray, rest: np.ndarray, local: np.ndarray, moved: np.ndarray,
                 k: int) -> None:
    """Vertex k of the pass: its position into local[k], whether it left its rest into moved[k]."""
    v = vertices[k]
    x, y, z = pos[v, 0], pos[v, 1], pos[v, 2]
    local[k, 0] = x
    local[k, 1] = y
    local[k, 2] = z
    moved[k] = x != rest[k, 0] or y != rest[k, 1] or z != rest[k, 2]


@njit(cache=True)
def _edge_compression(edges: np.ndarray, local: np.ndarray, moved: np.ndarray, inverse_length: np.ndarray,
                      onset: np.ndarray, dead_zone: float, scale: float, e: int) -> float:
    """Edge e's compression strength: 0 where neither end moved or it is not shorter
    than its onset, otherwise what may still be 0 or less (within the dead zone)."""
    i, j = edges[e, 0], edges[e, 1]
    if not (moved[i] or moved[j]):
        return 0.0
    dx, dy, dz = local[j, 0] - local[i, 0], local[j, 1] - local[i, 1], local[j, 2] - local[i, 2]
    squared = dx * dx + dy * dy + dz * dz
    if squared >= onset[e]:
        return 0.0
    c = (1.0 - math.sqrt(squared) * inverse_length[e] - dead_zone) * scale
    return c


@njit(cache=True)
def _write_vertex(pos: np.ndarray, vertices: np.ndarray, inverse_degree: np.ndarray, bulge: np.ndarray,
                  normals: np.ndarray, out: np.ndarray, k: int, strength: float, x: float, y: float,
                  z: float) -> None:
    """Vertex k's compression (summed strength, weighted direction) into out, its bulge into pos."""
    if strength <= 0.0:
        return
    norm = math.sqrt(x ** 2 + y ** 2 + z ** 2)
    if norm <= 1e-12:
        return
    v = vertices[k]
    s = strength * inverse_degree[k] / norm
    out[v, 0] = s * x
    out[v, 1] = s * y
    out[v, 2] = s * z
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
    for k in range(vertices.shape[0]):
        _read_vertex(pos, vertices, rest, local, moved, k)
        acc[k, 0] = 0.0
        acc[k, 1] = 0.0
        acc[k, 2] = 0.0
        acc[k, 3] = 0.0
    for e in range(edges.shape[0]):
        c = _edge_compression(edges, local, moved, inverse_length, onset, dead_zone, scale, e)
        if c <= 0.0:
            continue
        i, j = edges[e, 0], edges[e, 1]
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
    for k in range(vertices.shape[0]):
        _write_vertex(pos, vertices, inverse_degree, bulge, normals, out, k, acc[k, 0], acc[k, 1], acc[k, 2],
                      acc[k, 3])


@njit(cache=True, parallel=True)
def crease_threaded_into(pos: np.ndarray, vertices: np.ndarray, rest: np.ndarray, edges: np.ndarray,
                         inverse_length: np.ndarray, onset: np.ndarray, direction: np.ndarray,
                         inverse_degree: np.ndarray, dead_zone: float, scale: float,
                         bulge: np.ndarray, normals: np.ndarray, local: np.ndarray, moved: np.ndarray,
                         first_edge: np.ndarray, vertex_edges: np.ndarray, strength: np.ndarray,
                         out: np.ndarray, threads: int) -> None:
    """crease_into split over `threads` threads, the same numbers bit for bit: the vertices
    read, a share per thread; each edge's strength into strength (E,), a share of the
    edges per thread; then each vertex's sums gathered from its edges
    vertex_edges[first_edge[k]:first_edge[k + 1]] in ascending order (the same terms, in
    the same order, as crease_into adds them edge by edge) and written with its bulge, a
    share of the vertices per thread."""
    n = vertices.shape[0]
    for part in prange(threads):
        lo, hi = _span(n, part, threads)
        for k in range(lo, hi):
            _read_vertex(pos, vertices, rest, local, moved, k)
    for part in prange(threads):
        lo, hi = _span(edges.shape[0], part, threads)
        for e in range(lo, hi):
            strength[e] = _edge_compression(edges, local, moved, inverse_length, onset, dead_zone, scale, e)
    for part in prange(threads):
        lo, hi = _span(n, part, threads)
        for k in range(lo, hi):
            if not moved[k]:
                continue
            s = x = y = z = 0.0
            for f in range(first_edge[k], first_edge[k + 1]):
                e = vertex_edges[f]
                c = strength[e]
                if c <= 0.0:
                    continue
                s += c
                x += c * direction[e, 0]
                y += c * direction[e, 1]
                z += c * direction[e, 2]
            _write_vertex(pos, vertices, inverse_degree, bulge, normals, out, k, s, x, y, z)
