"""Overdub: new control moves recorded onto some targets of a script, the rest left alone.

The modes are the automation modes of mixing desks:

  write   the recorded value replaces the script's everywhere (in the punch range)
  touch   replaces it while the control is touched or moving; when it stops, the value
          glides back to the script's curve over `glide_frames` (under an easing law)
  latch   the script's curve until the control is first touched, the recorded value
          from then on
  trim    the recorded value is an offset (0 = no change) added to the script's curve

With a punch range (first_frame, last_frame), both inclusive, nothing changes outside it.
`merge_track` is the pure merge of one track; `overdub_sequence` merges the chosen targets
of a FacialSequence and fits them again as keyed curves (rig.takes.fitting), keeping every
other action of the script as it was.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from faces_core.animate import laws
from faces_core.animate.sequence import Action, FacialSequence, FrameState
from faces_base.errors import UserError

MODES = ("write", "touch", "latch", "trim")
GLIDE_FRAMES = 15
HOLD_FRAMES = 6            # a control still for this many frames counts as let go (touch)


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise UserError(f"unknown overdub mode {mode!r}; expected one of: {', '.join(MODES)}")
    return mode


def parse_punch(text: str) -> tuple[int, int]:
    """'A:B' -> (A, B): whole frames, A <= B."""
    try:
        a, b = (int(x) for x in text.split(":"))
    except ValueError:
        raise UserError(f"punch range {text!r}: expected A:B with whole frame numbers, like 120:360") from None
    if a < 0 or b < a:
        raise UserError(f"punch range {text!r}: expected 0 <= A <= B")
    return a, b


def merge_track(base: np.ndarray, new: np.ndarray, moving: np.ndarray, mode: str,
                punch: tuple[int, int] | None = None, glide_frames: int = GLIDE_FRAMES,
                law: str = "accelerate-decelerate") -> np.ndarray:
    """The merged track, frame by frame. `base` and `new` are (frames,) or (frames, dim);
    `moving` says at which frames the control is touched or moving (touch, latch); in trim
    mode `new` is the offset to add."""
    check_mode(mode)
    base = np.asarray(base, dtype=np.float64)
    new = np.asarray(new, dtype=np.float64)
    moving = np.asarray(moving, dtype=bool)
    n = len(base)
    if new.shape != base.shape or moving.shape != (n,):
        raise UserError(f"overdub needs the recorded track and its moves over the script's {n} frames, "
                        f"got {new.shape} and {moving.shape} for {base.shape}")
    inside = np.zeros(n, dtype=bool)
    first, last = (0, n - 1) if punch is None else punch
    if first > last:
        raise UserError(f"punch range {first}:{last}: the last frame is before the first")
    inside[max(0, first):max(0, min(n - 1, last) + 1)] = True
    out = base.copy()
    if mode == "write":
        out[inside] = new[inside]
    elif mode == "trim":
        out[inside] = base[inside] + new[inside]
    elif mode == "latch":
        touched = np.flatnonzero(moving & inside)
        if len(touched):
            latched = inside & (np.arange(n) >= touched[0])
            out[latched] = new[latched]
    else:
        glide = max(1, int(glide_frames))
        released_at = None        # frame the control was let go, and the value it left
        left = None
        for i in np.flatnonzero(inside):
            if moving[i]:
                out[i] = new[i]
                released_at, left = None, new[i]
            elif left is not None:
                if released_at is None:
                    released_at = i
                k = i - released_at + 1
                if k >= glide:
                    left = None
                else:
                    f = laws.fraction(k / glide, law)
                    out[i] = left + (base[i] - left) * f
    return out


def touched_frames(new: np.ndarray, hold_frames: int = HOLD_FRAMES) -> np.ndarray:
    """Where a recorded control was moving: frames where its value changed, and the
    `hold_frames` after each (a hand resting on a fader between moves is still touching)."""
    new = np.asarray(new, dtype=np.float64)
    changed = np.zeros(len(new), dtype=bool)
    if len(new) > 1:
        diff = np.abs(np.diff(new, axis=0))
        changed[1:] = diff.reshape(len(diff), -1).max(axis=1) > 0
    out = changed.copy()
    for k in range(1, hold_frames + 1):
        out[k:] |= changed[:-k] if k < len(changed) else False
    return out


# ---------------------------------------------------------------------- sequences
def target_values(state: FrameState, target: str) -> float:
    """What a frame state asks of one target (the inverse of rig.mapping.targets.frame_state; per-eye
    gaze targets are the eye's offset from the mean of both eyes)."""
    from rig.mapping.targets import GAZE_REST, PUPIL_REST
    if target.startswith("gaze"):
        group, axis = target.split(".")
        i = "xyz".index(axis)
        left, right = _eyes(state, GAZE_REST)
        mean = (left[i] + right[i]) / 2
        if group == "gaze":
            return mean
        return (left if group == "gaze_l" else right)[i] - mean
    if target == "pupil":
        return PUPIL_REST if state.pupil is None else state.pupil
    if target in state.tint:
        return state.tint[target]
    return state.intensities.get(target, 0.0)


def _eyes(state: FrameState, rest: Mapping[str, float]):
    front = tuple(rest[a] for a in "xyz")
    g = state.gaze
    if g is None:
        return front, front
    if isinstance(g, Mapping):
        left = g.get("l") or g.get("r") or front
        right = g.get("r") or g.get("l") or front
        return tuple(left), tuple(right)
    return tuple(g), tuple(g)


def _drives(action: Action, targets: set[str]) -> bool:
    """Whether an action drives one of the targets (gaze: any gaze target, as the eyes' tracks
    are fitted together)."""
    if action.kind == "gaze":
        return any(t.startswith("gaze") for t in targets)
    if action.kind == "pupil":
        return "pupil" in targets
    return action.name in targets


@dataclass
class _Tracks:
    """Take-like values (what rig.takes.fitting reads): targets, frames, values, fps."""

    targets: list[str]
    frames: np.ndarray
    values: np.ndarray
    fps: float


def _recorded(recorded, targets: Sequence[str]) -> dict[str, np.ndarray]:
    if isinstance(recorded, Mapping):
        return {t: np.asarray(recorded[t], dtype=np.float64) for t in targets if t in recorded}
    return {t: np.asarray(recorded.values[:, recorded.targets.index(t)], dtype=np.float64)
            for t in targets if t in recorded.targets}


def overdub_sequence(base: FacialSequence, recorded, targets: Sequence[str], mode: str = "write",
                     punch: tuple[int, int] | None = None, tolerance: float = 0.01,
                     moving: Mapping[str, np.ndarray] | None = None,
                     glide_frames: int = GLIDE_FRAMES) -> FacialSequence:
    """`base` with `targets` merged from `recorded` (a Take, or target -> values per frame,
    frame 0 = the script's frame 0) in `mode`; every other action of `base` is kept as is.

    `moving` (target -> bool per frame) says when each control was touched; by default a
    control counts as touched where its recorded value changes (touched_frames)."""
    from rig.takes.fitting import take_to_sequence
    from rig.mapping.targets import check_target, clamp, gaze_targets

    check_mode(mode)
    chosen = [check_target(t) for t in targets]
    if not chosen:
        raise UserError("overdub needs at least one target")
    tracks = _recorded(recorded, chosen)
    missing = [t for t in chosen if t not in tracks]
    if missing:
        raise UserError(f"the recording has no values for {', '.join(missing)}")
    lengths = {len(v) for v in tracks.values()}
    recorded_frames = max(lengths)
    n = max(base.last_frame + 1, recorded_frames)
    # gaze is fitted per eye from all its targets together, so every gaze target joins in
    refit = list(dict.fromkeys(chosen + ([t for t in gaze_targets()] if any(t.startswith("gaze") for t in chosen)
                                         else [])))
    states = [base.state(f) for f in range(n)]
    columns = {}
    for t in refit:
        base_track = np.array([target_values(s, t) for s in states])
        if t not in tracks:
            columns[t] = base_track
            continue
        new = tracks[t]
        padded = np.zeros(n) if mode == "trim" else base_track.copy()   # beyond the recording: the script as it was
        padded[:len(new)] = new[:n]
        touched = np.zeros(n, dtype=bool)
        touched_rec = (np.asarray(moving[t], dtype=bool) if moving is not None and t in moving
                       else touched_frames(new))
        touched[:len(touched_rec)] = touched_rec[:n]
        merged = merge_track(base_track, padded, touched, mode, punch, glide_frames)
        columns[t] = np.array([clamp(t, v) for v in merged])
    values = np.column_stack([columns[t] for t in refit])
    fitted = take_to_sequence(_Tracks(refit, np.arange(n), values, base.fps), tolerance, whole_take=False)
    out = FacialSequence(fps=base.fps, auto_blink=base.auto_blink)
    keep = set(refit)
    for action in base.actions:
        if not _drives(action, keep):
            out.add(action)
    for action in fitted.actions:
        out.add(action)
    return out
