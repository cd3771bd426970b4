"""The iBUG 300-W 68 facial landmarks and the two pupils on every head the importer makes.

They are placed once on the built-in head (rig.farm.ibug_layout writes
faces_core/data/ibug70.toml: each point's vertex there, its position, and the built-in
head's named landmarks). The importer carries them to its head through the landmarks it
shares with the built-in head (eye corners, lid and lip midpoints, brows, nose tip, chin,
jaw angles ...): a thin-plate warp through those takes each point to where it falls on the
new face, and the point is the new head's nearest vertex of the same feature (a brow point
on its brow, a lid point on its lid, a lip point on the red of its lip, a nose point on its
skin). The jaw's points are the new face's own outline, found as on the built-in head.
A point that is one of the named landmarks (an eye or mouth corner, the nose tip, the
chin, a pupil) is that landmark. The 70 vertices, in iBUG order (point 0 on the
image's left, the subject's right; 68 the right pupil, 69 the left), are the head's
group `landmarks.ibug70`, so they are written and read with it.
"""
from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources

import numpy as np

from faces_core.head.head import Head

GROUP = "landmarks.ibug70"
DATA_FILE = "ibug70.toml"
COUNT = 70
JAW_WINDOW_DEG = 4.0    # the jaw's points: the outline's furthest vertex within this of each angle
SMOOTHING = 1e-4        # the warp's: near-coincident landmarks do not throw it far


def feature(index: int) -> str:
    """The head feature iBUG point `index` lies on: 'skin', 'brow_r', 'lid_upper_l',
    'lip_upper', 'pupil_r' ... (the subject's right is point 0's side)."""
    if index <= 16 or 27 <= index <= 35:
        return "skin"
    if index <= 26:
        return "brow_r" if index <= 21 else "brow_l"
    if index <= 47:
        side = "r" if index <= 41 else "l"
        k = (index - 36) % 6               # 0 and 3 the corners, 1-2 the upper lid, 4-5 the lower
        return "skin" if k in (0, 3) else f"lid_{'upper' if k in (1, 2) else 'lower'}_{side}"
    if index <= 67:
        upper = 49 <= index <= 53 or 61 <= index <= 63
        return "lip_upper" if upper else "lip_lower" if index not in (48, 54, 60, 64) else "lips"
    return "pupil_r" if index == 68 else "pupil_l"


@cache
def layout() -> dict:
    """The data file: vertex_count, vertices, points (70 positions) and [named] positions."""
    return tomllib.loads(resources.files("faces_core.data").joinpath(DATA_FILE).read_text("utf-8"))


def _candidates(head: Head, name: str) -> np.ndarray:
    """The vertices of `head` a point on feature `name` may be carried to."""
    n = head.vertex_count
    skin = head.material_mask("skin")
    if "skin" in head.groups:
        in_skin = np.zeros(n, dtype=bool)
        in_skin[head.groups["skin"]] = True
        skin &= in_skin
    if name.startswith("pupil"):
        chosen = np.zeros(n, dtype=bool)
        chosen[head.groups.get(name, np.zeros(0, dtype=np.int64))] = True
    elif name.startswith(("brow", "lid", "lip")):
        chosen = np.zeros(n, dtype=bool)
        chosen[head.groups.get(name, np.zeros(0, dtype=np.int64))] = True
        chosen &= head.material_mask("lip") if name.startswith("lip") else skin
        if name.startswith("lip") and "mouth" in head.material_names:
            # not on the lip's inner rim, where its triangles turn into the mouth
            tris = np.asarray(head.triangles, dtype=np.int64)
            rim = tris[head.material_mask("mouth")[tris].any(axis=1)].ravel()
            chosen[rim] = False
    else:
        chosen = skin
    return np.flatnonzero(chosen if chosen.any() else skin)


def jaw_outline(head: Head) -> np.ndarray:
    """(17,) the jaw's points 0-16 on `head`, as the built-in head's were placed: the
    outline of the front of the face seen from the front, at evenly spaced angles round
    the eyes' level from the subject's right to the left, no lower than the chin (point
    8). The front is the skin before the jaw angles, so the ears and neck stay out."""
    P = np.asarray(head.positions, dtype=np.float64)
    L = head.landmarks
    eye_y = P[[L["eye_outer_r"], L["eye_outer_l"]], 1].mean()
    front_z = P[[L["jaw_angle_l"], L["jaw_angle_r"]], 2].min()
    skin = _candidates(head, "skin")
    for name in ("neck_upper", "neck_lower"):
        skin = np.setdiff1d(skin, head.groups.get(name, np.zeros(0, dtype=np.int64)))
    front = skin[(P[skin, 2] >= front_z) & (P[skin, 1] >= P[L["chin"], 1])]
    rel = P[front, :2] - (0.0, eye_y)
    angle = np.degrees(np.arctan2(rel[:, 1], rel[:, 0])) % 360.0
    out = np.empty(17, dtype=np.int32)
    for i in range(17):
        if i == 8:
            out[i] = L["chin"]
            continue
        off = np.abs((angle - (180.0 + i * 180.0 / 16.0) + 180.0) % 360.0 - 180.0)
        close = off < JAW_WINDOW_DEG
        pool = front[close] if close.any() else front[np.argsort(off)[:3]]
        out[i] = pool[int(np.argmax(np.hypot(*(P[pool, :2] - (0.0, eye_y)).T)))]
    return out


def carry_ibug(head: Head) -> np.ndarray:
    """(70,) int32: the vertices of `head` that are the iBUG 68 and the pupils."""
    from scipy.interpolate import RBFInterpolator

    data = layout()
    named = {k: np.asarray(v, dtype=np.float64) for k, v in data["named"].items()}
    shared, seen = [], set()
    for k in sorted(named):                 # one control per place (the built-in head's inner lips meet)
        key = tuple(np.round(named[k], 5))
        if k in head.landmarks and key not in seen:
            shared.append(k)
            seen.add(key)
    P = np.asarray(head.positions, dtype=np.float64)
    source = np.array([named[k] for k in shared])
    target = P[[head.landmarks[k] for k in shared]]
    warp = RBFInterpolator(source, target, kernel="thin_plate_spline", degree=1, smoothing=SMOOTHING)
    points = warp(np.asarray(data["points"], dtype=np.float64))
    same = {tuple(np.round(v, 6)): k for k, v in named.items()}
    out = np.empty(COUNT, dtype=np.int32)
    out[:17] = jaw_outline(head)
    for i in range(17, COUNT):
        name = same.get(tuple(np.round(np.asarray(data["points"][i], dtype=np.float64), 6)))
        if name is not None and name in head.landmarks:
            out[i] = head.landmarks[name]
            continue
        pool = _candidates(head, feature(i))
        out[i] = pool[int(np.argmin(np.linalg.norm(P[pool] - points[i], axis=1)))]
    return out
