"""A frame's target values as ARKit channels: the ARKit -> FACS table read backwards.

What the rig sends to ARKit-speaking receivers (VMC avatars over OSC, Unreal over Live
Link) is worked out here once:

- a blendshape takes its AU's intensity (the inverse of the table: mouthSmileLeft <-
  AU12L, or AU12 when the mapping drives both sides at once; mouthPressLeft and
  mouthPressRight both <- AU24); blendshapes the table leaves unmapped are 0;
- an angle the table routes to a pair of AUs (headYaw: negative AU52, positive AU51) is
  the positive AU's intensity less the negative one's, in the table's -1..1;
- the eyes' yaw and pitch, when the frame has gaze targets, are the angles (radians) at
  which each eye looks at its gaze point, positive towards the subject's left (+x) and
  up, as ``leftEyeYaw`` positive drives AU61L (eyes turn left) in the table;
- the eyeLook* blendshapes, when the frame has gaze targets, are where each eye looks
  (its gaze angles plus the eye AUs' turn) over the turn of the shape's AU at full
  intensity (AU61: 0.5 rad), the inverse of reading them in; `faces export --shapes
  arkit` and `--avatar` work them out the same way from the engine's eyes.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

from devices.arkit import ANGLES, BLENDSHAPES
from rig.mapping.face_table import FaceTable


def _unsided(target: str) -> str:
    return target[:-1] if target.startswith("AU") and target[-1] in "LR" else target


def _value(values: Mapping[str, float], target: str) -> float:
    """A target's value, also when the mapping drives its sided or unsided form."""
    base = _unsided(target)
    v = max(values.get(target, 0.0), values.get(base, 0.0))
    if base == target:          # an unsided shape (browInnerUp <- AU1) follows either side too
        v = max(v, values.get(base + "L", 0.0), values.get(base + "R", 0.0))
    return float(v)


def blendshape_values(values: Mapping[str, float], inverse: Mapping[str, list[str]]) -> dict[str, float]:
    """Each mapped blendshape's value from the frame's targets (see the module docstring)."""
    out: dict[str, float] = {}
    for target, shapes in inverse.items():
        v = _value(values, target)
        for shape in shapes:
            out[shape] = v
    return out


def gaze_angles(values: Mapping[str, float]) -> dict[str, float] | None:
    """Each eye's yaw and pitch (radians) towards its gaze point; None when the frame has no gaze."""
    if not any(name.startswith("gaze") for name in values):
        return None
    from rig.mapping.targets import AXES, GAZE_REST

    out: dict[str, float] = {}
    for eye, group in (("leftEye", "gaze_l"), ("rightEye", "gaze_r")):
        x, y, z = (values.get(f"gaze.{a}", GAZE_REST[a]) + values.get(f"{group}.{a}", 0.0) for a in AXES)
        z = max(z, 1e-3)
        out[eye + "Yaw"] = math.atan2(x, z)
        out[eye + "Pitch"] = math.atan2(y, math.hypot(x, z))
    return out


class EyeLooks:
    """The eyeLook* blendshapes of an inverted ARKit table (`inverse`) and the AU table's
    actions: which shape each eye-turning unit gives and which units turn each eye are
    worked out here once, so a frame only looks its values up."""

    def __init__(self, inverse: Mapping[str, list[str]], actions: Mapping):
        #: (eye: 0 left, 1 right; the unit's turn at full intensity, yaw and pitch; its shapes)
        self.shapes: list[tuple[int, float, float, tuple[str, ...]]] = []
        for target, shapes in inverse.items():
            action = actions.get(_unsided(target))
            side = target[-1:] if target != _unsided(target) else ""
            if action is None or side not in ("L", "R") or not (action.gaze_yaw or action.gaze_pitch):
                continue
            self.shapes.append((0 if side == "L" else 1, action.gaze_yaw, action.gaze_pitch, tuple(shapes)))
        #: per eye, the targets that turn it and their (yaw, pitch) at full intensity, in
        #: the AU table's order: AU61-AU64 on their side, AU65/AU66 outward on both
        self.turns: tuple[list[tuple[str, float, float]], ...] = ([], [])
        for code, action in actions.items():
            for eye, (side, outwards) in enumerate((("L", 1.0), ("R", -1.0))):
                if action.gaze_yaw or action.gaze_pitch:
                    self.turns[eye].append((code + side if action.bilateral else code,
                                            action.gaze_yaw, action.gaze_pitch))
                if action.gaze_outward:
                    self.turns[eye].append((code, outwards * action.gaze_outward, 0.0))

    def of_angles(self, angles) -> dict[str, float]:
        """The shapes of each eye's (yaw, pitch) (radians, left eye first): the inverse of
        reading them in, where eyeLookOutLeft at w drives AU61L at w and so turns the eye by
        w times AU61's turn (its `gaze` in the AU table). A shape whose action unit turns the
        eye takes the eye's angle along that turn over the turn at full intensity, within 0..1."""
        out: dict[str, float] = {}
        for eye, turn_yaw, turn_pitch, shapes in self.shapes:
            yaw, pitch = angles[eye]
            w = (yaw * turn_yaw + pitch * turn_pitch) / (turn_yaw ** 2 + turn_pitch ** 2)
            for shape in shapes:
                out[shape] = float(min(max(w, 0.0), 1.0))
        return out

    def of(self, values: Mapping[str, float]) -> dict[str, float]:
        """A live frame's shapes when it has gaze targets: each eye's angle towards its gaze
        point (`gaze_angles`) plus the eye AUs' turn (AU61-AU66), as the engine adds them;
        {} without gaze (the eye AUs then give them through the table, as
        `blendshape_values` reads it)."""
        angles = gaze_angles(values)
        if angles is None:
            return {}
        turned = []
        for eye, turns in zip(("leftEye", "rightEye"), self.turns):
            yaw, pitch = angles[eye + "Yaw"], angles[eye + "Pitch"]
            for target, turn_yaw, turn_pitch in turns:
                v = _value(values, target)
                yaw, pitch = yaw + v * turn_yaw, pitch + v * turn_pitch
            turned.append((yaw, pitch))
        return self.of_angles(turned)


class ArkitChannels:
    """The 61 channels (devices.arkit.CHANNELS order) of a frame, as Live Link Face sends
    them; the table is read backwards once, each frame only looks values up."""

    def __init__(self, table: FaceTable):
        from faces_core.engine.actions import default_table

        self.inverse = table.inverse()
        self.eye_looks = EyeLooks(self.inverse, default_table().actions)
        routes = table.routes()
        #: angle -> (negative, positive) target, for the angles the table routes to AUs
        self.angle_targets = {name: routes[name].targets for name in ANGLES if routes[name].bipolar}

    def of(self, values: Mapping[str, float]) -> tuple[float, ...]:
        shapes = blendshape_values(values, self.inverse)
        shapes.update(self.eye_looks.of(values))
        angles = {name: _value(values, positive) - _value(values, negative)
                  for name, (negative, positive) in self.angle_targets.items()}
        angles.update(gaze_angles(values) or {})
        return tuple(shapes.get(name, 0.0) for name in BLENDSHAPES) + tuple(angles.get(name, 0.0) for name in ANGLES)


def channel_values(values: Mapping[str, float], table: FaceTable) -> tuple[float, ...]:
    """All 61 channels of one frame (see `ArkitChannels`)."""
    return ArkitChannels(table).of(values)
