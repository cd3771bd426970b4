"""Compiled per-frame loops for the engine's hot path: muscle pulls, surface offsets,
weighted rotations (jaw, lids), the head pose, eyes (ball, seam, lids in one call),
vertex normals and the skin's compression with its bulges.

The loops live in faces_core.engine.kernels, one module per concept (series, muscle_pulls,
turns, eyes, surface, compression); this module gathers them under the names the engine
and its tests use, lays the muscles out for them (CompiledPull, CompiledStage) and checks
each compiled pull against its numpy kernel.

The Waters formulas live in faces_core.engine.muscles (vectorised numpy, tested against the
per-vertex reference). This module evaluates the same formulas vertex by vertex in
code compiled by numba, which on a face of a few thousand vertices is several times
faster than many small numpy operations. It is a pure speed-up, never a second
definition: `CompiledPull.matches_kernel` compares a compiled pull with
faces_core.engine.muscles.displacement on the muscle's own zone, and the engine uses the
compiled pull only where they agree (it falls back to the numpy kernel otherwise, and
everywhere when numba is not installed: `AVAILABLE` is then False). A fallback is never
silent: the first time a muscle's compiled pull disagrees, or an engine is built without
numba, a CompiledFallbackWarning says which muscle and by how much.

Where the formulas call arccos, cosine and sine, the loops use series and polynomials
fitted once (acos_near, cos_sin, angular_fall_off), each within 1e-13 of the function
it stands for (tests/faces_core/engine/test_engine_fast_path.py; docs/engine-speed.md).
"""
from __future__ import annotations

import functools
import math
import warnings

import numpy as np

from faces_core.head.head import Muscle
from faces_core.engine.muscles import displacement, sheet_frame, sphincter_frame, tension_factor
from faces_core.engine.kernels.jit import AVAILABLE, get_num_threads, njit, prange  # noqa: F401
from faces_core.engine.kernels.series import (  # noqa: F401
    COS_TAYLOR, HALF_PI, SIN_TAYLOR, _cos_half_pi, _cos_small, _fall_off, acos_near, cos_sin)
from faces_core.engine.kernels.muscle_pulls import (  # noqa: F401
    LANES, LINEAR, SHEET, SPHINCTER, THREADED_STAGE, _pull, _pull_linear, _pull_sheet,
    _pull_sphincter, add_offsets, add_zone_offsets, listed_levels_into, listed_tensions_into,
    muscle_fractions_into, muscle_stage, muscle_stage_threaded)
from faces_core.engine.kernels.muscle_frame import run_steps, soft_tissue_into, stage_from_rest_into  # noqa: F401
from faces_core.engine.kernels.turns import jaw_into, rotate_scaled_into, rotate_weighted_into  # noqa: F401
from faces_core.engine.kernels.eyes import eye_into, eyes_into, hold_seam_into, place_eyeball_into  # noqa: F401
from faces_core.engine.kernels.surface import (  # noqa: F401
    pose_into, posed_positions_and_normals_into, positions_and_normals_into, vertex_normals_into)
from faces_core.engine.kernels.compression import crease_into  # noqa: F401
from faces_core.engine.parts import threads_to_use

AGREEMENT = 1e-9  # head units: largest difference from the numpy kernel accepted
PARAMETERS = 20   # numbers per muscle in a compiled pull's parameter row


ANGULAR_DEGREE = 10      # of the linear muscles' angular fall-off as a polynomial
ANGULAR_AGREEMENT = 1e-13  # largest difference from cos(mu / omega pi/2) accepted for it


@functools.lru_cache(maxsize=256)
def angular_fall_off(omega: float) -> np.ndarray | None:
    """Power-series coefficients in u = (1 - cos mu) / (1 - cos omega) of a linear
    muscle's angular fall-off cos(mu / omega pi/2), mu = acos(cos mu) in [0, omega]: one
    polynomial instead of an arccos and a cosine per vertex. The fall-off is a smooth
    function of cos mu (mu^2 is one, and the cosine is a series in mu^2), so a Chebyshev fit
    of degree 10 matches it to about 3e-15; checked here on a fine grid, and None (the
    arccos way) if it does not match to ANGULAR_AGREEMENT or the cone is wider than
    90 degrees."""
    from numpy.polynomial import Chebyshev, Polynomial

    if not 0.0 < omega <= HALF_PI:
        return None
    span = 1.0 - math.cos(omega)
    k = np.arange(400)
    u = 0.5 * (1.0 + np.cos(np.pi * (k + 0.5) / len(k)))
    exact = np.cos(np.arccos(1.0 - u * span) / omega * HALF_PI)
    fit = Chebyshev.fit(u, exact, ANGULAR_DEGREE, domain=[0.0, 1.0])
    coefficients = np.zeros(ANGULAR_DEGREE + 1)   # (convert may drop a last coefficient of 0)
    converted = fit.convert(kind=Polynomial, domain=[-1.0, 1.0], window=[-1.0, 1.0]).coef
    coefficients[:len(converted)] = converted
    grid = np.linspace(0.0, 1.0, 20001)
    fitted = np.polynomial.polynomial.polyval(grid, coefficients)
    worst = np.abs(fitted - np.cos(np.arccos(1.0 - grid * span) / omega * HALF_PI)).max()
    return coefficients if worst <= ANGULAR_AGREEMENT else None


def _inverse(value: float) -> float:
    """1 / value, or 0 for a parameter that is 0 (not used then)."""
    return 1.0 / value if value != 0.0 else 0.0


class CompiledPull:
    """One muscle's constants laid out for the compiled pull."""

    def __init__(self, muscle: Muscle):
        self.muscle = muscle
        prm = muscle.params
        self.origin = np.asarray(muscle.origin, dtype=np.float64).reshape(3)
        zero = np.zeros(3)
        if muscle.kind == "linear":
            self.kind = LINEAR
            axis = np.asarray(muscle.insertion, dtype=np.float64) - self.origin
            self.a, self.b, self.n = axis / np.linalg.norm(axis), zero, zero
            omega = math.radians(float(prm["omega"]))
            # cos(omega) a hair below its value, so the cheap cone test never rejects a
            # vertex the exact test mu <= omega keeps (the pull there is 0 anyway)
            rs, rf = float(prm["rs"]), float(prm["rf"])
            # with the reciprocals the pull multiplies by instead of dividing
            angular = angular_fall_off(omega)
            self.prm = np.array([omega, rs, rf, math.cos(omega) - 1e-12, 1.0 / omega, 1.0 / rs,
                                 1.0 / (rf - rs) if rf > rs else math.inf,
                                 1.0 / (1.0 - math.cos(omega)) if angular is not None else 0.0,
                                 1.0 if angular is not None else 0.0,
                                 *(angular if angular is not None else np.zeros(ANGULAR_DEGREE + 1))])
            self.c = float(prm["c"])
        elif muscle.kind == "sphincter":
            self.kind = SPHINCTER
            self.a, self.b, self.n = (np.ascontiguousarray(v, dtype=np.float64) for v in sphincter_frame(muscle))
            depth, hole = prm.get("depth"), prm.get("hole")
            lx, ly = float(prm["lx"]), float(prm["ly"])
            depth = float(depth) if depth is not None else 0.0
            hole = float(hole) if hole is not None else 0.0
            self.prm = np.zeros(PARAMETERS)
            self.prm[:7] = (lx, ly, depth, hole, 1.0 / (lx * ly), _inverse(depth), _inverse(hole))
            self.c = None
        else:
            self.kind = SHEET
            u, lateral = sheet_frame(muscle)
            rf = float(prm["rf"])
            has_lateral = lateral is not None
            self.a = np.ascontiguousarray(u, dtype=np.float64)
            self.b = np.ascontiguousarray(lateral, dtype=np.float64) if has_lateral else zero
            self.n = np.cross(u, lateral) if has_lateral else zero
            depth = prm.get("depth")
            width, ext = float(prm["width"]), float(prm["xt"]) * rf
            depth = float(depth) if depth is not None else 0.0
            self.prm = np.zeros(PARAMETERS)
            self.prm[:9] = (rf, width, ext, 1.0 if has_lateral else 0.0, depth, 1.0 / rf, 1.0 / width,
                            _inverse(ext), _inverse(depth))
            self.c = float(prm.get("c", 1.0))

    def fraction(self, tension: float, elasticity: float) -> float:
        """The pull's scale at tension T: min(k*c, 1) (min(k, 1) for a sphincter)."""
        k = tension_factor(self.muscle, tension, elasticity)
        return min(k * self.c, 1.0) if self.c is not None else min(k, 1.0)

    def offsets(self, pos: np.ndarray, idx: np.ndarray, factor: np.ndarray, out: np.ndarray,
                tension: float, elasticity: float) -> np.ndarray:
        """Offsets (len(idx), 3) of pos[idx] at this tension, written into out."""
        _pull(self.kind, pos, idx, factor, out, 0, len(idx), self.origin[None], self.a[None], self.b[None],
              self.n[None], self.prm[None], 0, self.fraction(tension, elasticity), False,
              np.empty(len(idx), dtype=np.int32), np.empty((LANES, len(idx))), 0)
        return out

    def layout(self) -> tuple:
        """What decides the compiled pull's branches: kind, name, which parameters the
        muscle has and which of them are zero, but not where it sits nor how big it is.

        Conformation moves a muscle's origin and insertion and may scale its radii, but
        it keeps these, so a layout checked once against the kernel (agrees_with_kernel)
        stays checked for the in-between heads.
        """
        shape = []
        for key, value in sorted(self.muscle.params.items()):
            if isinstance(value, (int, float, tuple, list, np.ndarray)) and not isinstance(value, bool):
                numbers = np.ravel(np.asarray(value, dtype=np.float64))
                shape.append((key, numbers.size, bool(np.any(numbers != 0.0))))
            else:
                shape.append((key, repr(value)))
        return (self.muscle.kind, self.muscle.name, tuple(shape))

    def disagreement(self, pos: np.ndarray, idx: np.ndarray, elasticity: float) -> float:
        """Largest difference (head units) between this pull and
        faces_core.engine.muscles.displacement on pos[idx], at two tensions."""
        ones = np.ones(len(idx))
        out = np.zeros((len(idx), 3))
        worst = 0.0
        for tension in (0.35, 1.0):
            expected = displacement(pos[idx], self.muscle, tension, elasticity)
            got = self.offsets(pos, idx, ones, out, tension, elasticity)
            difference = np.abs(got - expected)
            worst = max(worst, float(difference.max()) if difference.size else 0.0)
            if not np.isfinite(difference).all():
                return math.inf
        return worst

    def matches_kernel(self, pos: np.ndarray, idx: np.ndarray, elasticity: float) -> bool:
        """True when this pull equals faces_core.engine.muscles.displacement on pos[idx]."""
        return AVAILABLE and self.disagreement(pos, idx, elasticity) <= AGREEMENT


class CompiledFallbackWarning(RuntimeWarning):
    """The engine moves a muscle with its numpy kernel instead of the compiled pull: the
    frame is the same, only slower. Raised once per muscle layout (or once for no numba)."""


# Process-wide memos, filled on first use: muscle layouts whose compiled pull matched the
# kernel (checked once), and those already reported as falling back (warned once).
_AGREED: set[tuple] = set()
_WARNED: set[tuple] = set()


def _warn_once(key: tuple, message: str) -> None:
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(message, CompiledFallbackWarning, stacklevel=3)


def agrees_with_kernel(pull: CompiledPull, pos: np.ndarray, idx: np.ndarray, elasticity: float) -> bool:
    """matches_kernel, run once per muscle layout in a process: the in-between heads of a
    conformation sequence (same muscles, moved) then build their engines without it. A
    pull that disagrees (or numba missing) is reported once with a CompiledFallbackWarning."""
    if not AVAILABLE:
        _warn_once(("numba",), "numba is not installed: the engine moves every muscle with its numpy "
                               "kernel (same frames, several times slower)")
        return False
    key = pull.layout()
    if key in _AGREED:
        return True
    error = pull.disagreement(pos, idx, elasticity)
    if error > AGREEMENT:
        _warn_once(key, f"compiled pull of muscle {pull.muscle.name!r} ({pull.muscle.kind}) differs from "
                        f"its numpy kernel by {error:.3g} (more than {AGREEMENT:g}); the engine uses "
                        f"the numpy kernel for it")
        return False
    _AGREED.add(key)
    return True


class CompiledStage:
    """All muscle pulls of a head in one compiled call per frame.

    `steps` lists, in the order of application, groups of members (muscle index in the
    head, pull, vertex indices, factors); the pulls of one group act together from the
    same positions.
    """

    def __init__(self, steps: list[list[tuple[int, CompiledPull, np.ndarray, np.ndarray]]], threads: int = 1):
        steps = [_shared_last(step) for step in steps]
        shared_from = [start for step in steps for start in step[1]]
        steps = [step[0] for step in steps]
        members = [member for step in steps for member in step]
        pulls = [pull for _, pull, _, _ in members]
        self.order = np.array([index for index, _, _, _ in members], dtype=np.int64)
        self.kinds = np.array([pull.kind for pull in pulls], dtype=np.int64)
        sizes = [len(idx) for _, _, idx, _ in members]
        self.starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.shared = (self.starts[:-1] + np.array(shared_from, dtype=np.int64)).astype(np.int64)
        self.idx = np.concatenate([np.zeros(0, np.int64)] + [idx for _, _, idx, _ in members]).astype(np.int32)
        self.factor = np.concatenate([np.zeros(0)] + [w for _, _, _, w in members]).astype(np.float64)
        self.origins = np.array([pull.origin for pull in pulls]).reshape(-1, 3)
        self.a = np.array([pull.a for pull in pulls]).reshape(-1, 3)
        self.b = np.array([pull.b for pull in pulls]).reshape(-1, 3)
        self.n = np.array([pull.n for pull in pulls]).reshape(-1, 3)
        self.prm = np.array([pull.prm for pull in pulls]).reshape(-1, PARAMETERS)
        self.k = np.array([float(pull.muscle.params["k"]) for pull in pulls])
        self.c = np.array([pull.c if pull.c is not None else 1.0 for pull in pulls])
        self.steps = np.concatenate([[0], np.cumsum([len(step) for step in steps])]).astype(np.int64)
        self.scratch = np.zeros((len(self.idx), 3))
        self._built = (self.idx.copy(), self.factor.copy())   # the one-thread order (use_threads)
        # The kept positions after the steps before a frame's first change (of a frame from
        # rest) and that step (-1: none), the fractions of the muscles before it in
        # _kept_fracs (NaN after them, equal to nothing), the last frame's in _last_fracs
        # (NaN before the first frame).
        members = len(self.order)
        self._fracs = np.zeros(members)
        self._last_fracs = np.full(members, np.nan)
        self._kept_fracs = np.full(members, np.nan)
        self._kept_pos = np.zeros((0, 3))
        self._kept_step = np.full(1, -1, dtype=np.int64)
        # the step of each member, and of "no member changed" (the last, which runs none)
        self._step_of = np.append(np.repeat(np.arange(len(self.steps) - 1), np.diff(self.steps)),
                                  len(self.steps) - 1).astype(np.int64)
        self.state: tuple = ()
        self.use_threads(threads)

    @property
    def kept_step(self) -> int:
        """The step a frame from rest whose earlier steps did not change starts at (0: none kept)."""
        return max(int(self._kept_step[0]), 0)

    def forget(self) -> None:
        """Keep nothing from the frames before: the next frame from rest runs every step."""
        self._kept_step[0] = -1
        self._last_fracs[:] = np.nan
        self._kept_fracs[:] = np.nan

    def state_for(self, vertex_count: int) -> tuple:
        """`state` with the kept positions sized for heads of `vertex_count` vertices."""
        if self._kept_pos.shape[0] != vertex_count:
            self._kept_pos = np.zeros((vertex_count, 3))
            self._kept_step[0] = -1
            self.state = (self.order, self.k, self.c, self._fracs, self._last_fracs, self._kept_fracs,
                          self._kept_pos, self._kept_step, self._step_of)
        return self.state

    def use_threads(self, threads: int) -> None:
        """Run the stage on up to `threads` threads (the same frame, bit for bit). Only
        where the muscles are many vertices (a dense head): on the default head a frame's
        muscles take less time than waking a second thread."""
        self._lay_out(threads_to_use(threads, AVAILABLE and len(self.idx) >= THREADED_STAGE))

    def _lay_out(self, parts: int) -> None:
        """The candidates in `parts` parts for muscle_stage_threaded (one part: the
        one-thread order). Each vertex is owned by one part: the vertices in blocks of
        OWNED_BLOCK indices dealt in turn to the part with the fewest candidates so far
        (each muscle's candidates then fall in about equal shares); within each muscle's
        own and shared candidates, those of part 0 first, then part 1's, each in their
        order (`bounds`), and each part's lane columns from lane_first."""
        self.threads = parts
        idx, factor = self._built
        members = len(self.kinds)
        owner = _owners(idx, parts)
        order = np.arange(len(idx))
        self.bounds = np.zeros((members, 2, parts + 1), dtype=np.int64)
        for m in range(members):
            for r, (first, last) in enumerate(((self.starts[m], self.shared[m]), (self.shared[m], self.starts[m + 1]))):
                of = owner[idx[first:last]]
                order[first:last] = first + np.argsort(of, kind="stable")
                self.bounds[m, r] = first + np.concatenate([[0], np.cumsum(np.bincount(of, minlength=parts))])
        self.idx[:] = idx[order]
        self.factor[:] = factor[order]
        # the pulls' working rows, as long as the largest muscle's candidates (reused by
        # each muscle: a frame's lanes stay in the cache instead of streaming through
        # rows as long as every candidate of every muscle); on threads, as long as each
        # part's largest range, one after the other
        widest = int(np.diff(self.starts).max(initial=0))
        widths = np.diff(self.bounds, axis=2).max(axis=(0, 1), initial=0)
        self.lane_first = np.concatenate([[0], np.cumsum(widths)]).astype(np.int64) if parts > 1 else \
            np.array([0, widest], dtype=np.int64)
        self.lane_index = np.zeros(max(widest, int(self.lane_first[-1])), dtype=np.int32)
        self.lanes = np.zeros((LANES, len(self.lane_index)))
        # what the compiled calls read, made once (compiled.stage_from_rest_into, soft_tissue_into)
        self.arrays = (self.kinds, self.starts, self.shared, self.idx, self.factor, self.origins, self.a, self.b,
                       self.n, self.prm, self.steps, self.scratch, self.lane_index, self.lanes, self.bounds,
                       self.lane_first)

    def apply(self, pos: np.ndarray, tensions: np.ndarray, elasticity: float, from_rest: bool = False) -> None:
        """Contract every muscle at its tension (tensions in the head's muscle order), in place.

        With `from_rest` (pos is the rest shape, as in every frame of the engine) the steps
        from the first whose pulls equal the last frame's need not run again: each muscle
        pulls from what the ones before it moved, so the positions after the steps that
        did not change are kept (where the last frame's first change was: a live source
        changes the same few actions frame after frame) and the next frame whose earlier
        steps are the same starts there, the same numbers bit for bit. A frame in which
        every muscle changes keeps nothing.
        """
        if from_rest:
            stage_from_rest_into(pos, pos, False, tensions, float(elasticity), self.state_for(pos.shape[0]),
                                 self.arrays, self.threads)
            return
        fracs = self._fracs
        muscle_fractions_into(tensions, self.order, self.k, self.c, float(elasticity), self._last_fracs,
                              self._kept_fracs, fracs)
        run_steps(pos, fracs, 0, len(self.steps) - 1, self.arrays, self.threads)


OWNED_BLOCK = 64   # vertex indices a part owns together (24 cache lines of positions: few shared by two threads)


def _owners(idx: np.ndarray, parts: int) -> np.ndarray:
    """Each vertex's part (up to the largest in idx): blocks of OWNED_BLOCK vertex indices,
    in order, each to the part with the fewest candidates so far (the first of them on a tie)."""
    vertices = int(idx.max(initial=-1)) + 1
    if parts == 1:
        return np.zeros(vertices, dtype=np.int64)
    counts = np.bincount(idx, minlength=vertices)
    blocks = np.add.reduceat(counts, np.arange(0, vertices, OWNED_BLOCK)) if vertices else counts
    load = np.zeros(parts, dtype=np.int64)
    block_owner = np.empty(len(blocks), dtype=np.int64)
    for k, count in enumerate(blocks):
        block_owner[k] = t = int(np.argmin(load))
        load[t] += count
    return np.repeat(block_owner, OWNED_BLOCK)[:vertices]


def _shared_last(step: list[tuple[int, CompiledPull, np.ndarray, np.ndarray]]
                 ) -> tuple[list[tuple[int, CompiledPull, np.ndarray, np.ndarray]], list[int]]:
    """The members of a step with each one's candidates reordered: first those no other
    member reaches, then the shared ones; and where each member's shared ones start."""
    if len(step) == 1:
        return step, [len(step[0][2])]
    every, counts = np.unique(np.concatenate([np.asarray(idx) for _, _, idx, _ in step]), return_counts=True)
    twice = every[counts > 1]
    out, starts = [], []
    for index, pull, idx, weights in step:
        shared = np.isin(idx, twice, kind="table") if len(twice) else np.zeros(len(idx), dtype=bool)
        order = np.concatenate([np.flatnonzero(~shared), np.flatnonzero(shared)])
        out.append((index, pull, np.asarray(idx)[order], np.asarray(weights)[order]))
        starts.append(int((~shared).sum()))
    return out, starts
