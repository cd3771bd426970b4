"""The live rig run from the studio: `faces perform` on a thread, its figures for the page.

A `RigSession` runs rig.show.performance.perform (headless, no renderer of its own: the
studio's viewport shows the face) for a mapping file in the workspace, optionally
recording a take folder in the workspace. Every frame report (target values, latency)
is kept for the page; `stop()` ends the show, after which the take's script (take.scr)
is there to open in the timeline.
"""
from __future__ import annotations

import threading
from pathlib import Path
from collections.abc import Callable
from typing import Any

from faces_base.errors import UserError


def _reason(exc: BaseException) -> str:
    """Why a show stopped, in the one line the page shows."""
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _loop_status(loop: Any) -> dict[str, Any]:
    """The running loop's devices, latency and frame count, as the page shows them."""
    return {"devices": [{"name": s.name, "url": s.url, "kind": s.kind, "connected": s.connected,
                         "events": s.events} for s in loop.status.values()],
            "latency_ms": loop.stats.latency.percentiles(), "frames": loop.stats.frames}


class _ShowThread:
    """A loop run on its own thread (`self._thread`), which sets `self.loop` once it runs."""

    loop: Any = None
    _thread: threading.Thread

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> None:
        """Wait for the show to end by itself (an overdub pass at the end of its script)."""
        self._thread.join(timeout)

    def stop(self, timeout: float = 60.0) -> None:
        """End the loop and wait for what it writes (take, script) to be there."""
        if self.loop is not None:
            self.loop.stop()
        self._thread.join(timeout)


class RigSession(_ShowThread):
    """One show of the live rig; see the module docstring."""

    def __init__(self, mapping: Path, take: Path | None, on_report: Callable[[Any], None], head: str | None = None):
        from rig.mapping.state import load_mapping

        self.mapping_path = mapping
        self.mapping = load_mapping(mapping)        # a bad file is refused before anything starts
        self.take = take
        self.head = head
        self._on_report = on_report
        self.loop = None
        self.report = None
        self.result = None
        self.error: str | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="studio rig", daemon=True)

    def start(self, timeout: float = 60.0) -> None:
        self._thread.start()
        self._ready.wait(timeout)
        if self.error:
            raise UserError(self.error)

    def _run(self) -> None:
        from rig.show.performance import PerformOptions, perform

        options = PerformOptions(headless=True, record=self.take, render=False, status=False,
                                 storyboard=False, script=self.take is not None, head=self.head,
                                 keep_going=True)

        def on_loop(loop: Any) -> None:
            self.loop = loop
            self._ready.set()

        def on_report(report: Any) -> None:
            self.report = report
            self._on_report(report)

        try:
            self.result = perform(self.mapping_path, options, on_report=on_report, on_loop=on_loop)
        except Exception as exc:  # noqa: BLE001 - the page shows why the rig stopped
            self.error = _reason(exc)
        finally:
            self._ready.set()

    def status(self) -> dict[str, Any]:
        """Devices, meters and latency for the page."""
        loop, report = self.loop, self.report
        out: dict[str, Any] = {"mapping": self.mapping_path.name, "running": self.running,
                               "take": self.take.name if self.take else None, "error": self.error}
        if loop is not None:
            out.update(_loop_status(loop))
            out["recording"] = loop.recording
        if report is not None:
            out["values"] = {k: round(float(v), 4) for k, v in report.values.items()}
            out["frame_latency_ms"] = report.latency_ms
        if self.result is not None and self.result.script is not None:
            out["script"] = str(self.result.script)
        return out


class OverdubSession(_ShowThread):
    """An overdub pass of the open script (rig.commands.overdub.overdub) on a thread: the
    script plays at its frame rate while the mapping's controls record the chosen targets;
    the merged script is written to `out`. Same face as RigSession for the studio."""

    def __init__(self, script: Path, mapping: Path, targets: list[str], mode: str,
                 punch: tuple[int, int] | None, out: Path, on_values: Callable[[dict], None]):
        from rig.mapping.state import load_mapping
        from rig.takes.overdub import check_mode
        from rig.mapping.targets import check_target

        load_mapping(mapping)
        check_mode(mode)
        self.targets = [check_target(t) for t in targets]
        if not self.targets:
            raise UserError("overdub: name at least one target, e.g. AU12")
        self.mapping_path, self.script, self.mode, self.punch, self.out = mapping, script, mode, punch, out
        self._on_values = on_values
        self.loop = None
        self.frame = 0
        self.done = False
        self.error: str | None = None
        self.take = None
        self._thread = threading.Thread(target=self._run, name="studio overdub", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        from rig.commands.overdub import overdub

        def on_values(frame: int, values: dict) -> None:
            self.frame = frame
            self._on_values(values)

        def on_loop(loop: Any) -> None:
            self.loop = loop

        try:
            overdub(self.script, self.mapping_path, self.targets, mode=self.mode, punch=self.punch,
                    out=self.out, render=False, keep_going=True, on_values=on_values, on_loop=on_loop)
            self.done = True
        except Exception as exc:  # noqa: BLE001 - the page shows why the pass stopped
            self.error = _reason(exc)

    def status(self) -> dict[str, Any]:
        loop = self.loop
        out: dict[str, Any] = {"mapping": self.mapping_path.name, "running": self.running, "take": None,
                               "error": self.error, "overdub": {"targets": self.targets, "mode": self.mode,
                                                                "frame": self.frame, "out": self.out.name,
                                                                "done": self.done}}
        if loop is not None:
            out.update(_loop_status(loop))
            out["values"] = {t: round(float(loop.last_values.get(t, 0.0)), 4) for t in self.targets}
        return out
