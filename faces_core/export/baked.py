"""An animation's frames evaluated once, for the exporters [issue: face data out].

The engine is non-linear (muscles act one after another on the current positions, the jaw
and lids rotate), so exports carry the evaluated vertex positions of every frame rather
than per-action shapes that a viewer would add up linearly.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from faces_base.errors import UserError
from faces_base.textfile import write_file_atomic
from faces_core.head.head import Head

# One head unit is 0.25 m: the default head (inside [-0.5, 0.5]^3) is life-sized, and the
# midline band of 0.01 units is 2.5 mm (docs/muscles.md: 1 head unit = 250 mm).
METRES_PER_UNIT = 0.25


class FrameSource(Protocol):
    """What the exporters read: an animation (faces_core.animate.animation.Animation) or
    anything else with the same frame-by-frame face."""

    head: Head
    first_frame: int
    last_frame: int
    fps: float

    def frame(self, t: int) -> tuple[Any, Any]: ...

    def state(self, t: int) -> Any: ...


@dataclass
class BakedFrames:
    """Every frame of an animation as the engine made it; frame i is script frame frames[i]."""

    head: Head                      # the animation's (rest) head: topology, materials, groups
    frames: list[int]
    fps: float
    positions: np.ndarray | None    # (F, N, 3) float32; None when only the states were asked for
    normals: np.ndarray | None      # (F, N, 3) float32; None when not asked for
    states: list[Any]               # the FrameState of each frame (intensities, gaze, pupil)

    @property
    def times(self) -> np.ndarray:
        """Seconds from the first exported frame, one per frame."""
        return (np.asarray(self.frames, dtype=np.float64) - self.frames[0]) / self.fps


def frame_numbers(source: FrameSource, frames: Sequence[int] | None = None) -> list[int]:
    """`frames`, or every frame of the source; an empty choice is an error."""
    frames = list(range(int(source.first_frame), int(source.last_frame) + 1) if frames is None else frames)
    if not frames:
        raise UserError("no frames to export")
    return frames


def frame_positions(source: FrameSource, frames: Sequence[int]) -> Iterator[np.ndarray]:
    """Each frame's (N, 3) float32 positions in turn, checked to keep the head's vertex count
    (a point cache can be written as they come, without holding a long take)."""
    n = source.head.vertex_count
    for t in frames:
        positions = source.frame(t)[0].positions
        if positions.shape != (n, 3):
            raise UserError(f"frame {t} has {positions.shape[0]} vertices, the head {n}: "
                            "an export needs one vertex order throughout")
        yield positions


def bake(source: FrameSource, frames: Sequence[int] | None = None, *, geometry: bool = True,
         normals: bool = True) -> BakedFrames:
    """Evaluate `frames` (default: all of the source's) into one BakedFrames. Without
    `geometry` only the states are kept (no frame is evaluated); without `normals` only
    positions and states."""
    frames = frame_numbers(source, frames)
    if not geometry:
        return BakedFrames(source.head, frames, float(source.fps), None, None, [source.state(t) for t in frames])
    n = source.head.vertex_count
    positions = np.empty((len(frames), n, 3), dtype=np.float32)
    normal_array = np.empty((len(frames), n, 3), dtype=np.float32) if normals else None
    states = []
    for i, t in enumerate(frames):
        frame, state = source.frame(t)
        if frame.positions.shape != (n, 3):
            raise UserError(f"frame {t} has {frame.positions.shape[0]} vertices, the head {n}: "
                            "an export needs one vertex order throughout")
        positions[i] = frame.positions
        if normal_array is not None:
            normal_array[i] = frame.normals
        states.append(state)
    return BakedFrames(source.head, frames, float(source.fps), positions, normal_array, states)


def write_atomically(path: Path, write: Callable[[Path], None], what: str) -> None:
    """Call write(temporary path) beside `path`, then rename it over `path`
    (faces_base.textfile.write_file_atomic): a failed export leaves no half file, and a
    missing folder or a failed write is a one-line error."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise UserError(f"cannot write {what} {path}: folder {folder} does not exist")
    try:
        write_file_atomic(path, write, what)
    except OSError as exc:
        raise UserError(f"cannot write {what} {path}: {exc.strerror or exc}") from None


def material_colors(head: Head, colors: dict[str, tuple[float, float, float]] | None) -> dict[str, tuple]:
    """The colour of each of the head's materials: `colors`, else the renderer's palette."""
    if colors is None:
        from faces_core.render.palette import Palette

        palette = Palette.default()
        return {name: tuple(palette.color(name)) for name in head.material_names}
    skin = colors.get("skin", (0.8, 0.8, 0.8))
    return {name: tuple(colors.get(name, skin)) for name in head.material_names}


def vertex_materials(head: Head) -> np.ndarray:
    """(N,) material index per vertex (all skin when the head has none)."""
    if head.vertex_material is None:
        return np.zeros(head.vertex_count, dtype=np.int64)
    return np.asarray(head.vertex_material, dtype=np.int64)


def triangle_materials(head: Head) -> np.ndarray:
    """(M,) material of each triangle: the one most of its corners have (ties: the first
    corner's), so a lip edge triangle is lip when two of its corners are."""
    corner = vertex_materials(head)[np.asarray(head.triangles, dtype=np.int64)]
    a, b, c = corner[:, 0], corner[:, 1], corner[:, 2]
    return np.where((b == c) & (a != b), b, a)
