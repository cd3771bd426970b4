"""The Ray actor that renders chunks of frames. Its OpenGL context is made in the actor's
own process (in __init__), never in the driver: a context inherited from a parent makes
children's contexts hang (moderngl issue #414)."""
from __future__ import annotations

import io
import os

import numpy as np
from PIL import Image

from faces_core.render.frames import render_frame
from faces_core.render.images import PNG_COMPRESS_LEVEL
from faces_core.render.options import make_renderer
from rig.farm.render_job import RenderJob


def encode_png(image: np.ndarray) -> bytes:
    """The PNG bytes faces_core.render.images.write_png writes for this image."""
    buffer = io.BytesIO()
    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(buffer, format="PNG",
                                                            compress_level=PNG_COMPRESS_LEVEL)
    return buffer.getvalue()


class FrameRenderer:
    """Head, animation and renderer for one job, built once per actor."""

    def __init__(self, job: RenderJob):
        head, self.source, _ = job.load()
        self.renderer = make_renderer(job.namespace(), head)

    def render_chunk(self, frames: list[int]) -> list[tuple[int, bytes]]:
        """(frame, PNG bytes) for each frame of the chunk."""
        return [(t, encode_png(render_frame(self.source, self.renderer, t))) for t in frames]

    def pid(self) -> int:
        """The actor's process id (a test kills it to check that no frame is lost)."""
        return os.getpid()
