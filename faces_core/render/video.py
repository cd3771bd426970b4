"""Writing rendered sequences as video: MP4 (H.264 through imageio-ffmpeg) or animated
GIF (Pillow), chosen by the file's suffix. Frames stream in one at a time; the file is
written under a temporary name and renamed when complete."""
from __future__ import annotations

import logging
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from PIL import Image

from faces_base.errors import UserError
from faces_base.textfile import new_file_mode

VIDEO_SUFFIXES: tuple[str, ...] = (".mp4", ".gif")
#: x264's speed presets, fastest first (each slower one spends more time for a smaller file)
X264_PRESETS: tuple[str, ...] = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow",
                                 "slower", "veryslow")
log = logging.getLogger(__name__)


def check_video_path(path: str | os.PathLike) -> Path:
    """The path, if its suffix names a format this writer makes."""
    target = Path(path)
    if target.suffix.lower() not in VIDEO_SUFFIXES:
        raise UserError(f"{target}: video files must end in {' or '.join(VIDEO_SUFFIXES)}")
    return target


class VideoWriter:
    """Append frames, then close (or use as a context manager) to finish the file.

    An exception inside the `with` block discards the partial file."""

    def __init__(self, path: str | os.PathLike, fps: float, preset: str | None = None):
        """`preset`: x264's speed preset for an MP4 ("veryfast" for frames made live, where
        the encoder shares the machine with the show; None: x264's own, "medium")."""
        self.path = check_video_path(path)
        if preset is not None and preset not in X264_PRESETS:
            raise UserError(f"x264 preset must be one of {', '.join(X264_PRESETS)}, got {preset!r}")
        self.preset = preset
        if not fps > 0:
            raise UserError(f"fps must be positive, got {fps}")
        self.fps = float(fps)
        self.frame_count = 0
        self._kind = self.path.suffix.lower()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self._kind,
                                       dir=self.path.parent)
        except OSError as exc:
            raise UserError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        os.close(fd)
        self._tmp = Path(tmp)
        self._gif_frames: list[Image.Image] = []
        self._mp4 = None
        self._size: tuple[int, int] | None = None

    def append(self, image: np.ndarray) -> None:
        """Add one (h, w, 3) uint8 frame; every frame must have the first one's size."""
        image = np.asarray(image, dtype=np.uint8)
        size = image.shape[:2]
        if self._size is None:
            self._size = size
        elif size != self._size:
            raise ValueError(f"video frames must all be {self._size}, got {size}")
        if self._kind == ".gif":
            self._gif_frames.append(Image.fromarray(image).quantize(colors=256, dither=Image.Dither.NONE))
        else:
            if self._mp4 is None:
                import imageio.v2 as imageio

                self._mp4 = imageio.get_writer(
                    self._tmp, format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                    pixelformat="yuv420p", macro_block_size=1, ffmpeg_log_level="error",
                    output_params=["-movflags", "+faststart",
                                   *(["-preset", self.preset] if self.preset else [])])
            self._mp4.append_data(_even(image))
        self.frame_count += 1

    def close(self) -> Path:
        """Finish the file and move it into place; returns its path."""
        if self.frame_count == 0:
            self.discard()
            raise UserError(f"{self.path}: no frames to write")
        if self._kind == ".gif":
            first, *rest = self._gif_frames
            duration = max(20, int(round(1000.0 / self.fps / 10.0)) * 10)
            first.save(self._tmp, format="GIF", save_all=True, append_images=rest,
                       duration=duration, loop=0, disposal=1)
            self._gif_frames = []
        else:
            self._mp4.close()
            self._mp4 = None
        os.chmod(self._tmp, new_file_mode(self.path))
        os.replace(self._tmp, self.path)
        return self.path

    def discard(self) -> None:
        """Stop the encoder and drop the partial file: nothing is moved into place (as an
        exception inside the `with` block does)."""
        if self._mp4 is not None:
            try:
                self._mp4.close()
            except (OSError, RuntimeError) as exc:  # ffmpeg gone or failed: the file is discarded anyway
                log.warning("%s: ffmpeg did not finish cleanly while the partial video was discarded: %s",
                            self.path, exc)
            self._mp4 = None
        self._gif_frames = []
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()


def write_video(path: str | os.PathLike, images: Iterable[np.ndarray], fps: float) -> Path:
    """Write all `images` to one video file."""
    with VideoWriter(path, fps) as writer:
        for image in images:
            writer.append(image)
    return writer.path


def _even(image: np.ndarray) -> np.ndarray:
    """H.264 in yuv420p needs even sides: repeat the last row/column when odd."""
    h, w = image.shape[:2]
    if h % 2 or w % 2:
        image = np.pad(image, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
    return image
