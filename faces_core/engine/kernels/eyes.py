"""Compiled eyes: each eyeball placed with its pupil, the seam round its lids held, the lids
turned; both eyes of a head in one call (faces_core.engine.eyes.EyePair lays them out),
one after the other or, on a dense head, on two threads.
"""
from __future__ import annotations

import math

import numpy as np

from faces_core.engine.kernels.jit import njit, prange
from faces_core.engine.kernels.turns import rotate_scaled_into

# A row of eyes_into's `frame`: each eye's fixed numbers (its pupil's and iris's angles, the
# pupil's smallest and largest, the lids' full closing angles, the lids' largest raise and
# how far they follow the eye's pitch), then the frame's inputs (the eye's aim, pupil
# dilation and lid amounts).
FRAME_FIXED = ("theta_pupil", "theta_iris", "theta_min", "theta_max", "upper_close", "lower_close",
               "max_lid_raise", "upper_lid_follow", "lower_lid_follow", "max_yaw", "max_pitch", "min_depth")
# aim: NO_TARGET (straight ahead), TARGET (at target x, y, z) or AIMED (yaw and pitch are
# the eye's final angles, worked out in Python); then the action units' yaw and pitch
FRAME_INPUTS = ("aim", "x", "y", "z", "yaw", "pitch", "pupil", "upper", "lower")
NO_TARGET, TARGET, AIMED = 0.0, 1.0, 2.0

@njit(cache=True)
def _push_out(pos: np.ndarray, v: int, center: np.ndarray, x: float, y: float, z: float, floor: float) -> None:
    """pos[v] = center + (x, y, z), pushed out along its ray to at least `floor` from center."""
    r = math.sqrt(x * x + y * y + z * z)
    if r < floor:
        s = floor / max(r, 1e-12)
        x, y, z = x * s, y * s, z * s
    pos[v, 0] = center[0] + x
    pos[v, 1] = center[1] + y
    pos[v, 2] = center[2] + z


@njit(cache=True)
def hold_seam_into(pos: np.ndarray, center: np.ndarray, skin: np.ndarray, skin_rest: np.ndarray,
                   band: np.ndarray, band_cols: np.ndarray, band_weights: np.ndarray,
                   skin_floor: np.ndarray, lids: np.ndarray,
                   near: np.ndarray, near_weight: np.ndarray, lid_floor: np.ndarray) -> None:
    """faces_core.engine.eyes.Eye._hold_seam: the skin round an eye opening evened out and kept
    outside the lids, then the lids moved with the skin over them, in place."""
    n = len(skin)
    pulled = np.empty((n, 3))
    moved = False
    for i in range(n):
        for c in range(3):
            pulled[i, c] = pos[skin[i], c] - skin_rest[i, c]
            if pulled[i, c] != 0.0:
                moved = True
    if not moved:
        return
    smooth = pulled.copy()
    for b in range(len(band)):    # the three coordinates together: each neighbour read once
        x = y = z = 0.0
        for m in range(band_cols.shape[1]):
            w, col = band_weights[b, m], band_cols[b, m]
            x += w * pulled[col, 0]
            y += w * pulled[col, 1]
            z += w * pulled[col, 2]
        smooth[band[b], 0] = x
        smooth[band[b], 1] = y
        smooth[band[b], 2] = z
    for i in range(n):
        v = skin[i]
        _push_out(pos, v, center, skin_rest[i, 0] - center[0] + smooth[i, 0],
                  skin_rest[i, 1] - center[1] + smooth[i, 1], skin_rest[i, 2] - center[2] + smooth[i, 2],
                  skin_floor[i])
        for c in range(3):
            smooth[i, c] = pos[v, c] - skin_rest[i, c]
    for li in range(len(lids)):
        v = lids[li]
        x, y, z = pos[v, 0] - center[0], pos[v, 1] - center[1], pos[v, 2] - center[2]
        for k in range(near.shape[1]):
            w = near_weight[li, k]
            j = near[li, k]
            x += w * smooth[j, 0]
            y += w * smooth[j, 1]
            z += w * smooth[j, 2]
        _push_out(pos, v, center, x, y, z, lid_floor[li])


@njit(cache=True)
def eye_into(pos: np.ndarray, ball: np.ndarray, local: np.ndarray, iris: np.ndarray, rho: np.ndarray,
             theta: np.ndarray, radial: np.ndarray, axis: np.ndarray, theta_pupil: float, theta_iris: float,
             edge: float, r: np.ndarray, center: np.ndarray, seam: tuple, upper: np.ndarray,
             upper_weights: np.ndarray, up: float, lower: np.ndarray, lower_weights: np.ndarray,
             low: float, x_axis: np.ndarray) -> None:
    """faces_core.engine.eyes.Eye.apply after its angles, in one call: the eyeball placed,
    the seam held (`seam`: the arguments of hold_seam_into after pos, or an empty skin),
    then the upper lid turned down by `up` and the lower one up by `low` (each vertex by
    its closing weight) about the x axis through the centre."""
    place_eyeball_into(pos, ball, local, iris, rho, theta, radial, axis, theta_pupil, theta_iris, edge, r,
                       center)
    if seam[1].shape[0]:
        hold_seam_into(pos, seam[0], seam[1], seam[2], seam[3], seam[4], seam[5], seam[6], seam[7], seam[8],
                       seam[9], seam[10])
    if up != 0.0:
        rotate_scaled_into(pos, upper, center, x_axis, upper_weights, up)
    if low != 0.0:
        rotate_scaled_into(pos, lower, center, x_axis, lower_weights, -low)


@njit(cache=True)
def eyes_into(pos: np.ndarray, ints: np.ndarray, int_bounds: np.ndarray, floats: np.ndarray,
              float_bounds: np.ndarray, widths: np.ndarray, frame: np.ndarray, x_axis: np.ndarray) -> None:
    """eye_into for every eye of a head in one call, their arrays laid end to end
    (faces_core.engine.eyes.EyePair): eye e's integer arrays are ints[int_bounds[e, s]:
    int_bounds[e, s + 1]] for s = ball, iris, seam skin, seam band, band columns, seam
    lids, nearest skin, upper lid, lower lid; its float arrays floats[float_bounds[e, s]:
    ...] for s = eyeball (rest, own frame), rho, theta, radial, axis, centre, seam skin
    rest, band weights, skin floor, nearest weights, lid radius, upper lid weights, lower
    lid weights; widths[e] the band's and the nearest skin's columns; frame[e] the eye's
    fixed numbers (FRAME_FIXED) then this frame's (FRAME_INPUTS): its target, the action
    units' yaw and pitch, pupil dilation and lid amounts, from which the aim, the pupil's
    edge and the lids' closing angles are worked out here as eye_aim, Eye.pupil_angle and
    Eye.lid_angles do.
    The same steps and numbers as eye_into, eye by eye."""
    for e in range(frame.shape[0]):
        _eye_of_pair(pos, e, ints, int_bounds, floats, float_bounds, widths, frame, x_axis)


@njit(cache=True, parallel=True)
def eyes_threaded_into(pos: np.ndarray, ints: np.ndarray, int_bounds: np.ndarray, floats: np.ndarray,
                       float_bounds: np.ndarray, widths: np.ndarray, frame: np.ndarray, x_axis: np.ndarray) -> None:
    """eyes_into with the eyes on threads of their own, for eyes that share no vertex
    (faces_core.engine.eyes.EyePair checks): each eye reads and writes only its own
    vertices, so the frame is the same, bit for bit, whichever eye runs first."""
    for e in prange(frame.shape[0]):
        _eye_of_pair(pos, e, ints, int_bounds, floats, float_bounds, widths, frame, x_axis)


@njit(cache=True)
def _eye_of_pair(pos: np.ndarray, e: int, ints: np.ndarray, int_bounds: np.ndarray, floats: np.ndarray,
                 float_bounds: np.ndarray, widths: np.ndarray, frame: np.ndarray, x_axis: np.ndarray) -> None:
    """Eye e of eyes_into."""
    ib, fb = int_bounds[e], float_bounds[e]
    ball = ints[ib[0]:ib[1]]
    iris = ints[ib[1]:ib[2]]
    skin = ints[ib[2]:ib[3]]
    band = ints[ib[3]:ib[4]]
    band_cols = ints[ib[4]:ib[5]].reshape((band.shape[0], widths[e, 0]))
    lids = ints[ib[5]:ib[6]]
    near = ints[ib[6]:ib[7]].reshape((lids.shape[0], widths[e, 1]))
    upper = ints[ib[7]:ib[8]]
    lower = ints[ib[8]:ib[9]]
    local = floats[fb[0]:fb[1]].reshape((ball.shape[0], 3))
    rho = floats[fb[1]:fb[2]]
    theta = floats[fb[2]:fb[3]]
    radial = floats[fb[3]:fb[4]].reshape((iris.shape[0], 3))
    axis = floats[fb[4]:fb[5]]
    center = floats[fb[5]:fb[6]]
    skin_rest = floats[fb[6]:fb[7]].reshape((skin.shape[0], 3))
    band_weights = floats[fb[7]:fb[8]].reshape((band.shape[0], widths[e, 0]))
    skin_floor = floats[fb[8]:fb[9]]
    near_weight = floats[fb[9]:fb[10]].reshape((lids.shape[0], widths[e, 1]))
    lid_floor = floats[fb[10]:fb[11]]
    upper_weights = floats[fb[11]:fb[12]]
    lower_weights = floats[fb[12]:fb[13]]
    f = frame[e]
    theta_pupil, theta_iris, theta_min, theta_max = f[0], f[1], f[2], f[3]
    max_yaw, max_pitch = f[9], f[10]
    if f[12] == AIMED:
        alpha, beta = f[16], f[17]
    else:    # faces_core.engine.eyes.eye_aim, step for step
        alpha = beta = 0.0
        if f[12] == TARGET:
            dx = f[13] - center[0]
            dy = f[14] - center[1]
            dz = _py_max(f[15] - center[2], f[11])
            alpha = _py_min(_py_max(math.atan2(dx, dz), -max_yaw), max_yaw)
            beta = _py_min(_py_max(math.atan2(dy, python_hypot(dx, dz)), -max_pitch), max_pitch)
        alpha = _py_min(_py_max(alpha + f[16], -max_yaw), max_yaw)
        beta = _py_min(_py_max(beta + f[17], -max_pitch), max_pitch)
    edge = theta_min + _py_min(_py_max(f[18], 0.0), 1.0) * (theta_max - theta_min)
    up, low = _lid_angles(f[19], f[20], beta, f[4], f[5], f[6], f[7], f[8])
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    r = np.empty((3, 3))    # faces_core.engine.eyes.eye_rotation, term for term
    r[0, 0], r[0, 1], r[0, 2] = ca, -sa * sb, sa * cb
    r[1, 0], r[1, 1], r[1, 2] = 0.0, cb, sb
    r[2, 0], r[2, 1], r[2, 2] = -sa, -ca * sb, ca * cb
    place_eyeball_into(pos, ball, local, iris, rho, theta, radial, axis, theta_pupil, theta_iris, edge, r, center)
    if skin.shape[0]:
        hold_seam_into(pos, center, skin, skin_rest, band, band_cols, band_weights, skin_floor, lids, near,
                       near_weight, lid_floor)
    if up != 0.0:
        rotate_scaled_into(pos, upper, center, x_axis, upper_weights, up)
    if low != 0.0:
        rotate_scaled_into(pos, lower, center, x_axis, lower_weights, -low)


@njit(cache=True)
def _exact_product(x: float, y: float) -> tuple:
    """(x * y rounded, the rest), exactly: Dekker's product by Veltkamp's split."""
    t = x * 134217729.0     # 2 ** 27 + 1
    xh = t - (t - x)
    xl = x - xh
    t = y * 134217729.0
    yh = t - (t - y)
    yl = y - yh
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@njit(cache=True)
def python_hypot(a: float, b: float) -> float:
    """math.hypot(a, b) as CPython works it out (its vector_norm: the squares summed
    without loss, a square root and one correction), not the C library's hypot, which
    numba calls and which differs in the last bit now and then. For finite a, b that are
    not both subnormal (the eyes' aim: the depth is at least min_depth); EyePair checks
    it against math.hypot before it uses it."""
    a, b = abs(a), abs(b)
    largest = b if b > a else a
    if largest == 0.0:
        return largest
    scale = math.ldexp(1.0, -math.frexp(largest)[1])
    total, low_products, low_sums = 1.0, 0.0, 0.0
    for x in (a * scale, b * scale):
        hi, lo = _exact_product(x, x)
        s = total + hi
        low_sums += (total - s) + hi
        total = s
        low_products += lo
    h = math.sqrt(total - 1.0 + (low_products + low_sums))
    hi, lo = _exact_product(-h, h)
    s = total + hi
    low_sums += (total - s) + hi
    total = s
    low_products += lo
    h += (total - 1.0 + (low_products + low_sums)) / (2.0 * h)
    return h / scale


@njit(cache=True)
def python_hypot_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out[i] = python_hypot(a[i], b[i])."""
    for i in range(a.shape[0]):
        out[i] = python_hypot(a[i], b[i])


@njit(cache=True)
def _py_min(a: float, b: float) -> float:
    """Python's min(a, b): a unless b is smaller (so min(-0.0, 0.0) is -0.0, as in Python)."""
    return b if b < a else a


@njit(cache=True)
def _py_max(a: float, b: float) -> float:
    """Python's max(a, b): a unless b is larger."""
    return b if b > a else a


@njit(cache=True)
def _lid_angles(upper: float, lower: float, beta: float, upper_close: float, lower_close: float,
                max_raise: float, upper_follow: float, lower_follow: float) -> tuple:
    """faces_core.engine.eyes.Eye.lid_angles, step for step (the same numbers)."""
    upper = _py_min(_py_max(upper, -max_raise), 1.0)
    lower = _py_min(_py_max(lower, -1.0), 1.0)
    follow = 1.0 - _py_max(upper, 0.0)
    up = upper * upper_close - upper_follow * beta * follow
    low = lower * lower_close + lower_follow * beta * follow
    low = _py_min(low, upper_close)
    up = _py_min(up, upper_close - _py_max(low, 0.0))
    up = _py_max(up, -max_raise * upper_close - upper_follow * abs(beta))
    return up, low


@njit(cache=True)
def place_eyeball_into(pos: np.ndarray, ball: np.ndarray, local: np.ndarray, iris: np.ndarray,
                       rho: np.ndarray, theta: np.ndarray, radial: np.ndarray, axis: np.ndarray,
                       theta_pupil: float, theta_iris: float, edge: float, r: np.ndarray,
                       center: np.ndarray) -> None:
    """An eyeball with its pupil's edge moved to angle `edge`, turned by r about its centre.

    Pupil vertices (angle <= theta_pupil from the axis) scale their angle to the new edge;
    iris vertices stretch between the new edge and the iris's rim; all keep their radius.
    """
    for i in range(ball.shape[0]):
        x, y, z = local[i, 0], local[i, 1], local[i, 2]
        j = ball[i]
        pos[j, 0] = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + center[0]
        pos[j, 1] = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + center[1]
        pos[j, 2] = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + center[2]
    if abs(edge - theta_pupil) <= 1e-9:
        return
    for k in range(iris.shape[0]):
        t = theta[k]
        if t <= theta_pupil:
            t = t * (edge / theta_pupil)
        else:
            t = edge + (t - theta_pupil) * ((theta_iris - edge) / (theta_iris - theta_pupil))
        c, s = math.cos(t), math.sin(t)
        x = rho[k] * (c * axis[0] + s * radial[k, 0])
        y = rho[k] * (c * axis[1] + s * radial[k, 1])
        z = rho[k] * (c * axis[2] + s * radial[k, 2])
        j = ball[iris[k]]
        pos[j, 0] = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + center[0]
        pos[j, 1] = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + center[1]
        pos[j, 2] = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + center[2]
