"""Refine a head by splitting every triangle into four (one new vertex per edge), or, to
reach a vertex budget, by splitting its longest skin edges (`subdivide_to`).

Original vertices keep their indices and places, so landmarks, groups and every table
keyed by vertex index stay valid; new vertices are appended. A new vertex:
  - on an interior skin edge is lifted onto the curved patch the two end normals describe
    (the mid-edge point of a PN triangle), so the face gets smoother, not just denser;
    on a boundary edge (lip line, eye opening, neck) it stays at the midpoint, so split
    edges stay closed;
  - on an eyeball or lid edge is put back on that part's sphere about the eye centre;
  - joins a group when both edge ends are in it, averages the two ends' weights, and takes
    the higher material index of the two ends (so lips and brows keep their borders);
  - gets the mirror partner the edge's mirror edge gives, placed as its exact mirror image.
Muscles, anchors, landmarks and the skull are carried unchanged.
"""
from __future__ import annotations

import copy

import numpy as np

from faces_base.errors import UserError

from faces_core.geometry import vertex_normals
from faces_core.head.head import Head

MIRROR = "mirror"


def subdivide(head: Head, levels: int = 1) -> Head:
    """The head with each triangle split into 4**levels (a new Head; the input is kept)."""
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 0:
        raise UserError(f"subdivision levels must be a whole number >= 0, got {levels!r}")
    out = copy.deepcopy(head)
    for _ in range(int(levels)):
        out = _split_once(out)
    return out


def _sphere_groups(head: Head) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertex mask, centre) of each part that lies on a sphere about an eye centre."""
    found = []
    n = head.vertex_count
    for side in ("l", "r"):
        center = head.anchors.get(f"eye_center_{side}")
        if center is None:
            continue
        for name in (f"eyeball_{side}", f"lid_upper_{side}", f"lid_lower_{side}"):
            if name in head.groups:
                mask = np.zeros(n, dtype=bool)
                mask[head.groups[name]] = True
                found.append((mask, np.asarray(center, dtype=np.float64)))
    return found


def subdivide_to(head: Head, vertices: int) -> Head:
    """The head refined to about `vertices` vertices (within a few per cent) by splitting
    the longest skin edges, a pass at a time; a new Head, the input is kept.

    Where `subdivide` multiplies the count by about four per level, this reaches any
    budget (benchmarks ask for about 10k and 50k). The longest edges are split first, so
    the skin becomes evenly dense; the chosen edges are closed under the mirror map, so
    a symmetric head stays symmetric. Every new vertex is made and carried exactly as in
    `subdivide` (groups, weights, materials, mirror partner, landmarks and muscles kept).
    """
    if isinstance(vertices, bool) or not isinstance(vertices, (int, np.integer)):
        raise UserError(f"a vertex budget must be a whole number, got {vertices!r}")
    if vertices < head.vertex_count:
        raise UserError(f"a vertex budget of {vertices} is below the head's {head.vertex_count} vertices")
    if "skin" not in head.groups:
        raise UserError(f"head {head.name!r} has no 'skin' group to refine")
    out = copy.deepcopy(head)
    while out.vertex_count < vertices:
        edges = _Edges(out)
        skin = np.zeros(out.vertex_count, dtype=bool)
        skin[out.groups["skin"]] = True
        candidates = np.flatnonzero(skin[edges.a] & skin[edges.b])
        if not len(candidates):
            break
        p = out.positions.astype(np.float64)
        length = np.linalg.norm(p[edges.a[candidates]] - p[edges.b[candidates]], axis=1)
        wanted = min(int(vertices) - out.vertex_count, len(candidates))
        longest = candidates[np.argsort(-length, kind="stable")[:wanted]]
        chosen = np.zeros(len(edges.keys), dtype=bool)
        chosen[longest] = True
        partner = _mirror_partner(out, edges)
        if partner is not None:
            chosen |= chosen[partner]
        out = _split(out, edges, chosen)
    return out


class _Edges:
    """The unique edges of a head's triangles: ends a < b, their keys, uses, and the
    edge index of each triangle's edges (01, 12, 20)."""

    def __init__(self, head: Head):
        tri = head.triangles.astype(np.int64)
        n = head.vertex_count
        edges = np.stack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]], axis=1).reshape(-1, 2)
        edges = np.sort(edges, axis=1)
        self.keys, inverse = np.unique(edges[:, 0] * n + edges[:, 1], return_inverse=True)
        self.inverse = inverse.reshape(-1)
        self.a, self.b = self.keys // n, self.keys % n
        self.uses = np.bincount(self.inverse, minlength=len(self.keys))
        self.n = n


def _mirror_partner(head: Head, edges: _Edges) -> np.ndarray | None:
    """Each edge's mirror edge (its own index on the midline), or None without a full mirror map."""
    if MIRROR not in head.groups or len(head.groups[MIRROR]) != edges.n:
        return None
    m = head.groups[MIRROR].astype(np.int64)
    pa, pb = np.sort(np.stack([m[edges.a], m[edges.b]], axis=1), axis=1).T
    pkeys = pa * edges.n + pb
    partner = np.clip(np.searchsorted(edges.keys, pkeys), 0, len(edges.keys) - 1)
    if not np.all(edges.keys[partner] == pkeys):
        return None
    return partner


def _split_once(head: Head) -> Head:
    edges = _Edges(head)
    return _split(head, edges, np.ones(len(edges.keys), dtype=bool))


def _split(head: Head, edges: _Edges, chosen: np.ndarray) -> Head:
    """The head with a new vertex on every chosen edge and the triangles split to match."""
    p = head.positions.astype(np.float64)
    tri = head.triangles.astype(np.int64)
    n = len(p)
    ea, eb, uses = edges.a, edges.b, edges.uses
    inverse = edges.inverse

    mid = 0.5 * (p[ea] + p[eb])
    if "skin" in head.groups:
        skin = np.zeros(n, dtype=bool)
        skin[head.groups["skin"]] = True
        curved = skin[ea] & skin[eb] & (uses > 1)
        normals = vertex_normals(p.astype(np.float32), tri.astype(np.int32)).astype(np.float64)
        d = p[eb] - p[ea]
        na, nb = normals[ea], normals[eb]
        w_ab = np.einsum("ij,ij->i", d, na)
        w_ba = np.einsum("ij,ij->i", -d, nb)
        lift = -(w_ab[:, None] * na + w_ba[:, None] * nb) / 8.0
        mid[curved] += lift[curved]
    for mask, center in _sphere_groups(head):
        on = mask[ea] & mask[eb]
        radius = 0.5 * (np.linalg.norm(p[ea[on]] - center, axis=1)
                        + np.linalg.norm(p[eb[on]] - center, axis=1))
        rel = mid[on] - center
        mid[on] = center + rel * (radius / np.maximum(np.linalg.norm(rel, axis=1), 1e-15))[:, None]

    # new vertex index of each edge (n + its rank among the chosen edges), -1 if not split
    new_index = np.full(len(edges.keys), -1, dtype=np.int64)
    chosen_edges = np.flatnonzero(chosen)
    new_index[chosen_edges] = n + np.arange(len(chosen_edges))

    groups: dict[str, np.ndarray] = {}
    mirror_new = None
    partner = _mirror_partner(head, edges)
    if partner is not None and np.array_equal(chosen, chosen[partner]):
        own = np.arange(len(edges.keys))
        canonical = np.minimum(own, partner)
        mirrored = canonical != own
        mid[mirrored] = mid[canonical[mirrored]] * np.array([-1.0, 1.0, 1.0])
        mid[partner == own, 0] = 0.0
        m = head.groups[MIRROR].astype(np.int64)
        mirror_new = np.concatenate([m, new_index[partner[chosen_edges]]]).astype(np.int32)

    new_p = np.vstack([p, mid[chosen_edges]])
    ca, cb = ea[chosen_edges], eb[chosen_edges]
    if chosen.all():
        e01, e12, e20 = (n + inverse[k::3] for k in range(3))
        v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
        new_tri = np.concatenate([
            np.stack([v0, e01, e20], axis=1), np.stack([e01, v1, e12], axis=1),
            np.stack([e20, e12, v2], axis=1), np.stack([e01, e12, e20], axis=1)])
    else:
        new_tri = _split_triangles(tri, new_index[inverse].reshape(-1, 3), new_p)

    for name, idx in head.groups.items():
        if name == MIRROR:
            continue
        mask = np.zeros(n, dtype=bool)
        mask[idx] = True
        added = n + np.flatnonzero(mask[ca] & mask[cb])
        groups[name] = np.concatenate([np.asarray(idx, dtype=np.int64), added]).astype(np.int32)
    if mirror_new is not None:
        groups[MIRROR] = mirror_new
    weights = {name: np.concatenate([w, 0.5 * (w[ca] + w[cb])]).astype(np.float32)
               for name, w in head.weights.items()}
    material = None
    if head.vertex_material is not None:
        vm = head.vertex_material
        material = np.concatenate([vm, np.maximum(vm[ca], vm[cb])]).astype(vm.dtype)

    return Head(
        name=head.name, positions=new_p.astype(np.float32), triangles=new_tri.astype(np.int32),
        groups=groups, landmarks=dict(head.landmarks),
        anchors={k: np.array(v, copy=True) for k, v in head.anchors.items()},
        muscles=copy.deepcopy(head.muscles), vertex_material=material,
        material_names=head.material_names, weights=weights,
        skull_positions=None if head.skull_positions is None else head.skull_positions.copy(),
        skull_triangles=None if head.skull_triangles is None else head.skull_triangles.copy(),
        elasticity=head.elasticity, jaw_scale=dict(head.jaw_scale),
    )


def _split_triangles(tri: np.ndarray, mids: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Triangles (v0, v1, v2) with new vertices mids (edges 01, 12, 20; -1 = not split)
    split into 1-4 triangles of the same winding: one split edge gives two triangles, two
    give three (the quad cut along its shorter diagonal, so mirror images cut alike), and
    three give four."""
    out = []
    split = mids >= 0
    count = split.sum(axis=1)
    out.append(tri[count == 0])
    # Rotate every triangle so its pattern is canonical: one split edge at 01; two split at
    # 01 and 20 (the unsplit one at 12). Corner r moves to the front.
    for k in (1, 2):
        rows = np.flatnonzero(count == k)
        if not len(rows):
            continue
        s = split[rows]
        if k == 1:
            r = np.argmax(s, axis=1)             # the split edge r, r+1
        else:
            r = (np.argmin(s, axis=1) + 2) % 3   # unsplit edge u, u+1: corner u+2 leads
        order = (r[:, None] + np.arange(3)) % 3
        v = np.take_along_axis(tri[rows], order, axis=1)
        m = np.take_along_axis(mids[rows], order, axis=1)
        v0, v1, v2 = v[:, 0], v[:, 1], v[:, 2]
        if k == 1:
            out += [np.stack([v0, m[:, 0], v2], axis=1), np.stack([m[:, 0], v1, v2], axis=1)]
        else:
            m01, m20 = m[:, 0], m[:, 2]
            out.append(np.stack([v0, m01, m20], axis=1))
            via_v2 = (np.linalg.norm(p[m01] - p[v2], axis=1) <= np.linalg.norm(p[v1] - p[m20], axis=1))[:, None]
            out.append(np.where(via_v2, np.stack([m01, v1, v2], axis=1), np.stack([m01, v1, m20], axis=1)))
            out.append(np.where(via_v2, np.stack([m01, v2, m20], axis=1), np.stack([v1, v2, m20], axis=1)))
    rows = count == 3
    v0, v1, v2 = tri[rows, 0], tri[rows, 1], tri[rows, 2]
    e01, e12, e20 = mids[rows, 0], mids[rows, 1], mids[rows, 2]
    out += [np.stack([v0, e01, e20], axis=1), np.stack([e01, v1, e12], axis=1),
            np.stack([e20, e12, v2], axis=1), np.stack([e01, e12, e20], axis=1)]
    return np.concatenate(out)
