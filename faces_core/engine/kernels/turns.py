"""Compiled weighted turns: the jaw's opening with its slides, the lids' closing.

Each vertex turns by its own angle (an amount times its weight) about a line, its cosine
and sine by the series of faces_core.engine.kernels.series.
"""
from __future__ import annotations

import numpy as np

from faces_core.engine.kernels.jit import njit
from faces_core.engine.kernels.series import (HALF_PI, _S0, _S1, _S2, _S3, _S4, _S5, _S6, _S7, _S8, _S9,
                                              _cos_small, cos_sin)

@njit(cache=True)
def rotate_weighted_into(pos: np.ndarray, idx: np.ndarray, pivot: np.ndarray, axis: np.ndarray,
                         angles: np.ndarray) -> None:
    """Rotate pos[idx] in place about the line (pivot, unit axis), each by its own angle."""
    kx, ky, kz = axis[0], axis[1], axis[2]
    for i in range(idx.shape[0]):
        j = idx[i]
        vx, vy, vz = pos[j, 0] - pivot[0], pos[j, 1] - pivot[1], pos[j, 2] - pivot[2]
        c, s = cos_sin(angles[i])
        d = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
        pos[j, 0] = pivot[0] + vx * c + (ky * vz - kz * vy) * s + kx * d
        pos[j, 1] = pivot[1] + vy * c + (kz * vx - kx * vz) * s + ky * d
        pos[j, 2] = pivot[2] + vz * c + (kx * vy - ky * vx) * s + kz * d


@njit(cache=True)
def rotate_scaled_into(pos: np.ndarray, idx: np.ndarray, pivot: np.ndarray, axis: np.ndarray,
                       weights: np.ndarray, scale: float) -> None:
    """rotate_weighted_into with the angles scale * weights, without making them."""
    kx, ky, kz = axis[0], axis[1], axis[2]
    for i in range(idx.shape[0]):
        j = idx[i]
        vx, vy, vz = pos[j, 0] - pivot[0], pos[j, 1] - pivot[1], pos[j, 2] - pivot[2]
        c, s = cos_sin(scale * weights[i])
        d = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
        pos[j, 0] = pivot[0] + vx * c + (ky * vz - kz * vy) * s + kx * d
        pos[j, 1] = pivot[1] + vy * c + (kz * vx - kx * vz) * s + ky * d
        pos[j, 2] = pivot[2] + vz * c + (kx * vy - ky * vx) * s + kz * d


@njit(cache=True)
def _cos_sin_series_into(t: np.ndarray, scale: float, cos_out: np.ndarray, sin_out: np.ndarray) -> None:
    """cos_sin(scale * t[i]) into cos_out and sin_out for turns all within 90 degrees: the
    series alone, no branch, so the compiler makes it four turns at a time."""
    for i in range(t.shape[0]):
        angle = scale * t[i]
        z = angle * angle
        z2 = z * z
        z4 = z2 * z2
        low = (_S0 + _S1 * z) + (_S2 + _S3 * z) * z2
        high = (_S4 + _S5 * z) + (_S6 + _S7 * z) * z2
        cos_out[i] = _cos_small(angle)
        sin_out[i] = angle * (low + high * z4 + (_S8 + _S9 * z) * (z4 * z4))


@njit(cache=True, error_model="numpy")
def _turn_rows_into(pos: np.ndarray, idx: np.ndarray, pivot: np.ndarray, axis: np.ndarray,
                    turns: np.ndarray) -> None:
    """pos[idx] turned about (pivot, unit axis), vertex i by the cosine turns[0, i] and sine
    turns[1, i], in three passes: the offsets from the pivot gathered into rows 2-4 of
    `turns`, turned there with no load or store out of order (which the compiler makes four
    vertices at a time), then written back. The same expressions as cos_sin's turn, so the
    same numbers."""
    kx, ky, kz = axis[0], axis[1], axis[2]
    px, py, pz = pivot[0], pivot[1], pivot[2]
    cos, sin, x, y, z = turns[0], turns[1], turns[2], turns[3], turns[4]
    for i in range(idx.shape[0]):
        j = idx[i]
        x[i] = pos[j, 0] - px
        y[i] = pos[j, 1] - py
        z[i] = pos[j, 2] - pz
    for i in range(idx.shape[0]):
        vx, vy, vz, c, s = x[i], y[i], z[i], cos[i], sin[i]
        d = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
        x[i] = px + vx * c + (ky * vz - kz * vy) * s + kx * d
        y[i] = py + vy * c + (kz * vx - kx * vz) * s + ky * d
        z[i] = pz + vz * c + (kx * vy - ky * vx) * s + kz * d
    for i in range(idx.shape[0]):
        j = idx[i]
        pos[j, 0] = x[i]
        pos[j, 1] = y[i]
        pos[j, 2] = z[i]


@njit(cache=True)
def _slide_into(pos: np.ndarray, idx: np.ndarray, offsets: np.ndarray, amount: float) -> None:
    """pos[idx] += amount * offsets, in place."""
    for i in range(idx.shape[0]):
        j = idx[i]
        pos[j, 0] += amount * offsets[i, 0]
        pos[j, 1] += amount * offsets[i, 1]
        pos[j, 2] += amount * offsets[i, 2]


@njit(cache=True)
def jaw_into(pos: np.ndarray, idx: np.ndarray, pivot: np.ndarray, axis: np.ndarray, weights: np.ndarray,
             opening: float, thrust_offsets: np.ndarray, thrust: float, sideways_offsets: np.ndarray,
             sideways: float, turns: np.ndarray) -> None:
    """faces_core.engine.pose.Jaw.apply, in place: each vertex turned by opening times its
    weight about (pivot, unit axis), then slid by thrust and sideways times its offsets
    (each step only where its amount is not zero, as Jaw.apply's numpy steps do it), each
    step a pass of its own over the vertices (the jaw's vertices are distinct, so each one
    sees the same steps in the same order as in one pass).

    When every turn is within 90 degrees (weights at most 1 and an opening to 90 degrees:
    always, on a rigged head) their cosines and sines are made first, four at a time, into
    `turns` (5, len(idx): the cosines, the sines, then the working rows of the turn), by
    the series cos_sin uses for them, and the vertices turned four at a time: the same
    numbers."""
    if opening != 0.0:
        largest = 0.0
        for i in range(idx.shape[0]):
            largest = max(largest, abs(opening * weights[i]))
        if largest <= HALF_PI:
            _cos_sin_series_into(weights, opening, turns[0], turns[1])
            _turn_rows_into(pos, idx, pivot, axis, turns)
        else:
            rotate_scaled_into(pos, idx, pivot, axis, weights, opening)
    if thrust != 0.0:
        _slide_into(pos, idx, thrust_offsets, thrust)
    if sideways != 0.0:
        _slide_into(pos, idx, sideways_offsets, sideways)
