"""Colours and light for rendering a face [SPEC 8, 9; thesis 7.5].

A `Palette` gives each material of a head its colour, plus the background, the one
directional light at infinity, the cornea highlight and the blush and pallor tints.
The built-in values live in palette.toml; a defaults file or user overrides replace
the user colours (skin, hair, iris, lip, background). Sclera and pupil are fixed: all
humans have a black pupil and a white sclera.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any
from collections.abc import Mapping

import numpy as np

from faces_base.errors import UserError
from faces_base.textfile import read_toml_file

RGB = tuple[float, float, float]

USER_COLORS: tuple[str, ...] = ("skin", "hair", "iris", "lip", "teeth", "tongue", "mouth", "background")
FIXED_COLORS: tuple[str, ...] = ("sclera", "pupil")
# Material names in the thesis's defaults file, and the renderer's name for each.
DEFAULTS_MATERIAL_NAMES: dict[str, str] = {
    "skin": "skin", "hair": "hair", "eye_col": "iris", "eye": "iris", "eyes": "iris",
    "iris": "iris", "lip_col": "lip", "lip": "lip", "lips": "lip",
    "teeth": "teeth", "mouth": "mouth",
}


@cache
def _palette_data() -> dict[str, Any]:
    """palette.toml beside this module, read on first use and kept (never modified)."""
    path = Path(str(resources.files("faces_core.render").joinpath("palette.toml")))
    return read_toml_file(path, "palette")[1]


@dataclass(frozen=True)
class Light:
    """One light at infinity: rays travel along `direction` (head coordinates)."""

    direction: RGB = (0.0, 0.0, -1.0)
    color: RGB = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    ambient: float = 0.22

    def towards_light(self) -> np.ndarray:
        """Unit vector from a surface towards the light (what Lambert's law dots with)."""
        d = -np.asarray(self.direction, dtype=np.float64)
        n = np.linalg.norm(d)
        if n < 1e-12:
            raise UserError("the light direction must not be the zero vector")
        return d / n


@dataclass(frozen=True)
class Palette:
    """Everything about colour the renderer needs; immutable, so renderers can share one."""

    colors: Mapping[str, RGB] = field(default_factory=dict)
    light: Light = field(default_factory=Light)
    highlight_strength: float = 0.9
    highlight_shininess: float = 300.0
    catchlight: tuple[float, float] = (-0.12, 0.12)
    blush_color: RGB = (0.85, 0.20, 0.24)
    blush_radius: float = 0.13
    blush_strength: float = 0.65
    pallor_desaturate: float = 0.6
    pallor_lighten: float = 0.2
    crease_depth: float = 0.6
    crease_spacing: float = 0.02
    crease_color: RGB = (0.85, 0.25, 0.2)

    @classmethod
    def default(cls) -> Palette:
        """The built-in palette from palette.toml."""
        data = _palette_data()
        colors = {name: _rgb(value, name) for name, value in data["colors"].items()}
        colors.update({name: _rgb(value, name) for name, value in data["fixed"].items()})
        lt, hl, bl, pa, cr = data["light"], data["highlight"], data["blush"], data["pallor"], data["crease"]
        return cls(
            colors=colors,
            light=Light(_rgb(lt["direction"], "light direction", unit=False), _rgb(lt["color"], "light colour"),
                        float(lt["intensity"]), float(lt["ambient"])),
            highlight_strength=float(hl["strength"]),
            highlight_shininess=float(hl["shininess"]),
            catchlight=(float(hl["catchlight"][0]), float(hl["catchlight"][1])),
            blush_color=_rgb(bl["color"], "blush colour"),
            blush_radius=float(bl["radius"]),
            blush_strength=float(bl["strength"]),
            pallor_desaturate=float(pa["desaturate"]),
            pallor_lighten=float(pa["lighten"]),
            crease_depth=float(cr["depth"]),
            crease_spacing=float(cr["spacing"]),
            crease_color=_rgb(cr["wire_color"], "crease wire colour"),
        )

    @property
    def background(self) -> RGB:
        return self.colors["background"]

    def color(self, material: str) -> RGB:
        """Colour of one material; materials the palette does not know render as skin."""
        return self.colors.get(material, self.colors["skin"])

    def with_colors(self, overrides: Mapping[str, Any]) -> Palette:
        """A copy with some user colours replaced; sclera and pupil cannot be changed."""
        colors = dict(self.colors)
        for name, value in overrides.items():
            if name in FIXED_COLORS:
                raise UserError(f"the {name} colour is fixed (pupils are black, sclera white)")
            if name not in USER_COLORS:
                raise UserError(f"unknown colour {name!r}; expected one of {', '.join(USER_COLORS)}")
            colors[name] = _rgb(value, name)
        return replace(self, colors=colors)

    def with_light(self, *, direction: Any = None, color: Any = None,
                   intensity: float | None = None) -> Palette:
        """A copy with the light changed (None keeps a value)."""
        light = self.light
        if direction is not None:
            light = replace(light, direction=_rgb(direction, "light direction", unit=False))
            light.towards_light()
        if color is not None:
            light = replace(light, color=_rgb(color, "light colour"))
        if intensity is not None:
            if intensity < 0:
                raise UserError(f"light intensity must be >= 0, got {intensity}")
            light = replace(light, intensity=float(intensity))
        return replace(self, light=light)


def _rgb(value: Any, what: str, *, unit: bool = True) -> RGB:
    """Three floats (each in [0, 1] when `unit`), or a UserError saying what was expected."""
    try:
        r, g, b = (float(c) for c in value)
    except (TypeError, ValueError):
        raise UserError(f"{what}: expected three numbers R,G,B, got {value!r}") from None
    if unit and not all(0.0 <= c <= 1.0 for c in (r, g, b)):
        raise UserError(f"{what}: colour components must be in [0, 1], got {r}, {g}, {b}")
    return (r, g, b)


def parse_rgb(text: str, what: str = "colour") -> RGB:
    """Parse 'R,G,B' (commas or spaces) as a colour in [0, 1]."""
    parts = text.replace(",", " ").split()
    if len(parts) != 3:
        raise UserError(f"{what}: expected R,G,B with three numbers in [0, 1], got {text!r}")
    return _rgb(parts, what)
