"""The live rig run from the studio: a show on a thread, its figures for the page.

A `RigSession` runs rig.show.performance.perform (headless, no renderer of its own: the
studio's viewport shows the face) for a mapping file in the workspace, optionally
recording a take folder in the workspace. An `OverdubSession` runs an overdub pass of the
open script (rig.show.overdub_pass.overdub). Both are show listeners: each frame's face
goes to the page (`on_report` / `on_values`), and the page asks for `status()`.

What the studio uses: `start()`, `stop()`, `running`, `status()`, `error`; an overdub pass
ends by calling its `on_done` with an `OverdubDone` (the merged script, or why it stopped).
"""
from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from faces_base.errors import UserError
from rig.show.listener import ShowListener

if TYPE_CHECKING:
    from rig.show.feedback import FaderFeedback
    from rig.show.loop import FrameReport, PerformanceLoop
    from rig.show.overdub_pass import OverdubResult
    from rig.show.performance import PerformResult
    from rig.show.recording import TakeRecording


def _reason(exc: BaseException) -> str:
    """Why a show stopped, in the one line the page shows."""
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


@dataclass(frozen=True)
class OverdubDone:
    """An overdub pass is over: `out` written with `result`, or `error` saying why not."""

    out: Path
    result: OverdubResult | None = None
    error: str | None = None

    @property
    def written(self) -> bool:
        return self.error is None and self.result is not None


class ShowSession(ShowListener, ABC):
    """A show run on its own thread; the loop is known once the show starts."""

    name = "studio show"

    def __init__(self) -> None:
        self.loop: PerformanceLoop | None = None
        self.error: str | None = None
        self._stop_asked = False
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._thread_main, name=self.name, daemon=True)

    # -- what the studio calls ----------------------------------------------------------
    def start(self, timeout: float = 60.0) -> None:
        """Start the show and wait (up to `timeout`) until it runs; a show that could not
        start raises its reason."""
        self._thread.start()
        self._ready.wait(timeout)
        if self.error:
            raise UserError(self.error)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> None:
        """Wait for the show to end by itself (an overdub pass at the end of its script)."""
        self._thread.join(timeout)

    def stop(self, *, wait: bool = True, timeout: float = 60.0) -> None:
        """End the show; with `wait`, until what it writes (take, script) is there."""
        self._stop_asked = True
        if self.loop is not None:
            self.loop.stop()
        if wait and self._thread.is_alive():
            self._thread.join(timeout)

    def status(self) -> dict[str, Any]:
        """Devices, latency and frames for the page."""
        loop = self.loop
        if loop is None:
            return {}
        return {"devices": [{"name": s.name, "url": s.url, "kind": s.kind, "connected": s.connected,
                             "events": s.events} for s in loop.status.values()],
                "latency_ms": loop.stats.latency.percentiles(), "frames": loop.stats.frames}

    # -- the show -----------------------------------------------------------------------
    def started(self, loop: PerformanceLoop) -> None:
        self.loop = loop
        if self._stop_asked:
            loop.stop()
        self._ready.set()

    def _thread_main(self) -> None:
        try:
            self._run()
        except Exception as exc:  # noqa: BLE001 - the page shows why the show stopped
            self.error = _reason(exc)
            self._failed()
        finally:
            self._ready.set()

    @abstractmethod
    def _run(self) -> None:
        """The show, start to finish (on the session's thread)."""

    def _failed(self) -> None:
        """After the show stopped on an error (`self.error` says why)."""


class RigSession(ShowSession):
    """One show of the live rig; see the module docstring."""

    name = "studio rig"

    def __init__(self, mapping: Path, take: Path | None, on_report: Callable[[FrameReport], None],
                 head: str | None = None):
        from rig.mapping.state import load_mapping

        self.mapping_path = mapping
        self.mapping = load_mapping(mapping)        # a bad file is refused before anything starts
        self.take = take
        self.head = head
        self._on_report = on_report
        self.report: FrameReport | None = None
        self.result: PerformResult | None = None
        self._recording: TakeRecording | None = None
        super().__init__()

    def _run(self) -> None:
        from rig.show.performance import PerformOptions, perform

        options = PerformOptions(headless=True, record=self.take, render=False, status=False,
                                 storyboard=False, script=self.take is not None, head=self.head,
                                 keep_going=True)
        self.result = perform(self.mapping_path, options, listeners=[self])

    def started(self, loop: PerformanceLoop) -> None:
        from rig.show.recording import TakeRecording

        self._recording = next((x for x in loop.listeners if isinstance(x, TakeRecording)), None)
        super().started(loop)

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        self.report = report
        self._on_report(report)

    @property
    def feedback(self) -> FaderFeedback | None:
        """The show's motorised surfaces (`feedback = true` devices), once it runs; else None."""
        from rig.show.feedback import FaderFeedback

        loop = self.loop
        if loop is None or not self.running:
            return None
        return next((x for x in loop.listeners if isinstance(x, FaderFeedback)), None)

    def status(self) -> dict[str, Any]:
        """Devices, meters and latency for the page."""
        report = self.report
        out: dict[str, Any] = {"mapping": self.mapping_path.name, "running": self.running,
                               "take": self.take.name if self.take else None, "error": self.error}
        out.update(super().status())
        if self.loop is not None:
            out["recording"] = self._recording is not None and self._recording.recording
        if report is not None:
            out["values"] = {k: round(float(v), 4) for k, v in report.values.items()}
            out["frame_latency_ms"] = report.latency_ms
        if self.result is not None and self.result.script is not None:
            out["script"] = str(self.result.script)
        return out


class OverdubSession(ShowSession):
    """An overdub pass of the open script on a thread: the script plays at its frame rate
    while the mapping's controls record the chosen targets; the merged script is written
    to `out`, and `on_done` is told (also when the pass failed)."""

    name = "studio overdub"

    def __init__(self, script: Path, mapping: Path, targets: list[str], mode: str,
                 punch: tuple[int, int] | None, out: Path, on_values: Callable[[dict[str, float]], None],
                 on_done: Callable[[OverdubDone], None] | None = None):
        from rig.mapping.state import load_mapping
        from rig.mapping.targets import check_target
        from rig.takes.overdub import check_mode

        load_mapping(mapping)
        check_mode(mode)
        self.targets = [check_target(t) for t in targets]
        if not self.targets:
            raise UserError("overdub: name at least one target, e.g. AU12")
        self.mapping_path, self.script, self.mode, self.punch, self.out = mapping, script, mode, punch, out
        self._on_values = on_values
        self._on_done = on_done
        self.frame = 0
        self.done: OverdubDone | None = None
        self.take = None
        super().__init__()

    def start(self, timeout: float = 0.0) -> None:
        """Start the pass without waiting for it: `on_done` tells how it ended."""
        self._thread.start()

    @property
    def running(self) -> bool:
        """Until the pass is over (`on_done` is told after it is no longer running)."""
        return super().running and self.done is None

    def _run(self) -> None:
        from rig.show.overdub_pass import overdub

        result = overdub(self.script, self.mapping_path, self.targets, mode=self.mode, punch=self.punch,
                         out=self.out, render=False, keep_going=True, listeners=[self])
        self._finish(OverdubDone(self.out, result=result))

    def _failed(self) -> None:
        self._finish(OverdubDone(self.out, error=self.error))

    def _finish(self, done: OverdubDone) -> None:
        self.done = done
        if self._on_done is not None:
            self._on_done(done)

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        self.frame = report.frame
        self._on_values(report.shown)

    def status(self) -> dict[str, Any]:
        loop = self.loop
        out: dict[str, Any] = {"mapping": self.mapping_path.name, "running": self.running, "take": None,
                               "error": self.error, "overdub": {"targets": self.targets, "mode": self.mode,
                                                                "frame": self.frame, "out": self.out.name,
                                                                "done": self.done is not None and self.done.written}}
        out.update(super().status())
        if loop is not None:
            out["values"] = {t: round(float(loop.last_values.get(t, 0.0)), 4) for t in self.targets}
        return out
