"""Per-vertex skin regions of a head, from its geometry, materials and landmarks.

The natural look and the exports need more than one material index per vertex:

- material weights blended across the lip/skin and brow/skin borders (a few rounds of
  averaging over the mesh's edges, among the skin-like materials only), so a border is a
  smooth ramp rather than the zigzag of the triangles a per-vertex material draws;
- where skin is redder (cheeks, nose, ears), where it is shinier (the T-zone: forehead
  and nose), where a beard would darken it, and the wet margin of the lower lid.

Landmarks place the cheeks, nose, brow and jaw; a head without them still gets its
borders, ears and lid margins, which come from the geometry alone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix, diags

from faces_core.head.head import Head

BLENDED_MATERIALS: tuple[str, ...] = ("skin", "lip", "hair")
EYE_MATERIALS: tuple[str, ...] = ("sclera", "iris", "pupil")
BORDER_ROUNDS = 2            # averaging rounds across material borders


@dataclass(frozen=True)
class SkinRegions:
    """(N,) float32 arrays in [0, 1], one value per vertex."""

    weights: np.ndarray      # (N, M) material weights, rows summing to 1
    redness: np.ndarray      # cheeks, nose tip, ears
    tzone: np.ndarray        # forehead and nose: oilier, shinier skin
    beard: np.ndarray        # upper lip, chin, jaw
    wet: np.ndarray          # the lower lid's wet margin


def edge_matrix(head: Head) -> coo_matrix:
    """(N, N) 0/1 adjacency of the mesh's edges."""
    tri = np.asarray(head.triangles, dtype=np.int64).reshape(-1, 3)
    i = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2], tri[:, 1], tri[:, 2], tri[:, 0]])
    j = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0], tri[:, 0], tri[:, 1], tri[:, 2]])
    n = head.vertex_count
    m = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    m.data[:] = 1.0
    return m


def material_weights(head: Head, rounds: int = BORDER_ROUNDS) -> np.ndarray:
    """(N, M) float32: each vertex's share of every material. Skin, lip and hair (brow)
    vertices average with their skin-like neighbours `rounds` times; the others (eyes,
    teeth, mouth) keep their own material."""
    n, names = head.vertex_count, list(head.material_names)
    material = (np.zeros(n, dtype=np.int64) if head.vertex_material is None
                else np.asarray(head.vertex_material, dtype=np.int64))
    w = np.zeros((n, len(names)))
    w[np.arange(n), material] = 1.0
    blended = np.isin(np.asarray(names, dtype=object)[material], BLENDED_MATERIALS)
    if rounds <= 0 or not blended.any():
        return w.astype(np.float32)
    adj = edge_matrix(head)
    keep = diags(blended.astype(np.float64))
    adj = (keep @ adj @ keep).tocsr() + diags(np.ones(n))
    norm = diags(1.0 / np.asarray(adj.sum(axis=1)).ravel())
    step = norm @ adj
    for _ in range(rounds):
        w = np.where(blended[:, None], step @ w, w)
    return (w / w.sum(axis=1, keepdims=True)).astype(np.float32)


def _bump(pos: np.ndarray, center: np.ndarray, radius: float) -> np.ndarray:
    """Raised cosine: 1 at `center`, 0 from `radius` away."""
    d = np.linalg.norm(pos - center, axis=1) / radius
    return np.where(d < 1.0, 0.5 * (1.0 + np.cos(np.pi * np.minimum(d, 1.0))), 0.0)


def _smoothstep(a: float, b: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - a) / (b - a), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def eye_vertices(head: Head) -> np.ndarray:
    """(N,) bool: the eyeballs' vertices (sclera, iris, pupil)."""
    return head.materials_mask(EYE_MATERIALS)


def lid_margins(head: Head, reach: float = 0.012) -> tuple[np.ndarray, np.ndarray]:
    """(N,) float weights of the upper and lower lid margins: skin within `reach` of an
    eyeball, above or below that eye's centre."""
    pos = np.asarray(head.positions, dtype=np.float64)
    eye = eye_vertices(head)
    upper, lower = np.zeros(len(pos)), np.zeros(len(pos))
    if not eye.any():
        return upper, lower
    skin = head.material_mask("skin")
    from scipy.spatial import cKDTree

    cx = float(np.median(pos[:, 0]))
    for side in (pos[:, 0] < cx, pos[:, 0] >= cx):
        ball = pos[eye & side]
        if not len(ball):
            continue
        d, _ = cKDTree(ball).query(pos)
        near = np.clip(1.0 - d / reach, 0.0, 1.0) * (skin & side)
        centre_y = float(ball[:, 1].mean())
        upper = np.maximum(upper, near * (pos[:, 1] > centre_y))
        lower = np.maximum(lower, near * (pos[:, 1] <= centre_y))
    return upper, lower


BROW_SIDES = (("inner_brow_l", "outer_brow_l"), ("inner_brow_r", "outer_brow_r"))


def brow_band(head: Head, points: np.ndarray | None = None, grow: float = 1.0) -> np.ndarray:
    """(K,) bool: which `points` (default: the head's vertices) lie on the skin of a brow,
    found from the landmarks at each brow's inner and outer end: a band along the brow
    ridge between them (arched a little, highest two thirds out), about a centimetre tall
    at the inner end and half that at the tail (`grow` times that). All False without
    those landmarks."""
    pos = np.asarray(head.positions, dtype=np.float64)
    pts = pos if points is None else np.asarray(points, dtype=np.float64)
    band = np.zeros(len(pts), dtype=bool)
    for inner_name, outer_name in BROW_SIDES:
        if inner_name not in head.landmarks or outer_name not in head.landmarks:
            continue
        inner, outer = pos[head.landmarks[inner_name]], pos[head.landmarks[outer_name]]
        span = outer[:2] - inner[:2]
        length = float(np.linalg.norm(span))
        if length < 1e-9:
            continue
        t = ((pts[:, :2] - inner[:2]) @ span) / length ** 2            # 0 inner .. 1 outer
        centre = inner[1] + t * (outer[1] - inner[1]) + 0.1 * length * np.sin(np.pi * np.clip(t, 0, 1) ** 0.8)
        half = grow * 0.16 * length * (1.0 - 0.5 * np.clip(t, 0, 1))
        depth = min(float(inner[2]), float(outer[2])) - 0.25 * length
        reach = 0.08 * grow
        band |= (t > -reach) & (t < 1 + reach) & (np.abs(pts[:, 1] - centre) < half) & (pts[:, 2] > depth)
    return band


def brow_vertices(head: Head) -> np.ndarray:
    """(N,) bool: where brows grow. The head's brow (`hair`) material where it lies on the
    brows (the landmarks' band, when there are landmarks); else the band itself, so a head
    whose `hair` is something else (lids, lashes) or absent still gets brows."""
    skin = head.material_mask("skin")
    hair = head.material_mask("hair") if "hair" in head.material_names else np.zeros(head.vertex_count, bool)
    band = brow_band(head) & (skin | hair)
    if hair.any() and (not band.any() or (hair & band).sum() >= 0.5 * hair.sum()):
        return hair
    return band


def brow_is_material(head: Head) -> bool:
    """Whether the head's brows are its `hair` material (else the landmarks' band)."""
    return "hair" in head.material_names and bool((brow_vertices(head) == head.material_mask("hair")).all())


def skin_regions(head: Head) -> SkinRegions:
    """The head's regions (see the module docstring)."""
    pos = np.asarray(head.positions, dtype=np.float64)
    marks = {name: pos[index] for name, index in head.landmarks.items()}
    skin = head.material_mask("skin").astype(np.float64)
    extent = float(np.ptp(pos[:, 1])) or 1.0
    redness = np.zeros(len(pos))
    for name in ("cheek_l", "cheek_r"):
        if name in marks:
            redness = np.maximum(redness, 0.8 * _bump(pos, marks[name], 0.16 * extent))
    if "nose_tip" in marks:
        redness = np.maximum(redness, _bump(pos, marks["nose_tip"], 0.09 * extent))
    # Ears: the skin furthest out to either side, at the height of the face.
    cx = float(np.median(pos[:, 0]))
    half = np.abs(pos[:, 0] - cx) / max(float(np.abs(pos[:, 0] - cx).max()), 1e-9)
    ears = _smoothstep(0.82, 0.97, half)
    redness = np.maximum(redness, 0.9 * ears)
    tzone = np.zeros(len(pos))
    for name, radius in (("forehead_mid", 0.2), ("nose_tip", 0.1)):
        if name in marks:
            tzone = np.maximum(tzone, _bump(pos, marks[name], radius * extent))
    if "nose_tip" in marks and "forehead_mid" in marks:     # the bridge between them
        for t in np.linspace(0.2, 0.8, 4):
            tzone = np.maximum(tzone, _bump(pos, marks["nose_tip"] * (1 - t) + marks["forehead_mid"] * t,
                                            0.07 * extent))
    beard = np.zeros(len(pos))
    if "nose_tip" in marks and "chin" in marks:
        top = float(marks["nose_tip"][1]) - 0.04 * extent
        chin = marks["chin"]
        below_nose = _smoothstep(top, top - 0.05 * extent, pos[:, 1])
        above_neck = _smoothstep(float(chin[1]) - 0.12 * extent, float(chin[1]) - 0.03 * extent, pos[:, 1])
        if "jaw_angle_l" in marks and "jaw_angle_r" in marks:
            width = 0.5 * abs(float(marks["jaw_angle_l"][0] - marks["jaw_angle_r"][0])) + 0.02 * extent
        else:
            width = 0.3 * extent
        inside = _smoothstep(width, width - 0.05 * extent, np.abs(pos[:, 0] - cx))
        front = _smoothstep(float(np.median(pos[:, 2])) - 0.05 * extent, float(np.median(pos[:, 2])) + 0.05 * extent,
                            pos[:, 2])
        beard = below_nose * above_neck * inside * front
    _, lower = lid_margins(head, reach=0.005)
    f32 = np.float32
    return SkinRegions(weights=material_weights(head), redness=(redness * skin).astype(f32),
                       tzone=(tzone * skin).astype(f32), beard=(beard * skin).astype(f32),
                       wet=lower.astype(f32))


def blended_colors(head: Head, colors: dict[str, tuple[float, float, float]]) -> np.ndarray:
    """(N, 3) float32 colours: each material's colour weighted by the vertex's share of it
    (smooth across the lip and brow borders); `colors` maps material names to RGB."""
    weights = material_weights(head)
    skin = colors.get("skin", (0.8, 0.8, 0.8))
    table = np.array([colors.get(name, skin) for name in head.material_names], dtype=np.float64)
    return (weights @ table).astype(np.float32)
