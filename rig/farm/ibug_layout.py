"""Placing the iBUG 68 facial landmarks and the two pupils on the built-in head, once: the
vertex indices and their positions go into faces_core/data/ibug70.toml, with the head's
named landmarks, which the importer carries them to other heads by
(faces_core.head.ibug) and datasets read. Run `python -m rig.farm.ibug_layout` to write
the file again after the built-in head changes.

The points follow the iBUG 300-W layout (0-16 jaw, 17-26 brows, 27-35 nose, 36-47 eyes,
48-67 lips) as seen in the image: point 0 is on the image's left, the subject's right
(negative x on this head). Each is found from the head's own named landmarks and vertex
groups: brow tops, lid margins and lip edges at evenly spaced x, the nose ridge at evenly
spaced heights, and the jaw as the face's outline in the front view at evenly spaced
angles round the eyes' level, no lower than the chin.
"""
from __future__ import annotations


import numpy as np

from faces_core.head.head import Head

DATA_FILE = "ibug70.toml"
WINDOW = 0.012          # head units either side of a target x or y
JAW_WINDOW_DEG = 4.0


def _near(P: np.ndarray, candidates: np.ndarray, axis: int, target: float, pick: str, by: int) -> int:
    """Among `candidates` within WINDOW of `target` along `axis`, the one with the largest
    (pick='max') or smallest coordinate `by`."""
    c = np.asarray(candidates)
    close = c[np.abs(P[c, axis] - target) < WINDOW]
    if len(close) == 0:
        close = c[np.argsort(np.abs(P[c, axis] - target))[:3]]
    values = P[close, by]
    return int(close[np.argmax(values) if pick == "max" else np.argmin(values)])


def ibug70(head: Head) -> list[int]:
    """Vertex indices of the 68 iBUG points and the right and left pupils, in order."""
    P = np.asarray(head.positions, dtype=np.float64)
    L = head.landmarks
    g = head.groups
    hair = np.flatnonzero(head.material_mask("hair"))
    lip = np.flatnonzero(head.material_mask("lip"))
    skin = np.flatnonzero(head.material_mask("skin"))
    out: list[int] = []

    # Jaw 0-16: the outline of the front of the face, from the subject's right at eye level
    # round the chin to the left.
    eye_y = P[[L["eye_outer_r"], L["eye_outer_l"]], 1].mean()
    excluded = set()
    for name in ("ear_l", "ear_r", "neck_upper", "neck_lower"):
        excluded |= set(g.get(name, np.zeros(0, dtype=int)).tolist())
    chin_y = P[L["chin"], 1]
    front = np.array([v for v in skin if P[v, 2] > 0.0 and P[v, 1] >= chin_y and v not in excluded])
    rel = P[front, :2] - (0.0, eye_y)
    angle = np.degrees(np.arctan2(rel[:, 1], rel[:, 0])) % 360.0
    radius = np.hypot(rel[:, 0], rel[:, 1])
    for i in range(17):
        if i == 8:
            out.append(int(L["chin"]))
            continue
        theta = 180.0 + i * 180.0 / 16.0
        close = np.abs((angle - theta + 180.0) % 360.0 - 180.0) < JAW_WINDOW_DEG
        out.append(int(front[close][np.argmax(radius[close])]))

    # Brows 17-21 (right, outer to inner) and 22-26 (left, inner to outer): their top edge.
    for side, order in (("r", ("outer", "inner")), ("l", ("inner", "outer"))):
        brow = g[f"brow_{side}"]
        a, b = P[L[f"{order[0]}_brow_{side}"], 0], P[L[f"{order[1]}_brow_{side}"], 0]
        out += [_near(P, brow, 0, a + (b - a) * t, "max", 1) for t in np.linspace(0.0, 1.0, 5)]

    # Nose 27-30: the ridge from between the eyes to the tip; 31-35 the base, right to left.
    midline = np.array([v for v in skin if abs(P[v, 0]) < 0.004 and P[v, 2] > 0.2])
    top, tip = P[L["eye_inner_r"], 1], P[L["nose_tip"], 1]
    out += [_near(P, midline, 1, top + (tip - top) * t, "max", 2) for t in (0.0, 1 / 3, 2 / 3)]
    out.append(int(L["nose_tip"]))
    base = np.intersect1d(g["nose_lower"], skin)
    half = 0.75 * np.abs(P[base, 0]).max()
    out += [_near(P, base, 0, x, "min", 1) for x in np.linspace(-half, half, 5)]

    # Eyes 36-41 (right: outer corner, upper lid, inner corner, lower lid) and 42-47 (left).
    for side, first, second in (("r", "outer", "inner"), ("l", "inner", "outer")):
        a, b = P[L[f"eye_{first}_{side}"], 0], P[L[f"eye_{second}_{side}"], 0]
        upper = np.intersect1d(g[f"lid_upper_{side}"], hair)
        lower = g[f"lid_lower_{side}"]
        lower = lower[P[lower, 2] > P[g[f"lid_lower_{side}"], 2].mean()]
        out.append(int(L[f"eye_{first}_{side}"]))
        out += [_near(P, upper, 0, a + (b - a) * t, "min", 1) for t in (1 / 3, 2 / 3)]
        out.append(int(L[f"eye_{second}_{side}"]))
        out += [_near(P, lower, 0, a + (b - a) * t, "max", 1) for t in (2 / 3, 1 / 3)]

    # Lips 48-59 (outer: right corner, upper edge, left corner, lower edge) and 60-67 (inner).
    right, left = int(L["mouth_corner_r"]), int(L["mouth_corner_l"])
    c = P[left, 0]
    upper, lower = np.intersect1d(g["lip_upper"], lip), np.intersect1d(g["lip_lower"], lip)
    out.append(right)
    out += [_near(P, upper, 0, x, "max", 1) for x in (-2 / 3 * c, -1 / 3 * c, 0.0, 1 / 3 * c, 2 / 3 * c)]
    out.append(left)
    out += [_near(P, lower, 0, x, "min", 1) for x in (2 / 3 * c, 1 / 3 * c, 0.0, -1 / 3 * c, -2 / 3 * c)]
    out.append(right)
    out += [_near(P, upper, 0, x, "min", 1) for x in (-0.5 * c, 0.0, 0.5 * c)]
    out.append(left)
    out += [_near(P, lower, 0, x, "max", 1) for x in (0.5 * c, 0.0, -0.5 * c)]

    out += [int(L["pupil_r"]), int(L["pupil_l"])]
    if len(out) != 70:
        raise AssertionError(f"expected 70 points, placed {len(out)}")
    return out


def data_text(head: Head, vertices: list[int]) -> str:
    """The data file: the points' vertices on `head`, their positions, and the head's
    named landmarks' positions (what another head is aligned to it by)."""
    P = np.asarray(head.positions, dtype=np.float64)

    def xyz(v: int) -> str:
        return "[" + ", ".join(f"{c:.6f}" for c in P[v]) + "]"

    lines = ["# The iBUG 300-W 68 facial landmarks and the two pupils (68 right, 69 left) on the",
             "# built-in head, as its vertex indices and their positions, point 0 first; written by",
             "# `python -m rig.farm.ibug_layout` (see there how each point is placed). Heads with",
             "# the built-in head's vertices (conformed or rigged copies) carry them as they are;",
             "# the importer carries them to its heads through [named] (faces_core.head.ibug).",
             f"vertex_count = {head.vertex_count}",
             "vertices = ["]
    for i in range(0, len(vertices), 10):
        lines.append("    " + ", ".join(str(v) for v in vertices[i:i + 10]) + ",")
    lines.append("]")
    lines.append("points = [")
    lines += [f"    {xyz(v)}," for v in vertices]
    lines.append("]")
    lines.append("")
    lines.append("[named]")
    lines += [f"{name} = {xyz(v)}" for name, v in sorted(head.landmarks.items())]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    from faces_core.data import DATA_DIR
    from faces_core.head.load import load_head

    head = load_head()
    path = DATA_DIR / DATA_FILE
    path.write_text(data_text(head, ibug70(head)), encoding="utf-8")
    print(f"wrote {path}")
