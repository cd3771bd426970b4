"""An overdub pass: a script plays while the mapping's controls record onto some of its targets.

The script plays frame by frame (its FrameState each frame; script frame k is the show's
frame k) while the mapping's controls are recorded onto the chosen targets. Until a
control takes over (its soft takeover mode: pickup, scale or jump) its targets follow the
script: each frame the script's values are handed to the mapping (MappingState.set_values),
so a pickup fader is caught where the script is. The face shows the script with the
recorded targets over it (trim: added to it). In touch mode a touch-sensitive fader (a Mackie touch note) that is
let go hands its target back to the script there and then. When the script ends, the recorded tracks
are merged into it (rig.takes.overdub: write, touch, latch or trim, only inside the punch
range when given) and fitted again; every other action of the script is kept as it was.

`OverdubPass` is the show listener that does this; `overdub()` runs a whole pass
(`faces overdub`, the studio's overdub).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from faces_base.errors import UserError
from rig.show.listener import ShowListener

if TYPE_CHECKING:
    from faces_core.animate.sequence import FacialSequence, FrameState
    from rig.mapping.state import MappingState
    from rig.show.loop import FrameReport, PerformanceLoop


@dataclass
class OverdubResult:
    """What a pass did: the targets recorded, the script's frames, the frames the loop made
    and missed, the recorded tracks (per target, one value a script frame), where each
    control was moving, and the merged script (written to `out`)."""

    targets: list[str]
    frames: int
    frames_played: int
    missed_frames: int
    recorded: dict[str, np.ndarray]
    moving: dict[str, np.ndarray]
    sequence: FacialSequence
    out: Path
    #: messages (MIDI) or output reports (HID) sent to each motorised surface (`feedback = true`)
    feedback_sent: dict[str, int] = field(default_factory=dict)


def script_values(state: FrameState, gaze_names: list[str]) -> dict[str, float]:
    """A script's FrameState as target values (what rig.mapping.targets.frame_state turns back into it)."""
    from rig.takes.overdub import target_values

    values: dict[str, float] = dict(state.intensities)
    values.update(state.tint)
    for name in gaze_names + ["pupil"]:
        values[name] = target_values(state, name)
    return values


class OverdubPass(ShowListener):
    """Plays `base` under the show and records `targets` from the mapping's controls; see
    the module docstring."""

    def __init__(self, base: FacialSequence, state: MappingState, targets: Sequence[str], mode: str):
        from rig.mapping.targets import gaze_targets

        self.base = base
        self.state = state
        self.targets = list(targets)
        self.mode = mode
        self.n = base.last_frame + 1
        gaze_names = gaze_targets()
        self.script_at = [script_values(base.state(k), gaze_names) for k in range(self.n)]
        self.recorded = {t: np.zeros(self.n) for t in self.targets}
        self.engaged = {t: np.zeros(self.n, dtype=bool) for t in self.targets}
        self.touched = {t: np.zeros(self.n, dtype=bool) for t in self.targets}
        self.filled = np.zeros(self.n, dtype=bool)
        #: touch mode: the targets whose touch-sensitive control was held at the last frame
        self.held: set[str] = set()
        #: the script frame last played
        self.frame = 0

    def frame_starting(self, frame: int, t: float, loop: PerformanceLoop) -> None:
        if self.mode == "trim":
            return  # trim records the control's own value: an offset from rest
        k = min(frame, self.n - 1)
        if self.mode == "touch":
            # a touch-sensitive fader let go hands its target back to the script, as a desk's
            # touch mode does (a motorised fader is then taken back along the script)
            released = {tgt for tgt in self.held if not self.state.touched(tgt)}
            self.held = {tgt for tgt in self.targets if self.state.touched(tgt)}
            if released:
                self.state.set_values({tgt: self.script_at[k].get(tgt, 0.0) for tgt in released})
        # until a control takes over, its targets are where the script is
        waiting = {tgt: self.script_at[k].get(tgt, 0.0) for tgt in self.state.targets if not self.state.engaged(tgt)}
        if waiting:
            self.state.set_values(waiting)

    def face(self, frame: int, values: Mapping[str, float]) -> Mapping[str, float]:
        merged = dict(self.script_at[min(frame, self.n - 1)])
        for tgt in self.targets:
            merged[tgt] = merged.get(tgt, 0.0) + values[tgt] if self.mode == "trim" else values[tgt]
        return merged

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        k = report.frame
        self.frame = min(k, self.n - 1)
        if k >= self.n:
            return
        for tgt in self.targets:
            self.recorded[tgt][k] = report.values[tgt]
            self.engaged[tgt][k] = self.state.engaged(tgt)
            self.touched[tgt][k] = self.state.touched(tgt)
        self.filled[k] = True

    def merge(self, punch: tuple[int, int] | None, tolerance: float) -> tuple[FacialSequence, dict, dict]:
        """The script with the recorded tracks merged in, the tracks, and where each moved."""
        from rig.takes.overdub import HOLD_FRAMES, overdub_sequence, touched_frames

        recorded, engaged, touched = self.recorded, self.engaged, self.touched
        # frames the loop missed hold the value of the frame before
        for tgt in self.targets:
            last = (self.script_at[0].get(tgt, 0.0), False, False)
            for k in range(self.n):
                if self.filled[k]:
                    last = (recorded[tgt][k], engaged[tgt][k], touched[tgt][k])
                else:
                    recorded[tgt][k], engaged[tgt][k], touched[tgt][k] = last
        # a control is moving where it drives its target and its value changes (and a few frames
        # after: a hand resting on a fader), or while its touch sensor is held
        moving = {t: engaged[t] & (touched_frames(recorded[t], HOLD_FRAMES) | touched[t]) for t in self.targets}
        if self.mode == "trim":
            # trim records offsets: the control's value beyond its rest (a centred control: 0)
            from rig.mapping.targets import rest_value

            recorded = {t: v - rest_value(t) for t, v in recorded.items()}
        merged = overdub_sequence(self.base, recorded, self.targets, self.mode, punch, tolerance, moving=moving)
        return merged, recorded, moving


def overdub(script: Path, mapping_path: Path, targets: list[str], *, mode: str = "write",
            punch: tuple[int, int] | None = None, out: Path, tolerance: float = 0.01, headless: bool = True,
            video: Path | None = None, size: tuple[int, int] = (256, 256), keep_going: bool = False,
            render: bool = True, head: str | None = None,
            listeners: Sequence[ShowListener] = ()) -> OverdubResult:
    """Play `script`, record `targets` from the mapping's controls, merge, write `out`.
    `listeners` follow the pass after it (the studio shows the face from their frames)."""
    from faces_core.animate.script import read_facial_script, write_script
    from rig.mapping.state import load_mapping
    from rig.mapping.targets import check_target
    from rig.show.show import Show
    from rig.takes.overdub import check_mode

    check_mode(mode)
    chosen = [check_target(t) for t in targets]
    if not chosen:
        raise UserError("--targets: name at least one target, e.g. AU12")
    base = read_facial_script(script)
    mapping = load_mapping(mapping_path)
    undriven = [t for t in chosen if t not in mapping.targets]
    if undriven:
        raise UserError(f"{mapping_path}: no control of the mapping drives {', '.join(undriven)}; "
                        f"it drives: {', '.join(mapping.targets)}")
    n = base.last_frame + 1
    if punch is not None and punch[0] >= n:
        raise UserError(f"--punch {punch[0]}:{punch[1]} starts after the script's last frame {n - 1}")
    fps = float(base.fps)
    with Show.open(mapping, head=head, fps=fps, size=size, render=render, keep_going=keep_going,
                   headless=headless, video=video, status=False) as show:
        dub = OverdubPass(base, show.state, chosen, mode)
        show.listen(dub)
        for listener in listeners:
            show.listen(listener)
        show.run(duration=n / fps)
    merged, recorded, moving = dub.merge(punch, tolerance)
    write_script(merged, out)
    return OverdubResult(targets=chosen, frames=n, frames_played=show.stats.frames,
                         missed_frames=show.stats.missed_frames, recorded=recorded, moving=moving,
                         sequence=merged, out=Path(out),
                         feedback_sent=dict(show.feedback.sent) if show.feedback is not None else {})
