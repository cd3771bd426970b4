"""Action-unit magnitudes in millimetres, and calibrating an imported head's muscles to them.

The muscles are placed through landmarks, so on a foreign head of other proportions (a
narrow jaw, a long upper lip, a coarse mesh) the same muscle can pull a lip corner 3 mm
where the default head's pulls it 6. The calibrated magnitudes (faces_core/data/
magnitudes.toml) are what the default head does at intensity 1.0, at its eye span; an
imported head is measured at the same intensity, at its own eye span (so a smaller face
moves less, in proportion), and each action unit's chief muscle has its contraction scaled
until the measure matches, a few rounds since muscles act one after another. The jaw's
units (AU26, AU27) scale the head's own jaw turn for the unit instead (Head.jaw_scale): a
jaw hinged further back, or a face longer from joint to lip, opens as far as the reference.

    from faces_core.head.magnitudes import calibrate_magnitudes, measure_magnitudes
    head = calibrate_magnitudes(head)          # a copy; the muscles' c (or k) rescaled
    measure_magnitudes(head)                   # {'AU12': 11.2, 'AU26': 24.3, ...} in mm
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from faces_base.errors import FileFormatError
from faces_base.textfile import read_toml_file, toml_line
from faces_core.data import DATA_DIR
from faces_core.head.head import Head

MAGNITUDES_FILE = DATA_DIR / "magnitudes.toml"
MEASURES = ("inner_brow_up", "outer_brow_up", "inner_brow_down", "inner_brow_in", "cheek_up", "ala_up", "upper_lip_up",
            "corner_moves", "corner_down", "corner_out", "lower_lip_moves")


@dataclass(frozen=True)
class Magnitude:
    """One action unit's calibrated magnitude: the measure, its millimetres at the
    reference eye span, and the muscle (without its side) whose contraction is scaled, or
    `jaw` (no muscle): the head's jaw turn for the unit is scaled."""

    action: str
    measure: str
    mm: float
    muscle: str = ""
    jaw: bool = False


@dataclass(frozen=True)
class Calibration:
    eye_span_mm: float          # the reference head's pupil-to-pupil distance
    rounds: int
    tolerance: float            # a measure within this fraction of its target is left
    largest_step: float         # no round scales a muscle by more than this (or 1/this)
    largest_gain: float         # nor all rounds together
    magnitudes: tuple[Magnitude, ...]


def read_calibration(path: Path = MAGNITUDES_FILE) -> Calibration:
    """The calibrated magnitudes file; a bad entry names the file and line."""
    text, data = read_toml_file(path, "magnitudes file")
    items = []
    for action, row in data.get("action", {}).items():
        line = toml_line(text, table=f"action.{action}")
        if not isinstance(row, dict) or row.get("measure") not in MEASURES:
            raise FileFormatError(path, line, f"[action.{action}] measure: expected one of {', '.join(MEASURES)}")
        jaw = row.get("jaw", False) is True
        if not isinstance(row.get("mm"), (int, float)) or jaw == isinstance(row.get("muscle"), str):
            raise FileFormatError(path, line, f"[action.{action}]: expected mm (a number) and either muscle "
                                              "(a name) or jaw = true")
        items.append(Magnitude(action, row["measure"], float(row["mm"]), row.get("muscle", ""), jaw))
    try:
        c = data["calibration"]
        return Calibration(float(data["eye_span_mm"]), int(c["rounds"]), float(c["tolerance"]),
                           float(c["largest_step"]), float(c["largest_gain"]), tuple(items))
    except (KeyError, TypeError, ValueError) as error:
        raise FileFormatError(path, None, f"expected eye_span_mm and [calibration] rounds, tolerance, "
                                          f"largest_step, largest_gain ({error})") from None


@cache
def calibration() -> Calibration:
    return read_calibration()


def eye_span(head: Head) -> float:
    """Pupil to pupil, in head units."""
    p = head.positions
    return float(np.linalg.norm(p[head.landmarks["pupil_l"]] - p[head.landmarks["pupil_r"]]))


def _front_skin_point(head: Head, x: float, y: float, window: float) -> int:
    """The skin vertex seen from the front nearest (x, y): the most forward one near it."""
    p = head.positions
    skin = np.asarray(head.groups["skin"], dtype=np.int64)
    for w in (window, 2 * window, 4 * window):
        near = skin[(np.abs(p[skin, 0] - x) < w) & (np.abs(p[skin, 1] - y) < w)]
        if len(near):
            return int(near[np.argmax(p[near, 2])])
    return int(skin[np.argmin(np.hypot(p[skin, 0] - x, p[skin, 1] - y))])


def _points(head: Head) -> dict[str, int]:
    """The landmarks, plus the nose wings and the malar skin the measures need."""
    lm = dict(head.landmarks)
    p = head.positions
    window = 0.054 * eye_span(head)
    tip, inner = p[lm["nose_tip"]], p[lm["eye_inner_l"]]
    for side, sign in (("l", 1.0), ("r", -1.0)):
        lm[f"ala_{side}"] = _front_skin_point(head, sign * 0.85 * inner[0], tip[1] + 0.018 * eye_span(head), window)
        lid, cheek = p[lm[f"lower_lid_mid_{side}"]], p[lm[f"cheek_{side}"]]
        width = np.linalg.norm(p[lm[f"eye_outer_{side}"]] - p[lm[f"eye_inner_{side}"]])
        lm[f"malar_{side}"] = _front_skin_point(head, cheek[0], lid[1] - 0.75 * width, window)
    return lm


def _measure(measure: str, d) -> float:
    """One measure from d(name) -> displacement (mm) of a named point; both sides where
    there are two, the smaller."""
    if measure == "inner_brow_up":
        return min(d("inner_brow_l")[1], d("inner_brow_r")[1])
    if measure == "outer_brow_up":
        return min(d("outer_brow_l")[1], d("outer_brow_r")[1])
    if measure == "inner_brow_down":
        return -max(d("inner_brow_l")[1], d("inner_brow_r")[1])
    if measure == "inner_brow_in":
        return min(-d("inner_brow_l")[0], d("inner_brow_r")[0])
    if measure == "cheek_up":
        return min(d("malar_l")[1], d("malar_r")[1])
    if measure == "ala_up":
        return min(d("ala_l")[1], d("ala_r")[1])
    if measure == "upper_lip_up":
        return d("upper_lip_mid")[1]
    if measure == "corner_moves":
        return float(np.linalg.norm(d("mouth_corner_l")))
    if measure == "corner_down":
        return -max(d("mouth_corner_l")[1], d("mouth_corner_r")[1])
    if measure == "lower_lip_moves":
        return float(np.linalg.norm(d("lower_lip_mid")))
    return min(d("mouth_corner_l")[0], -d("mouth_corner_r")[0])      # corner_out


def measure_magnitudes(head: Head, engine=None, settings: Calibration | None = None,
                       pose=None) -> dict[str, float]:
    """Each calibrated action unit's measure at intensity 1.0, in mm at the head's own eye
    span taken as the reference's; `pose(action)` -> positions replaces the engine (to
    measure a blendshape rig the same way)."""
    settings = settings or calibration()
    if pose is None:
        from faces_core.engine.engine import Engine

        engine = engine or Engine(head)

        def pose(action: str) -> np.ndarray:
            return engine.evaluate({action: 1.0}).positions
    mm = settings.eye_span_mm / eye_span(head)
    points = _points(head)
    rest = head.positions.astype(np.float64)
    out = {}
    def shift(moved: np.ndarray):
        return lambda n: (moved[points[n]] - rest[points[n]]) * mm

    for item in settings.magnitudes:
        out[item.action] = float(_measure(item.measure, shift(np.asarray(pose(item.action), dtype=np.float64))))
    return out


def _set_jaw_gain(head: Head, rigged: Head, action: str, gain: float) -> None:
    """Set the head's jaw turn for an action to `gain` times its rigged one."""
    head.jaw_scale[action] = float(rigged.jaw_scale.get(action, 1.0) * gain)


def _set_gain(head: Head, rigged: Head, base: str, gain: float) -> None:
    """Set a muscle's contraction (both sides) to `gain` times its rigged one: c for linear
    and sheet muscles (at most 0.95, so no skin passes the origin), then its spring
    constant k for what c could not take (at most 1); k alone for sphincters."""
    original = {m.name: m for m in rigged.muscles}
    for muscle in head.muscles:
        if muscle.name not in (base, f"{base}_l", f"{base}_r"):
            continue
        was = original[muscle.name].params
        left = gain
        if muscle.kind != "sphincter":
            muscle.params["c"] = float(min(float(was["c"]) * gain, 0.95))
            left = gain * float(was["c"]) / muscle.params["c"]
        muscle.params["k"] = float(min(float(was["k"]) * left, 1.0))


def calibrate_magnitudes(head: Head, settings: Calibration | None = None,
                         at_least: dict[str, float] | None = None) -> Head:
    """A copy of a rigged head whose action units move as far as the calibrated magnitudes
    say (at its own eye span), or as far as `at_least` says where that is more (a head's
    own blendshapes): each one's chief muscle (or the jaw's turn) scaled, a few rounds."""
    from dataclasses import replace

    from faces_core.engine.engine import Engine

    settings = settings or calibration()
    if at_least:
        settings = replace(settings, magnitudes=tuple(
            replace(m, mm=max(m.mm, float(at_least.get(m.action, 0.0)))) for m in settings.magnitudes))
    out = copy.deepcopy(head)
    best, best_error = copy.deepcopy(out), np.inf
    gain = {m.action: 1.0 for m in settings.magnitudes}
    for _ in range(settings.rounds + 1):
        measured = measure_magnitudes(out, Engine(out), settings)
        errors = {m.action: abs(measured[m.action] - m.mm) / m.mm for m in settings.magnitudes}
        error = max(errors.values(), default=0.0)
        if error < best_error:       # the rounds may overshoot: the closest kept
            best, best_error = copy.deepcopy(out), error
        if error <= settings.tolerance:
            break
        for item in settings.magnitudes:
            if errors[item.action] <= settings.tolerance:
                continue
            now = measured[item.action]
            step = item.mm / now if now > 1e-6 else settings.largest_step
            step = float(np.clip(step, 1.0 / settings.largest_step, settings.largest_step))
            gain[item.action] = float(np.clip(gain[item.action] * step, 1.0 / settings.largest_gain,
                                              settings.largest_gain))
            if item.jaw:
                _set_jaw_gain(out, head, item.action, gain[item.action])
            else:
                _set_gain(out, head, item.muscle, gain[item.action])
    return best
