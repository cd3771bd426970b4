"""Openings a mesh keeps closed without a hole: eye sockets lined with inward-turned skin,
and lips that touch along the lip line without being joined.

A production head mesh (the MakeHuman base mesh, most sculpted heads) has no boundary at the
eyes or the mouth. Its lids roll over their margins into a lining that runs back round the
eyeball; its lips roll inward into a mouth bag, so the lip line is a slit between two sheets
of skin that touch but share no edge. Cutting across such an opening (what a mask needs)
cuts the lids' inner surfaces and the mouth bag instead. Here the lining is found by the way
it faces (towards the eye's centre, not away from it), and the slit by the surface: two
vertices a hair apart in space that the skin joins only by a long way round.
"""
from __future__ import annotations

import numpy as np


def sphere_fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere through the points (an eye mesh): centre, radius."""
    p = np.asarray(points, dtype=np.float64)
    a = np.c_[2.0 * p, np.ones(len(p))]
    sol = np.linalg.lstsq(a, (p ** 2).sum(axis=1), rcond=None)[0]
    return sol[:3], float(np.sqrt(max(sol[3] + sol[:3] @ sol[:3], 0.0)))


def socket_lining(p: np.ndarray, tris: np.ndarray, centre: np.ndarray, radius: float,
                  reach: float) -> np.ndarray:
    """(T,) bool: the triangles lining an eye socket, within `reach` radii of the eye's
    centre and facing it (the lids' inner surfaces and what runs back from them). The
    triangles are wound counter-clockwise seen from outside the head."""
    t = np.asarray(tris, dtype=np.int64)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    normal = np.cross(b - a, c - a)
    middle = (a + b + c) / 3.0
    towards = np.einsum("ij,ij->i", normal, np.asarray(centre) - middle) > 0
    return towards & (np.linalg.norm(middle - centre, axis=1) < reach * radius)


def lip_slit(p: np.ndarray, tris: np.ndarray, region: np.ndarray, gap: float) -> np.ndarray:
    """Vertices of `region` (a bool mask round the mouth) with another within `gap` that the
    skin inside the region does not join to it within four gaps: both sides of a lip line
    that is closed but not joined. Empty when the lips are one sheet (a mask's mouth)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    idx = np.flatnonzero(region)
    if len(idx) < 2:
        return np.zeros(0, dtype=np.int64)
    local = np.full(len(p), -1)
    local[idx] = np.arange(len(idx))
    t = np.asarray(tris, dtype=np.int64)
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    edges = local[edges[(local[edges] >= 0).all(axis=1)]]
    q = p[idx]
    w = np.maximum(np.linalg.norm(q[edges[:, 0]] - q[edges[:, 1]], axis=1), 1e-12)
    n = len(idx)
    graph = coo_matrix((np.r_[w, w], (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                       shape=(n, n)).tocsr()
    pairs = cKDTree(q).query_pairs(gap, output_type="ndarray")
    if not len(pairs):
        return np.zeros(0, dtype=np.int64)
    src = np.unique(pairs[:, 0])
    dist = dijkstra(graph, indices=src, limit=4.0 * gap)
    row = np.searchsorted(src, pairs[:, 0])
    apart = ~np.isfinite(dist[row, pairs[:, 1]])
    return idx[np.unique(pairs[apart])]


def joined_far(p: np.ndarray, tris: np.ndarray, a: int, b: int, farther_than: float) -> bool:
    """True when the skin joins vertices a and b only by a path longer than `farther_than`
    (or not at all): the opening between them is already open, however close they lie."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    t = np.asarray(tris, dtype=np.int64)
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    w = np.maximum(np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1), 1e-12)
    n = len(p)
    graph = coo_matrix((w, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    along = dijkstra(graph, directed=False, indices=[a], limit=farther_than)[0, b]
    return not np.isfinite(along)
