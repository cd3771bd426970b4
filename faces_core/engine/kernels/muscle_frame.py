"""A frame's soft tissue up to its compression in one compiled call: the muscles' tensions
and pull fractions, the muscle steps that changed since the last frame, the surface drives.

A call from Python pays numba's check of every argument and the Python around it (some
microseconds a call on the default head, whose whole frame is a few tenths of a
millisecond), so the steps a frame always runs one after the other are one call here,
with the arrays they read laid out once per head (faces_core.engine.compiled.CompiledStage:
`state` and `arrays`). The same steps, in the same order, on the same numbers as the calls
they replace (faces_core.engine.kernels.muscle_pulls), so the same frames, bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine.kernels.jit import njit
from faces_core.engine.kernels.muscle_pulls import (add_zone_offsets, listed_tensions_into, muscle_fractions_into,
                                                    muscle_stage, muscle_stage_threaded)


@njit(cache=True)
def _copy(dst: np.ndarray, src: np.ndarray) -> None:
    """dst[:] = src for C-ordered arrays of one shape, element by element (numba's slice
    assignment makes a temporary copy first: several times slower)."""
    d, s = dst.reshape(-1), src.reshape(-1)
    for i in range(d.shape[0]):
        d[i] = s[i]


@njit(cache=True)
def run_steps(pos: np.ndarray, fracs: np.ndarray, first: int, last: int, arrays: tuple, threads: int) -> None:
    """Muscle steps first..last-1 of a stage (`arrays`: CompiledStage.arrays), in place."""
    if first >= last:
        return
    kinds, starts, shared, idx, factor, origins, a, b, n, prm, steps, scratch, lane_index, lanes, bounds, lane_first = \
        arrays
    if threads > 1:
        muscle_stage_threaded(pos, kinds, starts, shared, idx, factor, origins, a, b, n, prm, fracs,
                              steps[first:last + 1], scratch, lane_index, lanes, bounds, lane_first)
        return
    muscle_stage(pos, kinds, starts, shared, idx, factor, origins, a, b, n, prm, fracs, steps[first:last + 1],
                 scratch, lane_index, lanes)


@njit(cache=True)
def stage_from_rest_into(pos: np.ndarray, rest: np.ndarray, copy_rest: bool, tensions: np.ndarray,
                         elasticity: float, state: tuple, arrays: tuple, threads: int) -> None:
    """faces_core.engine.compiled.CompiledStage.apply from the rest shape, in one call: the
    pull fractions of this frame; the positions kept after the steps before the last such
    frame's first change when this frame's steps before them are the same (else the rest
    shape, copied into pos first with `copy_rest`, or pos as it is: the rest shape); then
    the steps to this frame's first change, whose positions are kept for the next frame,
    then the others.

    `state` (CompiledStage.state): order, k, c (per member), this frame's fractions, the
    last frame's, those kept (NaN after the kept step), the kept positions, the kept step
    (one number, -1 for none) and each member's step (and "none changed" last)."""
    order, k, c, fracs, last_fracs, kept_fracs, kept_pos, kept_step, step_of = state
    steps = arrays[10]
    first_last, first_kept = muscle_fractions_into(tensions, order, k, c, elasticity, last_fracs, kept_fracs, fracs)
    last_step = steps.shape[0] - 1
    start = 0
    held = kept_step[0]
    if held >= 0 and first_kept >= steps[held]:
        _copy(pos, kept_pos)
        start = held
    elif copy_rest:
        _copy(pos, rest)
    _copy(last_fracs, fracs)
    first = step_of[first_last]
    if start < first:            # run to the first change, keep the positions there, run the rest
        run_steps(pos, fracs, start, first, arrays, threads)
        _copy(kept_pos, pos)
        kept_fracs[:] = math.nan
        kept_fracs[:steps[first]] = fracs[:steps[first]]
        kept_step[0] = first
        start = first
    run_steps(pos, fracs, start, last_step, arrays, threads)


@njit(cache=True)
def soft_tissue_into(pos: np.ndarray, rest: np.ndarray, level: np.ndarray, gains: tuple, cap: np.ndarray,
                     tensions: np.ndarray, elasticity: float, state: tuple, arrays: tuple, threads: int,
                     zones: tuple) -> None:
    """A frame's muscles and surface drives from the rest shape into pos: the tensions of
    `level` (listed_tensions_into, `gains` its first three arguments, into `tensions`),
    the muscles (stage_from_rest_into, pos the rest shape or the kept positions), then
    every surface drive (add_zone_offsets; `zones`: its arguments after pos and before the
    level, then those after it)."""
    starts, actions, gain = gains
    listed_tensions_into(starts, actions, gain, level, cap, tensions)
    stage_from_rest_into(pos, rest, True, tensions, elasticity, state, arrays, threads)
    starts, idx, offsets, side, action = zones
    add_zone_offsets(pos, starts, idx, offsets, level, side, action)
