"""Where the live frames go: a window with the HUD, or a video and a status line on stderr.

Each output is a show listener (rig.show.listener). The window is pygame's, as in
faces_core.render.playback: the renderer draws headless (EGL) and each image is copied to
the window. Without a display the frames are written to a video as they are made. The HUD
(`Hud`) is a listener too: told of each frame before the outputs, it draws the frame's HUD
once for the window and the video, and gives the status line its text.
"""
from __future__ import annotations

import os
import queue
import sys
import threading
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from faces_base.errors import UserError
from rig.show.hud import HudState, draw_hud, hud_lines
from rig.show.listener import ShowListener
from rig.show.loop import FrameReport, PerformanceLoop

if TYPE_CHECKING:
    from rig.show.recording import TakeRecording

#: how often the status line is rewritten on a terminal, and written as a new line off one (a log)
STATUS_EVERY_S = 0.25
STATUS_LOG_EVERY_S = 5.0
#: x264's preset for a video written while the show runs (faces_core.render.video.X264_PRESETS)
LIVE_PRESET = "veryfast"
#: frames waiting for the video's encoder, at most (the show waits beyond this, never drops one)
MAX_QUEUED_BYTES = 64 << 20
#: how often the HUD's figures (frame rate, frame time, latency, elapsed) are taken afresh, in show seconds
FIGURES_EVERY_S = 0.25
#: frame images kept for the storyboard (one every this many seconds), and at most this many
STORYBOARD_EVERY_S = 0.5
MAX_IMAGES = 64


def hud_figures(report: FrameReport, loop: PerformanceLoop, take: TakeRecording | None = None) -> dict[str, Any]:
    """The HUD's figures at one frame: frame rate, frame time, latency p50/p99, the take's elapsed time."""
    stats = loop.stats
    recent = list(stats.recent_latency_ms)
    return {"fps": (stats.frames - 1) / report.time if report.time > 0 and stats.frames > 1 else loop.fps,
            "frame_ms": report.frame_ms,
            "latency_p50_ms": float(np.percentile(recent, 50)) if recent else None,
            "latency_p99_ms": float(np.percentile(recent, 99)) if recent else None,
            "elapsed": report.time if take is not None else 0.0}


def hud_state(report: FrameReport, loop: PerformanceLoop, take: TakeRecording | None = None,
              figures: dict[str, Any] | None = None) -> HudState:
    """The HUD's content for one frame of a running loop (REC while `take` records), with
    `figures` (`hud_figures`) of this frame or an earlier one."""
    from rig.mapping.targets import rest_value

    return HudState(
        values=report.values, rests={t: rest_value(t) for t in report.values},
        devices=[(s.name, s.connected, s.dropped) for s in loop.status.values()],
        recording=take is not None and take.recording, take_name=take.name if take is not None else "",
        **(figures if figures is not None else hud_figures(report, loop, take)))


class Hud(ShowListener):
    """The heads-up display of the latest frame: its state and the frame drawn with it,
    each made at most once a frame, when an output first asks. Its meters, devices and REC
    follow every frame; its figures (`hud_figures`) are taken afresh every
    `FIGURES_EVERY_S` of the show, so they can be read, and so the HUD's texts are mostly
    ones already drawn (hud.text_mask)."""

    def __init__(self, take: TakeRecording | None = None):
        self.take = take
        self._frame: tuple[FrameReport, np.ndarray | None, PerformanceLoop] | None = None
        self._state: HudState | None = None
        self._drawn: np.ndarray | None = None
        self._figures: tuple[float, dict[str, Any]] | None = None     # (show time taken, figures)

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        self._frame, self._state, self._drawn = (report, image, loop), None, None

    @property
    def state(self) -> HudState:
        if self._state is None:
            if self._frame is None:
                raise UserError("the HUD has no frame yet")
            report, _, loop = self._frame
            if self._figures is None or not 0.0 <= report.time - self._figures[0] < FIGURES_EVERY_S:
                self._figures = (report.time, hud_figures(report, loop, self.take))
            self._state = hud_state(report, loop, self.take, self._figures[1])
        return self._state

    def drawn(self) -> np.ndarray:
        """The latest frame's image with the HUD over it."""
        if self._drawn is None:
            image = self._frame[1] if self._frame is not None else None
            if image is None:
                raise UserError("the HUD has no image to draw on (the show does not render)")
            self._drawn = draw_hud(image, self.state)
        return self._drawn


class VideoOutput(ShowListener):
    """Frames (with the HUD, when given one) appended to a video file as they are made.

    The encoder runs beside the show, on a thread of its own, so a frame never waits for it
    (unless `MAX_QUEUED_BYTES` of frames are waiting: then the show waits rather than lose
    one). A frame slot the show made no frame in (a missed slot; a still face in a
    low-latency show) shows the frame before it again, so the video keeps the show's time.
    An MP4 is encoded with x264's `LIVE_PRESET`, which leaves the show more of the machine
    than x264's default would."""

    def __init__(self, path: str | os.PathLike, fps: float, hud: Hud | None = None,
                 preset: str | None = LIVE_PRESET):
        from faces_core.render.video import VideoWriter

        self.writer = VideoWriter(path, fps, preset=preset)
        self.hud = hud
        self.path = Path(self.writer.path)
        self._held: tuple[int, np.ndarray] | None = None     # the newest frame: its slots are not all known yet
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        self._failure: BaseException | None = None

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        if image is None:
            return
        image = self.hud.drawn() if self.hud is not None else image
        if self._held is not None:
            frame, held = self._held
            self._write(held, max(1, report.frame - frame))
        self._held = (report.frame, image)

    def _write(self, image: np.ndarray, slots: int) -> None:
        if self._failure is not None:
            raise self._failure
        if self._queue is None:
            self._queue = queue.Queue(maxsize=max(2, MAX_QUEUED_BYTES // max(1, image.nbytes)))
            self._thread = threading.Thread(target=self._encode, name="faces-video", daemon=True)
            self._thread.start()
        self._queue.put((image, slots))

    def _encode(self) -> None:
        """The encoder's thread: each image once for every slot it holds, until None."""
        while (item := self._queue.get()) is not None:
            if self._failure is None:
                image, slots = item
                try:
                    for _ in range(slots):
                        self.writer.append(image)
                except BaseException as exc:  # noqa: BLE001 - told to the show at its next frame
                    self._failure = exc

    @property
    def written(self) -> bool:
        return self.path.is_file()

    def stopped(self, loop: PerformanceLoop) -> None:
        held, self._held = self._held, None
        if held is not None and self._failure is None:
            self._write(held[1], 1)
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        if self._failure is not None:
            self.writer.discard()
            raise self._failure
        if self.writer.frame_count:
            self.writer.close()
        else:
            self.writer.discard()


class StatusLine(ShowListener):
    """A one-line status on stderr. On a terminal it is rewritten in place a few times a
    second; into a pipe or a log a new line is written every `log_every_s` seconds, and the
    last one when the show stops."""

    def __init__(self, hud: Hud, stream: TextIO | None = None, every_s: float = STATUS_EVERY_S,
                 log_every_s: float = STATUS_LOG_EVERY_S, clock: Callable[[], float] = _time.monotonic):
        self.hud = hud
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s if self.tty else log_every_s
        self.clock = clock
        self._last: float | None = None
        self._shown = False
        self._pending = False

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        now = self.clock()
        self._pending = True
        if self._last is not None and now - self._last < self.every_s:
            return
        self._last = now
        self._write()

    def _write(self) -> None:
        line = " | ".join(hud_lines(self.hud.state))
        self.stream.write(f"{line[:160]:<160}\r" if self.tty else line + "\n")
        self.stream.flush()
        self._shown = True
        self._pending = False

    def stopped(self, loop: PerformanceLoop) -> None:
        if self.tty:
            if self._shown:
                self.stream.write("\n")
                self.stream.flush()
        elif self._pending:          # the log ends with the show's last state
            self._write()


class Window(ShowListener):
    """A pygame window showing each frame with the HUD; closing it (or Esc, q) stops the show."""

    def __init__(self, size: tuple[int, int], hud: Hud, caption: str = "FACES perform"):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        os.environ.setdefault("SDL_FRAMEBUFFER_ACCELERATION", "0")
        import pygame

        self.pygame = pygame
        self.size = size
        self.hud = hud
        self.closed = False
        try:
            pygame.display.init()
            self.screen = pygame.display.set_mode(size)
            pygame.display.set_caption(caption)
        except pygame.error as exc:
            pygame.display.quit()
            raise UserError(f"cannot open the performance window: {exc} (use --headless)") from None

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        pygame = self.pygame
        if image is not None:
            shown = self.hud.drawn()
            self.screen.blit(pygame.image.frombuffer(shown.tobytes(), self.size, "RGB"), (0, 0))
            pygame.display.flip()
        for event in pygame.event.get():
            if event.type == pygame.QUIT or (event.type == pygame.KEYDOWN
                                             and event.key in (pygame.K_ESCAPE, pygame.K_q)):
                self.closed = True
        if self.closed:
            loop.stop()

    def stopped(self, loop: PerformanceLoop) -> None:
        self.close()

    def close(self) -> None:
        self.pygame.display.quit()


class Storyboard(ShowListener):
    """Frame images kept for a storyboard: one every `every_s` seconds; past MAX_IMAGES,
    every other one is let go and the rest kept twice as far apart (any length of show)."""

    def __init__(self, fps: float, every_s: float = STORYBOARD_EVERY_S):
        self.every = max(1, int(round(every_s * fps)))
        self.images: list[tuple[int, np.ndarray]] = []

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        if image is not None and report.frame % self.every == 0:
            self.images.append((report.frame, image))
            if len(self.images) >= MAX_IMAGES:
                self.images = self.images[::2]
                self.every *= 2


def choose_outputs(*, headless: bool, size: tuple[int, int], fps: float, video: Path | None,
                   status: bool = True, take: TakeRecording | None = None) -> list[ShowListener]:
    """The HUD, then a window when there is a display and not `headless` (and the video
    beside it when a path is given); otherwise the video (when a path is given) and the
    status line."""
    from faces_core.render.playback import has_display

    hud = Hud(take)
    outputs: list[ShowListener] = [hud]
    windowed = not headless and has_display()
    try:
        if windowed:
            outputs.append(Window(size, hud))
        if video is not None:
            outputs.append(VideoOutput(video, fps, hud))
        if status and not windowed:
            outputs.append(StatusLine(hud))
    except BaseException:
        for output in outputs:            # a window already open is closed again
            if isinstance(output, Window):
                output.close()
        raise
    return outputs
