"""Compiled muscle pulls: every muscle of a frame in one call, vertices four at a time.

The Waters formulas of faces_core.engine.muscles, vertex by vertex, with each kind's cheap
tests first; faces_core.engine.compiled.CompiledStage lays the muscles out for them. Also
the surface drives' offsets and the muscles' tensions and pull fractions of a frame.
"""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine.kernels.jit import njit, prange
from faces_core.engine.kernels.series import _cos_half_pi, _fall_off, acos_near

LINEAR, SPHINCTER, SHEET = 0, 1, 2


@njit(cache=True)
def _emit(pos: np.ndarray, out: np.ndarray, i: int, j: int, direct: bool, dx: float, dy: float,
          dz: float) -> None:
    """A candidate's offset: added to its vertex j (direct), or kept in out's row i."""
    if direct:
        pos[j, 0] += dx
        pos[j, 1] += dy
        pos[j, 2] += dz
    else:
        out[i, 0] = dx
        out[i, 1] = dy
        out[i, 2] = dz


LANES = 4   # rows of a compiled stage's lane buffer: the listed offsets x, y, z, and their scales


@njit(cache=True, error_model="numpy")
def _pull_linear(pos: np.ndarray, idx: np.ndarray, factor: np.ndarray, out: np.ndarray, first: int, last: int,
                 origins: np.ndarray, a: np.ndarray, prm: np.ndarray, m: int, frac: float, direct: bool,
                 li: np.ndarray, lanes: np.ndarray, lane0: int) -> None:
    """_pull of a linear muscle whose angular fall-off is a polynomial, in three passes
    whose middle one the compiler turns into vector instructions (four vertices at once).

    First every candidate's offset from the origin is gathered, and those that may lie in
    the cone (within rf, and with cos mu above cos omega less a margin, by their squares:
    no square root) are listed, without a branch, into the lanes (the offsets x, y, z in
    columns lane0.. of the rows of `lanes`, their candidate numbers in li); then the
    pull's scale of each one listed, the exact tests deciding, with no branch either (one
    cosine, of the argument of the side of rs the vertex is on); then the offsets of
    those inside, added or written. The same operations on the same numbers as a loop
    vertex by vertex with a branch per test, so the same offsets, bit for bit.
    """
    # prm: omega (rad), rs, rf, cos(omega), 1/omega, 1/rs, 1/(rf - rs), 1/(1 - cos omega),
    # 1 where the angular fall-off is a polynomial, its coefficients
    lane1 = lane0 + last - first
    li, lx, ly, lz = li[lane0:lane1], lanes[0, lane0:lane1], lanes[1, lane0:lane1], lanes[2, lane0:lane1]
    ls = lanes[3, lane0:lane1]
    ox, oy, oz = origins[m, 0], origins[m, 1], origins[m, 2]
    a0, a1, a2 = a[m, 0], a[m, 1], a[m, 2]
    rf2 = prm[m, 2] * prm[m, 2]
    cone = prm[m, 3] - 1e-9            # a hair wider than the exact test, which then decides
    cone2 = cone * cone if cone > 0.0 else 0.0
    listed = 0    # columns from first, in the lanes' views
    for i in range(first, last):
        j = idx[i]
        if not direct:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
        rx = pos[j, 0] - ox
        ry = pos[j, 1] - oy
        rz = pos[j, 2] - oz
        d2 = rx * rx + ry * ry + rz * rz
        dot = rx * a0 + ry * a1 + rz * a2
        li[listed] = i
        lx[listed] = rx
        ly[listed] = ry
        lz[listed] = rz
        # the tests joined by & and |, not `and` and `or`: every one is made, and no branch waits on them
        near = (d2 <= rf2) & (d2 > 1e-24) & ((cone <= 0.0) | ((dot > 0.0) & (dot * dot >= cone2 * d2)))
        listed += np.int64(near)
    rs, rf, cos_omega = prm[m, 1], prm[m, 2], prm[m, 3]
    inverse_rs, inverse_span, inverse_u = prm[m, 5], prm[m, 6], prm[m, 7]
    p0, p1, p2, p3, p4, p5 = prm[m, 9], prm[m, 10], prm[m, 11], prm[m, 12], prm[m, 13], prm[m, 14]
    p6, p7, p8, p9, p10 = prm[m, 15], prm[m, 16], prm[m, 17], prm[m, 18], prm[m, 19]
    for k in range(listed):       # the squared distance and the cosine's numerator made again: fewer stores
        rx, ry, rz = lx[k], ly[k], lz[k]
        dist = math.sqrt(rx * rx + ry * ry + rz * rz)
        cosmu = (rx * a0 + ry * a1 + rz * a2) / dist
        u = (1.0 - cosmu) * inverse_u
        u2 = u * u
        u4 = u2 * u2
        angular = ((p0 + p1 * u) + (p2 + p3 * u) * u2
                   + ((p4 + p5 * u) + (p6 + p7 * u) * u2) * u4
                   + ((p8 + p9 * u) + p10 * u2) * (u4 * u4))
        beyond = (dist - rs) * inverse_span     # one cosine: of the argument of the side it is on
        radial = _cos_half_pi((1.0 - dist * inverse_rs) if dist <= rs else min(beyond, 1.0))
        radial = radial if (dist <= rs or beyond < 1.0) else 0.0
        inside = cosmu >= cos_omega and dist <= rf and u <= 1.0
        ls[k] = -frac * angular * radial if inside else math.nan
    for k in range(listed):
        s = ls[k]
        if s != s:                  # outside the cone
            continue
        i = li[k]
        s = s * factor[i]
        _emit(pos, out, i, idx[i], direct, s * lx[k], s * ly[k], s * lz[k])


@njit(cache=True, error_model="numpy")
def _pull_sphincter(pos: np.ndarray, idx: np.ndarray, factor: np.ndarray, out: np.ndarray, first: int, last: int,
                    origins: np.ndarray, a: np.ndarray, b: np.ndarray, n: np.ndarray, prm: np.ndarray, m: int,
                    frac: float, direct: bool, li: np.ndarray, lanes: np.ndarray, lane0: int) -> None:
    """_pull of a sphincter in the three passes of _pull_linear: the candidates inside its
    ellipse listed, their scales (the depth and hole tests deciding, without a branch),
    then the offsets; the same offsets, bit for bit."""
    # prm: lx, ly, depth, hole (0 = none), 1/(lx ly), 1/depth, 1/hole; a, b: in-plane axes; n: normal
    lane1 = lane0 + last - first
    li, lx, ly, lz = li[lane0:lane1], lanes[0, lane0:lane1], lanes[1, lane0:lane1], lanes[2, lane0:lane1]
    ls = lanes[3, lane0:lane1]
    ox, oy, oz = origins[m, 0], origins[m, 1], origins[m, 2]
    a0, a1, a2, b0, b1, b2 = a[m, 0], a[m, 1], a[m, 2], b[m, 0], b[m, 1], b[m, 2]
    ex, ey = prm[m, 0], prm[m, 1]
    exey = ex * ey
    limit = exey * exey
    listed = 0    # columns from first, in the lanes' views
    for i in range(first, last):
        j = idx[i]
        if not direct:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
        rx = pos[j, 0] - ox
        ry = pos[j, 1] - oy
        rz = pos[j, 2] - oz
        x = rx * a0 + ry * a1 + rz * a2
        y = rx * b0 + ry * b1 + rz * b2
        q = ey * ey * x * x + ex * ex * y * y
        li[listed] = i
        lx[listed] = rx
        ly[listed] = ry
        lz[listed] = rz
        listed += np.int64(q < limit)
    n0, n1, n2 = n[m, 0], n[m, 1], n[m, 2]
    inverse_area, depth, inverse_depth, hole, inverse_hole = prm[m, 4], prm[m, 2], prm[m, 5], prm[m, 3], prm[m, 6]
    for k in range(listed):       # the ellipse's square made again: fewer stores
        rx, ry, rz = lx[k], ly[k], lz[k]
        x = rx * a0 + ry * a1 + rz * a2
        y = rx * b0 + ry * b1 + rz * b2
        rho = math.sqrt(ey * ey * x * x + ex * ex * y * y) * inverse_area
        f = 1.0 - rho
        z = abs(rx * n0 + ry * n1 + rz * n2) * inverse_depth
        deep = _cos_half_pi(min(z, 1.0))
        held = f * deep if depth > 0.0 else f
        h = max(rho * inverse_hole - 1.0, 0.0)
        edge = _cos_half_pi(min(h, 1.0))
        edge = edge if h < 1.0 else 0.0
        held = held * (1.0 - edge) if hole > 0.0 else held
        inside = f > 0.0 and (depth <= 0.0 or z < 1.0)
        ls[k] = -frac * held if inside else math.nan
    for k in range(listed):
        s = ls[k]
        if s != s:                  # outside its depth, or on its rim
            continue
        i = li[k]
        s = s * factor[i]
        _emit(pos, out, i, idx[i], direct, s * lx[k], s * ly[k], s * lz[k])


@njit(cache=True, error_model="numpy")
def _pull_sheet(pos: np.ndarray, idx: np.ndarray, factor: np.ndarray, out: np.ndarray, first: int, last: int,
                origins: np.ndarray, a: np.ndarray, b: np.ndarray, n: np.ndarray, prm: np.ndarray, m: int,
                frac: float, direct: bool, li: np.ndarray, lanes: np.ndarray, lane0: int) -> None:
    """_pull of a sheet in the three passes of _pull_linear: the candidates within its span
    along the fibres listed, their scales (the band and depth tests deciding, without a
    branch), then the offsets along the fibres; the same offsets, bit for bit."""
    # prm: rf, width, ext, has_lateral, depth, 1/rf, 1/width, 1/ext, 1/depth; a: u, b: lateral, n: u x lateral
    lane1 = lane0 + last - first
    li, lx, ly, lz = li[lane0:lane1], lanes[0, lane0:lane1], lanes[1, lane0:lane1], lanes[2, lane0:lane1]
    ls = lanes[3, lane0:lane1]
    ox, oy, oz = origins[m, 0], origins[m, 1], origins[m, 2]
    a0, a1, a2 = a[m, 0], a[m, 1], a[m, 2]
    rf, width, ext = prm[m, 0], prm[m, 1], prm[m, 2]
    reach = rf + ext
    listed = 0    # columns from first, in the lanes' views
    for i in range(first, last):
        j = idx[i]
        if not direct:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
        rx = pos[j, 0] - ox
        ry = pos[j, 1] - oy
        rz = pos[j, 2] - oz
        along = rx * a0 + ry * a1 + rz * a2
        li[listed] = i
        lx[listed] = rx
        ly[listed] = ry
        lz[listed] = rz
        listed += np.int64((along > 0.0) & (along <= reach))
    b0, b1, b2, n0, n1, n2 = b[m, 0], b[m, 1], b[m, 2], n[m, 0], n[m, 1], n[m, 2]
    lateral = prm[m, 3] > 0.0
    deep = lateral and prm[m, 4] > 0.0
    inverse_rf, inverse_width, inverse_ext, inverse_depth = prm[m, 5], prm[m, 6], prm[m, 7], prm[m, 8]
    for k in range(listed):       # the span along the fibres made again: fewer stores
        rx, ry, rz = lx[k], ly[k], lz[k]
        along = rx * a0 + ry * a1 + rz * a2
        across = abs(rx * b0 + ry * b1 + rz * b2)
        px, py, pz = rx - along * a0, ry - along * a1, rz - along * a2
        s2 = px * px + py * py + pz * pz
        side = across if lateral else math.sqrt(s2)
        inside = side <= width if lateral else (s2 <= width * width and side <= width)
        x = (along - rf) * inverse_ext
        fall = _cos_half_pi((1.0 - along * inverse_rf) if along <= rf else min(x, 1.0))
        fall = fall if (along <= rf or (ext > 0.0 and x < 1.0)) else 0.0
        y = side * inverse_width
        band = _cos_half_pi(min(y, 1.0))
        band = band if y < 1.0 else 0.0
        z = abs(rx * n0 + ry * n1 + rz * n2) * inverse_depth
        depth = _cos_half_pi(min(z, 1.0))
        depth = depth if z < 1.0 else 0.0
        band = band * depth if deep else band
        ls[k] = -frac * fall * band * along if inside else math.nan
    for k in range(listed):
        s = ls[k]
        if s != s:                  # outside its band
            continue
        i = li[k]
        s = s * factor[i]
        _emit(pos, out, i, idx[i], direct, s * a0, s * a1, s * a2)


@njit(cache=True)
def _pull(kind: int, pos: np.ndarray, idx: np.ndarray, factor: np.ndarray, out: np.ndarray, first: int,
          last: int, origins: np.ndarray, a: np.ndarray, b: np.ndarray, n: np.ndarray, prm: np.ndarray,
          m: int, frac: float, direct: bool, lane_index: np.ndarray, lanes: np.ndarray, lane0: int) -> None:
    """Offsets of muscle m (its rows of origins, a, b, n and prm) on its candidates
    pos[idx[first:last]] into out[first:last], scaled by factor[first:last]; with
    `direct`, added to pos at once instead (for vertices no other pull of the same step
    reads, which then need neither the offsets buffer nor a second pass).

    Most candidates of a zone lie outside it on a given frame, so each kind rejects a
    vertex with the cheapest test first (squared distance against Rf squared, the cone's
    cosine before acos, the ellipse's square before sqrt, the axis span before the band)
    and only vertices that pass reach the transcendental functions. A linear
    muscle with its angular fall-off fitted, a sphincter and a sheet go by _pull_linear,
    _pull_sphincter and _pull_sheet (the same tests, vertices four at a time), through
    `lanes` (LANES rows) and lane_index from column lane0 (the range's first candidate
    less the muscle's, or a thread's first column in muscle_stage_threaded: the buffers
    are as long as the largest muscle's candidates and every muscle reuses them; the
    arrays whole and the range as numbers, only the lanes sliced per call); the
    loop below is the linear muscle's whose cone the polynomial does not fit.
    """
    if kind == LINEAR and prm[m, 8] > 0.0:
        _pull_linear(pos, idx, factor, out, first, last, origins, a, prm, m, frac, direct, lane_index, lanes,
                     lane0)
        return
    if kind == SPHINCTER:
        _pull_sphincter(pos, idx, factor, out, first, last, origins, a, b, n, prm, m, frac, direct, lane_index,
                        lanes, lane0)
        return
    if kind == SHEET:
        _pull_sheet(pos, idx, factor, out, first, last, origins, a, b, n, prm, m, frac, direct, lane_index, lanes,
                    lane0)
        return
    o, axis, prm_m = origins[m], a[m], prm[m]
    for i in range(first, last):
        j = idx[i]
        if not direct:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
        rx = pos[j, 0] - o[0]
        ry = pos[j, 1] - o[1]
        rz = pos[j, 2] - o[2]
        # prm: omega (rad), rs, rf, cos(omega), 1/omega, 1/rs, 1/(rf - rs), as for _pull_linear
        d2 = rx * rx + ry * ry + rz * rz
        if d2 > prm_m[2] * prm_m[2] or d2 <= 1e-24:
            continue
        dist = math.sqrt(d2)
        cosmu = (rx * axis[0] + ry * axis[1] + rz * axis[2]) / dist
        if cosmu < prm_m[3] or dist > prm_m[2]:
            continue
        mu = acos_near(min(max(cosmu, -1.0), 1.0))
        if mu > prm_m[0]:
            continue
        angular = _fall_off(mu * prm_m[4])
        if dist <= prm_m[1]:
            radial = _cos_half_pi(1.0 - dist * prm_m[5])
        else:
            radial = _fall_off((dist - prm_m[1]) * prm_m[6])
        s = -frac * angular * radial * factor[i]
        _emit(pos, out, i, j, direct, s * rx, s * ry, s * rz)


@njit(cache=True)
def add_offsets(pos: np.ndarray, idx: np.ndarray, offsets: np.ndarray) -> None:
    """pos[idx] += offsets, in place."""
    for i in range(idx.shape[0]):
        j = idx[i]
        pos[j, 0] += offsets[i, 0]
        pos[j, 1] += offsets[i, 1]
        pos[j, 2] += offsets[i, 2]


@njit(cache=True)
def add_zone_offsets(pos: np.ndarray, starts: np.ndarray, idx: np.ndarray, offsets: np.ndarray,
                     level: np.ndarray, side: np.ndarray, action: np.ndarray) -> None:
    """Every surface drive in order, in one call: pos[idx[z]] += amount * offsets[z] for
    the zones z (rows starts[z]:starts[z + 1]) whose amount, level[side[z], action[z]],
    is not zero, in place."""
    for z in range(side.shape[0]):
        scale = level[side[z], action[z]]
        if scale == 0.0:
            continue
        for i in range(starts[z], starts[z + 1]):
            j = idx[i]
            pos[j, 0] += scale * offsets[i, 0]
            pos[j, 1] += scale * offsets[i, 1]
            pos[j, 2] += scale * offsets[i, 2]


@njit(cache=True)
def muscle_stage(pos: np.ndarray, kinds: np.ndarray, starts: np.ndarray, shared: np.ndarray,
                 idx: np.ndarray, factor: np.ndarray, origins: np.ndarray, a: np.ndarray, b: np.ndarray,
                 n: np.ndarray, prm: np.ndarray, fracs: np.ndarray, steps: np.ndarray,
                 scratch: np.ndarray, lane_index: np.ndarray, lanes: np.ndarray) -> None:
    """Every muscle in order, in place; the muscles of one step pull from the same positions.

    A muscle's candidates idx[starts[m]:starts[m+1]] list first those no other muscle of
    its step reaches (moved at once), from shared[m] on those another one does (their
    offsets wait in scratch until every pull of the step has read them); lane_index and
    lanes (LANES rows), as long as the largest muscle's candidates, are the pulls' working
    rows, reused muscle by muscle (_pull_linear).
    """
    for s in range(steps.shape[0] - 1):
        for m in range(steps[s], steps[s + 1]):
            if fracs[m] > 0.0:
                lo, mid, hi = starts[m], shared[m], starts[m + 1]
                _pull(kinds[m], pos, idx, factor, scratch, lo, mid, origins, a, b, n, prm, m, fracs[m], True,
                      lane_index, lanes, 0)
                _pull(kinds[m], pos, idx, factor, scratch, mid, hi, origins, a, b, n, prm, m, fracs[m], False,
                      lane_index, lanes, mid - lo)
        for m in range(steps[s], steps[s + 1]):
            if fracs[m] > 0.0:
                mid, hi = shared[m], starts[m + 1]
                add_offsets(pos, idx[mid:hi], scratch[mid:hi])


THREADED_STAGE = 40_000      # candidates in all, from which a stage runs threaded (a head of about 17k vertices)


@njit(cache=True, parallel=True)
def muscle_stage_threaded(pos: np.ndarray, kinds: np.ndarray, starts: np.ndarray, shared: np.ndarray,
                          idx: np.ndarray, factor: np.ndarray, origins: np.ndarray, a: np.ndarray,
                          b: np.ndarray, n: np.ndarray, prm: np.ndarray, fracs: np.ndarray,
                          steps: np.ndarray, scratch: np.ndarray, lane_index: np.ndarray, lanes: np.ndarray,
                          bounds: np.ndarray, lane_first: np.ndarray) -> None:
    """muscle_stage in one parallel region for the whole stage, each part moving the vertices it owns.

    Every vertex has one owner part (CompiledStage.use_threads), and each muscle's own and
    shared candidates are ordered by owner: part t's are idx[bounds[m, r, t]:bounds[m, r, t + 1]]
    (r = 0 own, 1 shared), its lane columns from lane_first[t]. A pull reads and writes
    only its own vertex's row (and its scratch row), so part t does to each vertex it owns
    what the one-thread stage does, in the same order, step after step, with no wait for
    the other parts: the threads wake once a stage instead of once per large muscle, and
    the frame is the same, bit for bit."""
    for t in prange(bounds.shape[2] - 1):
        lane0 = lane_first[t]
        for s in range(steps.shape[0] - 1):
            for m in range(steps[s], steps[s + 1]):
                if fracs[m] > 0.0:
                    for r in range(2):           # its own vertices (moved at once), then those it shares
                        _pull(kinds[m], pos, idx, factor, scratch, bounds[m, r, t], bounds[m, r, t + 1], origins,
                              a, b, n, prm, m, fracs[m], r == 0, lane_index, lanes, lane0)
            for m in range(steps[s], steps[s + 1]):
                if fracs[m] > 0.0:
                    first, last = bounds[m, 1, t], bounds[m, 1, t + 1]
                    add_offsets(pos, idx[first:last], scratch[first:last])


@njit(cache=True)
def listed_levels_into(values: np.ndarray, starts: np.ndarray, columns: np.ndarray, drives: np.ndarray,
                       out: np.ndarray) -> bool:
    """Per-side action intensities of one frame: `values` (one per name) clipped to [0, 1]
    in place, summed name by name through the drive matrix (names, 2 n_actions), each
    name's row listed without its zeros (row i is entries starts[i]:starts[i + 1] of
    `columns` and `drives`, in the columns' order), into
    out (2, n_actions), each clipped to [0, 1]; False (out untouched) if a value is not
    finite. The sums of the whole matrix row by row, in the same order, less the terms that
    add +0.0 (an intensity in (0, 1] times a drive of 0), which leave every sum as it is
    (none is ever -0.0): the same intensities, bit for bit."""
    for i in range(values.shape[0]):
        if not math.isfinite(values[i]):
            return False
    flat = out.reshape(-1)
    flat[:] = 0.0
    for i in range(values.shape[0]):
        v = min(max(values[i], 0.0), 1.0)
        values[i] = v
        if v == 0.0:
            continue
        for k in range(starts[i], starts[i + 1]):
            flat[columns[k]] += v * drives[k]
    for j in range(flat.shape[0]):
        flat[j] = min(max(flat[j], 0.0), 1.0)
    return True


@njit(cache=True)
def listed_tensions_into(starts: np.ndarray, actions: np.ndarray, gains: np.ndarray, level: np.ndarray,
                         cap: np.ndarray, out: np.ndarray) -> None:
    """Muscle tensions: gain[0] @ left + gain[1] @ right + gain[2] @ min(left, right), each
    at most its cap, into out, with each muscle's gains listed without their zeros: row r (left,
    right, midline) of muscle i is entries starts[r * m + i]:starts[r * m + i + 1] of
    `actions` and `gains` (m muscles), in the actions' order. The same sums in the same
    order, less the terms that add +0.0 (a gain of 0 times an intensity in [0, 1]), which
    leave every sum as it is (none is ever -0.0): the same tensions, bit for bit."""
    m = out.shape[0]
    for i in range(m):
        a = 0.0
        for k in range(starts[i], starts[i + 1]):
            a += gains[k] * level[0, actions[k]]
        b = 0.0
        for k in range(starts[m + i], starts[m + i + 1]):
            b += gains[k] * level[1, actions[k]]
        c = 0.0
        for k in range(starts[2 * m + i], starts[2 * m + i + 1]):
            j = actions[k]
            c += gains[k] * min(level[0, j], level[1, j])
        out[i] = min(a + b + c, cap[i])


@njit(cache=True)
def muscle_fractions_into(tensions: np.ndarray, order: np.ndarray, k: np.ndarray, c: np.ndarray,
                          elasticity: float, last: np.ndarray, kept: np.ndarray, fracs: np.ndarray
                          ) -> tuple[int, int]:
    """Each compiled member's pull fraction, min(max(tension, 0) k elasticity c, 1), into
    fracs; returns the first member whose fraction differs from `last`, and the first
    that differs from `kept` (the number of members where none does)."""
    n = fracs.shape[0]
    first_last, first_kept = n, n
    for m in range(n):
        f = min(max(tensions[order[m]], 0.0) * k[m] * elasticity * c[m], 1.0)
        fracs[m] = f
        if first_last == n and f != last[m]:
            first_last = m
        if first_kept == n and f != kept[m]:
            first_kept = m
    return first_last, first_kept
