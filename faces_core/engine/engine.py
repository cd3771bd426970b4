"""The engine: action and expression intensities in, a deformed face out [SPEC 3-5].

    from faces_core import load_head, Engine
    engine = Engine(load_head())
    frame = engine.evaluate({"AU12": 1.0, "AU26": 0.4, "happiness": 0.3},
                            gaze=(0.0, 0.0, 2.0), pupil=0.5)
    frame.positions, frame.normals      # (N, 3) float32, the head's vertex order

Expressions expand to their actions and add to the actions given directly; every
combined intensity is clamped to [0, 1] per side. Then, in this order: muscle
contractions (the head's fixed order, each from the current positions), surface pushes
(cheek puff and suck, nostrils), the skin's compression (frame.compression, for
creases) and the bulges where it piles up, the jaw, the lids and eyes (gaze and pupil),
and the head pose last, so eyes, lids and brows ride along with the head. All set-up (muscle
zones, drive tables, pivots, normal bookkeeping) happens once in Engine(head).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from faces_core.engine.actions import ActionTable, Narrowing, SurfacePush
from faces_core.engine import compiled
from faces_core.engine.compiled import CompiledPull, CompiledStage, add_offsets, agrees_with_kernel
from faces_core.engine.compression import SurfaceCompression
from faces_core.engine.expressions import ExpressionLibrary
from faces_core.engine.eyes import Eye, EyePair, eye_aim
from faces_core.head.head import Head
from faces_core.engine.muscles import displacement, prepare_head_muscles
from faces_core.engine.pose import HeadPose, Jaw
from faces_core.engine.normals import SurfaceNormals
from faces_base.errors import UserError

SIDE_ROWS = {"both": (0, 1), "l": (0,), "r": (1,)}
DRIVE_MATRICES_KEPT = 32  # sets of names remembered by intensities() (a live rig uses one or two)
MIDLINE_BAND = 0.01  # head units (2.5 mm): a paired muscle's pull fades out across the midline
# Lids and eyeballs move only by rotating about the eye centre (faces_core.engine.eyes), so they
# never cut into the eyeball and closed lids always meet; the muscles move the skin round them.
EYE_GROUPS = ("lid_upper_l", "lid_upper_r", "lid_lower_l", "lid_lower_r", "eyeball_l", "eyeball_r")
Gaze = Sequence[float] | Mapping[str, Sequence[float]] | None


@dataclass
class Frame:
    """One evaluated face: positions and unit normals, (N, 3) float32 each, and the skin's
    compression (faces_core.engine.compression): (N, 3) float32, strength times the unit
    direction the skin is squeezed in (rest frame), zero at rest; None when not computed."""

    positions: np.ndarray
    normals: np.ndarray
    compression: np.ndarray | None = None


@dataclass
class _MuscleOnSide:
    """A prepared muscle, its candidate vertices on its own side and their side factors."""

    index: int                     # position in the head's muscle list (and tensions)
    indices: np.ndarray
    factor: np.ndarray | None      # (n, 1) pull factor fading across the midline, or None
    compiled: CompiledPull | None = None   # the compiled pull, where it matches the kernel
    weights: np.ndarray | None = None      # (n,) the factor for the compiled pull
    out: np.ndarray | None = None          # (n, 3) its offsets buffer


@dataclass
class _Zone:
    """A surface drive of one action on one side: vertices and unit-intensity offsets."""

    action: int
    side: int
    indices: np.ndarray
    offsets: np.ndarray


class Engine:
    """Evaluates frames of one head; build one per head (the set-up is per head).

    One Engine works in one thread at a time (it reuses its working buffers); frames it
    returns are new arrays the caller owns.
    """

    def __init__(self, head: Head, table: ActionTable | None = None,
                 expressions: ExpressionLibrary | None = None, threads: int = 1):
        """`threads` > 1 runs a dense head's frame on up to that many threads: each large
        muscle split over them (faces_core.engine.compiled.CompiledStage.use_threads), and
        the compression and bulges, the eyes, the float32 store with the pose and the
        normals (their use_threads): the same frames bit for bit, faster on a machine with
        idle cores, slower on one whose cores are all busy."""
        self.head = head
        self.threads = threads
        self.table = table or ActionTable.default()
        self.expressions = expressions or ExpressionLibrary.default()
        if not head.muscles:
            raise UserError(f"head {head.name!r} has no muscles: rig it with "
                            "faces_core.head.rigging.rig_head (load_head() does) before driving it")
        self.table.check_muscles(m.name for m in head.muscles)
        self.codes = list(self.table.actions)
        self._action_index = {code: i for i, code in enumerate(self.codes)}
        actions = [self.table.actions[c] for c in self.codes]
        self._rest = head.positions.astype(np.float64)
        self._rest32 = np.ascontiguousarray(head.positions, dtype=np.float32)
        self._work = self._rest.copy()
        # ((intensities as bytes, elasticity, muscle set-up), positions after the soft
        # tissue and jaw, compression) of the last intensities that came twice running
        self._held: tuple[tuple, np.ndarray, np.ndarray] | None = None
        # (key, positions, normals, compression) of the last frame evaluated
        self._last_frame: tuple[tuple, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._last_key: tuple | None = None        # of the last frame, kept or not
        self._last_soft_key: tuple | None = None   # of the last soft tissue, kept or not
        self._normals = SurfaceNormals(head.triangles, head.vertex_count, threads, head.positions)
        self._rest_normals = self._normals.compute(self._rest32)
        self._resolved: dict[str, list[tuple[int, tuple[int, ...], float]]] = {}
        self._drive_matrices: dict[tuple, np.ndarray] = {}
        self._drives_for: tuple[ExpressionLibrary | None, int] = (None, -1)   # the library they were made from

        self._prepare_muscles(actions)
        n = len(actions)
        # Drives of one side (rows: upper lid, lower lid, yaw, pitch, pupil) ...
        self._per_side = np.array([[a.lid_upper, a.lid_lower, a.gaze_yaw, a.gaze_pitch, a.pupil]
                                   for a in actions]).reshape(n, 5).T.copy()
        # ... and of the whole head (rows: jaw, outward, rotation x y z, shift x y z); the
        # jaw's turn as far as this head's jaw turns for the unit (Head.jaw_scale)
        jaw = [a.jaw * float(head.jaw_scale.get(code, 1.0)) for code, a in zip(self.codes, actions)]
        self._whole = np.array([[turn, a.gaze_outward, *np.multiply(a.pose_axis, a.pose_angle), *a.translate]
                                for turn, a in zip(jaw, actions)]).reshape(n, 8).T.copy()
        # ... and of the mandible's slide: thrust follows the stronger side, a sideways
        # slide goes towards the side acting (left minus right; both at once cancel)
        self._thrust = np.array([a.jaw_thrust for a in actions], dtype=np.float64).reshape(n)
        self._sideways = np.array([a.jaw_sideways for a in actions], dtype=np.float64).reshape(n)
        self._zones = self._prepare_zones(actions)
        # ... laid end to end for one compiled call per frame (the same sums, in the same order)
        self._zone_action = np.array([z.action for z in self._zones], dtype=np.int64)
        self._zone_side = np.array([z.side for z in self._zones], dtype=np.int64)
        self._zone_starts = np.concatenate([[0], np.cumsum([len(z.indices) for z in self._zones])]).astype(np.int64)
        self._zone_idx = np.concatenate([np.zeros(0, np.int64)] + [z.indices for z in self._zones]).astype(np.int64)
        self._zone_offsets = np.ascontiguousarray(
            np.concatenate([np.zeros((0, 3))] + [z.offsets for z in self._zones]), dtype=np.float64)
        self._zone_arrays = (self._zone_starts, self._zone_idx, self._zone_offsets, self._zone_side, self._zone_action)
        self._tension = np.zeros(self._gain.shape[1])    # a frame's muscle tensions (compiled.soft_tissue_into)
        # The skin's compression is measured where the muscles and surface drives reach.
        reached = [m.indices for step in self._steps for m in step] + [z.indices for z in self._zones]
        self._compression = SurfaceCompression(head, movable=np.concatenate(reached) if reached else None,
                                               threads=threads)
        self.jaw = Jaw(head)
        self.pose = HeadPose(head)
        self.eyes = (Eye(head, "l"), Eye(head, "r"))
        self._eye_pair = EyePair(self.eyes, threads) if compiled.AVAILABLE else None

    # ----------------------------------------------------------------- set-up
    def _prepare_muscles(self, actions) -> None:
        names = [m.name for m in self.head.muscles]
        where = {name: j for j, name in enumerate(names)}
        m, n = len(names), len(actions)
        self._gain = np.zeros((3, m, n))          # rows: left side, right side, midline
        for a, action in enumerate(actions):
            for muscle, gain in action.muscles.items():
                if muscle in where:
                    self._gain[2, where[muscle], a] = gain
                else:
                    self._gain[0, where[f"{muscle}_l"], a] = gain
                    self._gain[1, where[f"{muscle}_r"], a] = gain
        # Combining actions never drives a muscle harder than its strongest single action.
        self._cap = np.maximum(self._gain.max(axis=(0, 2)), 1e-12)
        # the gains without their zeros, row by row (compiled.listed_tensions_into): of 3 x 40 x
        # 63 on the default head, a few hundred are not zero
        self._gain_listed = _without_zeros(self._gain.reshape(3 * m, n))
        self._prepared = prepare_head_muscles(self.head)
        self._steps = self._muscle_steps()
        self._segments = self._muscle_segments()

    def numpy_muscles(self) -> list[str]:
        """Names of the muscles moved by their numpy kernel instead of a compiled pull (all
        of them without numba; any other is a compiled pull that disagreed, and warned)."""
        return [self.head.muscles[m.index].name for step in self._steps for m in step
                if m.compiled is None and len(m.indices)]

    def _muscle_segments(self) -> list[CompiledStage | list[_MuscleOnSide]]:
        """Runs of steps whose pulls are all compiled become one compiled stage each;
        a step with a pull that is not (see faces_core.engine.compiled) runs on its own."""
        segments: list[CompiledStage | list[_MuscleOnSide]] = []
        run: list[list[_MuscleOnSide]] = []
        for step in self._steps:
            if all(m.compiled is not None or not len(m.indices) for m in step):
                run.append([m for m in step if m.compiled is not None])
                continue
            if run:
                segments.append(CompiledStage([[(m.index, m.compiled, m.indices, m.weights) for m in st]
                                               for st in run], self.threads))
                run = []
            segments.append(step)
        if run:
            segments.append(CompiledStage([[(m.index, m.compiled, m.indices, m.weights) for m in st] for st in run],
                                          self.threads))
        return segments

    def _muscle_steps(self) -> list[list[_MuscleOnSide]]:
        """The muscles in the head's order; a left/right pair is one step.

        Both muscles of a pair pull from the same current positions, so a face driven on
        both sides stays mirror-symmetric. A paired muscle acts on its own side only:
        its pull fades smoothly to zero across a narrow band at the midline, as the
        muscles of one side do not reach across the face.
        """
        steps: list[list[_MuscleOnSide]] = []
        previous_base = None
        eye_parts = [self.head.groups[g] for g in EYE_GROUPS if g in self.head.groups]
        on_eyes = np.zeros(self.head.vertex_count, dtype=bool)
        for part in eye_parts:
            on_eyes[part] = True
        for j, prepared in enumerate(self._prepared):
            muscle = prepared.muscle
            side = muscle.side or (muscle.name[-1] if muscle.name[-2:] in ("_l", "_r") else "")
            off_eyes = ~on_eyes[prepared.indices]
            idx = prepared.indices[off_eyes]
            # The pull's factor per vertex: the muscle's soft domain (faces_core.engine.muscles) ...
            gain = np.ones(len(idx)) if prepared.gain is None else np.asarray(prepared.gain, dtype=np.float64)[off_eyes]
            if side in ("l", "r"):  # ... times its side's share across the midline
                gain = gain * _side_fade(self._rest[idx, 0], side)
            keep = gain > 0.0
            idx, gain = idx[keep], gain[keep]
            factor = gain[:, None] if np.any(gain < 1.0) else None
            entry = _MuscleOnSide(j, idx, factor)
            compiled = CompiledPull(muscle)
            if len(idx) and agrees_with_kernel(compiled, self._rest, idx, self.head.elasticity):
                entry.compiled = compiled
                entry.weights = np.ascontiguousarray(factor[:, 0] if factor is not None else np.ones(len(idx)))
                entry.out = np.zeros((len(idx), 3))
            base = muscle.name[:-2] if side in ("l", "r") else None
            if side == "r" and base == previous_base and steps:
                steps[-1].append(entry)
            else:
                steps.append([entry])
            previous_base = base if side == "l" else None
        return steps

    def _prepare_zones(self, actions) -> list[_Zone]:
        head = self.head
        skin = np.asarray(head.groups.get("skin", np.arange(head.vertex_count)), dtype=np.int64)
        rest = self._rest
        zones: list[_Zone] = []
        for a, action in enumerate(actions):
            for drive in (action.push, action.narrow):
                if drive is None:
                    continue
                sides = ("l", "r") if action.bilateral else ("both",)
                for side in sides:
                    centre_name = drive.landmark if drive.landmark in head.landmarks else \
                        f"{drive.landmark}_{side}" if side != "both" else drive.landmark
                    if centre_name not in head.landmarks:
                        raise UserError(f"{action.code} ({action.name}) needs landmark {centre_name!r}, "
                                        f"which head {head.name!r} does not have")
                    centre = rest[head.landmarks[centre_name]]
                    distance = np.linalg.norm(rest[skin] - centre, axis=1)
                    weight = np.where(distance < drive.radius,
                                      0.5 * (1.0 + np.cos(np.pi * np.minimum(distance / drive.radius, 1.0))), 0.0)
                    if side != "both":  # one side's share, fading across the midline like a paired muscle
                        weight = weight * _side_fade(rest[skin, 0], side)
                    inside = weight > 0.0
                    idx, weight = skin[inside], weight[inside]
                    if isinstance(drive, SurfacePush):
                        offsets = (drive.depth * weight)[:, None] * self._rest_normals[idx].astype(np.float64)
                    elif isinstance(drive, Narrowing):
                        offsets = np.zeros((len(idx), 3))
                        offsets[:, 0] = -drive.amount * weight * rest[idx, 0]
                    else:
                        raise TypeError(f"{action.code}: a surface drive is a SurfacePush or a Narrowing, "
                                        f"not {type(drive).__name__}")
                    for row in SIDE_ROWS[side]:
                        zones.append(_Zone(a, row, idx, offsets))
                        if side == "both":
                            break
        return zones

    # ----------------------------------------------------------------- names
    def action_names(self) -> list[str]:
        """Every name `evaluate` accepts: action codes (sided too), action names, expressions."""
        return self.table.names() + self.expressions.names

    def expand(self, name: str) -> dict[str, float]:
        """The actions a name stands for: canonical key ('AU12L') -> scale."""
        return {f"{self.codes[a]}{'' if len(rows) == 2 else 'LR'[rows[0]]}": scale
                for a, rows, scale in self._lookup(name)}

    def _lookup(self, name: str) -> list[tuple[int, tuple[int, ...], float]]:
        if name in self.expressions:
            out = []
            for key, scale in self.expressions.get(name).actions.items():
                out += [(a, rows, s * scale) for a, rows, s in self._lookup_action(key)]
            return out
        return self._lookup_action(name)

    def _lookup_action(self, name: str) -> list[tuple[int, tuple[int, ...], float]]:
        found = self._resolved.get(name)
        if found is None:
            resolved = self.table.resolve(name, also_valid=self.expressions.names)
            found = [(self._action_index[resolved.action.code], SIDE_ROWS[resolved.side], 1.0)]
            self._resolved[name] = found
        return found

    def intensities(self, values: Mapping[str, float]) -> np.ndarray:
        """Per-side action intensities (2, n_actions): row 0 left, row 1 right, in [0, 1].

        A live source sends the same names frame after frame, so the names of a call map,
        once, to a matrix (names -> per-side action drives): a frame is then one small
        product. Any name or value the fast path cannot take goes the checking way, which
        gives the error.
        """
        self._forget_stale_drives()
        names = tuple(values)
        drives = self._drive_matrices.get(names)
        if drives is None:
            try:
                matrix = self._drive_matrix(names)
            except UserError:
                return self._intensities_checked(values)
            if len(self._drive_matrices) >= DRIVE_MATRICES_KEPT:
                self._drive_matrices.pop(next(iter(self._drive_matrices)))
            # with each name's drives listed without their zeros (compiled.listed_levels_into)
            drives = (matrix, _without_zeros(matrix))
            self._drive_matrices[names] = drives
        matrix, listed = drives
        try:
            v = np.fromiter(values.values(), dtype=np.float64, count=len(names))
        except (TypeError, ValueError):
            return self._intensities_checked(values)
        if compiled.AVAILABLE:   # the same sums in one compiled call, names in order
            out = np.empty((2, len(self.codes)))
            if not compiled.listed_levels_into(v, *listed, out):
                return self._intensities_checked(values)
            return out
        if not np.isfinite(v).all():
            return self._intensities_checked(values)
        _clip_unit(v)
        out = (v @ matrix).reshape(2, len(self.codes))
        return _clip_unit(out)

    def _forget_stale_drives(self) -> None:
        """Drop the drive matrices and resolved names made from another library (one put in
        `expressions` since), or from this one before an expression was added or replaced."""
        library = self.expressions
        made_from, version = self._drives_for
        if made_from is not library or version != library.version:
            self._drive_matrices.clear()
            self._resolved.clear()
            self._drives_for = (library, library.version)

    def _drive_matrix(self, names: tuple) -> np.ndarray:
        """(len(names), 2 * n_actions): what unit intensity of each name adds per side."""
        n = len(self.codes)
        matrix = np.zeros((len(names), 2 * n))
        for i, name in enumerate(names):
            if not isinstance(name, str):
                raise UserError(f"action names must be strings like 'AU12' or 'happiness', got {name!r}")
            for a, rows, scale in self._lookup(name):
                for row in rows:
                    matrix[i, row * n + a] += scale
        return matrix

    def _intensities_checked(self, values: Mapping[str, float]) -> np.ndarray:
        """intensities() name by name, raising the error for the first bad name or value."""
        n = len(self.codes)
        acc = [0.0] * (2 * n)
        for name, value in values.items():
            if not isinstance(name, str):
                raise UserError(f"action names must be strings like 'AU12' or 'happiness', got {name!r}")
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise UserError(f"intensity of {name!r} must be a number, got {value!r}") from None
            if not math.isfinite(v):
                raise UserError(f"intensity of {name!r} must be finite, got {value!r}")
            entries = self._lookup(name)
            v = min(max(v, 0.0), 1.0)
            if v == 0.0:
                continue
            for a, rows, scale in entries:
                for row in rows:
                    acc[row * n + a] += v * scale
        out = np.array(acc).reshape(2, n)
        np.clip(out, 0.0, 1.0, out=out)
        return out

    def tensions(self, level: np.ndarray) -> np.ndarray:
        """Muscle tensions (head's muscle order) for per-side intensities (see intensities).

        Paired muscles follow their own side, midline muscles the weaker side; combining
        actions never drives a muscle harder than its strongest single action does.
        """
        if compiled.AVAILABLE:
            tension = np.empty(self._gain.shape[1])
            compiled.listed_tensions_into(*self._gain_listed, np.ascontiguousarray(level, dtype=np.float64),
                                          self._cap, tension)
            return tension
        left, right = level
        tension = self._gain[0] @ left + self._gain[1] @ right + self._gain[2] @ np.minimum(left, right)
        return np.minimum(tension, self._cap, out=tension)

    # ----------------------------------------------------------------- frames
    def _contract_muscles(self, pos: np.ndarray, tension: np.ndarray, from_rest: bool = False) -> None:
        """Every muscle at its tension, in the head's order, from the current positions
        (`from_rest`: they are the rest shape, and a compiled stage that is the whole pass
        may start after the steps that did not change since the last such call)."""
        elasticity = self.head.elasticity
        whole = len(self._segments) == 1
        for segment in self._segments:
            if isinstance(segment, CompiledStage):
                segment.apply(pos, tension, elasticity, from_rest=from_rest and whole)
                continue
            pulls = []                     # a pair's pulls, all from the same positions
            for member in segment:
                t = float(tension[member.index])
                if t <= 0.0 or not len(member.indices):
                    continue
                if member.compiled is not None:
                    offset = member.compiled.offsets(pos, member.indices, member.weights, member.out, t, elasticity)
                else:
                    offset = displacement(pos[member.indices], self._prepared[member.index].muscle, t, elasticity)
                    if member.factor is not None:
                        offset = offset * member.factor
                pulls.append((member.indices, offset))
            for idx, offset in pulls:
                if compiled.AVAILABLE:
                    add_offsets(pos, idx, offset)
                else:
                    pos[idx] += offset

    def _soft_tissue(self, pos: np.ndarray, level: np.ndarray, level_bytes: bytes | None = None,
                     whole: np.ndarray | None = None, either: np.ndarray | None = None) -> np.ndarray:
        """Muscles, surface drives, compression and bulges, then the jaw, of `level` into
        pos; returns the compression (a new array).

        They depend on the intensities alone, and a held expression (a performer keeping a
        smile, a take's plateau) repeats them frame after frame: once a frame's intensities
        equal the last frame's, its result is kept, and the same intensities again copy it
        back, the same numbers bit for bit (frames whose intensities change keep nothing,
        so they pay no copy). The eyes and pose, which also follow the gaze and pupil,
        always run. `level_bytes`, `whole` and `either` are level.tobytes(), the whole
        head's drives and the stronger side's intensities, where the caller has them.
        """
        held = self._held
        key = (level.tobytes() if level_bytes is None else level_bytes, float(self.head.elasticity),
               id(self._segments))
        repeated, self._last_soft_key = key == self._last_soft_key, key
        if held is not None and held[0] == key:
            np.copyto(pos, held[1])
            return held[2].copy()
        segments = self._segments
        if compiled.AVAILABLE and len(segments) == 1 and isinstance(segments[0], CompiledStage):
            # the tensions, muscles (from the rest shape or the steps kept) and surface drives in one call
            stage = segments[0]
            compiled.soft_tissue_into(pos, self._rest, np.ascontiguousarray(level), self._gain_listed, self._cap,
                                      self._tension, float(self.head.elasticity), stage.state_for(len(pos)),
                                      stage.arrays, stage.threads, self._zone_arrays)
        elif compiled.AVAILABLE:
            np.copyto(pos, self._rest)
            self._contract_muscles(pos, self.tensions(level), from_rest=True)
            compiled.add_zone_offsets(pos, self._zone_starts, self._zone_idx, self._zone_offsets,
                                      np.ascontiguousarray(level), self._zone_side, self._zone_action)
        else:
            np.copyto(pos, self._rest)
            self._contract_muscles(pos, self.tensions(level), from_rest=True)
            for zone in self._zones:
                amount = float(level[zone.side, zone.action])
                if amount:
                    pos[zone.indices] += amount * zone.offsets
        # Skin the muscles compress: its creases' strength and direction, and the tissue
        # piling up beside them; before the jaw and the pose, which turn parts of the head
        # rigidly, and the lids, which follow the skin over them.
        compression = self._compression.apply(pos)
        if either is None:   # drives of the whole head follow the stronger side
            either = np.maximum(level[0], level[1])
        if whole is None:
            whole = self._whole @ either
        self.jaw.apply(pos, float(whole[0]), float(self._thrust @ either),
                       float(self._sideways @ (level[0] - level[1])))
        if not repeated:
            return compression
        if held is None:
            held = (key, pos.copy(), compression.copy())
        else:
            np.copyto(held[1], pos)
            np.copyto(held[2], compression)
            held = (key, held[1], held[2])
        self._held = held
        return compression

    def evaluate(self, intensities: Mapping[str, float], gaze: Gaze = None,
                 pupil: float | None = None) -> Frame:
        """The face for these intensities, gaze target(s) and pupil size (None = rest)."""
        level = self.intensities(intensities)
        targets = _targets(gaze)
        if pupil is not None:
            try:
                pupil = float(pupil)
            except (TypeError, ValueError):
                raise UserError(f"pupil must be a number in [0, 1], got {pupil!r}") from None
            if not math.isfinite(pupil):
                raise UserError(f"pupil must be a number in [0, 1], got {pupil!r}")
            pupil = min(max(pupil, 0.0), 1.0)
        if pupil is None and targets == (None, None) and not np.count_nonzero(level):
            return Frame(self._rest32.copy(), self._rest_normals.copy(),
                         np.zeros((self.head.vertex_count, 3), dtype=np.float32))

        # The same intensities, gaze and pupil as the last frame (a paused show, a held
        # pose with the eyes still): the same frame again, copied.
        level_bytes = level.tobytes()
        key = (level_bytes, targets, pupil, float(self.head.elasticity), id(self._segments))
        last, repeated, self._last_key = self._last_frame, key == self._last_key, key
        if last is not None and last[0] == key:
            return Frame(last[1].copy(), last[2].copy(), last[3].copy())

        pos = self._work
        either = np.maximum(level[0], level[1])   # the whole head follows the stronger side
        whole = self._whole @ either
        compression = self._soft_tissue(pos, level, level_bytes, whole, either)

        posed = any(whole[2:8].tolist())    # a turn or a shift of the head (NaN counts, as in count_nonzero)
        eye_inputs = self._eye_inputs(level, whole, targets, posed)
        if self._eye_pair is not None:     # both eyes in one compiled call
            (left, (l_upper, l_lower, l_yaw, l_pitch, l_dilation)), (right, (r_upper, r_lower, r_yaw, r_pitch,
                                                                              r_dilation)) = eye_inputs
            left_eye, right_eye = self.eyes
            self._eye_pair.apply(pos, ((left, l_yaw, l_pitch, (left_eye.rest_pupil if pupil is None else pupil)
                                        + l_dilation, l_upper, l_lower),
                                       (right, r_yaw, r_pitch, (right_eye.rest_pupil if pupil is None else pupil)
                                        + r_dilation, r_upper, r_lower)))
        else:
            for eye, (target, (upper, lower, yaw, pitch, dilation)) in zip(self.eyes, eye_inputs):
                eye.apply(pos, target, yaw=yaw, pitch=pitch,
                          pupil=(eye.rest_pupil if pupil is None else pupil) + dilation,
                          upper=upper, lower=lower)

        rotation, shift = whole[2:5], whole[5:8]
        pose = None
        if posed and compiled.AVAILABLE:    # posed as the positions are stored, in one pass (pos stays unposed)
            pose = self.pose.compiled_arguments(rotation, shift)
        elif posed:
            self.pose.apply(pos, rotation, shift)
        positions, normals = self._normals.stored_and_normals(pos, pose)
        frame = Frame(positions, normals, compression)
        if repeated:    # the same frame twice running: keep it for the next ones
            self._last_frame = (key, positions.copy(), frame.normals.copy(), compression.copy())
        return frame


    def _eye_inputs(self, level: np.ndarray, whole: np.ndarray,
                    targets: tuple[Sequence[float] | None, Sequence[float] | None],
                    posed: bool | None = None) -> list[tuple]:
        """Each eye's (target, [upper, lower, yaw, pitch, pupil]) from the action units, left
        eye first: the target turned back into the unposed head (the eyes are aimed before
        the head pose is applied; one shared target is turned once), the yaw with the eyes'
        outward turn added (away from the nose on each side)."""
        outward = float(whole[1])
        rotation, shift = whole[2:5], whole[5:8]
        if posed is None:
            posed = np.count_nonzero(whole[2:8]) > 0
        per_side = (self._per_side @ level.T).T.tolist()
        per_side[0][2] += outward
        per_side[1][2] -= outward
        left, right = targets
        if posed:     # one shared target is turned once
            shared = left is right or left == right
            left = None if left is None else self.pose.to_head(np.asarray(left, dtype=np.float64), rotation, shift)
            right = left if shared else (None if right is None else
                                         self.pose.to_head(np.asarray(right, dtype=np.float64), rotation, shift))
        return [(left, per_side[0]), (right, per_side[1])]

    def eye_angles(self, intensities: Mapping[str, float], gaze: Gaze = None) -> np.ndarray:
        """(2, 2) each eye's (yaw, pitch) in radians, left eye first, as `evaluate` turns it:
        towards its gaze target, plus the action units' turn (AU61-AU66), within the eyes'
        range. Positive yaw is towards +x (the subject's left), positive pitch up."""
        level = self.intensities(intensities)
        whole = self._whole @ np.maximum(level[0], level[1])
        return np.array([eye_aim(eye.center, target, side[2], side[3])
                         for eye, (target, side) in zip(self.eyes, self._eye_inputs(level, whole, _targets(gaze)))])


def _clip_unit(values: np.ndarray) -> np.ndarray:
    """values clipped to [0, 1] in place (finite values; two ufuncs, cheaper than np.clip)."""
    np.maximum(values, 0.0, out=values)
    return np.minimum(values, 1.0, out=values)


def _side_fade(x: np.ndarray, side: str) -> np.ndarray:
    """1 on `side` ('l': x > 0), 0 on the other, smooth across the midline band.

    The left and right fades add up to 1 everywhere, so both sides together act fully.
    """
    t = np.clip(((x if side == "l" else -x) + MIDLINE_BAND) / (2.0 * MIDLINE_BAND), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _without_zeros(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A matrix's entries that are not zero, row by row: where each row's start (R + 1),
    their columns and their values (compiled.listed_levels_into, listed_tensions_into)."""
    return (np.concatenate([[0], np.cumsum(np.count_nonzero(rows, axis=1))]).astype(np.int64),
            np.nonzero(rows)[1].astype(np.int64), np.ascontiguousarray(rows[rows != 0.0]))


def _targets(gaze: Gaze) -> tuple[Sequence[float] | None, Sequence[float] | None]:
    """(left target, right target) from one shared target or {'l': ..., 'r': ...}."""
    if gaze is None:
        return (None, None)
    if type(gaze) is tuple:     # the usual case, ahead of the Mapping test (an abstract class: slower)
        point = _point(gaze)
        return (point, point)
    if isinstance(gaze, Mapping):
        unknown = set(gaze) - {"l", "r"}
        if unknown:
            raise UserError(f"gaze keys {sorted(unknown)}: expected 'l' and/or 'r'")
        return (_point(gaze.get("l")), _point(gaze.get("r")))
    point = _point(gaze)
    return (point, point)


def _point(value: object) -> tuple[float, float, float] | None:
    if value is None:
        return None
    try:
        x, y, z = value  # type: ignore[misc]
        x, y, z = float(x), float(y), float(z)
    except (TypeError, ValueError):
        raise UserError(f"gaze target {value!r}: expected three numbers (x, y, z)") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise UserError(f"gaze target {value!r}: expected finite numbers")
    return (x, y, z)
