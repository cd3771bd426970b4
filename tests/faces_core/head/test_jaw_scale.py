"""Each head's own jaw turn: the realistic head's jaw drop (AU26) opens its mouth as far as
its own ARKit blendshapes' jawOpen does at the same value, measured the same way (the lower
lip's midpoint, in mm at a 56 mm eye span), while the default head, the reference the AU
table's turns were set on, turns exactly as the table says."""
from __future__ import annotations

import functools

import numpy as np
import pytest

from faces_base.errors import FileFormatError
from faces_core import Engine, load_head
from faces_core.engine.actions import ActionTable
from faces_core.engine.pose import Jaw
from faces_core.head.magnitudes import eye_span, read_calibration


@functools.cache
def _realistic():
    return load_head("realistic")


def _lip_moves(head, positions) -> float:
    lip = head.landmarks["lower_lip_mid"]
    return float(np.linalg.norm(np.asarray(positions, np.float64)[lip] - head.positions[lip]) * 56.0 / eye_span(head))


@pytest.mark.parametrize("value", [0.5, 0.8, 1.0])
def test_the_realistic_jaw_drop_opens_the_mouth_as_far_as_its_blendshapes_jaw_open(value):
    from faces_core.head.realistic import arkit_rig

    head = _realistic()
    muscles = _lip_moves(head, Engine(head).evaluate({"AU26": value}).positions)
    shapes = _lip_moves(head, arkit_rig(head).pose({"jawOpen": value}))
    assert shapes > 14.0 * value
    assert abs(muscles - shapes) <= 0.15 * shapes, f"AU26 {value}: {muscles:.1f} mm, jawOpen {shapes:.1f} mm"


def test_surprise_on_the_realistic_head_opens_the_mouth_as_its_blendshape_surprise_does():
    """Surprise holds AU26 at 0.8; the sheet's blendshape surprise sends jawOpen 0.8."""
    from faces_core.head.realistic import arkit_rig

    head = _realistic()
    muscles = _lip_moves(head, Engine(head).evaluate({"surprise": 1.0}).positions)
    shapes = _lip_moves(head, arkit_rig(head).pose({"jawOpen": 0.8}))
    assert abs(muscles - shapes) <= 0.15 * shapes
    # mouth stretch still opens further than the jaw drop
    assert _lip_moves(head, Engine(head).evaluate({"AU27": 1.0}).positions) > 1.1 * shapes / 0.8


def test_the_default_head_turns_its_jaw_as_the_table_says():
    head = load_head()
    assert head.jaw_scale == {}
    table = ActionTable.default()
    for action, mm in (("AU26", 24.3), ("AU27", 42.7)):
        moved = Engine(head).evaluate({action: 1.0}).positions
        assert _lip_moves(head, moved) == pytest.approx(mm, abs=0.1)
        # the jaw's part is the table's turn about the head's hinge, nothing more
        jawed = head.positions.astype(np.float64)
        Jaw(head).apply(jawed, table.actions[action].jaw)
        jaw_only = Jaw(head).indices
        if not table.actions[action].muscles:
            assert np.allclose(moved[jaw_only], jawed[jaw_only], atol=1e-6)


def test_a_head_s_jaw_scale_scales_its_jaw_turn():
    head = load_head()
    rest = Engine(head).evaluate({"AU26": 1.0}).positions
    head.jaw_scale = {"AU26": 1.5}
    opened = Engine(head).evaluate({"AU26": 1.0}).positions
    jawed = head.positions.astype(np.float64)
    Jaw(head).apply(jawed, 1.5 * ActionTable.default().actions["AU26"].jaw)
    assert np.allclose(opened, jawed, atol=1e-6)
    assert _lip_moves(head, opened) > 1.4 * _lip_moves(head, rest)
    assert np.array_equal(Engine(head).evaluate({"AU12": 1.0}).positions,
                          Engine(load_head()).evaluate({"AU12": 1.0}).positions)


def test_imported_heads_calibrate_their_jaw_turns():
    """The realistic head's jaw drop is scaled to its blendshapes' jawOpen; its mouth
    stretch already opens within the calibration's tolerance of the reference's."""
    head = _realistic()
    assert head.jaw_scale["AU26"] == pytest.approx(1.5, abs=0.1)
    assert head.jaw_scale.get("AU27", 1.0) == pytest.approx(1.0, abs=0.1)


@pytest.mark.parametrize("row,words", [
    ('measure = "lower_lip_moves"\nmm = 24.3\n', "either muscle"),
    ('measure = "lower_lip_moves"\nmm = 24.3\nmuscle = "risorius"\njaw = true\n', "either muscle"),
])
def test_a_jaw_magnitude_names_the_jaw_or_a_muscle(tmp_path, row, words):
    path = tmp_path / "magnitudes.toml"
    path.write_text('eye_span_mm = 56.0\n[calibration]\nrounds = 1\ntolerance = 0.1\nlargest_step = 2.0\n'
                    f'largest_gain = 2.0\n\n[action.AU26]\n{row}')
    with pytest.raises(FileFormatError, match=words) as err:
        read_calibration(path)
    assert err.value.line == 8
