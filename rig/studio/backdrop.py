"""A photograph laid over or behind the studio's viewport, to model a likeness by eye.

A photograph of the workspace is aligned by two clicks: on a front photograph the two
eye centres, on a side one (|angle| >= 45 degrees) the near eye's centre and the tip of
the nose. The clicked points (photograph pixels, x right, y down) are put onto the same
points of the head seen at the photograph's angle (`landmarks`: the engine's eye centres
and the head's `nose_tip`, in view units: head units in the view plane, x right, y up),
which gives the photograph's scale, rotation and offset (`Alignment`). The points are
paired left to right, so they may be clicked in either order.

Where they were put is kept with the clicks, so the photograph stays where it was laid
while the head is reshaped to match it, and a recipe reopened puts it back exactly. Each
photograph keeps its own alignment; the recipe records them all ([[photo]] tables,
faces_core/construct/recipe_photos.py).

The page shows a photograph while the view is turned near its angle: fully within
`SHOW_WITHIN` degrees, fading to nothing at `FADE_TO` (docs/conformation.md).
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from faces_base.errors import UserError
from faces_core.construct.recipe_photos import MAX_PHOTOS
from faces_core.engine.engine import Engine
from faces_core.head.head import Head
from rig.studio.changes import Changes
from rig.studio.workspace import Workspace

SHOW_WITHIN = 10.0      # degrees of orbit from a photograph's angle where it shows fully
FADE_TO = 15.0          # degrees where it has faded out
SIDE_FROM = 45.0        # |angle| from which a photograph is aligned as a side one
DEFAULTS = {"mode": "front", "angle": 0.0, "opacity": 0.5, "place": "over"}
SIDE_ANGLE = 90.0


def view_points(points: np.ndarray, angle: float) -> np.ndarray:
    """Head points as the studio's orthographic camera sees them turned `angle` degrees
    (faces_core/render/camera.py): view units, x right, y up."""
    from faces_core.render.camera import Camera

    view = Camera("ortho", orbit_deg=angle).view_matrix()
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    return (pts @ view[:3, :3].T + view[:3, 3])[:, :2]


def landmarks(head: Head, engine: Engine, angle: float) -> tuple[tuple[str, str], np.ndarray]:
    """The two head points a photograph at `angle` is aligned on, and where the view at
    that angle sees them, left to right: the eye centres, or from the side the near eye's
    centre and the nose tip."""
    eyes = {eye.side: eye.center for eye in engine.eyes}
    if abs(angle) < SIDE_FROM:
        names, points = ("eye_center_r", "eye_center_l"), np.array([eyes["r"], eyes["l"]])
    else:
        if "nose_tip" not in head.landmarks:
            raise UserError(f"head {head.name!r} has no nose_tip landmark: a side photograph is aligned on it")
        near = "l" if view_depth(eyes["l"], angle) > view_depth(eyes["r"], angle) else "r"
        names = (f"eye_center_{near}", "nose_tip")
        points = np.array([eyes[near], head.positions[head.landmarks["nose_tip"]]])
    seen = view_points(points, angle)
    order = np.argsort(seen[:, 0], kind="stable")
    return (names[order[0]], names[order[1]]), seen[order]


def view_depth(point: np.ndarray, angle: float) -> float:
    """How near the camera at `angle` a head point is (larger is nearer)."""
    a = math.radians(angle)
    return float(point[0] * math.sin(a) + point[2] * math.cos(a))


@dataclass(frozen=True)
class Alignment:
    """Photograph pixels (x right, y down) to view units (x right, y up):
    view = scale * rotate(rotation) * (x, -y) + offset."""

    scale: float
    rotation: float          # degrees, anticlockwise in the view
    offset: tuple[float, float]

    @classmethod
    def of_points(cls, clicked: Any, on: Any) -> Alignment:
        """The similarity that puts the two clicked photograph points onto `on` (two view
        points), pairing them left to right; UserError when the clicks coincide."""
        clicked = sorted((tuple(map(float, p)) for p in clicked), key=lambda p: p[0])
        on = sorted((tuple(map(float, p)) for p in on), key=lambda p: p[0])
        p1, p2 = (complex(x, -y) for x, y in clicked)
        q1, q2 = (complex(x, y) for x, y in on)
        if abs(p2 - p1) < 1.0:
            raise UserError("the two points clicked on the photograph are less than a pixel apart; "
                            "click the two points far apart")
        if abs(q2 - q1) < 1e-6:
            raise UserError("the head's two points coincide in this view; align the photograph at another angle")
        a = (q2 - q1) / (p2 - p1)
        b = q1 - a * p1
        return cls(abs(a), math.degrees(cmath.phase(a)), (b.real, b.imag))

    def apply(self, points: Any) -> np.ndarray:
        """Photograph pixels to view units."""
        a = cmath.rect(self.scale, math.radians(self.rotation))
        out = [a * complex(x, -y) + complex(*self.offset) for x, y in np.atleast_2d(points)]
        return np.array([[z.real, z.imag] for z in out])

    def json(self) -> dict[str, Any]:
        return {"scale": self.scale, "rotation": self.rotation, "offset": list(self.offset)}


def shown_opacity(opacity: float, angle: float, orbit: float) -> float:
    """How strongly a photograph at `angle` shows with the view turned to `orbit`: fully
    within SHOW_WITHIN degrees, fading linearly to nothing at FADE_TO (the page does the same)."""
    off = abs((orbit - angle + 180.0) % 360.0 - 180.0)
    if off <= SHOW_WITHIN:
        return opacity
    if off >= FADE_TO:
        return 0.0
    return opacity * (FADE_TO - off) / (FADE_TO - SHOW_WITHIN)


def photo_size(workspace: Workspace, name: str) -> tuple[int, int]:
    """A workspace photograph's width and height in pixels, checked as an upload is
    (rig/studio/photos.py)."""
    from rig.studio import photos

    found = photos.photo(workspace, name)
    return found.width, found.height


class Backdrop:
    """The photographs of the Construct and Modify tab: each one's settings and alignment,
    the one the panel edits (`selected`) and whether they are shown at all. Each shows
    while the view is turned near its angle (`shown_opacity`)."""

    def __init__(self, workspace: Workspace):
        self.workspace = workspace
        self.photos: dict[str, dict[str, Any]] = {}
        self.selected: str | None = None
        self.hidden = False

    def show(self, msg: dict[str, Any]) -> Changes:
        """Lay a photograph (checked, and its size read, the first time) with the settings
        the message gives, and select it; the photographs laid before stay."""
        name = msg["name"]
        if name not in self.photos:
            if len(self.photos) >= MAX_PHOTOS:
                raise UserError(f"at most {MAX_PHOTOS} photographs may be laid behind one head")
            width, height = photo_size(self.workspace, name)
            photo = {"name": name, **DEFAULTS, "width": width, "height": height}
            if msg.get("mode") == "side" and "angle" not in msg:
                photo["angle"] = SIDE_ANGLE
            self.photos[name] = photo
        photo = self.photos[name]
        angle = photo["angle"]
        if msg.get("mode") and msg["mode"] != photo["mode"] and "angle" not in msg:
            photo["angle"] = SIDE_ANGLE if msg["mode"] == "side" else 0.0
        for key in ("mode", "angle", "opacity", "place"):
            if key in msg:
                photo[key] = msg[key]
        if photo["angle"] != angle:          # an alignment holds for the view it was made in
            for key in ("points", "on", "alignment"):
                photo.pop(key, None)
        self.selected, self.hidden = name, False
        return Changes(state=True)

    def hide(self, hidden: bool) -> Changes:
        """Hide every photograph, or show them again (their settings stay)."""
        self.hidden = hidden
        return Changes(state=True)

    def align(self, name: str, clicked: Any, head: Head, engine: Engine) -> Changes:
        """Align a photograph shown before: its two clicked points onto the head's (see the
        module docstring), at the photograph's angle."""
        photo = self.photos.get(name)
        if photo is None:
            raise UserError(f"{name}: lay the photograph (choose it) before aligning it")
        for x, y in clicked:
            if not (0 <= x <= photo["width"] and 0 <= y <= photo["height"]):
                raise UserError(f"{name}: the point ({x:g}, {y:g}) is outside the photograph's "
                                f"{photo['width']} x {photo['height']} pixels")
        _, on = landmarks(head, engine, photo["angle"])
        alignment = Alignment.of_points(clicked, on)
        clicked = sorted(clicked, key=lambda p: p[0])
        photo.update(points=[list(map(float, p)) for p in clicked], on=on.tolist(),
                     alignment=alignment.json())
        return Changes(state=True)

    # ------------------------------------------------------------------ recipes
    def recipe_photos(self) -> list[dict[str, Any]]:
        """The photographs as the recipe records them."""
        return [dict(p) for p in self.photos.values()]

    def restore(self, tables: list[dict[str, Any]]) -> None:
        """The photographs of a recipe read (checked by faces_core/construct/recipe_photos.py), each
        aligned again from its points; the first is selected. A photograph no longer in the
        workspace is a UserError and nothing changes."""
        photos = {}
        for table in tables:
            width, height = photo_size(self.workspace, table["name"])
            photo = {"name": table["name"], **DEFAULTS, "width": width, "height": height}
            photo.update({k: table[k] for k in ("mode", "angle", "opacity", "place") if k in table})
            if "points" in table:
                photo["points"] = [list(p) for p in table["points"]]
                photo["on"] = [list(p) for p in table["on"]]
                photo["alignment"] = Alignment.of_points(table["points"], table["on"]).json()
            photos[photo["name"]] = photo
        self.photos = photos
        self.selected, self.hidden = next(iter(photos), None), False

    def json(self) -> dict[str, Any]:
        return {"photos": list(self.photos.values()), "selected": self.selected, "hidden": self.hidden}


def layout() -> dict[str, Any]:
    """What the page needs to show photographs as the studio does."""
    return {"show_within": SHOW_WITHIN, "fade_to": FADE_TO, "side_from": SIDE_FROM}

