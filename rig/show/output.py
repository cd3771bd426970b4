"""Where the live frames go: a window with the HUD, or a video and a status line on stderr.

The window is pygame's, as in faces_core.render.playback: the renderer draws headless
(EGL) and each image is copied to the window. Without a display the frames are written
to a video as they are made.
"""
from __future__ import annotations

import os
import sys
import time as _time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from faces_base.errors import UserError
from rig.show.hud import HudState, draw_hud, hud_lines
from rig.show.loop import FrameReport, FrameSink, PerformanceLoop


def hud_state(report: FrameReport, loop: PerformanceLoop) -> HudState:
    """The HUD's content for one frame of a running loop."""
    from rig.mapping.targets import rest_value

    stats = loop.stats
    recent = list(stats.recent_latency_ms)
    fps = (stats.frames - 1) / report.time if report.time > 0 and stats.frames > 1 else loop.fps
    rests = {t: rest_value(t) for t in report.values}
    return HudState(
        values=report.values, rests=rests, fps=fps, frame_ms=report.frame_ms,
        latency_p50_ms=float(np.percentile(recent, 50)) if recent else None,
        latency_p99_ms=float(np.percentile(recent, 99)) if recent else None,
        devices=[(s.name, s.connected, s.dropped) for s in loop.status.values()],
        recording=report.recording, take_name=report.take_name, elapsed=report.elapsed)


class VideoSink(FrameSink):
    """Frames (with the HUD) appended to a video file as they are made."""

    def __init__(self, path: str | os.PathLike, fps: float, *, hud: bool = True):
        from faces_core.render.video import VideoWriter

        self.writer = VideoWriter(path, fps)
        self.hud = hud
        self.path = self.writer.path

    def show(self, image: np.ndarray, report: FrameReport, loop: PerformanceLoop) -> None:
        self.writer.append(draw_hud(image, hud_state(report, loop)) if self.hud else image)

    def close(self) -> None:
        if self.writer.frame_count:
            self.writer.close()
        else:
            self.writer._discard()


class StatusLine(FrameSink):
    """A one-line status on stderr, rewritten a few times a second."""

    def __init__(self, stream: TextIO | None = None, every_s: float = 0.25):
        self.stream = stream or sys.stderr
        self.every_s = every_s
        self._last = 0.0
        self._shown = False

    def show(self, image: np.ndarray, report: FrameReport, loop: PerformanceLoop) -> None:
        now = _time.monotonic()
        if now - self._last < self.every_s:
            return
        self._last = now
        line = " | ".join(hud_lines(hud_state(report, loop)))
        end = "\r" if self.stream.isatty() else "\n"
        self.stream.write(f"{line[:160]:<160}{end}" if end == "\r" else line + end)
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown and self.stream.isatty():
            self.stream.write("\n")
            self.stream.flush()


class WindowSink(FrameSink):
    """A pygame window showing each frame with the HUD; closing it (or Esc, q) stops the show."""

    def __init__(self, size: tuple[int, int], caption: str = "FACES perform"):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        os.environ.setdefault("SDL_FRAMEBUFFER_ACCELERATION", "0")
        import pygame

        self.pygame = pygame
        self.size = size
        self._closed = False
        try:
            pygame.display.init()
            self.screen = pygame.display.set_mode(size)
            pygame.display.set_caption(caption)
        except pygame.error as exc:
            pygame.display.quit()
            raise UserError(f"cannot open the performance window: {exc} (use --headless)") from None

    def show(self, image: np.ndarray, report: FrameReport, loop: PerformanceLoop) -> None:
        pygame = self.pygame
        shown = draw_hud(image, hud_state(report, loop))
        self.screen.blit(pygame.image.frombuffer(shown.tobytes(), self.size, "RGB"), (0, 0))
        pygame.display.flip()
        for event in pygame.event.get():
            if event.type == pygame.QUIT or (event.type == pygame.KEYDOWN
                                             and event.key in (pygame.K_ESCAPE, pygame.K_q)):
                self._closed = True

    def stop_requested(self) -> bool:
        return self._closed

    def close(self) -> None:
        self.pygame.display.quit()


def choose_sinks(*, headless: bool, size: tuple[int, int], fps: float, video: Path | None,
                 status: bool = True) -> list[Any]:
    """A window when there is a display and not `headless`; otherwise a video (when a path
    is given) and the status line."""
    from faces_core.render.playback import has_display

    sinks: list[Any] = []
    if not headless and has_display():
        sinks.append(WindowSink(size))
        if video is not None:
            sinks.append(VideoSink(video, fps))
        return sinks
    if video is not None:
        sinks.append(VideoSink(video, fps))
    if status:
        sinks.append(StatusLine())
    return sinks
