"""The engine drives a foreign face (imported from tests-only data) like the default head."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine
from faces_core.head.importer import import_face


@pytest.fixture(scope="module")
def engine(external_module_dir) -> Engine:
    """Built once for the module."""
    folder = external_module_dir / "mediapipe-canonical-face"
    if not folder.is_dir():
        pytest.skip(f"external test data not found at {folder}")
    return Engine(import_face(folder / "canonical_face_model.obj", folder / "landmarks.toml"))


def _d(engine, frame, name):
    i = engine.head.landmarks[name]
    return frame.positions[i].astype(np.float64) - engine.head.positions[i]


def test_every_action_evaluates_on_a_foreign_face(engine):
    rest = engine.head.positions
    for code in engine.codes:
        frame = engine.evaluate({code: 1.0}, gaze=(0.1, 0.1, 1.0))
        assert np.isfinite(frame.positions).all() and np.isfinite(frame.normals).all(), code
    assert np.array_equal(engine.evaluate({}).positions, rest.astype(np.float32))


def test_foreign_face_smiles_closes_its_eyes_and_turns(engine):
    smile = engine.evaluate({"AU12": 1.0})
    assert _d(engine, smile, "mouth_corner_l")[1] > 0.01 and _d(engine, smile, "mouth_corner_l")[0] > 0.005
    lm, rest = engine.head.landmarks, engine.head.positions
    opening = np.linalg.norm(rest[lm["upper_lid_mid_l"]] - rest[lm["lower_lid_mid_l"]])
    closed = engine.evaluate({"AU43": 1.0}).positions
    assert np.linalg.norm(closed[lm["upper_lid_mid_l"]] - closed[lm["lower_lid_mid_l"]]) < 0.2 * opening
    assert _d(engine, engine.evaluate({"AU51": 1.0}), "nose_tip")[0] > 0.05
    assert _d(engine, engine.evaluate({"AU26": 1.0}), "chin")[1] < -0.03


def test_foreign_face_stays_mirror_symmetric(engine):
    mirror = engine.head.groups["mirror"]
    p = engine.evaluate({"happiness": 1.0, "AU26": 0.5}).positions.astype(np.float64)
    assert np.abs(p[mirror] * (-1.0, 1.0, 1.0) - p).max() < 1e-5
