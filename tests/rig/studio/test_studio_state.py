"""The studio's message checks, workspace rules and state, without a server."""
from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from faces_base.errors import UserError
from rig.studio.protocol import MAX_MESSAGE, ProtocolError, parse_message
from rig.studio.state import Studio, slider_groups
from rig.studio.workspace import Workspace

from repo import ROOT as _ROOT

ROOT = str(_ROOT)


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    return Studio(Workspace(tmp_path_factory.mktemp("ws")))


def act(studio, **msg):
    return studio.apply(parse_message(json.dumps(msg)))


@pytest.mark.parametrize("text, expected", [
    ("{not json", "malformed JSON"),
    ("[1, 2]", "a message is a JSON object"),
    ('{"action": "fly"}', "unknown action 'fly'"),
    ('{"action": "set", "name": "AU12", "value": 0.5, "colour": 1}', "unknown field 'colour'"),
    ('{"action": "set", "name": "AU12", "value": 1.5}', "field 'value': expected a number in [0, 1], got 1.5"),
    ('{"action": "set", "name": "AU12", "value": "high"}', "expected a number in [0, 1]"),
    ('{"action": "set", "name": "AU12", "value": NaN}', "expected a number in [0, 1], got nan"),
    ('{"action": "set", "name": "AU12"}', "missing field value"),
    ('{"action": "mode", "mode": "cartoon"}', "expected one of: shaded, flat, wire"),
    ('{"action": "set", "name": "AU12", "value": 0.5, "side": "up"}', "expected one of: both, l, r"),
])
def test_bad_messages_are_refused_with_a_reason(text, expected):
    with pytest.raises(ProtocolError, match=expected.replace("[", r"\[").replace("(", r"\(")):
        parse_message(text)


def test_oversized_message_is_refused():
    with pytest.raises(ProtocolError, match="larger than"):
        parse_message('{"action": "reset", "x": "' + "a" * MAX_MESSAGE + '"}')


def test_a_good_message_passes():
    assert parse_message('{"action": "set", "name": "AU12", "value": 1, "seq": 3}') == \
        {"action": "set", "name": "AU12", "value": 1.0, "seq": 3}


def test_every_action_unit_has_one_slider_group():
    from faces_core.engine.actions import ActionTable

    codes = [u["code"] for g in slider_groups() for u in g["units"]]
    table = {a.code for a in ActionTable.default().actions.values()} - {"AU0"}
    assert sorted(codes) == sorted(table) and len(codes) == len(set(codes))
    assert [g["name"] for g in slider_groups()][:6] == ["Brows", "Lids and eyes", "Nose and cheeks",
                                                       "Mouth", "Jaw", "Head"]


def test_workspace_keeps_files_inside(tmp_path):
    ws = Workspace(tmp_path)
    (tmp_path / "sub").mkdir()
    assert ws.path("sub/a.scr") == tmp_path.resolve() / "sub" / "a.scr"
    for bad in ["../x.scr", "/etc/passwd", "sub/../../x", "", "~/x", "a\\..\\b"]:
        with pytest.raises(UserError):
            ws.path(bad)
    outside = tmp_path.parent / f"{tmp_path.name}_outside"
    outside.mkdir()
    (tmp_path / "link").symlink_to(outside)
    with pytest.raises(UserError, match="outside the workspace"):
        ws.path("link/x.head")
    ws.write_text("sub/new.txt", "hello")
    assert (tmp_path / "sub" / "new.txt").read_text() == "hello"
    assert not [p for p in (tmp_path / "sub").iterdir() if p.name.startswith(".")]  # no temporary left


def test_sliders_drive_the_face_and_a_drag_is_one_undo_step(studio):
    rest, _ = studio.frame()
    act(studio, action="set", name="AU12", value=0.3)
    act(studio, action="set", name="AU12", value=0.6, drag=True)
    act(studio, action="set", name="AU12", value=0.9, drag=True)
    assert studio.expressions.editor.intensities == {"AU12": 0.9}
    moved, _ = studio.frame()
    corner = studio.head.landmarks["mouth_corner_l"]
    assert np.linalg.norm(moved.positions[corner] - rest.positions[corner]) > 0.005
    act(studio, action="undo", target="expression")
    assert studio.expressions.editor.intensities == {}
    act(studio, action="redo", target="expression")
    assert studio.expressions.editor.intensities == {"AU12": 0.9}
    act(studio, action="set", name="AU12", side="l", value=0.4)
    assert studio.expressions.editor.intensities == {"AU12": 0.9, "AU12L": 0.4}
    with pytest.raises(ProtocolError, match="no left and right"):
        act(studio, action="set", name="AU26", side="l", value=0.4)
    with pytest.raises(ProtocolError, match="unknown action"):
        act(studio, action="set", name="AU99", value=0.4)
    act(studio, action="reset")
    assert studio.expressions.editor.intensities == {}


def test_commit_saves_to_the_library_and_scripts_can_use_it(studio):
    act(studio, action="set", name="AU12", side="l", value=0.8)
    act(studio, action="commit", name="smirk", description="half a smile")
    act(studio, action="library_save")
    text = (studio.workspace.root / "expressions.toml").read_text()
    assert "[smirk]" in text and "AU12L = 0.8" in text
    act(studio, action="set", name="smirk", value=1.0)       # at once a slider
    (studio.workspace.root / "s.scr").write_text("EXPR 7 smirk\nSTART_FRAME 0\nEND_FRAME 4\n"
                                                 "START_TENSION 0\nEND_TENSION 1\n")
    act(studio, action="script_open", path="s.scr")           # and usable by scripts
    assert studio.scripts.sequence.actions[0].name == "smirk"
    act(studio, action="reset")


def test_construct_drag_replaces_its_step_and_the_recipe_reproduces_the_head(studio, tmp_path):
    before = studio.head.positions.copy()
    act(studio, action="construct", step={"skull_proportions": [1.0, 1.02, 1.0]})
    act(studio, action="construct", step={"skull_proportions": [1.0, 1.05, 1.0]}, drag=True)
    assert studio.modelling.pending_step == {"skull_proportions": [1.0, 1.05, 1.0]} and studio.modelling.undo_depth == 1
    act(studio, action="construct_ignore")                    # Keep or Ignore [SPEC 10]
    np.testing.assert_array_equal(studio.head.positions, before)
    act(studio, action="construct", step={"skull_proportions": [1.0, 1.05, 1.0]})
    act(studio, action="construct_keep")
    modelling = studio.modelling
    assert len(modelling.steps) == 1 and modelling.undo_depth == 1 and modelling.pending_step is None
    with pytest.raises(UserError, match="no global change"):
        act(studio, action="construct_keep")
    act(studio, action="construct", step={"face_proportions": [1.0, 1.0, 1.1]})
    act(studio, action="construct", step={"feature": "eyelids", "scale": 1.05, "side": "l"})   # keeps it
    act(studio, action="construct", step={"bone": "zygomatic", "shift": [0.01, 0, 0], "side": "l"})
    act(studio, action="construct", step={"feature": "lower_nose", "scale": 1.1})
    act(studio, action="construct", step={"face_region": "lower", "axis": "y", "at": 0.5, "to": 0.45})
    assert len(studio.modelling.steps) == 6
    act(studio, action="undo", target="construct")
    assert len(studio.modelling.steps) == 5
    assert not np.allclose(studio.head.positions, before)
    with pytest.raises(ProtocolError):
        act(studio, action="construct", step={"bone": "zygomatic", "shift": [1e9, 0, 0]})
    with pytest.raises(UserError):
        act(studio, action="construct", step={"bone": "femur"})
    assert len(studio.modelling.steps) == 5
    act(studio, action="head_save", path="made.head")
    act(studio, action="recipe_save", path="made.toml")
    root = studio.workspace.root
    out = tmp_path / "again.head"
    done = subprocess.run([sys.executable, "-m", "rig", "head", "conform", "default", str(out),
                           "--recipe", str(root / "made.toml")], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": ROOT}, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    from faces_core.head.files import read_head

    saved, again = read_head(root / "made.head"), read_head(out)
    np.testing.assert_array_equal(saved.positions, again.positions)
    np.testing.assert_array_equal(saved.skull_positions, again.skull_positions)
    np.testing.assert_array_equal(saved.positions, studio.head.positions)
    for _ in range(5):
        act(studio, action="undo", target="construct")
    np.testing.assert_array_equal(studio.head.positions, before)


def test_script_editing_round_trips(studio):
    root = studio.workspace.root
    (root / "edit.scr").write_text("AU 12 Lip_Corner_Puller\nSTART_FRAME 0\nEND_FRAME 10\n"
                                   "START_TENSION 0.0\nEND_TENSION 0.8\n")
    act(studio, action="script_open", path="edit.scr")
    act(studio, action="script_edit", op="update", index=0, item={"start_frame": 5, "end_frame": 20})
    act(studio, action="script_edit", op="add", item={"kind": "au", "name": "AU1", "side": "l",
                                                     "start_frame": 2, "end_frame": 6, "start": [0.2],
                                                     "end": [0.4], "law": "decelerate"})
    names = sorted(a.name for a in studio.scripts.sequence.actions)
    assert names == ["AU12", "AU1L"]
    act(studio, action="undo", target="script")
    assert len(studio.scripts.sequence.actions) == 1
    act(studio, action="redo", target="script")
    act(studio, action="script_save", path="edited.scr")
    from faces_core.animate.script import read_script

    again = read_script(root / "edited.scr")
    assert again == studio.scripts.sequence
    assert again.state(20).intensities["AU12"] == pytest.approx(0.8)
    from faces_core.animate.animation import load_animation      # plays the same as `faces render`

    animation = load_animation(root / "edited.scr", head=studio.head)
    for t in (3, 12):
        act(studio, action="script_frame", frame=t)
        np.testing.assert_array_equal(studio.frame()[0].positions, animation.frame(t)[0].positions)
    with pytest.raises(ProtocolError):
        act(studio, action="script_edit", op="delete", index=7)


def test_a_bad_script_is_refused_and_the_open_one_kept(studio):
    root = studio.workspace.root
    (root / "good.scr").write_text("AU 12\nSTART_FRAME 0\nEND_FRAME 4\nSTART_TENSION 0\nEND_TENSION 1\n")
    act(studio, action="script_open", path="good.scr")
    (root / "bad.scr").write_text("AU 12\nSTART_FRAME 0\nEND_FRAME 4\nLAW fast\n")
    with pytest.raises(UserError, match=r"bad.scr:4: unknown law 'fast'"):
        act(studio, action="script_open", path="bad.scr")
    assert studio.scripts.path == "good.scr" and len(studio.scripts.sequence.actions) == 1
    assert "unknown law" in studio.scripts.json()["error"]
    with pytest.raises(UserError, match="outside|not allowed"):
        act(studio, action="script_open", path="../good.scr")


def test_facial_scripts_merge_and_a_conformation_script_morphs_the_head(studio):
    from faces_core.head.files import write_head

    root = studio.workspace.root
    (root / "a.scr").write_text("AU 12\nSTART_FRAME 0\nEND_FRAME 10\nSTART_TENSION 0\nEND_TENSION 1\n")
    (root / "b.scr").write_text("AU 1\nSTART_FRAME 5\nEND_FRAME 20\nSTART_TENSION 0\nEND_TENSION 1\n")
    act(studio, action="script_open", path="a.scr")
    act(studio, action="script_open", path="b.scr", add=True)
    assert sorted(a.name for a in studio.scripts.sequence.actions) == ["AU1", "AU12"]
    wide = copy.deepcopy(studio.head)
    wide.positions = wide.positions * np.array([1.2, 1.0, 1.0], dtype=np.float32)
    write_head(wide, root / "wide.head")
    (root / "widen.scr").write_text("FROM current\nTO wide\nSTART_FRAME 0\nEND_FRAME 20\nLAW linear\n")
    act(studio, action="script_open", path="widen.scr")
    info = studio.scripts.json()
    assert info["conformation"] == "widen.scr" and info["morphs"][0]["to"] == "wide"
    assert len(info["actions"]) == 2                        # the facial script stays open
    act(studio, action="script_frame", frame=0)
    start, _ = studio.frame()
    act(studio, action="script_frame", frame=20)
    end, _ = studio.frame()
    x = np.abs(studio.head.positions[:, 0]).max()
    assert np.abs(end.positions[:, 0]).max() > 1.15 * x > np.abs(start.positions[:, 0]).max()
    outside = root.parent / f"{root.name}_elsewhere.head"
    write_head(wide, outside)
    (root / "far.head").symlink_to(outside)
    (root / "far.scr").write_text("FROM current\nTO far\nSTART_FRAME 0\nEND_FRAME 5\n")
    with pytest.raises(UserError, match="outside the workspace"):
        act(studio, action="script_open", path="far.scr")
    assert studio.scripts.conformation.name == "widen.scr"
    act(studio, action="script_new")
    assert studio.scripts.conformation is None


def test_the_studio_mapping_maps_the_pages_controls_to_their_targets():
    from devices.studio import StudioDecoder
    from rig.mapping.state import MappingState, load_mapping

    from faces_core.engine.expressions import ExpressionLibrary
    from rig.mapping.state import controls_of

    mapping = load_mapping(os.path.join(ROOT, "configs", "studio", "page.toml"))
    assert mapping.devices["page"].startswith("studio://127.0.0.1:8765")
    # every control it names is one a page emits (the page is its own simulator: the
    # browser tests drive it)
    emitted = {"gaze_x", "gaze_y", "gaze_z", "pupil", "blush", "pallor"}
    emitted |= {e.name for e in ExpressionLibrary.default()}
    for group in slider_groups():
        for unit in group["units"]:
            emitted |= {unit["code"]} | ({unit["code"] + "L", unit["code"] + "R"} if unit["bilateral"] else set())
    named = {control for _, control in controls_of(mapping)}
    assert named <= emitted and {"AU12", "AU12L", "AU26", "happiness", "gaze_x", "blush"} <= named
    state = MappingState(mapping)
    decoder = StudioDecoder("page")
    for t, (control, value) in enumerate([("AU12L", 0.75), ("gaze_x", 0.5), ("gaze_z", 2.6),
                                          ("happiness", 0.4), ("blush", 0.3)]):
        text = json.dumps({"type": "control", "control": control, "value": value})
        for event in decoder.feed(text.encode(), float(t)):
            state.feed(event)
    values = state.values(10.0)
    assert values["AU12L"] == pytest.approx(0.75) and values["happiness"] == pytest.approx(0.4)
    assert values["gaze.x"] == pytest.approx(0.5) and values["gaze.z"] == pytest.approx(2.6)
    assert values["blush"] == pytest.approx(0.3) and values["AU12"] == 0.0


def test_a_keyed_actions_key_curve_can_be_edited(studio):
    root = studio.workspace.root
    (root / "keys.scr").write_text("AU 1\nSIDE left\nLAW spline\nTENSION 0.5\nKEY 0 0.0\nKEY 6 0.9\nKEY 12 0.4\n")
    act(studio, action="script_open", path="keys.scr")
    act(studio, action="script_edit", op="update", index=0,
        item={"keys": [[0, [0.0]], [8, [0.7]], [16, [0.2]]], "law": "spline"})
    curve = studio.scripts.sequence.actions[0].curve
    assert curve.keys == ((0, (0.0,)), (8, (0.7,)), (16, (0.2,))) and curve.tension == 0.5
    assert studio.scripts.sequence.actions[0].name == "AU1L"
    act(studio, action="script_edit", op="update", index=0, item={"start_frame": 10, "end_frame": 26})
    assert [f for f, _ in studio.scripts.sequence.actions[0].curve.keys] == [10, 18, 26]   # moved, keys kept
    with pytest.raises(ProtocolError, match="keys are"):
        act(studio, action="script_edit", op="update", index=0, item={"keys": [5, 6]})


def modelling_state(studio):
    """Everything a Construct step may change, to compare before and after."""
    m = studio.modelling
    return ([dict(s) for s in m.steps], m.pending_step, m.undo_depth, m.version, m.engine,
            studio.head.positions.copy(), studio.head.skull_positions.copy())


def assert_same_modelling(studio, before):
    after = modelling_state(studio)
    assert after[:5] == before[:5]
    np.testing.assert_array_equal(after[5], before[5])
    np.testing.assert_array_equal(after[6], before[6])


def test_a_construct_value_outside_its_bar_is_refused_with_the_range_and_changes_nothing(tmp_path):
    from rig.studio.modelling import bar_limits

    studio = Studio(Workspace(tmp_path))
    act(studio, action="construct", step={"bone": "nasal", "scale": 1.1})
    before = modelling_state(studio)
    limits = bar_limits()
    assert limits["scale"] == {"min": 0.7, "max": 1.3, "rest": 1.0}
    for step, expected in [({"bone": "mandible", "scale": 10}, "scale = 10 is out of range [0.7, 1.3]"),
                           ({"bone": "mandible", "rotate": [0, 45, 0]}, "rotate = 45 is out of range [-20, 20]"),
                           ({"feature": "eyes", "shift": [0, 0, -0.5]}, "shift = -0.5 is out of range [-0.04, 0.04]"),
                           ({"skull_proportions": [1, 2, 1]}, "skull_proportions = 2 is out of range [0.8, 1.2]"),
                           ({"face_proportions": 0.1}, "face_proportions = 0.1 is out of range [0.7, 1.3]"),
                           ({"face_region": "lower", "axis": "y", "at": 0.5, "to": 0.99},
                            "to = 0.99 is out of range [0.05, 0.95]")]:
        with pytest.raises(ProtocolError, match=re.escape(expected)):
            act(studio, action="construct", step=step)
        assert_same_modelling(studio, before)
    act(studio, action="recipe_save", path="kept.toml")          # only the step that was made
    assert tomllib.loads((tmp_path / "kept.toml").read_text()) == {"step": [{"bone": "nasal", "scale": 1.1}]}
    act(studio, action="construct", step={"bone": "mandible", "scale": 1.3})   # the bar's own end: made
    act(studio, action="undo", target="construct")
    act(studio, action="undo", target="construct")
    assert studio.modelling.steps == [] and studio.modelling.undo_depth == 0


def test_a_step_the_head_cannot_take_leaves_the_state_exactly_as_it_was(tmp_path, monkeypatch):
    studio = Studio(Workspace(tmp_path))
    act(studio, action="construct", step={"skull_proportions": [1.0, 1.05, 1.0]})      # on trial
    act(studio, action="construct", step={"feature": "eyelids", "scale": 1.1, "side": "l"})
    before = modelling_state(studio)
    assert before[0] == [{"skull_proportions": [1.0, 1.05, 1.0]}, {"feature": "eyelids", "scale": 1.1, "side": "l"}]
    # the same bar dragged on, to a value the head cannot take: the step it would replace stays
    with pytest.raises(UserError, match="inside the eyeball"):
        act(studio, action="construct", step={"feature": "eyelids", "scale": 0.7, "side": "l"}, drag=True)
    assert_same_modelling(studio, before)

    # an engine that cannot animate the changed head (what a bone scaled tenfold did)
    import rig.studio.modelling as modelling

    def broken(*args, **kwargs):
        raise ValueError("need at least one array to concatenate")

    monkeypatch.setattr(modelling, "Engine", broken)
    with pytest.raises(UserError, match="cannot be animated after that change"):
        act(studio, action="construct", step={"bone": "mandible", "scale": 1.2})
    assert_same_modelling(studio, before)
    with pytest.raises(UserError, match="cannot be animated"):
        act(studio, action="undo", target="construct")
    assert_same_modelling(studio, before)
    monkeypatch.undo()
    frame, _ = studio.frame()                                  # the face still animates
    assert np.isfinite(frame.positions).all()
    act(studio, action="construct", step={"bone": "mandible", "scale": 1.2})
    act(studio, action="recipe_save", path="after.toml")
    steps = tomllib.loads((tmp_path / "after.toml").read_text())["step"]
    assert steps == before[0] + [{"bone": "mandible", "scale": 1.2}]
    for _ in range(3):
        act(studio, action="undo", target="construct")
    assert studio.modelling.steps == [] and studio.modelling.undo_depth == 0


def test_a_recipe_and_a_library_are_written_as_toml_that_reads_back_the_same(tmp_path):
    from faces_core.construct.conformation import read_recipe
    from faces_core.engine.expressions import ExpressionLibrary
    from rig.studio.modelling import recipe_text

    steps = [{"skull_proportions": [1.0, 1.05, 1.0]}, {"bone": "zygomatic", "shift": [0.01, 0, -0.02], "side": "l"},
             {"face_region": "lower", "axis": "y", "at": 0.5, "to": 0.45}, {"feature": "eyes", "scale": 1.1}]
    (tmp_path / "r.toml").write_text(recipe_text(steps, 'odd "name"'))
    assert [{k: v for k, v in s.items() if k != "_line"} for s in read_recipe(tmp_path / "r.toml")] == steps
    library = ExpressionLibrary.default()
    library.add("quote", {"AU12L": 0.8, "AU6": 0.25}, 'a "quoted" \\ description\nover two lines')
    library.save(tmp_path / "lib.toml")
    again = ExpressionLibrary.load(tmp_path / "lib.toml")
    assert [(e.name, e.index, e.actions, e.description, e.sources) for e in again] == \
        [(e.name, e.index, e.actions, e.description, e.sources) for e in library]
