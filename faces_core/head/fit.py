"""A whole rigged head fitted to digitised points [SPEC 11, thesis 3.3.3].

Digitising photographs (faces_core.head.photographs) gives the points of the mesh drawn on
the subject; they are numbered as `digitising_points` in faces_core/data/head_fit.toml
names them, so each is a landmark every head carries. Fitting a head to them:

1. a similarity (scale, rotation, translation; Procrustes) takes the head's landmarks onto
   the points, so the head as a whole has the subject's size and place;
2. a thin-plate spline (scipy's RBFInterpolator, smoothed for click noise) carries the
   rest of the way, from each aligned landmark to its point; its displacement fades out
   with the distance from the nearest point, so away from the face (the crown, the back
   of the head, the neck) the head keeps its skull's proportions under the similarity;
3. every part moves with that warp: skin, lids, brows, teeth, tongue, the skull mesh and
   the jaw and neck pivots. The eyeballs move as rigid spheres: each is scaled and turned
   by the similarity and placed so its pupil lands where the warp puts it. Vertex groups,
   weights and landmarks are by vertex and stay as they are;
4. the rig is made again for the new shape: the muscles placed from the fitted landmarks
   (faces_core.head.rigging, with their zones and the jaw and neck weights), or with
   muscles="carry" the head's own muscles moved by the warp (ends warped, lengths scaled
   by the similarity); then their strengths (and the jaw's turn) calibrated to the
   project's action-unit magnitudes (faces_core.head.magnitudes), or as far as the head's
   own went where that is further, so every action unit moves as far as it should.
   Placing is the default: a face much unlike the head's own leaves carried muscles'
   reaches out of proportion with the features they pull.

    from faces_core.head.fit import fit_head, read_digitised_points
    points = read_digitised_points("subject.pts")
    fitted = fit_head(load_head("realistic"), points)
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import RBFInterpolator

from faces_base.errors import FileFormatError, UserError
from faces_base.textfile import read_toml_file
from faces_core.data import DATA_DIR
from faces_core.head.files import read_head
from faces_core.head.head import Head, Muscle
from faces_core.head.photographs import View
from faces_core.head.magnitudes import calibrate_magnitudes, measure_magnitudes
from faces_core.head.rigging import check_rigable, rig_head, smoothstep

SETTINGS_FILE = DATA_DIR / "head_fit.toml"
#: muscle parameters that are lengths (scaled with the head) and directions (turned with it)
LENGTHS = ("rs", "rf", "width", "depth", "lx", "ly")
DIRECTIONS = ("lateral",)
#: head units within which a point is on the midline (as faces_core.head.photographs places them)
MIDLINE = 1e-3
#: how the fitted head gets its muscles (see the module docstring)
MUSCLE_MODES = ("place", "carry")
#: lid vertices within this many eyeball radii of the eye's centre are kept clear of it
LID_REACH = 1.5


@cache
def fit_settings() -> dict[str, Any]:
    """faces_core/data/head_fit.toml, read once."""
    return read_toml_file(SETTINGS_FILE, "head fit settings")[1]


def digitising_points() -> list[str]:
    """The landmark names of the drawn mesh's points, in their numbering order (the half face)."""
    return list(fit_settings()["digitising_points"])


def _mirror(name: str) -> str:
    return name[:-2] + "_r" if name.endswith("_l") else name


def point_names() -> list[str]:
    """Every landmark the fit matches: the digitised half face, then the right side's mirrors."""
    half = digitising_points()
    return half + [_mirror(n) for n in half if n.endswith("_l")]


def read_digitised_points(path: str | Path) -> dict[str, np.ndarray]:
    """Landmark name -> digitised point, from a head file of digitised points (the .pts
    `faces digitise merge` writes: the half face in number order first)."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"digitised points file not found: {path}")
    positions = read_head(path).positions.astype(np.float64)
    half = digitising_points()
    if len(positions) < len(half):
        raise FileFormatError(path, None, f"expected at least {len(half)} digitised points "
                              f"({', '.join(half)}), found {len(positions)}")
    off = [k for k in range(len(half)) if abs(positions[k, 0]) > MIDLINE]
    tail = positions[len(half):]
    if len(tail) and (len(tail) != len(off)
                      or not np.allclose(tail, positions[off] * [-1.0, 1.0, 1.0], atol=MIDLINE)):
        raise FileFormatError(path, None, f"expected the half face's {len(half)} points, then nothing or "
                              f"the mirror images of those off the midline (as 'faces digitise merge' "
                              f"writes them); found {len(positions)} points that are not")
    points = {name: positions[k] for k, name in enumerate(half)}
    for name in half:
        if name.endswith("_l"):
            points[_mirror(name)] = positions[half.index(name)] * np.array([-1.0, 1.0, 1.0])
    return points


def head_points(head: Head) -> dict[str, np.ndarray]:
    """The head's own places of the digitising points (its landmarks)."""
    missing = [n for n in point_names() if n not in head.landmarks]
    if missing:
        raise UserError(f"head {head.name!r} lacks the landmarks the fit matches: {', '.join(missing)}")
    p = np.asarray(head.positions, dtype=np.float64)
    return {n: p[head.landmarks[n]] for n in point_names()}


@dataclass
class Similarity:
    """x -> scale * rotation @ x + translation."""

    scale: float
    rotation: np.ndarray
    translation: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.scale * np.asarray(x, dtype=np.float64) @ self.rotation.T + self.translation


def procrustes(source: np.ndarray, target: np.ndarray) -> Similarity:
    """The similarity taking `source` points nearest `target` in least squares (Umeyama)."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    a, b = source - mu_s, target - mu_t
    u, sigma, vt = np.linalg.svd(b.T @ a / len(a))
    d = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        d[2] = -1.0  # a rotation, never a reflection
    rotation = u @ np.diag(d) @ vt
    variance = float((a ** 2).sum() / len(a))
    scale = float((sigma * d).sum() / variance)
    return Similarity(scale, rotation, mu_t - scale * rotation @ mu_s)


class Warp:
    """The similarity plus a thin-plate spline that fades out away from the points."""

    def __init__(self, source: np.ndarray, target: np.ndarray, *, smoothing: float,
                 inner: float, outer: float, held: np.ndarray | None = None):
        self.similarity = procrustes(source, target)
        self.anchors = self.similarity(source)
        # places on the skull far from every point (the crown, the back, the neck) that
        # the spline must leave where the similarity puts them
        fixed = self.similarity(held) if held is not None and len(held) else np.zeros((0, 3))
        self.spline = RBFInterpolator(np.r_[self.anchors, fixed],
                                      np.r_[target - self.anchors, np.zeros_like(fixed)],
                                      kernel="thin_plate_spline", smoothing=smoothing)
        self.inner, self.outer = inner, outer

    def fade(self, aligned: np.ndarray) -> np.ndarray:
        """1 near the points, 0 beyond `outer` from the nearest, smooth between."""
        d = np.min(np.linalg.norm(aligned[:, None, :] - self.anchors[None, :, :], axis=2), axis=1)
        return 1.0 - smoothstep(np.clip((d - self.inner) / (self.outer - self.inner), 0.0, 1.0))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if len(x) == 0:
            return x.copy()
        aligned = self.similarity(x)
        return aligned + self.fade(aligned)[:, None] * self.spline(aligned)


@dataclass
class FitReport:
    """How closely the fitted head's points land on the digitised ones, in head units."""

    #: landmark -> distance in 3D from the digitised point
    residuals: dict[str, float]
    #: the largest miss seen from the front (x, y) and from the side (z, y)
    front: float
    side: float
    scale: float

    def lines(self, mm_per_unit: float = 250.0) -> list[str]:
        worst = max(self.residuals, key=self.residuals.get)
        return [f"similarity scale {self.scale:.3f}",
                f"largest miss: front view {self.front * mm_per_unit:.2f} mm, side view "
                f"{self.side * mm_per_unit:.2f} mm (in 3D {self.residuals[worst] * mm_per_unit:.2f} mm "
                f"at {worst})"]


def _rigid_eyes(head: Head, out: Head, warp: Warp) -> None:
    """Each eyeball scaled and turned by the similarity, its pupil where the warp puts it."""
    s, rotation = warp.similarity.scale, warp.similarity.rotation
    p = np.asarray(head.positions, dtype=np.float64)
    for side in ("l", "r"):
        ball = head.groups.get(f"eyeball_{side}")
        if ball is None or len(ball) == 0:
            continue
        pupil = p[head.landmarks[f"pupil_{side}"]] if f"pupil_{side}" in head.landmarks else p[ball].mean(axis=0)
        moved = warp(pupil)[0]
        out.positions[ball] = (moved + s * (p[ball] - pupil) @ rotation.T).astype(np.float32)
        centre = head.anchors.get(f"eye_center_{side}")
        if centre is None:
            continue
        out.anchors[f"eye_center_{side}"] = moved + s * rotation @ (np.asarray(centre) - pupil)
        _lids_clear(head, out, side, np.asarray(centre, dtype=np.float64), s)


def _lids_clear(head: Head, out: Head, side: str, centre: np.ndarray, scale: float) -> None:
    """Lid vertices no nearer the (rigid) eyeball's centre than they were, scaled: the warp
    bends the lids a little and must not push them into the eye (the landmarks, digitised,
    stay put)."""
    lids = np.concatenate([head.groups.get(f"{g}_{side}", np.zeros(0, np.int64)) for g in ("lid_upper", "lid_lower")])
    if len(lids) == 0:
        return
    ball = head.groups[f"eyeball_{side}"]
    radius = float(np.linalg.norm(head.positions[ball] - centre, axis=1).max())
    before = np.linalg.norm(head.positions[lids] - centre, axis=1)
    # the digitised lid points stay where they were fitted
    near = (before < LID_REACH * radius) & ~np.isin(lids, list(head.landmarks.values()))
    lids, before = lids[near], before[near]
    new_centre = out.anchors[f"eye_center_{side}"]
    offset = out.positions[lids].astype(np.float64) - new_centre
    after = np.linalg.norm(offset, axis=1)
    wanted = np.maximum(after, scale * before)
    out.positions[lids] = (new_centre + offset * (wanted / np.maximum(after, 1e-12))[:, None]).astype(np.float32)


def _muscle(m: Muscle, warp: Warp) -> Muscle:
    s, rotation = warp.similarity.scale, warp.similarity.rotation
    origin = warp(m.origin)[0]
    if m.kind == "sphincter":  # the insertion marks the plane's normal: origin + unit normal
        insertion = origin + rotation @ (np.asarray(m.insertion) - np.asarray(m.origin))
    else:
        insertion = warp(m.insertion)[0]
    params: dict[str, Any] = dict(m.params)
    for key in LENGTHS:
        if key in params:
            params[key] = float(params[key]) * s
    for key in DIRECTIONS:
        if key in params:
            params[key] = tuple(float(v) for v in rotation @ np.asarray(params[key], dtype=np.float64))
    if "axis" in params:
        params["axis"] = tuple(float(v) for v in s * rotation @ np.asarray(params["axis"], dtype=np.float64))
    return Muscle(m.name, m.kind, origin, insertion, params, m.group, m.side)


def held_places(head: Head, points: np.ndarray, beyond: float, spacing: float) -> np.ndarray:
    """Skin vertices farther than `beyond` from every point, one per cube of side `spacing`:
    where the skull's proportions hold the warp."""
    p = np.asarray(head.positions, dtype=np.float64)[head.groups.get("skin", np.arange(head.vertex_count))]
    if len(p) == 0:
        return np.zeros((0, 3))
    far = np.min(np.linalg.norm(p[:, None, :] - points[None, :, :], axis=2), axis=1) > beyond
    p = p[far]
    _, first = np.unique(np.floor(p / spacing).astype(np.int64), axis=0, return_index=True)
    return p[np.sort(first)]


def fit_head(head: Head, points: dict[str, np.ndarray], *, name: str | None = None,
             muscles: str = "place", settings: dict[str, Any] | None = None) -> Head:
    """A copy of `head` warped onto the digitised points (see the module docstring)."""
    return fit_head_with_report(head, points, name=name, muscles=muscles, settings=settings)[0]


def fit_head_with_report(head: Head, points: dict[str, np.ndarray], *, name: str | None = None,
                         muscles: str = "place", settings: dict[str, Any] | None = None
                         ) -> tuple[Head, FitReport]:
    """The fitted head and how closely its landmarks land on the points."""
    if muscles not in MUSCLE_MODES:
        raise UserError(f"unknown muscles {muscles!r}; expected {' or '.join(MUSCLE_MODES)}")
    cfg = (settings or fit_settings())["warp"]
    point_anchors = (settings or fit_settings())["point_anchors"]
    own = head_points(head)
    names = [n for n in point_names() if n in points]
    if len(names) < 4:
        raise UserError(f"fitting a head needs at least 4 digitised points, found {len(names)}")
    source = np.array([own[n] for n in names])
    target = np.array([points[n] for n in names], dtype=np.float64)
    if not np.all(np.isfinite(target)):
        raise UserError("a digitised point is not a finite number")
    span = float(np.linalg.norm(own["pupil_l"] - own["pupil_r"]))
    if span < 1e-9:
        raise UserError(f"head {head.name!r}: its pupils coincide; cannot measure its face")
    held = held_places(head, source, float(cfg["held"]) * span, float(cfg["held_spacing"]) * span)
    try:
        warp = Warp(source, target, smoothing=float(cfg["smoothing"]), held=held,
                    inner=float(cfg["inner"]) * span, outer=float(cfg["outer"]) * span)
    except np.linalg.LinAlgError:
        raise UserError("the digitised points lie on a line or a plane; they cannot shape a head") from None
    out = copy.deepcopy(head)
    out.name = name or head.name
    out.positions = warp(head.positions).astype(np.float32)
    if head.skull_positions is not None:
        out.skull_positions = warp(head.skull_positions).astype(np.float32)
    _rigid_eyes(head, out, warp)
    for key in point_anchors:
        if key in head.anchors:
            out.anchors[key] = warp(head.anchors[key])[0]
    check_rigable(out, out.name)
    if muscles == "carry" and head.muscles:
        out.muscles = [_muscle(m, warp) for m in head.muscles]
    else:
        out = rig_head(out)
        # the head's own still middles of its rings (an imported head's differ from the data's)
        holes = {m.name: m.params["hole"] for m in head.muscles if "hole" in m.params}
        for muscle in out.muscles:
            if muscle.name in holes and "hole" in muscle.params:
                muscle.params["hole"] = holes[muscle.name]
    # the action units calibrated again, at least as far as the head's own went (an
    # imported head calibrated further by its own blendshapes, its jaw's turn with them)
    out = calibrate_magnitudes(out, at_least=measure_magnitudes(head) if head.muscles else None)
    return out, fit_report(out, points, warp.similarity.scale)


def fit_report(head: Head, points: dict[str, np.ndarray], scale: float = 1.0) -> FitReport:
    """Distances between a head's landmarks and the digitised points, in 3D and per view."""
    own = head_points(head)
    names = [n for n in point_names() if n in points]
    miss = np.array([own[n] - np.asarray(points[n], dtype=np.float64) for n in names])
    return FitReport(residuals={n: float(np.linalg.norm(d)) for n, d in zip(names, miss)},
                     front=float(np.max(np.linalg.norm(miss[:, [0, 1]], axis=1))),
                     side=float(np.max(np.linalg.norm(miss[:, [2, 1]], axis=1))), scale=scale)


def model_to_photo(h: float, y: float, view: View) -> tuple[float, float]:
    """Model (the view's horizontal coordinate, y) -> photograph (tablet counts): the inverse
    of faces_core.head.photographs.photo_to_model."""
    if view.frame is None:
        raise UserError(f"view {view.name}: no frame, so nothing to reproject into")
    (ax, ay), (bx, by) = view.frame
    h0, h1 = view.h_range  # type: ignore[misc]
    v0, v1 = view.v_range
    return ax + (h - h0) / (h1 - h0) * (bx - ax), ay + (y - v0) / (v1 - v0) * (by - ay)


def view_misses(head: Head, view: View) -> dict[int, float]:
    """Point number -> how far (tablet counts) the fitted head's point, reprojected into
    this photograph (orthographically), lands from the click; hidden points are left out."""
    half = digitising_points()
    own = head_points(head)
    c, s = math.cos(math.radians(view.angle)), math.sin(math.radians(view.angle))
    misses = {}
    for number, click in sorted(view.points.items()):
        if click is None or not 1 <= number <= len(half):
            continue
        p = own[half[number - 1]]
        x, y = model_to_photo(float(p[0] * c + p[2] * s), float(p[1]), view)
        misses[number] = math.hypot(x - click[0], y - click[1])
    return misses
