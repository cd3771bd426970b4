"""Target names and the face state they make, evaluated on the real engine and renderer."""
from __future__ import annotations

import numpy as np
import pytest

from faces_base.errors import UserError
from faces_core import Engine, load_head
from rig.mapping import targets as tg


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


@pytest.fixture(scope="module")
def gl_context():
    from faces_core.render import create_context

    ctx = create_context()
    yield ctx
    ctx.release()


def test_every_kind_of_target_is_listed_in_canonical_order():
    names = tg.list_targets()
    assert len(names) == len(set(names))
    for name in ("AU1", "AU12", "AU12L", "AU12R", "AU45", "AU51", "happiness", "wink",
                 "gaze.x", "gaze.z", "gaze_l.y", "gaze_r.z", "pupil", "blush", "pallor"):
        assert name in names
    assert "AU0" not in names
    assert names.index("AU12") < names.index("happiness") < names.index("gaze.x") < names.index("pupil")
    # one-sided forms only for bilateral actions
    from faces_core.engine.actions import ActionTable
    one_sided = [a.code for a in ActionTable.default().actions.values() if not a.bilateral and a.number]
    assert one_sided and all(f"{code}L" not in names for code in one_sided)


def test_check_target_gives_the_canonical_name_or_the_nearest():
    assert tg.check_target("au12l") == "AU12L"
    assert tg.check_target("Happiness") == "happiness"
    assert tg.check_target("gaze_L.x") == "gaze_l.x"
    with pytest.raises(UserError) as err:
        tg.check_target("hapiness")
    assert "unknown target 'hapiness'" in str(err.value) and "happiness" in str(err.value)
    with pytest.raises(UserError) as err:
        tg.check_target("gaze.w")
    assert "gaze.x" in str(err.value)


def test_rest_values():
    assert tg.rest_value("AU12") == 0.0 and tg.rest_value("blush") == 0.0
    assert tg.rest_value("gaze.z") == 2.0 and tg.rest_value("gaze.x") == 0.0
    assert tg.rest_value("gaze_l.z") == 0.0


def test_frame_state_at_rest_is_the_neutral_state():
    rest = {name: tg.rest_value(name) for name in ("AU12", "gaze.x", "gaze.y", "gaze.z", "pupil", "blush")}
    state = tg.frame_state(rest, 4)
    assert state.frame == 4.0 and state.gaze is None and state.pupil is None
    assert state.intensities == {"AU12": 0.0} and state.tint == {"blush": 0.0, "pallor": 0.0}


def test_frame_state_gaze_both_and_per_eye():
    state = tg.frame_state({"gaze.x": 0.3, "gaze.y": -0.2, "gaze.z": 2.0}, 0)
    assert state.gaze == (0.3, -0.2, 2.0)
    state = tg.frame_state({"gaze.x": 0.3, "gaze_l.x": 0.1}, 0)
    assert state.gaze == {"l": (0.4, 0.0, 2.0), "r": (0.3, 0.0, 2.0)}
    state = tg.frame_state({"gaze.x": 5.0}, 0)          # clamped into the target space
    assert state.gaze[0] < 1.0


def test_frame_state_of_mapping_values_drives_the_engine(engine):
    head = engine.head
    rest = head.positions.astype(np.float64)
    smile = engine.evaluate(**_evaluate_args(tg.frame_state({"AU12": 1.0, "gaze.x": 0.0}, 0)))
    corner = head.landmarks["mouth_corner_l"]
    assert np.linalg.norm(smile.positions[corner] - rest[corner]) > 0.01

    left = _iris_centre(engine, tg.frame_state({"gaze.x": 0.6, "gaze.z": 2.0}, 0))
    right = _iris_centre(engine, tg.frame_state({"gaze.x": -0.6, "gaze.z": 2.0}, 0))
    front = _iris_centre(engine, tg.frame_state({"gaze.x": 0.0}, 0))
    assert left[0] - front[0] > 0.005 and front[0] - right[0] > 0.005


def _evaluate_args(state):
    return {"intensities": state.intensities, "gaze": state.gaze, "pupil": state.pupil}


def _iris_centre(engine, state):
    frame = engine.evaluate(**_evaluate_args(state))
    return frame.positions[engine.head.groups["iris_l"]].astype(np.float64).mean(axis=0)


def test_blush_target_tints_the_render(engine, gl_context):
    from faces_core.render import Camera, Renderer
    head = engine.head
    size = (96, 96)
    with Renderer(head, size=size, ctx=gl_context) as r:
        calm_state = tg.frame_state({"blush": 0.0}, 0)
        red_state = tg.frame_state({"blush": 1.0}, 0)
        calm = r.render(engine.evaluate(calm_state.intensities), tint=calm_state.tint).astype(int)
        red = r.render(engine.evaluate(red_state.intensities), tint=red_state.tint).astype(int)
    x, y = Camera().project(head.positions[head.landmarks["cheek_l"]], size)[0]
    before, after = calm[int(y), int(x)], red[int(y), int(x)]
    assert (after[0] - after[1]) - (before[0] - before[1]) > 5
