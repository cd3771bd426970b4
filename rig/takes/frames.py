"""A recorded take as an animation: its frames.tsv rows, frame by frame, on a head.

Exporting a take this way carries every recorded frame as it was performed (a take's
script, `faces take script`, is a fitted approximation). A frame number the take skipped
(the loop dropped it) holds the row before it, as the live face did.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from faces_base.errors import UserError
from faces_core.animate.sequence import FrameState
from rig.mapping.targets import check_target, frame_state


class RecordedTake(Protocol):
    """What is read from a take folder (rig.takes.take.Take): frames and one column per target."""

    targets: list[str]
    frames: np.ndarray
    values: np.ndarray
    fps: float


class TakeAnimation:
    """first_frame, last_frame, fps, head and frame(t) of a take, like an Animation."""

    def __init__(self, take: RecordedTake, head: Any = None):
        if head is None:
            from faces_core.head.load import load_head

            head = load_head()
        frames = np.asarray(take.frames, dtype=np.int64)
        if not len(frames):
            raise UserError("the take has no frames")
        for target in take.targets:
            check_target(target)
        self.head = head
        self.fps = float(take.fps)
        self.targets: Sequence[str] = list(take.targets)
        self._frames = frames
        self._values = np.asarray(take.values, dtype=np.float64)
        self._engine = None

    @property
    def first_frame(self) -> int:
        return int(self._frames[0])

    @property
    def last_frame(self) -> int:
        return int(self._frames[-1])

    def state(self, t: float) -> FrameState:
        """The face the take asked for at frame t (the last row at or before it)."""
        row = max(int(np.searchsorted(self._frames, t, side="right")) - 1, 0)
        return frame_state(dict(zip(self.targets, self._values[row].tolist())), float(t))

    def engine_at(self, t: float):
        if self._engine is None:
            from faces_core.engine.engine import Engine

            self._engine = Engine(self.head)
        return self._engine

    def frame(self, t: float):
        state = self.state(t)
        return self.engine_at(t).evaluate(state.intensities, gaze=state.gaze, pupil=state.pupil), state
