"""The natural look's settings (look.toml) and its studio light: a three-point rig (the
palette's key light, a fill and a rim) and a soft environment as spherical harmonics.

The key light is the palette's light, turned further to the side by look.toml's
key.spread, so a defaults file's LT_* lines still aim, colour and scale it; fill and rim
follow it (the fill mirrors it across the face, the rim sits behind the head on the
other side). The environment is a sky/horizon/ground gradient projected onto nine SH
coefficients once; the shader evaluates the irradiance (Ramamoorthi & Hanrahan 2001)
and the palette's ambient scales it.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from faces_base.textfile import read_toml_file
from faces_core.render.palette import Palette

LOOKS: tuple[str, ...] = ("natural", "faces")
DEFAULT_AMBIENT = 0.22


@cache
def look_settings() -> dict[str, Any]:
    """look.toml beside this module, read once (never modified)."""
    path = Path(str(resources.files("faces_core.render").joinpath("look.toml")))
    return read_toml_file(path, "look")[1]


@dataclass(frozen=True)
class StudioLight:
    """Directions (head coordinates, towards the light) and colours times intensity."""

    key: np.ndarray
    key_color: np.ndarray
    fill: np.ndarray
    fill_color: np.ndarray
    rim: np.ndarray
    rim_color: np.ndarray
    sh: np.ndarray            # (9, 3) irradiance coefficients, head coordinates


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def sh_basis(d: np.ndarray) -> np.ndarray:
    """(K, 9) real SH basis up to band 2 at unit directions (K, 3)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
                     1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1),
                     1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=1)


def environment_sh(sky: Any, horizon: Any, ground: Any, samples: int = 4096) -> np.ndarray:
    """(9, 3) SH radiance coefficients of a gradient environment, y up."""
    rng = np.random.default_rng(7)
    d = rng.normal(size=(samples, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    up = d[:, 1:2]
    sky, horizon, ground = (np.asarray(c, dtype=np.float64) for c in (sky, horizon, ground))
    radiance = np.where(up > 0, horizon + (sky - horizon) * np.sqrt(np.clip(up, 0, 1)),
                        horizon + (ground - horizon) * np.sqrt(np.clip(-up, 0, 1)))
    return sh_basis(d).T @ radiance * (4.0 * np.pi / samples)


def studio_light(palette: Palette) -> StudioLight:
    s = look_settings()
    light = palette.light
    key = palette.light.towards_light()
    spread = float(s["key"]["spread"])
    key = _unit(np.array([key[0] * spread, key[1] * spread, key[2]]))
    key_color = np.asarray(light.color, dtype=np.float64) * light.intensity
    fill = _unit(np.array([-key[0], key[1] - float(s["fill"]["lower"]) - 0.2, max(key[2], 0.3)]))
    fill_color = np.asarray(s["fill"]["color"], dtype=np.float64) * float(s["fill"]["intensity"]) * light.intensity
    rim = np.asarray(s["rim"]["direction"], dtype=np.float64)
    rim = _unit(np.array([rim[0] * (1.0 if key[0] >= 0 else -1.0), rim[1], rim[2]]))
    rim_color = np.asarray(s["rim"]["color"], dtype=np.float64) * float(s["rim"]["intensity"]) * light.intensity
    amb = s["ambient"]
    sh = environment_sh(amb["sky"], amb["horizon"], amb["ground"])
    sh *= float(amb["strength"]) * light.ambient / DEFAULT_AMBIENT
    return StudioLight(key, key_color, fill, fill_color, rim, rim_color, sh)
