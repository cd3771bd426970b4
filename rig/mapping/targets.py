"""What a control can drive: the target names of the live rig and the face state they make.

A target name is also the column name of a take, as the engine names things:

  AU12, AU12L, AU12R     an action of the AU table (sided forms for bilateral actions only)
  happiness, wink, ...   an expression of the expression library
  gaze.x gaze.y gaze.z   the eye target of both eyes, in the SPEC 5 target space
  gaze_l.x ... gaze_r.z  one eye's target: an offset from the both-eyes target
  pupil                  pupil size 0..1
  blush, pallor          colour amounts 0..1

At rest every intensity and colour is 0, the eyes look at the point straight ahead
(0, 0, 2) and the pupil keeps the head's own size. `frame_state` turns a dict of target
values into the FrameState the Engine and the renderer take, the same object a script's
AU/EXPR/GAZE/PUPIL/BLUSH/PALLOR tracks become, so live and scripted frames render alike.
"""
from __future__ import annotations

import difflib
from collections.abc import Mapping
from functools import lru_cache

from faces_base.errors import UserError
from faces_core.animate.sequence import TINTS, FrameState

AXES = ("x", "y", "z")
GAZE_GROUPS = ("gaze", "gaze_l", "gaze_r")
GAZE_REST = {"x": 0.0, "y": 0.0, "z": 2.0}   # looking straight ahead, as scripts write it
PUPIL_REST = 0.5                              # the pupil as the head has it (FrameState.pupil None)
GAZE_LIMIT = 0.999                            # the target space is -1 < x, y < 1
GAZE_MIN_DEPTH = 0.001                        # ... and z > 0


@lru_cache(maxsize=1)
def _aus() -> tuple[str, ...]:
    from faces_core.engine.actions import ActionTable
    names: list[str] = []
    for action in ActionTable.default().actions.values():
        if action.number == 0:
            continue  # the neutral face drives nothing
        names.append(action.code)
        if action.bilateral:
            names += [action.code + "L", action.code + "R"]
    return tuple(names)


@lru_cache(maxsize=1)
def _expressions() -> tuple[str, ...]:
    from faces_core.engine.expressions import ExpressionLibrary
    return tuple(ExpressionLibrary.default().names)


def gaze_targets() -> list[str]:
    return [f"{group}.{axis}" for group in GAZE_GROUPS for axis in AXES]


@lru_cache(maxsize=1)
def _all() -> tuple[str, ...]:
    return _aus() + _expressions() + tuple(gaze_targets()) + ("pupil",) + TINTS


def list_targets() -> list[str]:
    """Every valid target name, in canonical order (AUs, expressions, gaze, pupil, tints)."""
    return list(_all())


@lru_cache(maxsize=1)
def _order() -> dict[str, int]:
    return {name: i for i, name in enumerate(_all())}


def sort_targets(names) -> list[str]:
    """Target names in canonical order, each once."""
    order = _order()
    return sorted(set(names), key=order.__getitem__)


def _canonical_spelling(name: str) -> str:
    text = name.strip()
    if text[:2].lower() == "au":
        return "AU" + text[2:].upper()
    return text.lower()


def check_target(name: str) -> str:
    """The canonical name of a target ('au12l' -> 'AU12L'); a UserError lists the nearest names."""
    if not isinstance(name, str):
        raise UserError(f"a target is a name like 'AU12', 'happiness' or 'gaze.x', got {name!r}")
    canonical = _canonical_spelling(name)
    if canonical in _order():
        return canonical
    near = difflib.get_close_matches(canonical, _all(), n=5, cutoff=0.5)
    hint = f"nearest: {', '.join(near)}" if near else "see `faces perform --list-targets`"
    raise UserError(f"unknown target {name!r}; {hint}")


def kind(target: str) -> str:
    """'au', 'expression', 'gaze', 'pupil' or 'tint'."""
    if target.startswith("AU"):
        return "au"
    if target.startswith("gaze"):
        return "gaze"
    if target == "pupil":
        return "pupil"
    if target in TINTS:
        return "tint"
    return "expression"


def rest_value(target: str) -> float:
    """The value a target has at rest (and eases back to when its device is lost)."""
    if target.startswith("gaze"):
        group, axis = target.split(".")
        return GAZE_REST[axis] if group == "gaze" else 0.0
    if target == "pupil":
        return PUPIL_REST
    return 0.0


def limits(target: str) -> tuple[float, float]:
    """The range a target's value is clamped to."""
    if target.startswith("gaze"):
        group, axis = target.split(".")
        if group != "gaze":
            return (-2.0, 2.0)   # an offset; the sum is clamped in frame_state
        return (GAZE_MIN_DEPTH, 1e6) if axis == "z" else (-GAZE_LIMIT, GAZE_LIMIT)
    return (0.0, 1.0)


def clamp(target: str, value: float) -> float:
    lo, hi = limits(target)
    return lo if value < lo else hi if value > hi else value


def _eye(values: Mapping[str, float], group: str) -> tuple[float, float, float]:
    point = []
    for axis in AXES:
        v = values.get(f"gaze.{axis}", GAZE_REST[axis]) + values.get(f"{group}.{axis}", 0.0)
        lo, hi = (GAZE_MIN_DEPTH, 1e6) if axis == "z" else (-GAZE_LIMIT, GAZE_LIMIT)
        point.append(lo if v < lo else hi if v > hi else float(v))
    return tuple(point)  # type: ignore[return-value]


def frame_state(values: Mapping[str, float], frame: float) -> FrameState:
    """The FrameState (intensities, gaze, pupil, tint) that target values ask of the face.

    Every AU and expression given is passed on (clamped to [0, 1]) so the Engine sees the
    same names frame after frame; gaze is None while every gaze target is at rest (the
    eyes look front), one target when both eyes agree, else {'l': ..., 'r': ...}; pupil
    is None at its rest value (the head's own pupil)."""
    intensities: dict[str, float] = {}
    tint = {name: 0.0 for name in TINTS}
    gaze_moved = False
    pupil = None
    for name, value in values.items():
        v = float(value)
        if name.startswith("gaze"):
            gaze_moved = gaze_moved or v != rest_value(name)
        elif name == "pupil":
            pupil = None if v == PUPIL_REST else min(1.0, max(0.0, v))
        elif name in tint:
            tint[name] = min(1.0, max(0.0, v))
        else:
            intensities[name] = min(1.0, max(0.0, v))
    gaze = None
    if gaze_moved:
        left, right = _eye(values, "gaze_l"), _eye(values, "gaze_r")
        gaze = left if left == right else {"l": left, "r": right}
    return FrameState(float(frame), intensities, gaze, pupil, tint)
