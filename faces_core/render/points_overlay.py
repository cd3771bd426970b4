"""A fitted head seen from the front and the side with the digitised points drawn over it,
so the fit can be judged by eye against the photographs (docs/head-fit.md).

Digitised points are drawn as red crosses, the fitted head's own points as green rings,
side by side: the front view (as the front photograph sees it) and the side view from the
subject's left (as the side photograph sees it).
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from faces_core.head.head import Head
from faces_core.render.renderer import Renderer

DIGITISED = (220, 30, 30)
FITTED = (40, 200, 70)
LABEL = (235, 235, 235)
#: (label, orbit in degrees): the front photograph and the side one
VIEWS = (("front", 0.0), ("side", 90.0))


def points_overlay(head: Head, digitised: Mapping[str, np.ndarray], size: int = 512) -> np.ndarray:
    """An (size, 2 * size, 3) uint8 image: the head front and side, the points over it."""
    names = [n for n in digitised if n in head.landmarks]
    clicked = np.array([digitised[n] for n in names], dtype=np.float64)
    own = np.asarray(head.positions, dtype=np.float64)[[head.landmarks[n] for n in names]]
    panels = []
    with Renderer(head, size=(size, size)) as renderer:
        for label, orbit in VIEWS:
            renderer.set_view(orbit_deg=orbit)
            image = Image.fromarray(renderer.render(head.positions))
            draw = ImageDraw.Draw(image)
            r = max(2, size // 128)
            for x, y in renderer.camera.project(own, (size, size)):
                draw.ellipse((x - r - 1, y - r - 1, x + r + 1, y + r + 1), outline=FITTED, width=2)
            for x, y in renderer.camera.project(clicked, (size, size)):
                draw.line((x - r, y - r, x + r, y + r), fill=DIGITISED, width=2)
                draw.line((x - r, y + r, x + r, y - r), fill=DIGITISED, width=2)
            draw.text((8, 8), f"{label}: x digitised, o fitted", fill=LABEL, font=ImageFont.load_default())
            panels.append(np.asarray(image))
    return np.concatenate(panels, axis=1)
