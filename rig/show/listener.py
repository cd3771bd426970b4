"""What follows a show as it runs: the window, the video, the take, the HUD, OSC out...

The performance loop makes frames; everything else listens. A `ShowListener` is told of
each event the loop has, in the order the listeners were given, and does nothing for the
events it does not override (as python-can's Listener, fed by a Notifier):

- `started`: the loop is about to make its first frame;
- `frame_starting`: a frame is about to take the devices' events (an overdub puts the
  script's values under the controls not yet taken over);
- `device_changed`: a device was lost or came back;
- `command`: a mapping button was pressed (record, marker, punch);
- `face`: what the face shows given the mapping's values (each listener may lay something
  under them; an overdub lays the script);
- `frame_made`: a frame is ready: its figures and its image (None without a renderer);
- `stopped`: the show is over, after its last frame: a listener finishes its file here.

A listener may call `loop.stop()` from any event (the window does when it is closed).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rig.mapping.state import Command
    from rig.show.loop import FrameReport, PerformanceLoop


class ShowListener:
    """Told of every event of a running show; each method does nothing until overridden."""

    def started(self, loop: PerformanceLoop) -> None:
        """The loop is about to make its first frame (its devices are open)."""

    def frame_starting(self, frame: int, t: float, loop: PerformanceLoop) -> None:
        """Frame `frame`, at the clock's time `t`, is about to take the devices' events."""

    def device_changed(self, device: str, connected: bool, time: float, loop: PerformanceLoop) -> None:
        """`device` was lost (connected False) or came back, `time` seconds into the show."""

    def command(self, command: Command, loop: PerformanceLoop) -> None:
        """A mapping button asked for something (record, marker, punch in/out)."""

    def face(self, frame: int, values: Mapping[str, float]) -> Mapping[str, float]:
        """What the face shows for the mapping's `values` (by default, those values)."""
        return values

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        """A frame is ready: its figures, and its image when the show renders."""

    def stopped(self, loop: PerformanceLoop) -> None:
        """The show is over (its last frame made): finish and close what the listener writes."""
