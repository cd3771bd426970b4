"""Eyes on the default head: aiming, convergence, offsets, pupils, lids and blinking."""
from __future__ import annotations

import math

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.engine.eyes import MAX_PITCH, MAX_YAW, BlinkGenerator, eye_rotation, gaze_angles
from faces_base.errors import UserError


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def centre(engine: Engine, side: str) -> np.ndarray:
    return np.asarray(engine.head.anchors[f"eye_center_{side}"], dtype=np.float64)


def looking(engine: Engine, frame, side: str) -> np.ndarray:
    """Unit direction from the eye centre through the pupil centre."""
    v = frame.positions[engine.head.landmarks[f"pupil_{side}"]] - centre(engine, side)
    return v / np.linalg.norm(v)


def expected_direction(eye: np.ndarray, target) -> np.ndarray:
    """SPEC 5: tan(alpha) = dx/dz about y, tan(beta) = dy/sqrt(dx^2+dz^2) about x."""
    dx, dy, dz = np.asarray(target, dtype=np.float64) - eye
    alpha = math.atan(dx / dz)
    beta = math.atan(dy / math.sqrt(dx * dx + dz * dz))
    return np.array([math.sin(alpha) * math.cos(beta), math.sin(beta), math.cos(alpha) * math.cos(beta)])


@pytest.mark.parametrize("target", [(0.3, 0.1, 1.5), (-0.2, -0.15, 0.8), (0.0, 0.3, 1.0), (0.5, 0.0, 2.0)])
def test_gaze_angles_follow_the_spec_formulas(target):
    eye = np.array([0.118, 0.075, 0.248])
    alpha, beta = gaze_angles(eye, target)
    dx, dy, dz = np.asarray(target) - eye
    assert alpha == pytest.approx(math.atan(dx / dz))
    assert beta == pytest.approx(math.atan(dy / math.hypot(dx, dz)))


@pytest.mark.parametrize("target", [(0.3, 0.1, 1.5), (-0.25, -0.1, 0.9), (0.1, 0.2, 0.6)])
def test_each_eye_points_its_pupil_at_the_target(engine, target):
    frame = engine.evaluate({}, gaze=target)
    for side in "lr":
        direction = looking(engine, frame, side)
        assert np.allclose(direction, expected_direction(centre(engine, side), target), atol=2e-3)


def test_a_target_at_plus_x_turns_both_pupils_to_plus_x(engine):
    rest = engine.head.positions
    frame = engine.evaluate({}, gaze=(1.0, 0.075, 1.5))
    for side in "lr":
        idx = engine.head.landmarks[f"pupil_{side}"]
        assert frame.positions[idx, 0] - rest[idx, 0] > 0.01


def test_a_near_target_converges_the_eyes(engine):
    rest = engine.head.positions
    lm = engine.head.landmarks
    eye_y = centre(engine, "l")[1]
    frame = engine.evaluate({}, gaze=(0.0, eye_y, 0.45))
    assert frame.positions[lm["pupil_l"], 0] - rest[lm["pupil_l"], 0] < -0.005
    assert frame.positions[lm["pupil_r"], 0] - rest[lm["pupil_r"], 0] > 0.005


def test_each_eye_can_have_its_own_target(engine):
    frame = engine.evaluate({}, gaze={"l": (1.0, 0.075, 1.0), "r": (-1.0, 0.075, 1.0)})
    assert looking(engine, frame, "l")[0] > 0.3 and looking(engine, frame, "r")[0] < -0.3
    only_left = engine.evaluate({}, gaze={"l": (0.5, 0.5, 1.0)})
    assert np.allclose(looking(engine, only_left, "r"), [0.0, 0.0, 1.0], atol=1e-4)


@pytest.mark.parametrize("target", [(0.3, 0.0, 0.1), (0.0, 0.0, -3.0), (-2.0, 1.0, 0.248), (0.118, 0.075, 0.248)])
def test_targets_at_or_behind_the_eyes_are_clamped_not_a_crash(engine, target):
    frame = engine.evaluate({}, gaze=target)
    assert np.isfinite(frame.positions).all()
    for side in "lr":
        alpha, beta = gaze_angles(centre(engine, side), target)
        assert abs(alpha) <= MAX_YAW and abs(beta) <= MAX_PITCH
        assert looking(engine, frame, side)[2] >= math.cos(MAX_YAW) * math.cos(MAX_PITCH) - 1e-4


def test_gaze_offsets_add_to_a_target(engine):
    target = (0.0, 0.075, 2.0)
    plain = engine.evaluate({}, gaze=target)
    turned = engine.evaluate({"AU61": 1.0}, gaze=target)
    for side in "lr":
        assert looking(engine, turned, side)[0] > looking(engine, plain, side)[0] + 0.2


def test_bad_gaze_values_are_user_errors(engine):
    with pytest.raises(UserError, match="three numbers"):
        engine.evaluate({}, gaze=(1.0, 2.0))
    with pytest.raises(UserError, match="'l' and/or 'r'"):
        engine.evaluate({}, gaze={"left": (0, 0, 1)})
    with pytest.raises(UserError, match="finite"):
        engine.evaluate({}, gaze=(0.0, float("inf"), 1.0))


def _pupil_radius(engine: Engine, frame, side: str) -> float:
    idx = engine.head.groups[f"pupil_{side}"]
    middle = frame.positions[engine.head.landmarks[f"pupil_{side}"]]
    return float(np.linalg.norm(frame.positions[idx] - middle, axis=1).max())


def test_pupil_dilation_runs_between_a_smallest_and_a_largest_radius(engine):
    sizes = [_pupil_radius(engine, engine.evaluate({}, pupil=p), "l") for p in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert all(a < b for a, b in zip(sizes, sizes[1:]))
    rest = _pupil_radius(engine, engine.evaluate({}), "l")
    assert sizes[0] < rest < sizes[-1]
    iris = engine.head.groups["iris_l"]
    middle = engine.head.positions[engine.head.landmarks["pupil_l"]]
    iris_edge = float(np.linalg.norm(engine.head.positions[iris] - middle, axis=1).max())
    assert sizes[-1] < iris_edge
    assert _pupil_radius(engine, engine.evaluate({"AU68": 1.0}), "l") == pytest.approx(sizes[-1], rel=1e-4)
    assert _pupil_radius(engine, engine.evaluate({}, pupil=3.0), "l") == pytest.approx(sizes[-1], rel=1e-6)


def test_pupils_stay_on_the_eyeball_when_dilated_and_turned(engine):
    frame = engine.evaluate({"AU68": 1.0}, gaze=(0.4, 0.2, 1.0))
    for side in "lr":
        ball = engine.head.groups[f"eyeball_{side}"]
        rest_r = np.linalg.norm(engine.head.positions[ball] - centre(engine, side), axis=1)
        now_r = np.linalg.norm(frame.positions[ball] - centre(engine, side), axis=1)
        assert np.abs(now_r - rest_r).max() < 1e-5


def test_pupils_dilate_in_anger_surprise_and_fear(engine):
    rest = _pupil_radius(engine, engine.evaluate({}), "l")
    for name in ("anger", "surprise", "fear"):
        assert _pupil_radius(engine, engine.evaluate({name: 1.0}), "l") > rest * 1.1, name
    assert _pupil_radius(engine, engine.evaluate({"happiness": 1.0}), "l") == pytest.approx(rest, rel=1e-6)


CLOSURES = [{}, {"AU5": 1.0}, {"AU7": 1.0}, {"AU41": 1.0}, {"AU42": 1.0}, {"AU43": 1.0}, {"AU44": 1.0},
            {"AU45": 1.0}, {"AU46": 1.0}, {"AU43": 1.0, "AU7": 1.0}, {"AU5": 1.0, "AU44": 1.0},
            {"AU6": 1.0, "AU45": 0.5}, {"surprise": 1.0}, {"wink": 1.0}]
GAZES = [None, (0.0, 1.0, 1.0), (0.0, -1.0, 1.0), (1.0, 0.0, 0.5), (-1.0, 0.0, 0.5), (0.0, 0.075, 0.35)]


@pytest.mark.parametrize("values", CLOSURES, ids=lambda v: "+".join(v) or "open")
def test_lids_never_cut_into_the_eyeball(engine, values):
    for gaze in GAZES:
        frame = engine.evaluate(values, gaze=gaze)
        for side in "lr":
            ball = engine.head.groups[f"eyeball_{side}"]
            radius = np.linalg.norm(engine.head.positions[ball] - centre(engine, side), axis=1).max()
            lids = np.concatenate([engine.head.groups[f"lid_upper_{side}"], engine.head.groups[f"lid_lower_{side}"]])
            distance = np.linalg.norm(frame.positions[lids] - centre(engine, side), axis=1)
            assert distance.min() >= radius - 1e-6, (values, gaze, side)


def _opening(engine: Engine, frame, side: str) -> float:
    lm = engine.head.landmarks
    upper, lower = lm[f"upper_lid_mid_{side}"], lm[f"lower_lid_mid_{side}"]
    return float(np.linalg.norm(frame.positions[upper] - frame.positions[lower]))


def test_upper_lid_follows_the_gaze_up_and_down(engine):
    idx = engine.head.landmarks["upper_lid_mid_l"]
    rest_y = engine.head.positions[idx, 1]
    up = engine.evaluate({}, gaze=(0.0, 0.6, 1.0)).positions[idx, 1]
    down = engine.evaluate({}, gaze=(0.0, -0.6, 1.0)).positions[idx, 1]
    assert up > rest_y + 0.002 and down < rest_y - 0.002


def test_closed_eyes_stay_closed_whatever_the_gaze(engine):
    for gaze in GAZES:
        frame = engine.evaluate({"AU43": 1.0}, gaze=gaze)
        assert _opening(engine, frame, "l") < 0.002 and _opening(engine, frame, "r") < 0.002


def test_closing_both_lids_together_meets_without_crossing(engine):
    frame = engine.evaluate({"AU43": 1.0, "AU7": 1.0})
    lm = engine.head.landmarks
    upper = frame.positions[lm["upper_lid_mid_l"]]
    lower = frame.positions[lm["lower_lid_mid_l"]]
    assert upper[1] >= lower[1] - 0.002


def test_blink_generator_is_seeded_and_deterministic():
    times = np.arange(0.0, 60.0, 1.0 / 60.0)
    a = [BlinkGenerator(seed=3)(t) for t in times]
    b = [BlinkGenerator(seed=3)(t) for t in times]
    c = [BlinkGenerator(seed=4)(t) for t in times]
    assert a == b and a != c
    assert min(a) == 0.0 and max(a) == 1.0


def test_blinks_come_every_two_to_ten_seconds_and_last_about_0_15_s():
    blink = BlinkGenerator(seed=11)
    starts = blink.starts_until(300.0)
    gaps = np.diff(starts) - blink.length
    assert len(starts) > 25 and gaps.min() >= 2.0 and gaps.max() <= 10.0
    step = 0.001
    closed = sum(blink(starts[5] + k * step) >= 0.5 for k in range(int(1.0 / step))) * step
    assert closed == pytest.approx(0.15, abs=0.01)
    assert blink(starts[5] - 0.5) == 0.0


def test_blink_drives_the_lids_through_au45(engine):
    blink = BlinkGenerator(seed=1)
    start = blink.starts_until(20.0)[0]
    shut = engine.evaluate({"AU45": blink(start + blink.closing + 0.01)})
    assert _opening(engine, shut, "l") < 0.002


def test_bad_blink_interval_is_a_user_error():
    with pytest.raises(UserError, match="interval"):
        BlinkGenerator(interval=(5.0, 2.0))


def test_eye_settings_are_data_and_checked(tmp_path):
    from faces_core.engine import eyes
    from faces_base.errors import FileFormatError

    good = eyes.read_eye_settings(eyes.SETTINGS_FILE)
    assert good == eyes.eye_settings() and good.max_yaw == MAX_YAW
    bad = tmp_path / "eyes.toml"
    text = eyes.SETTINGS_FILE.read_text()
    bad.write_text(text.replace("max_pitch = 0.6", 'max_pitch = "far"'))
    line = next(n for n, row in enumerate(text.splitlines(), 1) if row.startswith("max_pitch"))
    with pytest.raises(FileFormatError, match=rf":{line}: \[gaze\] max_pitch: expected a number"):
        eyes.read_eye_settings(bad)
    bad.write_text("[gaze\n")
    with pytest.raises(FileFormatError, match="not valid TOML"):
        eyes.read_eye_settings(bad)


def test_a_bad_eye_settings_file_breaks_the_eyes_not_the_import(tmp_path):
    """eyes.toml is read when an eye is first built, so `import faces_core` and every tool
    that needs no eye (laws, scripts, decoders) still start with a broken file."""
    import subprocess
    import sys

    bad = tmp_path / "eyes.toml"
    bad.write_text("[gaze\n")
    code = ("from faces_core.engine import eyes; import faces_core.engine.engine; "
            f"eyes.SETTINGS_FILE = __import__('pathlib').Path({str(bad)!r}); "
            "from faces_base.errors import FileFormatError\n"
            "try:\n    eyes.gaze_angles((0, 0, 0), (0, 0, 1))\n"
            "except FileFormatError as e:\n    print('ERR', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ERR") and "not valid TOML" in out.stdout


@pytest.mark.parametrize("values, gaze", [
    ({}, (0.3, 0.2, 1.5)),
    ({"AU61L": 0.6, "AU63": 0.4}, (0.0, 0.0, 2.0)),
    ({"AU65": 0.5}, {"l": (0.1, -0.1, 1.0), "r": (-0.4, 0.0, 0.8)}),
    ({"AU62R": 1.0, "AU64L": 0.7}, None),
    ({"AU61": 1.0}, (3.0, 3.0, 0.5)),                   # past the eyes' range: clamped
])
def test_eye_angles_are_the_turn_the_engine_gives_the_eyeballs(engine, values, gaze):
    """engine.eye_angles, which the exports read, is how `evaluate` turns each eyeball."""
    frame = engine.evaluate(values, gaze=gaze)
    angles = engine.eye_angles(values, gaze)
    assert angles.shape == (2, 2)
    assert np.all(np.abs(angles[:, 0]) <= MAX_YAW + 1e-12) and np.all(np.abs(angles[:, 1]) <= MAX_PITCH + 1e-12)
    for side, (alpha, beta) in zip("lr", angles):
        eye = engine.eyes["lr".index(side)]
        turned = eye.ball_local @ eye_rotation(alpha, beta).T + eye.center
        np.testing.assert_allclose(frame.positions[eye.ball], turned, atol=2e-5)
