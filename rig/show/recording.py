"""The take a show records: every frame's values, the buttons' marks and the devices' gaps.

`TakeRecording` is the listener that writes a `rig.takes.take.TakeRecorder`: each frame
made while recording (the record button pauses and resumes it; the raw logs the devices
write run on throughout), a mark for each marker, punch and record button, a gap mark
when a device is lost and when it comes back, record-start at the show's first frame and
record-stop at its last.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rig.show.listener import ShowListener

if TYPE_CHECKING:
    from rig.mapping.state import Command
    from rig.show.loop import FrameReport, PerformanceLoop
    from rig.takes.take import TakeRecorder


class TakeRecording(ShowListener):
    """Writes a show into its take; see the module docstring."""

    def __init__(self, recorder: TakeRecorder, name: str):
        self.recorder = recorder
        self.name = name
        #: the record button pauses the take (frames not written) and resumes it
        self.paused = False
        self.last_time = 0.0
        self.last_frame = 0

    @property
    def recording(self) -> bool:
        return not self.paused

    def started(self, loop: PerformanceLoop) -> None:
        self.recorder.mark("record-start", 0.0, 0)

    def device_changed(self, device: str, connected: bool, time: float, loop: PerformanceLoop) -> None:
        self.recorder.mark("gap-end" if connected else "gap-start", time, loop.frame, device)

    def command(self, command: Command, loop: PerformanceLoop) -> None:
        at = command.time - (loop.t0 or 0.0)
        if command.kind == "marker" and command.pressed:
            self.recorder.mark("marker", at, loop.frame, command.control)
        elif command.kind == "punch":
            self.recorder.mark("punch-in" if command.pressed else "punch-out", at, loop.frame, command.control)
        elif command.kind == "record" and command.pressed:
            self.paused = not self.paused
            self.recorder.mark("record-stop" if self.paused else "record-start", at, loop.frame, command.control)

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        self.last_time, self.last_frame = report.time, report.frame
        if not self.paused:
            self.recorder.write_frame(report.frame, report.time, report.values, report.consumed)

    def stopped(self, loop: PerformanceLoop) -> None:
        try:
            self.recorder.mark("record-stop", self.last_time, max(self.last_frame, 0))
        finally:
            self.recorder.close()
