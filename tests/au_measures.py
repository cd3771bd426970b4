"""Landmark displacements of single action units, in millimetres, on any rigged head.

1 head unit = 250 mm (the engine's own conversion). Points that are not landmarks (the
nose wings, the nasion) are found on the skin from the landmarks, so the measures work on
the default head, a refined one and an imported one alike.
"""
from __future__ import annotations

import numpy as np

MM = 250.0  # millimetres per head unit


def front_skin_point(head, x: float, y: float, window: float = 0.012) -> int:
    """The skin vertex seen from the front nearest (x, y): the most forward one near it."""
    p = np.asarray(head.positions, dtype=np.float64)
    skin = np.asarray(head.groups["skin"], dtype=np.int64)
    for w in (window, 2 * window, 4 * window):
        near = skin[(np.abs(p[skin, 0] - x) < w) & (np.abs(p[skin, 1] - y) < w)]
        if len(near):
            return int(near[np.argmax(p[near, 2])])
    raise ValueError(f"no skin near ({x}, {y})")


def points(head) -> dict[str, int]:
    """Landmarks plus the nose wings and the nasion, as vertex indices."""
    lm = dict(head.landmarks)
    p = np.asarray(head.positions, dtype=np.float64)
    tip = p[lm["nose_tip"]]
    inner = p[lm["eye_inner_l"]]
    # the alae: beside the nose tip, a little above it, about 0.85 of the inner canthus' x
    for side, sign in (("l", 1.0), ("r", -1.0)):
        lm[f"ala_{side}"] = front_skin_point(head, sign * 0.85 * inner[0], tip[1] + 0.004)
    lm["nasion"] = front_skin_point(head, 0.0, inner[1] + 0.01)
    # the malar skin the cheek raiser lifts: below the lower lid by 3/4 of the eye's width
    for side in ("l", "r"):
        lid, cheek = p[lm[f"lower_lid_mid_{side}"]], p[lm[f"cheek_{side}"]]
        width = np.linalg.norm(p[lm[f"eye_outer_{side}"]] - p[lm[f"eye_inner_{side}"]])
        lm[f"malar_{side}"] = front_skin_point(head, cheek[0], lid[1] - 0.75 * width)
    return lm


def mm_per_unit(head, reference=None) -> float:
    """250 mm a head unit on the default head; another head (an import fills the box)
    is measured at the reference head's size, by the distance between its eyes."""
    if reference is None:
        return MM

    def span(h) -> float:
        p = np.asarray(h.positions, dtype=np.float64)
        return float(np.linalg.norm(p[h.landmarks["pupil_l"]] - p[h.landmarks["pupil_r"]]))
    return MM * span(reference) / span(head)


class _Movement:
    """One evaluation against the rest face, in millimetres."""

    def __init__(self, engine, values: dict, scale: float = MM):
        self.head = engine.head
        self.scale = scale
        self.lm = points(engine.head)
        self.rest = np.asarray(engine.head.positions, dtype=np.float64)
        self.frame = engine.evaluate(values)
        self.pos = np.asarray(self.frame.positions, dtype=np.float64)

    def d(self, name: str) -> np.ndarray:
        i = self.lm[name]
        return (self.pos[i] - self.rest[i]) * self.scale

    def distance_change(self, a: str, b: str) -> float:
        i, j = self.lm[a], self.lm[b]
        now, rest = np.linalg.norm(self.pos[i] - self.pos[j]), np.linalg.norm(self.rest[i] - self.rest[j])
        return float(now - rest) * self.scale


def measures(engine, scale: float = MM) -> dict[str, dict[str, float]]:
    """The figures the magnitude floors speak of, per action unit at intensity 1.0."""
    out: dict[str, dict[str, float]] = {}

    def Movement(engine, values):  # noqa: N802 - the class, at this head's scale
        return _Movement(engine, values, scale)
    m = Movement(engine, {"AU1": 1.0})
    out["AU1"] = {"inner_brow_up": min(m.d("inner_brow_l")[1], m.d("inner_brow_r")[1])}
    m = Movement(engine, {"AU2": 1.0})
    out["AU2"] = {"outer_brow_up": min(m.d("outer_brow_l")[1], m.d("outer_brow_r")[1])}
    m = Movement(engine, {"AU4": 1.0})
    out["AU4"] = {"inner_brow_down": -max(m.d("inner_brow_l")[1], m.d("inner_brow_r")[1]),
                  "inner_brow_in": min(-m.d("inner_brow_l")[0], m.d("inner_brow_r")[0])}
    m = Movement(engine, {"AU6": 1.0})
    out["AU6"] = {"cheek_up": min(m.d("malar_l")[1], m.d("malar_r")[1]),
                  "lower_lid_up": min(m.d("lower_lid_mid_l")[1], m.d("lower_lid_mid_r")[1]),
                  "lid_to_cheek_shortens": -m.distance_change("lower_lid_mid_l", "malar_l")}
    m = Movement(engine, {"AU9": 1.0})
    out["AU9"] = {"ala_up": min(m.d("ala_l")[1], m.d("ala_r")[1]),
                  "upper_lip_up": m.d("upper_lip_mid")[1],
                  "nose_shortens": -m.distance_change("nasion", "nose_tip")}
    m = Movement(engine, {"AU10": 1.0})
    out["AU10"] = {"upper_lip_up": m.d("upper_lip_mid")[1], "upper_lip_inner_up": m.d("upper_lip_inner")[1]}
    m = Movement(engine, {"AU12": 1.0})
    corner = m.d("mouth_corner_l")
    out["AU12"] = {"corner_moves": float(np.linalg.norm(corner)), "corner_up": corner[1], "corner_out": corner[0]}
    m = Movement(engine, {"AU15": 1.0})
    out["AU15"] = {"corner_down": -max(m.d("mouth_corner_l")[1], m.d("mouth_corner_r")[1])}
    m = Movement(engine, {"AU20": 1.0})
    out["AU20"] = {"corner_out": min(m.d("mouth_corner_l")[0], -m.d("mouth_corner_r")[0])}
    for jaw in ("AU26", "AU27"):
        m = Movement(engine, {jaw: 1.0})
        out[jaw] = {"lower_lip_moves": float(np.linalg.norm(m.d("lower_lip_mid")))}
    return out


# The floors at intensity 1.0 (mm): what a real face does at its maximum, at the least.
FLOORS = {
    ("AU1", "inner_brow_up"): 8.0,
    ("AU2", "outer_brow_up"): 8.0,
    ("AU4", "inner_brow_down"): 5.0,
    ("AU4", "inner_brow_in"): 3.0,
    ("AU6", "cheek_up"): 4.0,
    ("AU6", "lid_to_cheek_shortens"): 1.0,
    ("AU9", "ala_up"): 3.0,
    ("AU9", "upper_lip_up"): 3.0,
    ("AU9", "nose_shortens"): 0.5,
    ("AU10", "upper_lip_up"): 3.0,
    ("AU12", "corner_moves"): 10.0,
    ("AU15", "corner_down"): 5.0,
    ("AU20", "corner_out"): 5.0,
}
