"""Brows and lashes as strands grown on the head, moving with its skin.

Brow strands are rooted at random on the brow (the head's hair material), area-weighted,
and lie along the brow: up and out at its inner end, out and a little down at its outer
end, lifted off the skin and curving back to it. Lashes are rooted along the lid
margins (the skin nearest each eyeball, upper and lower), pointing away from the eye's
opening and forward, curling away from the eye.

Every strand is a few points, each stored in the frame of one skin triangle near its
root at rest (barycentric root, offsets along the triangle's edge, its in-plane normal
and its normal). Each frame the points are rebuilt from the deformed triangles (by the
shader, hair.vert; `Strands.points` does the same in numpy), so the strands ride on the
skin: the brows follow a brow raise, the lashes a blink. A strand's
width is real (a tenth of a millimetre); the shader draws it at least a pixel wide
and fades it by the share of the pixel it covers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from faces_core.head.head import Head
from faces_core.render.eye_surface import _frame, fit_sphere
from faces_core.render.lighting import look_settings
from faces_core.render.regions import brow_band, brow_is_material, brow_vertices, eye_vertices

POINTS = 5                     # points along a strand, root first
RIBBON_INDICES = 6 * (POINTS - 1)   # triangle corners of one strand's ribbon
BROW, LASH = 0.0, 1.0


@dataclass(frozen=True)
class Strands:
    """Strands tied to a head's triangles; `points(positions)` poses them."""

    triangles: np.ndarray      # (S, 3) int: the triangle each strand rides on
    bary: np.ndarray           # (S, 3) affine coordinates of the root in it
    offsets: np.ndarray        # (S, P, 3) points in the triangle's frame
    width: np.ndarray          # (S,) head units
    kind: np.ndarray           # (S,) BROW or LASH

    @property
    def count(self) -> int:
        return len(self.triangles)

    def subset(self, index: np.ndarray) -> Strands:
        """These strands, reordered or chosen by `index`."""
        return Strands(self.triangles[index], self.bary[index], self.offsets[index], self.width[index],
                       self.kind[index])

    def points(self, positions: np.ndarray) -> np.ndarray:
        """(S, P, 3) float32 strand points on a posed head."""
        p = np.asarray(positions, dtype=np.float32)
        a, b, c = (p[self.triangles[:, k]] for k in range(3))
        e1, e2, nrm = _frames(a, b, c)
        root = self.bary[:, 0:1] * a + self.bary[:, 1:2] * b + self.bary[:, 2:3] * c
        o = self.offsets
        return (root[:, None, :] + o[:, :, 0:1] * e1[:, None, :] + o[:, :, 1:2] * e2[:, None, :]
                + o[:, :, 2:3] * nrm[:, None, :]).astype(np.float32)


def _frames(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle: unit edge a->b, the in-plane perpendicular, the unit normal."""
    e1 = b - a
    e1 = e1 / np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-12)
    nrm = np.cross(b - a, c - a)
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    return e1, np.cross(nrm, e1), nrm


def _attach(head: Head, curves: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tie rest-pose strand curves (S, P, 3) to the nearest allowed triangle at each root."""
    pos = np.asarray(head.positions, dtype=np.float64)
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)[allowed]
    centroids = pos[tri].mean(axis=1)
    _, nearest = cKDTree(centroids).query(curves[:, 0])
    tris = tri[nearest]
    a, b, c = (pos[tris[:, k]] for k in range(3))
    e1, e2, nrm = _frames(a, b, c)
    # affine coordinates of the root projected on the triangle's plane
    root = curves[:, 0]
    v0, v1, v2 = b - a, c - a, root - a
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = np.where(np.abs(d00 * d11 - d01 * d01) < 1e-18, 1e-18, d00 * d11 - d01 * d01)
    w1 = (d11 * d20 - d01 * d21) / den
    w2 = (d00 * d21 - d01 * d20) / den
    bary = np.stack([1 - w1 - w2, w1, w2], axis=1)
    base = bary[:, 0:1] * a + bary[:, 1:2] * b + bary[:, 2:3] * c
    rel = curves - base[:, None, :]
    offsets = np.stack([(rel * e1[:, None]).sum(2), (rel * e2[:, None]).sum(2), (rel * nrm[:, None]).sum(2)], axis=2)
    return tris.astype(np.int32), bary.astype(np.float32), offsets.astype(np.float32)


def _attach_to_edges(head: Head, curves: np.ndarray, first: np.ndarray, second: np.ndarray,
                     share: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tie curves whose roots lie on the segment first->second (at `share` along it) to a
    skin triangle with both ends as corners, so the root stays on that edge however the
    triangle stretches; a segment that is no edge falls back to a triangle at `first`."""
    pos = np.asarray(head.positions, dtype=np.float64)
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    skin = head.material_mask("skin")
    by_edge: dict[tuple[int, int], int] = {}
    by_vertex: dict[int, int] = {}
    for f in np.flatnonzero(skin[tri].all(axis=1)):
        for k in range(3):
            i, j = int(tri[f, k]), int(tri[f, (k + 1) % 3])
            by_edge.setdefault((min(i, j), max(i, j)), f)
            by_vertex.setdefault(i, f)
    for f in range(len(tri)):            # a root on no skin triangle (a lid of its own material)
        for k in range(3):
            by_vertex.setdefault(int(tri[f, k]), f)
    tris = np.zeros((len(curves), 3), dtype=np.int64)
    bary = np.zeros((len(curves), 3))
    loose = [i for i in set(first.tolist()) if i not in by_vertex]
    if loose:                            # a root on no triangle at all: the nearest vertex that has one
        known = np.array(sorted(by_vertex))
        _, near = cKDTree(pos[known]).query(pos[loose])
        stand_in = dict(zip(loose, known[near].tolist()))
    for n, (i, j, u) in enumerate(zip(first.tolist(), second.tolist(), share.tolist())):
        f = by_edge.get((min(i, j), max(i, j)))
        if f is None:
            i = stand_in[i] if i in loose else i
            f, j, u = by_vertex[i], i, 0.0
        tris[n] = tri[f]
        corners = tri[f].tolist()
        bary[n, corners.index(i)] += 1.0 - u
        bary[n, corners.index(j)] += u
    a, b, c = (pos[tris[:, k]] for k in range(3))
    e1, e2, nrm = _frames(a, b, c)
    base = bary[:, 0:1] * a + bary[:, 1:2] * b + bary[:, 2:3] * c
    rel = curves - base[:, None, :]
    offsets = np.stack([(rel * e1[:, None]).sum(2), (rel * e2[:, None]).sum(2), (rel * nrm[:, None]).sum(2)], axis=2)
    return tris.astype(np.int32), bary.astype(np.float32), offsets.astype(np.float32)


def _curve(root: np.ndarray, out: np.ndarray, bend: np.ndarray, length: np.ndarray) -> np.ndarray:
    """(S, P, 3): from each root along `out`, bending towards `bend` as it goes."""
    s = np.linspace(0.0, 1.0, POINTS)[None, :, None]
    return root[:, None, :] + length[:, None, None] * (s * out[:, None, :] + 0.5 * s * s * bend[:, None, :])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def brow_strands(head: Head, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Rest curves (S, P, 3) on the brows (regions.brow_vertices: the brow material, or
    the brow ridge the landmarks find) and their triangle mask, or None without brows."""
    settings = look_settings()["hair"]
    pos = np.asarray(head.positions, dtype=np.float64)
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    if brow_is_material(head):
        hair = head.material_mask("hair")
        on_brow = hair[tri].sum(axis=1) >= 2
    else:
        # the landmarks' band: roots on the skin triangles it reaches, kept where they fall
        # inside it (the band's outline, not the triangles', however coarse the mesh)
        hair = brow_vertices(head)
        skin = head.material_mask("skin")
        on_brow = skin[tri].all(axis=1) & brow_band(head, pos, grow=2.0)[tri].any(axis=1)
    if not on_brow.any():
        return None
    a, b, c = (pos[tri[on_brow, k]] for k in range(3))
    cross = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cross, axis=1)
    count = int(round(float(settings["brow_density"]) * area.sum()))
    if count == 0:
        return None
    pick = rng.choice(len(area), size=count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    root = a[pick] + u[:, None] * (b[pick] - a[pick]) + v[:, None] * (c[pick] - a[pick])
    cx = float(np.median(pos[:, 0]))
    brow_x = np.abs(pos[hair, 0] - cx)
    if not brow_is_material(head):
        keep = brow_band(head, root)
        root, pick, count = root[keep], pick[keep], int(keep.sum())
        if count == 0:
            return None
        brow_x = np.abs(root[:, 0] - cx)
    nrm = _unit(cross[pick])
    nrm *= np.where(nrm[:, 2] < 0, -1.0, 1.0)[:, None]      # out of the face (+z)
    side = np.sign(root[:, 0] - cx)
    along = np.clip((np.abs(root[:, 0] - cx) - brow_x.min()) / max(float(np.ptp(brow_x)), 1e-9), 0, 1)
    lateral = np.c_[side, np.zeros(count), np.zeros(count)]
    up = np.tile([0.0, 1.0, 0.0], (count, 1))
    jitter = rng.normal(scale=0.18, size=(count, 3))
    out = lateral * (0.3 + 0.7 * along[:, None]) + up * (0.95 - 1.05 * along[:, None]) + jitter
    out -= (out * nrm).sum(1, keepdims=True) * nrm          # along the skin...
    out = _unit(_unit(out) + 0.35 * nrm)                    # ...lifted off it
    length = float(settings["brow_length"]) * (0.55 + 0.45 * rng.random(count)) * (1.0 - 0.35 * along)
    curves = _curve(root, out, -0.9 * nrm, length)
    return curves, on_brow


def lash_strands(head: Head, rng: np.random.Generator) -> tuple[np.ndarray, ...] | None:
    """Rest curves on the lid margins and, per lash, the margin vertices its root lies
    between and how far along; None without eyes."""
    settings = look_settings()["hair"]
    pos = np.asarray(head.positions, dtype=np.float64)
    eye = eye_vertices(head)
    skin = head.material_mask("skin")
    if not eye.any() or "pupil" not in head.material_names:
        return None
    pupil = head.material_mask("pupil")
    cx = float(np.median(pos[:, 0]))
    curves, firsts, seconds, shares = [], [], [], []
    for side in (pos[:, 0] < cx, pos[:, 0] >= cx):
        part = eye & side
        if part.sum() < 8 or not (pupil & side).any():
            continue
        centre = fit_sphere(pos[part])
        radius = float(np.linalg.norm(pos[part] - centre, axis=1).mean())
        frame = _frame(pos[pupil & side].mean(axis=0) - centre)
        rel = (pos - centre) @ frame.T
        dist = np.linalg.norm(rel, axis=1)
        near = skin & side & (dist < radius * 1.35) & (rel[:, 2] > 0)
        if near.sum() < 6:
            continue
        idx = np.flatnonzero(near)
        theta = np.arctan2(rel[idx, 1], rel[idx, 0])
        polar = np.arccos(np.clip(rel[idx, 2] / dist[idx], -1, 1))
        # the margin: in each direction about the axis, the lid skin nearest the axis
        bins = np.round((theta + np.pi) / (2 * np.pi) * 48).astype(int) % 48
        margin = []
        for k in range(48):
            inside = np.flatnonzero(bins == k)
            if len(inside):
                margin.append(idx[inside[np.argmin(polar[inside])]])
        margin = np.unique(margin)
        if len(margin) < 6:
            continue
        mtheta = np.arctan2(rel[margin, 1], rel[margin, 0])
        order = np.argsort(mtheta)
        margin, mtheta = margin[order], mtheta[order]
        for upper, count, length in ((True, int(settings["upper_lashes"]), float(settings["upper_lash_length"])),
                                     (False, int(settings["lower_lashes"]), float(settings["lower_lash_length"]))):
            # lashes span the lid between the corners, thinning towards them
            lo, hi = (0.12 * np.pi, 0.88 * np.pi) if upper else (-0.85 * np.pi, -0.2 * np.pi)
            t = np.sort(rng.uniform(lo, hi, count))
            # the margin vertices either side of each root, and how far from the first
            ring = np.r_[mtheta, mtheta[0] + 2 * np.pi]
            tt = np.where(t < mtheta[0], t + 2 * np.pi, t)
            k = np.clip(np.searchsorted(ring, tt) - 1, 0, len(mtheta) - 1)
            share = np.clip((tt - ring[k]) / np.maximum(ring[k + 1] - ring[k], 1e-9), 0.0, 1.0)
            i, j = margin[k], margin[(k + 1) % len(margin)]
            root = pos[i] * (1 - share[:, None]) + pos[j] * share[:, None]
            firsts.append(i)
            seconds.append(j)
            shares.append(share)
            radial = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=1)
            forward = np.tile([0.0, 0.0, 1.0], (count, 1))
            out_local = _unit(0.4 * radial + 0.9 * forward + rng.normal(scale=0.08, size=(count, 3)))
            bend_local = 0.7 * radial - 0.4 * forward
            middle = np.sin(np.clip((t - lo) / (hi - lo), 0, 1) * np.pi)
            lengths = length * (0.45 + 0.55 * middle) * (0.8 + 0.2 * rng.random(count))
            curves.append(_curve(root, out_local @ frame, bend_local @ frame, lengths))
    if not curves:
        return None
    return np.concatenate(curves), np.concatenate(firsts), np.concatenate(seconds), np.concatenate(shares)


def head_strands(head: Head, seed: int = 1) -> Strands | None:
    """The head's brows and lashes, or None when it has neither."""
    rng = np.random.default_rng(seed)
    settings = look_settings()["hair"]
    parts = []
    brows = brow_strands(head, rng)
    if brows is not None:
        parts.append((*_attach(head, brows[0], brows[1]), float(settings["brow_width"]), BROW))
    lashes = lash_strands(head, rng)
    if lashes is not None:
        parts.append((*_attach_to_edges(head, *lashes), float(settings["lash_width"]), LASH))
    if not parts:
        return None
    return Strands(
        triangles=np.concatenate([p[0] for p in parts]),
        bary=np.concatenate([p[1] for p in parts]),
        offsets=np.concatenate([p[2] for p in parts]),
        width=np.concatenate([np.full(len(p[0]), p[3], dtype=np.float32) for p in parts]),
        kind=np.concatenate([np.full(len(p[0]), p[4], dtype=np.float32) for p in parts]),
    )


def ribbon_indices(strands: int, stride: int = 1) -> np.ndarray:
    """Triangle indices of every strand drawn as a ribbon: two vertices per point. With
    `stride` 2 the ribbon joins every other point (root, middle, tip: POINTS - 1 must
    divide by it), half the triangles for a strand a few pixels long."""
    point = np.arange(0, POINTS, stride)
    a, b = point[:-1], point[1:]
    quad = np.stack([2 * a, 2 * a + 1, 2 * b, 2 * a + 1, 2 * b + 1, 2 * b], axis=1).reshape(-1)
    base = (np.arange(strands) * 2 * POINTS)[:, None]
    return (base + quad[None, :]).astype(np.int32).reshape(-1)


def along(points: np.ndarray) -> np.ndarray:
    """(S, P, 3) direction of each strand at each point (central differences)."""
    tangent = np.empty_like(points)
    tangent[:, 1:-1] = points[:, 2:] - points[:, :-2]
    tangent[:, 0] = points[:, 1] - points[:, 0]
    tangent[:, -1] = points[:, -1] - points[:, -2]
    return tangent


def ribbon_vertices(strands: Strands) -> np.ndarray:
    """(S * P * 2, 16) float32 per ribbon vertex, for the shader to pose the strands:
    the triangle's corners (as float bits of int32), the root's coordinates in it, the
    point's offset and the strand's tangent in the triangle's frame, then side, along,
    width and kind. Each point comes twice, the left and right edge of the ribbon."""
    s = strands.count
    data = np.zeros((s, POINTS, 2, 16), dtype=np.float32)
    data[..., 0:3] = strands.triangles.astype(np.int32).view(np.float32)[:, None, None, :]
    data[..., 3:6] = strands.bary[:, None, None, :]
    data[..., 6:9] = strands.offsets[:, :, None, :]
    data[..., 9:12] = along(strands.offsets)[:, :, None, :]
    data[..., 12] = np.array([-1.0, 1.0])[None, None, :]
    data[..., 13] = np.linspace(0.0, 1.0, POINTS)[None, :, None]
    data[..., 14] = strands.width[:, None, None]
    data[..., 15] = strands.kind[:, None, None]
    return data.reshape(-1, 16)


def flat_ribbons(strands: Strands, positions: np.ndarray, widen: float = 3.0) -> np.ndarray:
    """(S * P * 2, 3) float32 corners of every strand as a ribbon lying across the skin's
    normal (for exports, which have no viewer to face): `widen` times the strand's width,
    tapering to the tip. Triangles: `ribbon_indices`."""
    points = strands.points(positions).astype(np.float64)
    p = np.asarray(positions, dtype=np.float64)
    a, b, c = (p[strands.triangles[:, k]] for k in range(3))
    normal = _unit(np.cross(b - a, c - a))
    across = _unit(np.cross(along(points), normal[:, None, :]))
    half = 0.5 * widen * strands.width[:, None, None] * np.linspace(1.0, 0.35, POINTS)[None, :, None]
    corners = np.stack([points - across * half, points + across * half], axis=2)
    return corners.reshape(-1, 3).astype(np.float32)
