"""The engine's fast path against what it stands for, at the tolerances of
docs/engine-speed.md: its series and fitted polynomials against math's arccos, cosine and
sine, the fitted angular fall-off of every linear muscle, the one-pass head pose against
the numpy pose, and a frame copied for a repeated input against the frame computed afresh."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from faces_core import load_head
from faces_core.engine import compiled
from faces_core.engine.engine import Engine
from faces_core.engine.pose import rotate_weighted

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")

SERIES_TOLERANCE = 5e-15       # acos_near and cos_sin against math (measured 6.7e-16 and 3.5e-15)
POSE_TOLERANCE = 1e-12         # head units: the compiled pose against the numpy pose
SUM_TOLERANCE = 1e-15          # intensities and tensions summed in order against numpy (measured 1.1e-16)


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def test_the_arccos_series_matches_math_acos_everywhere():
    c = np.concatenate([np.linspace(-1.0, 1.0, 40001), 1.0 - np.geomspace(1e-16, 1e-2, 400), [0.5, 0.5 - 1e-16]])
    worst = max(abs(compiled.acos_near(float(x)) - math.acos(float(x))) for x in c)
    assert worst <= SERIES_TOLERANCE


def test_the_cosine_and_sine_series_match_math_on_any_turn():
    for t in np.concatenate([np.linspace(-3.5, 3.5, 20001), [math.pi / 2, -math.pi / 2, 0.0]]):
        c, s = compiled.cos_sin(float(t))
        assert abs(c - math.cos(t)) <= SERIES_TOLERANCE and abs(s - math.sin(t)) <= SERIES_TOLERANCE


def test_every_linear_muscle_has_its_angular_fall_off_as_a_polynomial_within_the_agreement(engine):
    linear = [m for m in engine.head.muscles if m.kind == "linear"]
    assert linear
    for muscle in linear:
        omega = math.radians(float(muscle.params["omega"]))
        coefficients = compiled.angular_fall_off(omega)
        assert coefficients is not None, muscle.name          # the default head's cones are all fitted
        mu = np.linspace(0.0, omega, 5001)
        u = (1.0 - np.cos(mu)) / (1.0 - math.cos(omega))
        fitted = np.polynomial.polynomial.polyval(u, coefficients)
        assert np.abs(fitted - np.cos(mu / omega * math.pi / 2)).max() <= compiled.ANGULAR_AGREEMENT


def test_a_cone_the_polynomial_does_not_fit_takes_the_arccos_way(engine):
    assert compiled.angular_fall_off(math.radians(120.0)) is None
    prepared = next(p for p in engine._prepared if p.muscle.kind == "linear")
    wide = dataclasses.replace(prepared.muscle, params={**prepared.muscle.params, "omega": 120.0})
    pull = compiled.CompiledPull(wide)
    assert pull.prm[8] == 0.0                   # no polynomial: the arccos and cosine per vertex
    fitted = compiled.CompiledPull(prepared.muscle)
    assert fitted.prm[8] == 1.0
    for p in (pull, fitted):
        assert p.disagreement(engine._rest, prepared.indices, 1.0) <= 1e-12


def test_the_compiled_pose_turns_and_bends_the_head_as_the_numpy_pose_does(engine):
    pose = engine.pose
    rest = engine._rest
    rotation, shift = np.array([0.12, -0.2, 0.05]), np.array([0.004, -0.002, 0.01])
    fast = rest.copy()
    pose.apply(fast, rotation, shift)
    angle = float(np.linalg.norm(rotation))
    r = pose.rotation(rotation)
    slow = rest @ r.T + (pose.pivot - r @ pose.pivot + shift)
    slow[pose.fixed] = rest[pose.fixed]
    slow[pose.bending] = rotate_weighted(rest[pose.bending], pose.pivot, rotation / angle,
                                         angle * pose.bending_weights) + np.outer(pose.bending_weights, shift)
    assert len(pose.bending) and np.abs(fast - rest).max() > 0.01
    assert np.abs(fast - slow).max() <= POSE_TOLERANCE


def test_a_repeated_frame_is_copied_and_any_change_is_followed(engine):
    values = {"happiness": 0.6, "AU4": 0.4, "AU26": 0.3, "AU51": 0.2}
    frames = [engine.evaluate(values, gaze=(0.1, 0.0, 1.5), pupil=0.4) for _ in range(4)]
    fresh = Engine(engine.head).evaluate(values, gaze=(0.1, 0.0, 1.5), pupil=0.4)
    for frame in frames:
        assert np.array_equal(frame.positions, fresh.positions)
        assert np.array_equal(frame.normals, fresh.normals)
        assert np.array_equal(frame.compression, fresh.compression)
    frames[-1].positions[:] = 0.0           # frames are the caller's to change
    assert np.array_equal(engine.evaluate(values, gaze=(0.1, 0.0, 1.5), pupil=0.4).positions, fresh.positions)
    for gaze, pupil in (((0.1, 0.0, 1.5), 0.9), ((0.3, 0.1, 1.0), 0.4)):
        changed = engine.evaluate(values, gaze=gaze, pupil=pupil)
        assert np.array_equal(changed.positions, Engine(engine.head).evaluate(values, gaze=gaze, pupil=pupil).positions)
        assert not np.array_equal(changed.positions, fresh.positions)


def test_muscles_that_did_not_change_are_not_run_again_and_the_frames_are_the_same():
    engine = Engine(load_head())
    fresh = Engine(load_head())
    stage = engine._segments[0]
    base = {"AU1": 0.5, "AU4": 0.4, "AU6": 0.5}
    sequence = [{**base, "AU12": 0.3}, {**base, "AU12": 0.5}, {**base, "AU12": 0.7},   # a late muscle changes
                {**base, "AU12": 0.7, "AU26": 0.4},                                       # no muscle changes
                {**base, "AU1": 0.9, "AU12": 0.7},                                       # an early one changes
                {"AU1": 0.2, "AU4": 0.1, "AU6": 0.9, "AU12": 0.1}]                       # every one changes
    resumed = []
    for values in sequence:
        frame = engine.evaluate(values, gaze=(0.1, 0.0, 1.5))
        resumed.append(stage.kept_step)
        expected = fresh.evaluate(values, gaze=(0.1, 0.0, 1.5))
        fresh._segments[0].forget()             # the reference computes every muscle afresh
        assert np.array_equal(frame.positions, expected.positions)
        assert np.array_equal(frame.compression, expected.compression)
    assert max(resumed) > 0                         # later frames started after the unchanged steps


def test_compiled_intensities_and_tensions_are_the_products_summed_in_order(engine):
    """The per-frame intensities and tensions, one compiled call each, against the numpy
    products they replace (which sum in the order the linear algebra library chooses)."""
    rng = np.random.default_rng(5)
    names = tuple(engine.action_names()[:40])
    matrix = engine._drive_matrix(names)
    worst_level = worst_tension = 0.0
    for _ in range(300):
        values = rng.uniform(-0.3, 1.3, len(names)) * (rng.uniform(size=len(names)) < 0.7)
        level = engine.intensities(dict(zip(names, values)))
        expected = np.clip(np.clip(values, 0.0, 1.0) @ matrix, 0.0, 1.0).reshape(level.shape)
        worst_level = max(worst_level, float(np.abs(level - expected).max()))
        left, right = level
        tension = np.minimum(engine._gain[0] @ left + engine._gain[1] @ right
                             + engine._gain[2] @ np.minimum(left, right), engine._cap)
        worst_tension = max(worst_tension, float(np.abs(engine.tensions(level) - tension).max()))
    assert worst_level <= SUM_TOLERANCE and worst_tension <= SUM_TOLERANCE


def test_a_frames_stored_positions_and_normals_are_those_of_its_float32_positions(engine):
    pos = engine._rest * np.array([1.01, 0.98, 1.0]) + 0.003 * np.sin(np.arange(engine._rest.size)).reshape(-1, 3)
    positions, normals = engine._normals.stored_and_normals(pos)
    assert np.array_equal(positions, pos.astype(np.float32))
    assert np.array_equal(normals, engine._normals.compute(pos.astype(np.float32)))


def test_the_compiled_muscle_fractions_and_first_changes_are_the_numpy_ones(engine):
    stage = engine._segments[0]
    rng = np.random.default_rng(8)
    tensions = rng.uniform(-0.2, 1.5, len(engine.head.muscles))
    last = np.minimum(np.maximum(tensions[stage.order], 0.0) * stage.k * 0.7 * stage.c, 1.0)
    kept = last.copy()
    kept[5:] = np.nan
    changed = last.copy()
    changed[9] += 0.25
    fracs = np.empty_like(last)
    first_last, first_kept = compiled.muscle_fractions_into(tensions, stage.order, stage.k, stage.c, 0.7,
                                                            changed, kept, fracs)
    assert np.array_equal(fracs, last) and (first_last, first_kept) == (9, 5)
    assert compiled.muscle_fractions_into(tensions, stage.order, stage.k, stage.c, 0.7, last, last,
                                          fracs) == (len(last), len(last))


def test_a_posed_frame_is_stored_as_the_pose_then_the_store_would_make_it(engine):
    pos = engine._rest * np.array([1.01, 0.98, 1.0]) + 0.003 * np.sin(np.arange(engine._rest.size)).reshape(-1, 3)
    before = pos.copy()
    pose = engine.pose.compiled_arguments(np.array([0.12, -0.2, 0.05]), np.array([0.004, -0.002, 0.01]))
    positions, normals = engine._normals.stored_and_normals(pos, pose)
    assert np.array_equal(pos, before)                        # the working positions are left unposed
    posed = pos.copy()
    compiled.pose_into(posed, *pose)
    assert np.abs(posed - pos).max() > 0.01
    assert np.array_equal(positions, posed.astype(np.float32))
    assert np.array_equal(normals, engine._normals.compute(posed.astype(np.float32)))
    assert engine.pose.compiled_arguments(np.zeros(3), np.zeros(3)) is None


def every_gain_tensions(gain: np.ndarray, level: np.ndarray, cap: np.ndarray, out: np.ndarray) -> None:
    """The tensions summed over every gain, zeros too, in the actions' order (float64, as
    the compiled loops add: no fused multiply-adds)."""
    for i in range(gain.shape[1]):
        a = b = c = 0.0
        for j in range(gain.shape[2]):
            left, right = level[0, j], level[1, j]
            a += gain[0, i, j] * left
            b += gain[1, i, j] * right
            c += gain[2, i, j] * min(left, right)
        out[i] = min(a + b + c, cap[i])


def every_drive_levels(values: np.ndarray, matrix: np.ndarray, out: np.ndarray) -> None:
    """The intensities summed through every drive of the matrix, zeros too, name by name."""
    out[:] = 0.0
    for i in range(values.shape[0]):
        v = min(max(float(values[i]), 0.0), 1.0)
        if v == 0.0:
            continue
        for j in range(matrix.shape[1]):
            out[j] += v * matrix[i, j]
    np.clip(out, 0.0, 1.0, out=out)


def test_the_tensions_from_the_gains_without_their_zeros_are_those_of_every_gain(engine):
    """listed_tensions_into (the engine's) against every gain of the whole table summed in order,
    bit for bit, for random intensities with some actions at rest and sides differing."""
    rng = np.random.default_rng(11)
    n = len(engine.codes)
    for _ in range(300):
        level = rng.uniform(0.0, 1.0, (2, n)) * (rng.uniform(size=(2, n)) < 0.6)
        dense = np.empty(engine._gain.shape[1])
        every_gain_tensions(engine._gain, level, engine._cap, dense)
        assert np.array_equal(engine.tensions(level), dense)
    assert len(engine._gain_listed[2]) < engine._gain.size // 10     # most gains are zero


def test_the_intensities_from_the_drives_without_their_zeros_are_those_of_every_drive(engine):
    """listed_levels_into (the engine's) against every drive of the whole matrix summed in order,
    bit for bit, for random values of actions, sided actions and expressions."""
    rng = np.random.default_rng(12)
    names = tuple(engine.action_names()[::3])
    matrix = engine._drive_matrix(names)
    for _ in range(300):
        values = rng.uniform(-0.3, 1.3, len(names)) * (rng.uniform(size=len(names)) < 0.7)
        dense = np.empty(matrix.shape[1])
        every_drive_levels(values.copy(), matrix, dense)
        assert np.array_equal(engine.intensities(dict(zip(names, values))), dense.reshape(2, -1))


@pytest.mark.parametrize("opening, thrust, sideways", [(0.486, 0.01, -0.004), (2.2, 0.0, 0.003), (0.0, 0.02, 0.0)])
def test_the_jaws_turns_made_four_at_a_time_are_those_of_cos_sin_vertex_by_vertex(engine, opening, thrust, sideways):
    """The series four at a time (turns to 90 degrees), cos_sin vertex by vertex beyond,
    and a slide alone, each against the same steps in Python floats."""
    jaw = engine.jaw
    fast = engine._rest.copy()
    jaw.apply(fast, opening, thrust, sideways)
    slow = engine._rest.copy()
    (kx, ky, kz), (px, py, pz) = jaw.axis.tolist(), jaw.pivot.tolist()
    for i, j in enumerate(jaw.indices.tolist()):   # cos_sin per vertex, the same steps in Python floats
        if opening:                                 # each step only where its amount is not zero
            vx, vy, vz = slow[j, 0] - px, slow[j, 1] - py, slow[j, 2] - pz
            c, s = compiled.cos_sin(opening * float(jaw.weights[i]))
            d = (kx * vx + ky * vy + kz * vz) * (1.0 - c)
            slow[j] = (px + vx * c + (ky * vz - kz * vy) * s + kx * d, py + vy * c + (kz * vx - kx * vz) * s + ky * d,
                       pz + vz * c + (kx * vy - ky * vx) * s + kz * d)
        if thrust:
            slow[j] += thrust * jaw._thrust[i]
        if sideways:
            slow[j] += sideways * jaw._sideways[i]
    assert np.abs(fast - engine._rest).max() > 0.001
    assert np.array_equal(fast, slow)


@pytest.mark.parametrize("compiled_aim", [True, False], ids=["aim-compiled", "aim-in-python"])
def test_both_eyes_in_one_compiled_call_make_the_frames_of_each_eye_on_its_own(compiled_aim):
    """EyePair (both eyes, their arrays laid end to end, the aim, pupil and lid angles
    worked out in its compiled call, or the aim in Python) against Eye.apply eye by eye,
    bit for bit, over changing frames with the eyes' action units, gazes (one behind the
    eyes, clamped to their depth), pupils and a head turn (which turns the gaze targets
    into the head)."""
    paired = Engine(load_head())
    each = Engine(load_head())
    each._eye_pair = None              # Eye.apply, one compiled call per eye
    assert paired._eye_pair is not None and paired._eye_pair.compiled_aim
    paired._eye_pair.compiled_aim = compiled_aim
    sequence = [{"AU61": 0.6, "AU45": 0.3}, {"AU64": 0.8, "AU5": 0.5, "AU51": 0.6},
                {"AU63": 0.4, "AU43": 1.0, "AU53": 0.5, "AU12": 0.7}, {"AU62": 1.0, "AU55": 0.4, "AU26": 0.3},
                {code: 0.6 for code in paired.codes if code != "AU0"}]
    gazes = [None, (0.1, 0.05, 1.5), {"l": (0.3, -0.1, 0.8), "r": (-0.2, 0.2, 2.0)}, {"r": (0.0, 0.4, 0.5)},
             (0.02, -0.01, -1.0)]
    compared = 0
    for values in sequence:
        for gaze in gazes:
            for pupil in (None, 0.1, 0.9):
                frame = paired.evaluate(values, gaze=gaze, pupil=pupil)
                expected = each.evaluate(values, gaze=gaze, pupil=pupil)
                assert np.array_equal(frame.positions, expected.positions)
                assert np.array_equal(frame.normals, expected.normals)
                compared += 1
    assert compared == 75
    assert not np.array_equal(paired.evaluate({"AU61": 0.6}, gaze=(0.3, 0.0, 1.0)).positions,
                              paired.evaluate({"AU61": 0.6}, gaze=(-0.3, 0.0, 1.0)).positions)


def test_the_eyes_compiled_hypot_gives_pythons_numbers():
    """kernels.eyes.python_hypot against math.hypot, bit for bit, on a million aims near
    and far and on edge values (zeros, equal sides, the smallest depth, large and tiny
    sides): so the aim can move into the compiled call without changing a frame."""
    from faces_core.engine.kernels.eyes import python_hypot_into

    rng = np.random.default_rng(7)
    a = np.concatenate([rng.uniform(-3.0, 3.0, 500_000), rng.uniform(-1e-3, 1e-3, 250_000),
                        rng.standard_normal(250_000) * 1e6, [0.0, -0.0, 1.0, 3.0, 1e-3, 1e300, 1e-300]])
    b = np.concatenate([rng.uniform(1e-3, 5.0, 500_000), np.full(250_000, 1e-3),
                        rng.standard_normal(250_000) * 1e-6, [0.0, 0.0, 1.0, 4.0, 1e-3, 1e300, 1e-300]])
    got = np.empty_like(a)
    python_hypot_into(a, b, got)
    expected = np.array([math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist())])
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))
