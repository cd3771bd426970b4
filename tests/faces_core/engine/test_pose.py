"""Jaw and head pose on the default head."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.geometry import rotation_matrix
from faces_core.engine.pose import rotate_weighted


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def test_rotate_weighted_is_a_rotation_scaled_by_each_weight():
    rng = np.random.default_rng(0)
    p = rng.standard_normal((20, 3))
    pivot, axis = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.6, 0.8])
    weights = np.linspace(0.0, 1.0, 20)
    out = rotate_weighted(p, pivot, axis, 0.7 * weights)
    assert np.allclose(out[0], p[0])
    r = rotation_matrix(axis, 0.7)
    assert np.allclose(out[-1], (p[-1] - pivot) @ r.T + pivot)
    assert np.allclose(np.linalg.norm(out - pivot, axis=1), np.linalg.norm(p - pivot, axis=1))


def _jaw_axis(head):
    left = np.asarray(head.anchors["jaw_pivot_l"], dtype=np.float64)
    right = np.asarray(head.anchors["jaw_pivot_r"], dtype=np.float64)
    return 0.5 * (left + right), (left - right) / np.linalg.norm(left - right)


def test_jaw_drop_rotates_the_mandible_about_the_temporomandibular_axis(engine):
    head = engine.head
    pivot, axis = _jaw_axis(head)
    frame = engine.evaluate({"AU26": 1.0})
    jaw = head.weights["jaw"]
    full = np.flatnonzero(jaw == 1.0)
    full = full[np.isin(full, head.groups["skin"])]
    rest = head.positions[full].astype(np.float64)
    expected = rotate_weighted(rest, pivot, axis, np.full(len(full), engine.table.get("AU26").jaw))
    assert np.abs(frame.positions[full] - expected).max() < 1e-5
    assert frame.positions[head.landmarks["chin"], 1] < head.positions[head.landmarks["chin"], 1] - 0.04


def test_jaw_leaves_the_upper_face_alone(engine):
    head = engine.head
    frame = engine.evaluate({"AU26": 1.0})
    still = np.flatnonzero(head.weights["jaw"] == 0.0)
    assert np.array_equal(frame.positions[still], head.positions[still])
    for name in ("nose_tip", "upper_lip_mid", "upper_lip_inner", "forehead_mid"):
        assert np.array_equal(frame.positions[head.landmarks[name]], head.positions[head.landmarks[name]])


def test_lower_teeth_follow_the_jaw_and_upper_teeth_stay(engine):
    head = engine.head
    frame = engine.evaluate({"AU26": 1.0})
    lower = head.groups["teeth_lower"]
    upper = head.groups["teeth_upper"]
    assert (frame.positions[lower, 1] - head.positions[lower, 1]).mean() < -0.01
    assert np.array_equal(frame.positions[upper], head.positions[upper])


def test_mouth_stretch_opens_wider_than_jaw_drop(engine):
    chin = engine.head.landmarks["chin"]
    drop = engine.evaluate({"AU26": 1.0}).positions[chin, 1]
    stretch = engine.evaluate({"AU27": 1.0}).positions[chin, 1]
    assert stretch < drop - 0.02


POSES = ["AU51", "AU52", "AU53", "AU54", "AU55", "AU56", "AU57", "AU58"]


@pytest.mark.parametrize("code", POSES)
def test_the_lower_neck_row_stays_fixed(engine, code):
    head = engine.head
    frame = engine.evaluate({code: 1.0, "AU12": 0.5})
    lower = head.groups["neck_lower"]
    assert np.array_equal(frame.positions[lower], head.positions[lower])
    upper = head.groups["neck_upper"]
    assert np.abs(frame.positions[upper] - head.positions[upper]).max() > 0.01


@pytest.mark.parametrize("code, axis, sign", [("AU51", (0, 1, 0), 1), ("AU52", (0, 1, 0), -1),
                                              ("AU53", (1, 0, 0), -1), ("AU54", (1, 0, 0), 1),
                                              ("AU55", (0, 0, 1), -1), ("AU56", (0, 0, 1), 1)])
def test_head_rotations_turn_the_head_rigidly_about_the_neck_pivot(engine, code, axis, sign):
    head = engine.head
    action = engine.table.get(code)
    assert np.allclose(action.pose_axis, axis) and np.sign(action.pose_angle) == sign
    pivot = np.asarray(head.anchors["neck_pivot"], dtype=np.float64)
    frame = engine.evaluate({code: 0.5})
    on_head = np.flatnonzero(head.weights["neck"] >= 1.0)
    r = rotation_matrix(np.asarray(axis, dtype=np.float64), 0.5 * action.pose_angle)
    expected = (head.positions[on_head].astype(np.float64) - pivot) @ r.T + pivot
    assert np.abs(frame.positions[on_head] - expected).max() < 1e-5


def test_pose_comes_last_so_expressions_ride_along(engine):
    head = engine.head
    pivot = np.asarray(head.anchors["neck_pivot"], dtype=np.float64)
    values = {"AU12": 1.0, "AU1": 0.6, "AU43L": 1.0, "AU26": 0.5}
    still = engine.evaluate(values).positions.astype(np.float64)
    turned = engine.evaluate({**values, "AU51": 0.6}).positions
    on_head = np.flatnonzero(head.weights["neck"] >= 1.0)
    r = rotation_matrix((0.0, 1.0, 0.0), 0.6 * engine.table.get("AU51").pose_angle)
    expected = (still[on_head] - pivot) @ r.T + pivot
    assert np.abs(turned[on_head] - expected).max() < 1e-5


def test_eyes_keep_their_target_while_the_head_turns(engine):
    head = engine.head
    target = np.array([0.0, 0.1, 2.0])
    frame = engine.evaluate({"AU51": 0.5}, gaze=target)
    pivot = np.asarray(head.anchors["neck_pivot"], dtype=np.float64)
    r = rotation_matrix((0.0, 1.0, 0.0), 0.5 * engine.table.get("AU51").pose_angle)
    for side in "lr":
        eye = (np.asarray(head.anchors[f"eye_center_{side}"]) - pivot) @ r.T + pivot
        pupil = frame.positions[head.landmarks[f"pupil_{side}"]]
        look = (pupil - eye) / np.linalg.norm(pupil - eye)
        want = (target - eye) / np.linalg.norm(target - eye)
        assert np.allclose(look, want, atol=2e-3)


def test_head_forward_and_back_shift_the_head_not_the_lower_neck(engine):
    head = engine.head
    on_head = np.flatnonzero(head.weights["neck"] >= 1.0)
    forward = engine.evaluate({"AU57": 1.0}).positions
    shift = np.asarray(engine.table.get("AU57").translate)
    assert np.allclose(forward[on_head] - head.positions[on_head], shift, atol=1e-6)
