"""AU29 (jaw thrust) and AU30 (jaw sideways): the mandible slides, the chin goes the right way."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.engine.actions import default_table


@pytest.fixture(scope="module")
def face():
    head = load_head()
    return head, Engine(head)


def chin_move(face, intensities):
    head, engine = face
    rest = engine.evaluate({}).positions
    moved = engine.evaluate(intensities).positions
    return (moved - rest)[head.landmarks["chin"]], moved - rest


def test_the_table_has_both_jaw_slides():
    table = default_table()
    assert table.resolve("AU29").action.jaw_thrust > 0 and not table.resolve("AU29").action.bilateral
    assert table.resolve("AU30L").action.jaw_sideways > 0 and table.resolve("AU30L").side == "l"


def test_jaw_thrust_moves_the_chin_forward_only(face):
    head, _ = face
    chin, moved = chin_move(face, {"AU29": 1.0})
    assert chin[2] == pytest.approx(default_table().resolve("AU29").action.jaw_thrust, rel=1e-5)
    assert abs(chin[0]) < 1e-6 and abs(chin[1]) < 1e-6
    forehead = head.landmarks["forehead_mid"]
    assert np.abs(moved[forehead]).max() < 1e-7              # the skull stays where it is
    half, _ = chin_move(face, {"AU29": 0.5})
    assert half[2] == pytest.approx(chin[2] / 2, rel=1e-5)


def test_jaw_sideways_moves_the_chin_to_the_acting_side(face):
    head, _ = face
    left_of_subject = np.sign(head.anchors["jaw_pivot_l"][0])      # the subject's left is +x
    left, _ = chin_move(face, {"AU30L": 1.0})
    right, _ = chin_move(face, {"AU30R": 1.0})
    assert np.sign(left[0]) == left_of_subject and np.sign(right[0]) == -left_of_subject
    assert left[0] == pytest.approx(-right[0]) and abs(left[1]) < 1e-6 and abs(left[2]) < 1e-6
    both, moved = chin_move(face, {"AU30L": 1.0, "AU30R": 1.0})
    assert np.abs(moved).max() < 1e-7                                 # both ways at once: no slide


def test_slides_combine_with_the_jaw_drop(face):
    drop, _ = chin_move(face, {"AU26": 1.0})
    drop_thrust, _ = chin_move(face, {"AU26": 1.0, "AU29": 1.0})
    thrust = default_table().resolve("AU29").action.jaw_thrust
    assert drop_thrust[2] - drop[2] == pytest.approx(thrust, rel=1e-4)
    assert drop_thrust[1] == pytest.approx(drop[1], abs=1e-6)
