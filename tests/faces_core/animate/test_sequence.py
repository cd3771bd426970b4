import math
import random

import pytest

from faces_core.animate.sequence import Action, Curve, FacialSequence, au_name
from faces_base.errors import UserError


def test_action_interpolates_by_its_law_inside_its_frames():
    seq = FacialSequence()
    seq.add_au(12, 10, 20, 0.2, 0.8, law="decelerate")
    assert seq.state(10).intensities == {"AU12": pytest.approx(0.2)}
    assert seq.state(15).intensities["AU12"] == pytest.approx(0.2 + 0.6 * math.sin(math.pi / 4))
    assert seq.state(20).intensities["AU12"] == 0.8


def test_action_contributes_nothing_outside_its_frames():
    seq = FacialSequence()
    seq.add_au(5, 18, 22, 0.0, 0.5)
    assert "AU5" not in seq.state(17).intensities
    assert "AU5" not in seq.state(23).intensities
    assert seq.state(22).intensities["AU5"] == 0.5


def test_same_action_overlapping_adds_and_clamps():
    seq = FacialSequence()
    seq.add_au(12, 0, 10, 0.4, 0.4)
    seq.add_au(12, 5, 15, 0.3, 0.3)
    seq.add_au(12, 8, 9, 0.9, 0.9)
    assert seq.state(2).intensities["AU12"] == pytest.approx(0.4)
    assert seq.state(6).intensities["AU12"] == pytest.approx(0.7)
    assert seq.state(8).intensities["AU12"] == 1.0
    assert seq.state(12).intensities["AU12"] == pytest.approx(0.3)


def test_different_actions_and_sides_stay_separate():
    seq = FacialSequence()
    seq.add_au(12, 0, 10, 0.5, 0.5, side="left")
    seq.add_au(12, 0, 10, 0.2, 0.2)
    seq.add_expression("happiness", 0, 10, 0.3, 0.3, library=_Library())
    assert seq.state(5).intensities == {"AU12L": 0.5, "AU12": 0.2, "happiness": 0.3}


class _Expr:
    def __init__(self, name, index):
        self.name, self.index = name, index


class _Library:
    """A stand-in with the ExpressionLibrary interface the sequence uses."""
    names = ["happiness", "sadness", "disgust", "anger", "surprise", "fear", "wink"]

    def by_index(self, i):
        if not 0 <= i < len(self.names):
            raise UserError(f"no expression with index {i}")
        return _Expr(self.names[i], i)

    def get(self, name):
        if name not in self.names:
            raise UserError(f"unknown expression {name!r}")
        return _Expr(name, self.names.index(name))


def test_expression_by_index_or_name():
    seq = FacialSequence()
    a = seq.add_expression(4, 0, 1, 0.0, 1.0, library=_Library())
    b = seq.add_expression("surprise", 0, 1, 0.0, 1.0, library=_Library())
    assert a.name == b.name == "surprise" and a.index == b.index == 4
    with pytest.raises(UserError):
        seq.add_expression(9, 0, 1, 0.0, 1.0, library=_Library())


def _build(order):
    seq = FacialSequence()
    adds = [
        lambda s: s.add_au(12, 0, 10, 0.1, 0.7, law="accelerate"),
        lambda s: s.add_au(12, 3, 8, 0.2, 0.5, law="decelerate"),
        lambda s: s.add_au(4, 2, 12, 0.0, 0.6, side="right"),
        lambda s: s.add_keys("au", "AU1", [(0, 0.0), (5, 0.9), (10, 0.1)]),
        lambda s: s.add_gaze(0, 10, (0.0, 0.0, 2.0), (0.4, 0.0, 2.0)),
        lambda s: s.add_gaze(0, 10, (0.1, 0.1, 2.0), (0.1, 0.1, 2.0), eye="r"),
        lambda s: s.add_pupil(4, 9, 0.2, 0.9),
        lambda s: s.add_tint("blush", 1, 11, 0.0, 0.8),
        lambda s: s.add_tint("blush", 5, 6, 0.3, 0.3),
    ]
    for i in order:
        adds[i](seq)
    return seq


def test_insertion_order_does_not_matter():
    forward = _build(range(9))
    rng = random.Random(7)
    for _ in range(5):
        order = list(range(9))
        rng.shuffle(order)
        other = _build(order)
        assert other == forward
        for t in range(-1, 14):
            assert other.state(t) == forward.state(t)


def test_gaze_holds_and_latest_wins():
    seq = FacialSequence()
    seq.add_gaze(10, 20, (0.0, 0.0, 2.0), (0.5, 0.0, 2.0))
    seq.add_gaze(14, 16, (-0.2, 0.0, 1.0), (-0.2, 0.0, 1.0))
    assert seq.state(5).gaze is None
    assert seq.state(10).gaze == (0.0, 0.0, 2.0)
    assert seq.state(15).gaze == (-0.2, 0.0, 1.0)
    assert seq.state(18).gaze == pytest.approx((0.4, 0.0, 2.0))
    assert seq.state(40).gaze == (0.5, 0.0, 2.0)


def test_gaze_per_eye_and_following_eye():
    seq = FacialSequence()
    seq.add_gaze(0, 10, (0.3, 0.0, 2.0), (0.3, 0.0, 2.0), eye="l")
    assert seq.state(5).gaze == (0.3, 0.0, 2.0)  # the other eye looks at the same target
    seq.add_gaze(0, 10, (-0.3, 0.0, 2.0), (-0.3, 0.0, 2.0), eye="r")
    assert seq.state(5).gaze == {"l": (0.3, 0.0, 2.0), "r": (-0.3, 0.0, 2.0)}


def test_pupil_holds_and_tints_add():
    seq = FacialSequence()
    seq.add_pupil(0, 10, 0.2, 0.8)
    seq.add_tint("pallor", 0, 10, 0.5, 0.5)
    seq.add_tint("pallor", 5, 10, 0.7, 0.7)
    assert seq.state(30).pupil == 0.8
    assert seq.state(-1).pupil is None
    assert seq.state(7).tint == {"blush": 0.0, "pallor": 1.0}
    assert seq.state(11).tint == {"blush": 0.0, "pallor": 0.0}


def test_keyed_actions_pass_through_keys():
    seq = FacialSequence()
    seq.add_keys("au", "AU12", [(0, 0.0), (5, 0.9), (10, 0.2)])
    seq.add_keys("au", "AU2", [(0, 0.0), (5, 0.9), (10, 0.2)], law="linear")
    for t, v in ((0, 0.0), (5, 0.9), (10, 0.2)):
        assert seq.state(t).intensities["AU12"] == pytest.approx(v)
    assert seq.state(7.5).intensities["AU2"] == pytest.approx(0.55)
    assert seq.first_frame == 0 and seq.last_frame == 10


def test_frame_range():
    seq = FacialSequence()
    assert (seq.first_frame, seq.last_frame) == (0, 0)
    seq.add_au(1, 7, 9, 0, 1)
    seq.add_tint("blush", 3, 30, 0, 1)
    assert (seq.first_frame, seq.last_frame) == (3, 30)


def test_bad_actions_are_user_errors():
    seq = FacialSequence()
    with pytest.raises(UserError, match=r"\[0, 1\]"):
        seq.add_au(12, 0, 10, 0.0, 1.5)
    with pytest.raises(UserError, match="before start"):
        seq.add_au(12, 10, 5, 0.0, 1.0)
    with pytest.raises(UserError, match="whole frame"):
        seq.add_au(12, 0.5, 5, 0.0, 1.0)
    with pytest.raises(UserError, match="z > 0"):
        seq.add_gaze(0, 5, (0, 0, -1), (0, 0, 2))
    with pytest.raises(UserError, match="law"):
        seq.add_au(12, 0, 5, 0.0, 1.0, law="bouncy")
    with pytest.raises(UserError, match="side"):
        au_name(12, "up")
    with pytest.raises(UserError, match="colour track"):
        Action("tint", "green", Curve.between(0, 1, 0, 1))
    with pytest.raises(UserError, match="fps|frame rate"):
        FacialSequence(fps=0)
    with pytest.raises(UserError, match="AU12L"):
        Action("au", "12L", Curve.between(0, 1, 0, 1))
    with pytest.raises(UserError, match="lowercase"):
        Action("expression", "Big Smile", Curve.between(0, 1, 0, 1))
    with pytest.raises(UserError, match="3 value"):
        Action("gaze", "both", Curve.between(0, 1, 0, 1))
