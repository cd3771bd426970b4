"""Eyes: eyeballs that aim at targets, pupils that dilate, lids that close [SPEC 5].

Each eyeball rotates about its own centre (anchors eye_center_l/r) with two degrees of
freedom, each eye on its own target (so near targets converge the eyes):

    tan(alpha) = (xt - xe) / (zt - ze)                        about y
    tan(beta)  = (yt - ye) / sqrt((xt - xe)^2 + (zt - ze)^2)  about x

Limits, pupil range, lid following and blink timing are data (faces_core/data/eyes.toml).
The lids are shells on spheres about the eye centre (faces_core/eyelids.py); they close
by rotating about the x axis through the eye centre, each vertex by its closing weight,
so a lid never cuts into the eyeball. The upper lid follows the eye up and down a
little, as real lids do. Pupil dilation moves the pupil's edge along the eyeball's
surface between a smallest and a largest radius, the iris stretching to fit.

Where a lid tucks under the skin (closing weight 0) it is held to the skin over it:
before the lids rotate, each lid vertex moves by the displacement of the skin vertices
straight over it (nearest in direction from the eye centre; inverse-square weights over a
few, so neighbouring lid vertices move together): fully where the lid lies under the skin
(closing weight up to [seam] covered), less and less towards the margin, then it is kept
at or outside its own lid sphere. So brows and cheeks that pull the skin round the eye
opening pull the lid's seam with them, and no lid shell shows through the skin. That skin
itself first has its muscle pull evened out across the opening's edge (so the edge moves
as one, not vertex by vertex) and is kept outside the lids.
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from faces_core.engine import compiled
from faces_core.engine.kernels.eyes import (AIMED, FRAME_FIXED, FRAME_INPUTS, NO_TARGET, TARGET,
                                           eyes_threaded_into, python_hypot_into)
from faces_core.engine.kernels.jit import THREADED_VERTICES
from faces_core.engine.parts import threads_to_use
from faces_core.head.head import Head
from faces_core.engine.pose import rotate_in_place
from faces_base.textfile import read_toml_file, toml_line
from faces_base.fields import is_number
from faces_base.errors import FileFormatError, UserError
from faces_core.data import DATA_DIR

SETTINGS_FILE = DATA_DIR / "eyes.toml"


@dataclass(frozen=True)
class EyeSettings:
    """The numbers of eyes.toml: gaze limits (radians), pupil range (fractions), lid
    following and closing, the lid seam ([seam], in lid radii) and blink timing."""

    max_yaw: float
    max_pitch: float
    min_depth: float
    pupil_min: float
    pupil_max: float
    max_lid_raise: float
    upper_lid_follow: float
    lower_lid_follow: float
    lower_lid_close: float
    seam_reach: float
    seam_neighbours: int
    seam_edge: float
    seam_covered: float
    seam_smoothing: float
    seam_band: float
    seam_kernel: int
    seam_largest: float
    blink: dict


def read_eye_settings(path: Path) -> EyeSettings:
    """The eye settings file; every value a number (blink.interval two numbers)."""
    text, data = read_toml_file(path, "eye settings")
    expected = {"gaze": ("max_yaw", "max_pitch", "min_depth"), "pupil": ("smallest", "largest"),
                "lids": ("max_raise", "upper_follow", "lower_follow", "lower_close"),
                "seam": ("reach", "edge", "neighbours", "covered", "smoothing", "band", "kernel", "largest"),
                "blink": ("interval", "duration", "closing", "opening")}
    for table, keys in expected.items():
        for key in keys:
            value = data.get(table, {}).get(key)
            ok = (isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)
                  if key == "interval" else is_number(value))
            if not ok:
                line = toml_line(text, table=table, key=key) or toml_line(text, table=table)
                raise FileFormatError(path, line, f"[{table}] {key}: expected "
                                      f"{'two numbers [shortest, longest]' if key == 'interval' else 'a number'}"
                                      f", got {value!r}")
    gaze, pupil, lids, seam = data["gaze"], data["pupil"], data["lids"], data["seam"]
    return EyeSettings(
        max_yaw=float(gaze["max_yaw"]), max_pitch=float(gaze["max_pitch"]), min_depth=float(gaze["min_depth"]),
        pupil_min=float(pupil["smallest"]), pupil_max=float(pupil["largest"]),
        max_lid_raise=float(lids["max_raise"]), upper_lid_follow=float(lids["upper_follow"]),
        lower_lid_follow=float(lids["lower_follow"]), lower_lid_close=float(lids["lower_close"]),
        seam_reach=float(seam["reach"]), seam_neighbours=max(int(seam["neighbours"]), 1),
        seam_edge=float(seam["edge"]), seam_covered=min(float(seam["covered"]), 0.99),
        seam_smoothing=float(seam["smoothing"]), seam_band=float(seam["band"]),
        seam_kernel=max(int(seam["kernel"]), 1), seam_largest=float(seam["largest"]),
        blink=dict(data["blink"]))


@cache
def eye_settings() -> EyeSettings:
    """faces_core/data/eyes.toml, read on first use and kept: a bad file is an error when
    an eye is first built, not when faces_core is imported."""
    return read_eye_settings(SETTINGS_FILE)


# The settings under their former module-level names (MAX_YAW ...), read on first access.
_NAMES = {name.upper(): name for name in EyeSettings.__dataclass_fields__}


def __getattr__(name: str):
    if name in _NAMES:
        return getattr(eye_settings(), _NAMES[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


SIDES = ("l", "r")


def gaze_angles(eye_center: Sequence[float], target: Sequence[float]) -> tuple[float, float]:
    """(alpha about y, beta about x) for an eye at `eye_center` to look at `target`.

    Positive alpha turns the eye towards +x, positive beta up. A target at or behind the
    eye's depth is clamped to just in front of it, and both angles to the eye's range.
    """
    dx = float(target[0]) - float(eye_center[0])
    dy = float(target[1]) - float(eye_center[1])
    settings = eye_settings()
    dz = max(float(target[2]) - float(eye_center[2]), settings.min_depth)
    alpha = math.atan2(dx, dz)
    beta = math.atan2(dy, math.hypot(dx, dz))
    return _clamp(alpha, settings.max_yaw), _clamp(beta, settings.max_pitch)


def eye_aim(eye_center: Sequence[float], target: Sequence[float] | None, yaw: float,
            pitch: float) -> tuple[float, float]:
    """(alpha, beta) in radians at which an eye at `eye_center` is turned: towards `target`
    (straight ahead without one), plus the action units' `yaw` and `pitch`, within the eyes'
    range. The engine turns the eyeballs by these; the exports read them."""
    alpha, beta = (0.0, 0.0) if target is None else gaze_angles(eye_center, target)
    settings = eye_settings()
    return _clamp(alpha + yaw, settings.max_yaw), _clamp(beta + pitch, settings.max_pitch)


def _clamp(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)


def eye_rotation(alpha: float, beta: float) -> np.ndarray:
    """Rotation taking the rest gaze (+z) to (sin a cos b, sin b, cos a cos b).

    It is R_y(alpha) R_x(-beta): first up by beta about x, then sideways about y.
    """
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    return np.array([[ca, -sa * sb, sa * cb],
                     [0.0, cb, sb],
                     [-sa, -ca * sb, ca * cb]])


@dataclass
class _Lid:
    indices: np.ndarray       # vertices with a non-zero closing weight
    weights: np.ndarray       # their weights, float64
    close: float              # radians of the full closing rotation


class Eye:
    """One eye of a head: eyeball, pupil and both lids, prepared once."""

    def __init__(self, head: Head, side: str):
        self.side = side
        self.vertex_count = head.vertex_count
        key = f"eye_center_{side}"
        if key not in head.anchors:
            raise UserError(f"head {head.name!r} has no anchor {key!r}: the eyes need their centres")
        self.center = np.asarray(head.anchors[key], dtype=np.float64).reshape(3)
        self.ball = np.asarray(head.group(f"eyeball_{side}"), dtype=np.int64)
        self.ball_local = head.positions[self.ball].astype(np.float64) - self.center
        self._prepare_pupil(head)
        self._prepare_lids(head)
        self._prepare_seam(head)

    # --------------------------------------------------------------- pupil
    def _prepare_pupil(self, head: Head) -> None:
        pupil = np.asarray(head.group(f"pupil_{self.side}"), dtype=np.int64)
        iris = np.asarray(head.groups.get(f"iris_{self.side}", np.zeros(0, np.int64)), dtype=np.int64)
        landmark = head.landmarks.get(f"pupil_{self.side}")
        axis = (head.positions[landmark] - self.center) if landmark is not None else np.array([0, 0, 1.0])
        self.axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
        position_in_ball = {int(v): i for i, v in enumerate(self.ball)}
        selected = [position_in_ball[int(v)] for v in np.concatenate([pupil, iris]) if int(v) in position_in_ball]
        self.iris_sel = np.unique(np.asarray(selected, dtype=np.int64))
        local = self.ball_local[self.iris_sel]
        along = local @ self.axis
        radial = local - along[:, None] * self.axis
        radial_len = np.linalg.norm(radial, axis=1)
        self.rho = np.linalg.norm(local, axis=1)
        self.theta = np.arctan2(radial_len, along)
        self.radial = radial / np.where(radial_len > 1e-12, radial_len, 1.0)[:, None]
        in_pupil = np.isin(self.ball[self.iris_sel], pupil)
        self.theta_pupil = float(self.theta[in_pupil].max()) if in_pupil.any() else 0.0
        self.theta_iris = float(self.theta.max()) if len(self.theta) else 0.0
        if self.theta_pupil <= 0.0:   # no pupil to dilate on this head
            self.iris_sel = self.iris_sel[:0]
            self.rho, self.theta, self.radial = self.rho[:0], self.theta[:0], self.radial[:0]
            self.theta_pupil, self.theta_iris = 1.0, 2.0
        elif self.theta_pupil >= self.theta_iris:
            self.theta_iris = self.theta_pupil * 1.5
        settings = eye_settings()
        self.theta_min = settings.pupil_min * self.theta_pupil
        self.theta_max = self.theta_pupil + settings.pupil_max * (self.theta_iris - self.theta_pupil)
        span = self.theta_max - self.theta_min
        self.rest_pupil = float((self.theta_pupil - self.theta_min) / span) if span > 0 else 0.5

    def pupil_angle(self, amount: float) -> float:
        """Angle of the pupil's edge from the eye's axis at dilation `amount` in [0, 1]."""
        return self.theta_min + min(max(float(amount), 0.0), 1.0) * (self.theta_max - self.theta_min)

    def _dilated(self, edge: float) -> np.ndarray:
        """The eyeball in its own frame with the pupil's edge at angle `edge`."""
        if abs(edge - self.theta_pupil) <= 1e-9 or not len(self.iris_sel):
            return self.ball_local
        theta = self.theta
        inner = theta <= self.theta_pupil
        outer_scale = (self.theta_iris - edge) / (self.theta_iris - self.theta_pupil)
        scaled = np.where(inner, theta * (edge / self.theta_pupil), edge + (theta - self.theta_pupil) * outer_scale)
        local = self.ball_local.copy()
        local[self.iris_sel] = self.rho[:, None] * (np.cos(scaled)[:, None] * self.axis
                                                    + np.sin(scaled)[:, None] * self.radial)
        return local

    # ---------------------------------------------------------------- lids
    def _prepare_lids(self, head: Head) -> None:
        close = head.anchors.get(f"lid_close_{self.side}")
        up = self._lid(head, "upper")
        low = self._lid(head, "lower")
        if close is not None:
            upper_close, lower_close = float(close[0]), float(close[1])
        else:  # measured from the margins' landmarks: the angle between them at rest
            def elevation(name: str) -> float:
                rel = head.positions[head.landmarks[f"{name}_{self.side}"]] - self.center
                return float(np.arctan2(rel[1], rel[2]))
            upper_close = elevation("upper_lid_mid") - elevation("lower_lid_mid")
            lower_close = eye_settings().lower_lid_close * upper_close
        self.upper = _Lid(up[0], up[1], upper_close)
        self.lower = _Lid(low[0], low[1], lower_close)

    def _lid(self, head: Head, which: str) -> tuple[np.ndarray, np.ndarray]:
        name = f"lid_{which}_{self.side}"
        group = np.asarray(head.group(name), dtype=np.int64)
        weights = head.weights.get(name)
        if weights is None:
            raise UserError(f"head {head.name!r} has no weight {name!r}: the lids need closing weights")
        w = np.asarray(weights, dtype=np.float64)[group]
        keep = w > 0
        return group[keep], w[keep]

    def _prepare_seam(self, head: Head) -> None:
        """Attach every lid vertex to the skin over it and round this eye's opening.

        Each lid vertex follows its [seam] neighbours skin vertices nearest in direction
        from the eye centre (`seam_near`, indices into `seam_skin`), by inverse-square
        weights times its follow (`seam_near_weight`): 1 under the skin (closing weight
        up to [seam] covered), falling linearly to 0 at the margin (weight 1), so the seam
        moves with the skin over it and the margin only with the lid's closing.
        """
        settings = eye_settings()
        lids, follow = [], []
        for which in ("upper", "lower"):
            name = f"lid_{which}_{self.side}"
            group = np.asarray(head.group(name), dtype=np.int64)
            lids.append(group)
            closing = np.clip(np.asarray(head.weights[name], dtype=np.float64)[group], 0.0, 1.0)
            follow.append(np.clip((1.0 - closing) / (1.0 - settings.seam_covered), 0.0, 1.0))
        self.seam_lids = np.concatenate(lids)
        rest = head.positions.astype(np.float64)
        self.seam_lid_radius = np.linalg.norm(rest[self.seam_lids] - self.center, axis=1)
        lid_radius = float(self.seam_lid_radius.max(initial=0.0))
        corners = [head.positions[head.landmarks[f"eye_{c}_{self.side}"]] for c in ("inner", "outer")
                   if f"eye_{c}_{self.side}" in head.landmarks]
        if corners:   # the region stays round the eye, whatever the lid groups hold
            corner = float(max(np.linalg.norm(np.asarray(c, dtype=np.float64) - self.center) for c in corners))
            lid_radius = min(lid_radius, settings.seam_largest * corner)
        skin = covering_skin(head, self.center, settings.seam_reach * lid_radius)
        self.seam_skin = skin
        self.seam_skin_rest = rest[skin]
        rest_radius = np.linalg.norm(self.seam_skin_rest - self.center, axis=1)
        self.seam_skin_floor = np.minimum(rest_radius, rest_radius.min() if len(skin) else 0.0)
        k = min(settings.seam_neighbours, len(skin)) if len(self.seam_lids) else 0
        self.seam_near = np.zeros((len(self.seam_lids), k), dtype=np.int64)
        self.seam_near_weight = np.zeros((len(self.seam_lids), k))
        self._prepare_smoothing(head, rest, skin, lid_radius)
        if not k:
            return

        def directions(points: np.ndarray) -> np.ndarray:
            rel = points - self.center
            return rel / np.maximum(np.linalg.norm(rel, axis=1), 1e-12)[:, None]
        # Nearest by direction from the eye centre: the skin straight over each lid point.
        nearest, near = _k_nearest(directions(self.seam_skin_rest), directions(rest[self.seam_lids]), k)
        self.seam_near = np.ascontiguousarray(near)
        inverse = 1.0 / np.maximum(nearest, 1e-9) ** 2
        inverse /= inverse.sum(axis=1, keepdims=True)
        self.seam_near_weight = np.ascontiguousarray(inverse * np.concatenate(follow)[:, None])

    def _prepare_smoothing(self, head: Head, rest: np.ndarray, skin: np.ndarray, lid_radius: float) -> None:
        """How the skin round the opening evens out its pull: `seam_band` (indices into
        `seam_skin`) are the skin vertices near the opening's edge; each takes as its new
        displacement the `seam_band_weights`-weighted sum of the displacements of the skin
        vertices `seam_band_cols` (its [seam] kernel nearest, so a dense head costs no more
        per band vertex than the default one).

        Each row is a Gaussian average of the skin's displacement (width [seam]
        smoothing lid radii, rest distances) blended in fully at the opening's edge and not at all
        [seam] band lid radii away, so neighbouring edge vertices move together and the
        skin further out keeps its own pull.
        """
        settings = eye_settings()
        edge = skin_edge(head, self.center, settings.seam_edge * lid_radius)
        self.seam_band = np.zeros(0, dtype=np.int64)
        self.seam_band_cols = np.zeros((0, 1), dtype=np.int64)
        self.seam_band_weights = np.zeros((0, 1))
        if not len(edge) or not len(skin):
            return
        points = rest[skin]
        to_edge = _k_nearest(rest[edge], points, 1)[0][:, 0]
        t = np.clip(to_edge / (settings.seam_band * lid_radius), 0.0, 1.0)
        blend = 1.0 - t * t * (3.0 - 2.0 * t)
        self.seam_band = np.flatnonzero(blend > 0.0)
        between, cols = _k_nearest(points, points[self.seam_band], min(settings.seam_kernel, len(points)))
        weights = np.exp(-(between / (settings.seam_smoothing * lid_radius)) ** 2)
        weights /= weights.sum(axis=1, keepdims=True)
        weights *= blend[self.seam_band][:, None]
        weights[cols == self.seam_band[:, None]] += 1.0 - blend[self.seam_band]
        self.seam_band_cols = np.ascontiguousarray(cols)
        self.seam_band_weights = np.ascontiguousarray(weights)

    def _hold_seam(self, positions: np.ndarray) -> None:
        """Even out the skin's pull round the opening, keep that skin outside the lids (no
        nearer the eye centre than the nearest of it was at rest), then move the lids with
        it, never inside their own lid spheres (in place)."""
        if not len(self.seam_skin):
            return
        if compiled.AVAILABLE and positions.dtype == np.float64 and positions.flags.c_contiguous:
            compiled.hold_seam_into(positions, self.center, self.seam_skin, self.seam_skin_rest,
                                    self.seam_band, self.seam_band_cols, self.seam_band_weights,
                                    self.seam_skin_floor,
                                    self.seam_lids, self.seam_near, self.seam_near_weight, self.seam_lid_radius)
            return
        pulled = positions[self.seam_skin] - self.seam_skin_rest
        if not pulled.any():
            return
        pulled[self.seam_band] = (self.seam_band_weights[:, :, None] * pulled[self.seam_band_cols]).sum(axis=1)
        skin = _outside(self.seam_skin_rest - self.center + pulled, self.seam_skin_floor)
        positions[self.seam_skin] = self.center + skin
        pulled = skin - (self.seam_skin_rest - self.center)
        follow = (self.seam_near_weight[:, :, None] * pulled[self.seam_near]).sum(axis=1)
        positions[self.seam_lids] = self.center + _outside(positions[self.seam_lids] - self.center + follow,
                                                           self.seam_lid_radius)

    def lid_angles(self, upper: float, lower: float, beta: float) -> tuple[float, float]:
        """Closing rotations (upper down, lower up; radians) for amounts and eye pitch."""
        s = eye_settings()
        upper = min(max(float(upper), -s.max_lid_raise), 1.0)   # plain floats: a frame calls this twice
        lower = min(max(float(lower), -1.0), 1.0)
        follow = 1.0 - max(upper, 0.0)
        up = upper * self.upper.close - s.upper_lid_follow * beta * follow
        low = lower * self.lower.close + s.lower_lid_follow * beta * follow
        low = min(low, self.upper.close)
        up = min(up, self.upper.close - max(low, 0.0))
        up = max(up, -s.max_lid_raise * self.upper.close - s.upper_lid_follow * abs(beta))
        return up, low

    # ---------------------------------------------------------------- frame
    def apply(self, positions: np.ndarray, target: Sequence[float] | None, yaw: float, pitch: float,
              pupil: float, upper: float, lower: float) -> None:
        """Aim, dilate and set the lids of this eye in `positions` (in place)."""
        alpha, beta = eye_aim(self.center, target, yaw, pitch)
        edge = self.pupil_angle(pupil)
        rotation = eye_rotation(alpha, beta)
        if compiled.AVAILABLE and positions.dtype == np.float64 and positions.flags.c_contiguous:
            up, low = self.lid_angles(upper, lower, beta)
            seam = (self.center, self.seam_skin, self.seam_skin_rest, self.seam_band, self.seam_band_cols,
                    self.seam_band_weights, self.seam_skin_floor, self.seam_lids, self.seam_near,
                    self.seam_near_weight, self.seam_lid_radius)
            # the same steps as below, in one compiled call
            compiled.eye_into(positions, self.ball, self.ball_local, self.iris_sel, self.rho, self.theta,
                              self.radial, self.axis, self.theta_pupil, self.theta_iris, edge, rotation,
                              self.center, seam, self.upper.indices, self.upper.weights, float(up),
                              self.lower.indices, self.lower.weights, float(low), _X_AXIS)
            return
        positions[self.ball] = self._dilated(edge) @ rotation.T + self.center
        self._hold_seam(positions)
        up, low = self.lid_angles(upper, lower, beta)
        if up:
            _rotate_about_x(positions, self.upper.indices, self.center, up * self.upper.weights)
        if low:
            _rotate_about_x(positions, self.lower.indices, self.center, -low * self.lower.weights)


class EyePair:
    """The eyes of a head (left first) for one compiled call per frame: their arrays laid
    end to end once (compiled.eyes_into reads each eye's at its offsets), so a frame
    passes a few arrays instead of some thirty per eye. The same steps and numbers as
    Eye.apply, eye by eye. With `threads` > 1 on a dense head, eyes that share no vertex
    run on two threads (kernels.eyes.eyes_threaded_into): the same numbers."""

    def __init__(self, eyes: Sequence[Eye], threads: int = 1):
        self.eyes = tuple(eyes)
        ints, floats = [], []
        int_bounds, float_bounds, widths = [], [], []
        for eye in self.eyes:
            int_parts = (eye.ball, eye.iris_sel, eye.seam_skin, eye.seam_band, eye.seam_band_cols, eye.seam_lids,
                         eye.seam_near, eye.upper.indices, eye.lower.indices)
            float_parts = (eye.ball_local, eye.rho, eye.theta, eye.radial, eye.axis, eye.center, eye.seam_skin_rest,
                           eye.seam_band_weights, eye.seam_skin_floor, eye.seam_near_weight, eye.seam_lid_radius,
                           eye.upper.weights, eye.lower.weights)
            int_bounds.append(_bounds(int_parts, sum(len(a) for a in ints)))
            float_bounds.append(_bounds(float_parts, sum(len(a) for a in floats)))
            ints += [np.asarray(a, dtype=np.int64).ravel() for a in int_parts]
            floats += [np.asarray(a, dtype=np.float64).ravel() for a in float_parts]
            widths.append((eye.seam_band_cols.shape[1], eye.seam_near.shape[1]))
        self.ints = np.ascontiguousarray(np.concatenate(ints))
        self.floats = np.ascontiguousarray(np.concatenate(floats))
        self.int_bounds = np.array(int_bounds, dtype=np.int64)
        self.float_bounds = np.array(float_bounds, dtype=np.int64)
        self.widths = np.array(widths, dtype=np.int64).reshape(-1, 2)
        # per eye: its fixed numbers, set once, then each frame's aim, pupil and lid amounts
        # (kernels.eyes.FRAME_FIXED, FRAME_INPUTS), which the compiled call turns into the
        # pupil's edge and the lids' closing angles
        settings = eye_settings()
        self.frame = np.zeros((len(self.eyes), len(FRAME_FIXED) + len(FRAME_INPUTS)))
        self.frame[:, :len(FRAME_FIXED)] = [
            [eye.theta_pupil, eye.theta_iris, eye.theta_min, eye.theta_max, eye.upper.close, eye.lower.close,
             settings.max_lid_raise, settings.upper_lid_follow, settings.lower_lid_follow, settings.max_yaw,
             settings.max_pitch, settings.min_depth] for eye in self.eyes]
        # the aim in the compiled call only where its hypot is CPython's, bit for bit
        self.compiled_aim = compiled.AVAILABLE and _compiled_hypot_is_pythons()
        self._inputs = self.frame[:, len(FRAME_FIXED):]
        self._centers = [tuple(float(c) for c in eye.center) for eye in self.eyes]
        self._settings = settings
        self.threads = 1
        self.use_threads(threads)

    def use_threads(self, threads: int) -> None:
        """The eyes on threads of their own where `threads` > 1 (and numba has two), the
        head is dense (THREADED_VERTICES vertices or more) and no vertex is moved or read by
        more than one eye; otherwise one after the other."""
        dense = len(self.eyes) > 1 and self.eyes[0].vertex_count >= THREADED_VERTICES
        self.threads = threads_to_use(min(int(threads), len(self.eyes)), compiled.AVAILABLE and dense
                                      and _apart(self.eyes))

    def _aim(self, e: int, target: Sequence[float] | None, yaw: float, pitch: float) -> tuple[float, float]:
        """eye_aim(eye.center, target, yaw, pitch) of eye e, step for step (the same numbers)."""
        settings = self._settings
        alpha = beta = 0.0
        if target is not None:      # gaze_angles
            cx, cy, cz = self._centers[e]
            dx = float(target[0]) - cx
            dy = float(target[1]) - cy
            dz = max(float(target[2]) - cz, settings.min_depth)
            alpha = min(max(math.atan2(dx, dz), -settings.max_yaw), settings.max_yaw)
            beta = min(max(math.atan2(dy, math.hypot(dx, dz)), -settings.max_pitch), settings.max_pitch)
        return (min(max(alpha + yaw, -settings.max_yaw), settings.max_yaw),
                min(max(beta + pitch, -settings.max_pitch), settings.max_pitch))

    def apply(self, positions: np.ndarray, inputs: Sequence[tuple]) -> None:
        """Each eye's Eye.apply(positions, target, yaw, pitch, pupil, upper, lower), for
        `inputs` (target, yaw, pitch, pupil, upper, lower) one per eye, in one compiled
        call (positions: float64, C order, in place)."""
        if self.compiled_aim:
            self._inputs[:] = [[NO_TARGET, 0.0, 0.0, 0.0, yaw, pitch, pupil, upper, lower] if target is None else
                               [TARGET, target[0], target[1], target[2], yaw, pitch, pupil, upper, lower]
                               for target, yaw, pitch, pupil, upper, lower in inputs]
        else:
            aim = self._aim
            self._inputs[:] = [[AIMED, 0.0, 0.0, 0.0, *aim(e, target, yaw, pitch), pupil, upper, lower]
                               for e, (target, yaw, pitch, pupil, upper, lower) in enumerate(inputs)]
        run = eyes_threaded_into if self.threads > 1 else compiled.eyes_into
        run(positions, self.ints, self.int_bounds, self.floats, self.float_bounds, self.widths, self.frame, _X_AXIS)


@cache
def _compiled_hypot_is_pythons() -> bool:
    """True when the compiled python_hypot gives math.hypot's numbers on 20,000 aims of
    eyes at targets near and far (as it does on CPython 3.11; another version of its
    algorithm would show here, and the aim would then stay in Python)."""
    rng = np.random.default_rng(0)
    dx = np.concatenate([rng.uniform(-3.0, 3.0, 10_000), rng.uniform(-0.05, 0.05, 10_000)])
    dz = np.concatenate([rng.uniform(1e-3, 5.0, 10_000), rng.uniform(1e-3, 0.5, 10_000)])
    got = np.empty_like(dx)
    python_hypot_into(dx, dz, got)
    return got.tolist() == [math.hypot(x, z) for x, z in zip(dx.tolist(), dz.tolist())]


def _apart(eyes: Sequence[Eye]) -> bool:
    """True when no vertex is moved or read by two of the eyes (eyeball, seam skin and
    lids, upper and lower lid): then each eye's steps touch nothing the others do."""
    seen: set[int] = set()
    for eye in eyes:
        touched = set(np.concatenate([np.asarray(a, dtype=np.int64).ravel() for a in
                                      (eye.ball, eye.seam_skin, eye.seam_lids, eye.upper.indices,
                                       eye.lower.indices)]).tolist())
        if touched & seen:
            return False
        seen |= touched
    return True


def _bounds(parts: Sequence[np.ndarray], start: int) -> list[int]:
    """Where each of `parts`, flattened and laid end to end from `start`, begins, and the end."""
    bounds = [start]
    for part in parts:
        bounds.append(bounds[-1] + int(np.asarray(part).size))
    return bounds


def _k_nearest(points: np.ndarray, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(distances, indices into `points`), each (len(queries), k), nearest first, by a
    k-d tree, so a dense head's eye costs about what its region holds, not its square."""
    from scipy.spatial import cKDTree

    distance, index = cKDTree(points).query(queries, k=k)
    return distance.reshape(len(queries), k), index.reshape(len(queries), k).astype(np.int64)


def _outside(rel: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Points `rel` (about an eye centre) pushed out along their rays to at least `floor`."""
    radius = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    inside = radius < floor
    if inside.any():
        rel[inside] *= (floor[inside] / np.maximum(radius[inside], 1e-12))[:, None]
    return rel


_X_AXIS = np.array([1.0, 0.0, 0.0])
EYE_PARTS = ("lid_upper", "lid_lower", "eyeball")


def skin_edge(head: Head, center: np.ndarray, reach: float) -> np.ndarray:
    """Vertices of the skin's open edge within `reach` of an eye centre: its eye opening.

    The edge is where the mesh without lids and eyeballs has boundary edges (an edge
    of one triangle only); a closed skin (no opening) has none and gives an empty array.
    """
    near = np.linalg.norm(head.positions.astype(np.float64) - center, axis=1) < reach
    tri = np.asarray(head.triangles, dtype=np.int64)
    tri = tri[near[tri].any(axis=1) & ~_on_eye(head)[tri].any(axis=1)]   # every triangle on a near vertex
    if not len(tri):
        return np.zeros(0, dtype=np.int64)
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    key, count = np.unique(edges[:, 0] * head.vertex_count + edges[:, 1], return_counts=True)
    boundary = np.unique(np.concatenate([key[count == 1] // head.vertex_count, key[count == 1] % head.vertex_count]))
    return boundary[near[boundary]]


def _on_eye(head: Head) -> np.ndarray:
    """(N,) True on the lids and eyeballs."""
    on_eye = np.zeros(head.vertex_count, dtype=bool)
    for part in EYE_PARTS:
        for side in SIDES:
            if f"{part}_{side}" in head.groups:
                on_eye[np.asarray(head.groups[f"{part}_{side}"], dtype=np.int64)] = True
    return on_eye


def covering_skin(head: Head, center: np.ndarray, reach: float) -> np.ndarray:
    """Skin vertices within `reach` of an eye centre: the skin over the lids and round the
    eye opening (lids, eyeballs and the back of the head left out)."""
    on_eye = _on_eye(head)
    skin = np.asarray(head.groups.get("skin", np.arange(head.vertex_count)), dtype=np.int64)
    skin = skin[~on_eye[skin]]
    rel = head.positions[skin].astype(np.float64) - center
    near = (np.linalg.norm(rel, axis=1) < reach) & (rel[:, 2] > -reach)
    return skin[near]


def _rotate_about_x(positions: np.ndarray, idx: np.ndarray, center: np.ndarray, angles: np.ndarray) -> None:
    """Rotate vertices `idx` about the x axis through `center`, each by its own angle."""
    rotate_in_place(positions, idx, center, _X_AXIS, angles)


class BlinkGenerator:
    """Automatic blinking: time in seconds -> AU45 intensity, seeded and deterministic.

    The lids close every `interval` seconds (uniformly drawn, 2-10 s by default [6.6.7])
    and read as closed for about `duration` seconds: a quick close, a hold, a slower open.
    """

    def __init__(self, seed: int = 0, interval: tuple[float, float] | None = None,
                 duration: float | None = None, closing: float | None = None, opening: float | None = None):
        """Defaults come from faces_core/data/eyes.toml [blink]."""
        blink = eye_settings().blink
        interval = tuple(blink["interval"]) if interval is None else interval
        duration = float(blink["duration"]) if duration is None else duration
        closing = float(blink["closing"]) if closing is None else closing
        opening = float(blink["opening"]) if opening is None else opening
        if not 0 < interval[0] <= interval[1]:
            raise UserError(f"blink interval {interval}: expected 0 < shortest <= longest seconds")
        self.interval = (float(interval[0]), float(interval[1]))
        self.closing, self.opening = float(closing), float(opening)
        self.hold = max(float(duration) - 0.5 * (self.closing + self.opening), 0.0)
        self.length = self.closing + self.hold + self.opening
        self._rng = np.random.default_rng(seed)
        self._starts: list[float] = [self._draw()]

    def _draw(self) -> float:
        return float(self._rng.uniform(*self.interval))

    def starts_until(self, t: float) -> list[float]:
        """Start times of every blink that begins at or before `t`."""
        while self._starts[-1] <= t:
            self._starts.append(self._starts[-1] + self.length + self._draw())
        return self._starts[:bisect.bisect_right(self._starts, t)]

    def __call__(self, t: float) -> float:
        """AU45 intensity at time `t` seconds (0 open, 1 shut)."""
        starts = self.starts_until(t)
        if not starts:
            return 0.0
        u = t - starts[-1]
        if u < self.closing:
            return _smoothstep(u / self.closing)
        u -= self.closing
        if u <= self.hold:
            return 1.0
        u -= self.hold
        if u < self.opening:
            return 1.0 - _smoothstep(u / self.opening)
        return 0.0


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)
