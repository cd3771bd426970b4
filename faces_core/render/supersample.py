"""Supersampling for offline renders: a renderer drawing `factor` times the size in each
direction, each block of factor x factor pixels averaged into one (a box filter, in the
same stored values a multisample resolve averages).

It costs factor squared the pixels, so it is for `faces render --supersample N`, not the
live loop; it combines with multisampling (`--samples 4 --supersample 2` takes 16 samples
a pixel) and gives the reference images `faces bench aa` measures the anti-aliasing against.

    from faces_core.render.supersample import SupersampledRenderer
    with SupersampledRenderer(head, size=(512, 512), factor=3, samples=0) as renderer:
        image = renderer.render(frame)       # (512, 512, 3) uint8
"""
from __future__ import annotations

from typing import Any

import numpy as np

from faces_base.errors import UserError
from faces_core.render.renderer import MAX_SIDE, Renderer

MAX_FACTOR = 8


def downsample(image: np.ndarray, factor: int) -> np.ndarray:
    """(h*f, w*f, c) uint8 -> (h, w, c) uint8, each f x f block's mean, rounded."""
    if factor == 1:
        return image
    h, w, c = image.shape[0] // factor, image.shape[1] // factor, image.shape[2]
    blocks = image[:h * factor, :w * factor].reshape(h, factor, w, factor, c)
    total = blocks.sum(axis=(1, 3), dtype=np.uint32)
    area = factor * factor
    return ((total + area // 2) // area).astype(np.uint8)


class SupersampledRenderer:
    """A Renderer at `factor` x the size whose render() returns the box-filtered image
    at `size`; every other attribute and method is the inner renderer's (`inner`)."""

    def __init__(self, head: Any, size: tuple[int, int] = (512, 512), factor: int = 2, **options: Any):
        factor = int(factor)
        if not 1 <= factor <= MAX_FACTOR:
            raise UserError(f"supersampling factor must be between 1 and {MAX_FACTOR}, got {factor}")
        width, height = (int(v) for v in size)
        if max(width, height) * factor > MAX_SIDE:
            raise UserError(f"{width}x{height} supersampled {factor}x is {width * factor}x{height * factor}, "
                            f"above the renderer's {MAX_SIDE}x{MAX_SIDE}; use a smaller size or factor")
        self.factor = factor
        self.inner = Renderer(head, size=(width * factor, height * factor), **options)
        self.size = (width, height)

    def render(self, frame_or_positions: Any, normals: np.ndarray | None = None,
               tint: Any = None) -> np.ndarray:
        """The frame drawn at the large size, averaged down to `size`."""
        return downsample(self.inner.render(frame_or_positions, normals, tint), self.factor)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def release(self) -> None:
        self.inner.release()

    def __enter__(self) -> SupersampledRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
