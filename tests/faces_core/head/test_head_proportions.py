"""The default head's proportions against an average adult's (Farkas's norms, cited in
faces_core/data/head_default.toml), at 250 mm a head unit."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import load_head

MM = 250.0


@pytest.fixture(scope="module")
def head():
    return load_head()


def _p(head, name: str) -> np.ndarray:
    return head.positions[head.landmarks[name]].astype(np.float64) * MM


def test_mouth_is_an_adults_width(head):
    width = _p(head, "mouth_corner_l")[0] - _p(head, "mouth_corner_r")[0]
    assert 47.0 <= width <= 56.0     # ch-ch 50 (female) to 54 (male) mm


def test_lips_are_full(head):
    for group, least in (("lip_upper", 6.0), ("lip_lower", 7.0)):
        q = head.positions[head.groups[group]].astype(np.float64) * MM
        mid = q[np.abs(q[:, 0]) < 3.0]
        assert mid[:, 1].max() - mid[:, 1].min() >= least, group


def test_cheeks_stand_out_before_the_mouth_corners(head):
    assert _p(head, "cheek_l")[2] - _p(head, "mouth_corner_l")[2] >= 4.2   # was 3.9 mm


def test_jaw_is_not_narrow(head):
    p = head.positions.astype(np.float64) * MM
    skin = p[head.groups["skin"]]
    chin = _p(head, "chin")
    below = skin[np.abs(skin[:, 1] - (chin[1] + 10.0)) < 3.0]
    mouth = 2.0 * (_p(head, "mouth_corner_l")[0])
    assert 2.0 * below[:, 0].max() > 108.0               # the jaw above the chin (was 103.5 mm)
    assert 2.0 * below[:, 0].max() > 1.6 * mouth          # and well wider than the mouth
