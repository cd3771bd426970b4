"""Splitting a render's frames into chunks, the unit of work one actor renders and the
unit a resumed run skips."""
from __future__ import annotations

from collections.abc import Sequence

from faces_base.errors import UserError


def split_frames(frames: Sequence[int], chunk: int) -> list[list[int]]:
    """Consecutive runs of at most `chunk` frames, in order."""
    if chunk <= 0:
        raise UserError(f"--chunk must be a positive number of frames, got {chunk}")
    frames = list(frames)
    return [frames[i:i + chunk] for i in range(0, len(frames), chunk)]
