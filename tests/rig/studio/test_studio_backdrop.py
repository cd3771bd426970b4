"""A photograph laid behind the head in Construct and Modify: the alignment's maths, the
rule for when a photograph shows, and the recipe that records it (read back, reopened)."""
from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from faces_base.errors import FileFormatError, UserError
from faces_core.construct.conformation import read_recipe, read_recipe_file
from faces_core.render.camera import Camera
from rig.studio.backdrop import Alignment, landmarks, shown_opacity, view_points
from rig.studio.protocol import ProtocolError, parse_message
from rig.studio.state import Studio
from rig.studio.workspace import Workspace


def act(studio, **msg):
    return studio.apply(parse_message(json.dumps(msg)))


@pytest.fixture(scope="module")
def studio_and_folder(tmp_path_factory):
    from PIL import Image

    folder = tmp_path_factory.mktemp("ws")
    (folder / "photos").mkdir()
    Image.new("RGB", (600, 800), (120, 90, 70)).save(folder / "photos" / "front.png")
    Image.new("RGB", (500, 500), (90, 90, 70)).save(folder / "photos" / "side.jpg")
    return Studio(Workspace(folder)), folder


# ------------------------------------------------------------------ the maths
def test_two_point_pairs_give_the_similarity_that_maps_one_onto_the_other():
    made = Alignment(scale=0.0021, rotation=-7.5, offset=(-0.31, 0.52))
    clicked = np.array([[210.0, 305.0], [395.0, 290.0]])
    on = made.apply(clicked)
    found = Alignment.of_points(clicked, on)
    assert found.scale == pytest.approx(made.scale)
    assert found.rotation == pytest.approx(made.rotation)
    assert found.offset == pytest.approx(made.offset)
    assert np.allclose(found.apply(clicked), on)
    # clicked in the other order: the same alignment (points are paired left to right)
    again = Alignment.of_points(clicked[::-1], on)
    assert again.scale == pytest.approx(made.scale) and again.rotation == pytest.approx(made.rotation)
    # a point between the two lands between their targets
    assert np.allclose(found.apply(clicked.mean(axis=0)), on.mean(axis=0))


def test_a_level_photograph_needs_no_rotation_and_its_y_runs_down():
    found = Alignment.of_points([[100, 200], [300, 200]], [[-0.1, 0.1], [0.1, 0.1]])
    assert found.rotation == pytest.approx(0.0, abs=1e-9) and found.scale == pytest.approx(0.001)
    below = found.apply([[200, 300]])[0]            # 100 px lower in the photo: lower in the view
    assert below == pytest.approx([0.0, 0.0])


def test_clicks_that_coincide_are_refused():
    with pytest.raises(UserError, match="less than a pixel apart"):
        Alignment.of_points([[10, 10], [10.2, 10]], [[-0.1, 0], [0.1, 0]])


def test_the_head_points_are_the_eye_centres_from_the_front_and_eye_and_nose_from_the_side(studio_and_folder):
    studio, _ = studio_and_folder
    head, engine = studio.modelling.head, studio.modelling.engine
    names, seen = landmarks(head, engine, 0.0)
    assert names == ("eye_center_r", "eye_center_l")          # the subject's right eye is on the left
    eyes = {e.side: e.center for e in engine.eyes}
    assert np.allclose(seen, [eyes["r"][:2], eyes["l"][:2]])
    # the studio's camera puts them where the renderer's does (a 512 square image)
    pixels = Camera("ortho", 0.0).project(np.array([eyes["r"], eyes["l"]]), (512, 512))
    assert np.allclose((seen[:, 0] / 0.5 + 1) * 256, pixels[:, 0])
    assert np.allclose((1 - seen[:, 1] / 0.5) * 256, pixels[:, 1])
    names, seen = landmarks(head, engine, 90.0)
    assert set(names) == {"eye_center_l", "nose_tip"}         # turned to the subject's left: the left eye is near
    nose = head.positions[head.landmarks["nose_tip"]]
    assert np.allclose(seen[list(names).index("nose_tip")], view_points(nose, 90.0)[0])
    assert abs(seen[1, 0] - seen[0, 0]) > 0.1                  # well apart: a sound alignment
    names, _ = landmarks(head, engine, -90.0)
    assert "eye_center_r" in names


def test_a_photograph_shows_near_its_angle_and_fades_out_beyond():
    assert shown_opacity(0.6, 90.0, 90.0) == 0.6
    assert shown_opacity(0.6, 90.0, 80.0) == 0.6              # within 10 degrees: fully
    assert shown_opacity(0.6, 90.0, 102.5) == pytest.approx(0.3)   # half way through the fade
    assert shown_opacity(0.6, 90.0, 75.0) == 0.0 and shown_opacity(0.6, 90.0, 0.0) == 0.0
    assert shown_opacity(0.5, 180.0, -175.0) == 0.5            # angles wrap round


# ------------------------------------------------------------------ messages and state
def test_a_photograph_is_shown_aligned_and_kept_per_photograph(studio_and_folder):
    studio, _ = studio_and_folder
    act(studio, action="photo_show", name="photos/front.png", opacity=0.4)
    act(studio, action="photo_align", name="photos/front.png", points=[[380.0, 300.0], [220.0, 310.0]])
    act(studio, action="photo_show", name="photos/side.jpg", mode="side", place="behind")
    act(studio, action="photo_align", name="photos/side.jpg", points=[[200.0, 240.0], [330.0, 300.0]])
    state = studio.snapshot()["backdrop"]
    assert state["selected"] == "photos/side.jpg" and not state["hidden"]
    front, side = state["photos"]
    assert (front["mode"], front["angle"], front["opacity"], front["width"], front["height"]) == \
        ("front", 0.0, 0.4, 600, 800)
    assert (side["mode"], side["angle"], side["place"]) == ("side", 90.0, "behind")
    assert front["points"] == [[220.0, 310.0], [380.0, 300.0]]          # left to right
    _, eyes = landmarks(studio.modelling.head, studio.modelling.engine, 0.0)
    placed = Alignment(front["alignment"]["scale"], front["alignment"]["rotation"],
                       tuple(front["alignment"]["offset"])).apply(front["points"])
    assert np.allclose(placed, eyes)
    act(studio, action="photo_show", name="photos/front.png")
    assert studio.snapshot()["backdrop"]["photos"][0]["points"] == front["points"]   # kept


@pytest.mark.parametrize("msg, expected", [
    ({"action": "photo_show", "name": "photos/front.png", "opacity": 1.5}, "expected a number in [0, 1]"),
    ({"action": "photo_show", "name": "photos/front.png", "mode": "top"}, "expected one of: front, side"),
    ({"action": "photo_align", "name": "photos/front.png", "points": [[1, 2]]},
     "expected two [x, y] photograph pixels"),
    ({"action": "photo_align", "name": "photos/front.png", "points": [[1, 2], [1, 2]]}, "two different points"),
])
def test_bad_photograph_messages_are_refused_with_what_was_expected(msg, expected):
    with pytest.raises(ProtocolError, match=expected.replace("[", r"\[")):
        parse_message(json.dumps(msg))


def test_a_photograph_that_is_not_there_or_not_an_image_is_refused(studio_and_folder):
    studio, folder = studio_and_folder
    (folder / "notes.png").write_text("not an image")
    with pytest.raises(UserError, match="no such photograph"):
        act(studio, action="photo_show", name="photos/none.png")
    with pytest.raises(UserError, match="notes.png"):
        act(studio, action="photo_show", name="notes.png")
    with pytest.raises(UserError, match="not a photograph"):
        act(studio, action="photo_show", name="take.scr")
    act(studio, action="photo_show", name="photos/front.png")   # laid here: any test order
    with pytest.raises(UserError, match="outside the photograph"):
        act(studio, action="photo_align", name="photos/front.png", points=[[10, 10], [900, 10]])


# ------------------------------------------------------------------ the recipe
def test_the_recipe_records_the_photographs_and_reopening_it_lays_them_again(tmp_path):
    from PIL import Image

    (tmp_path / "photos").mkdir()
    Image.new("RGB", (640, 480)).save(tmp_path / "photos" / "front.png")
    studio = Studio(Workspace(tmp_path))
    act(studio, action="construct", step={"feature": "eyes", "shift": [0.0, 0.01, 0.0], "side": "both"})
    act(studio, action="photo_show", name="photos/front.png", opacity=0.35, place="behind")
    act(studio, action="photo_align", name="photos/front.png", points=[[250.5, 200.0], [390.0, 204.0]])
    before = studio.snapshot()
    act(studio, action="recipe_save", path="likeness.toml")
    data = tomllib.loads((tmp_path / "likeness.toml").read_text())
    assert data["photo"][0]["name"] == "photos/front.png" and data["photo"][0]["opacity"] == 0.35
    assert data["photo"][0]["points"] == [[250.5, 200.0], [390.0, 204.0]] and data["photo"][0]["angle"] == 0.0
    assert "width" not in data["photo"][0] and "alignment" not in data["photo"][0]
    assert len(read_recipe(tmp_path / "likeness.toml")) == 1          # `faces head conform` reads its steps

    again = Studio(Workspace(tmp_path))
    act(again, action="recipe_open", path="likeness.toml")
    after = again.snapshot()
    assert after["backdrop"] == before["backdrop"]
    assert after["steps"] == before["steps"] and again.modelling.undo_depth == 1
    assert np.allclose(again.head.positions, studio.head.positions)


def test_a_recipe_without_photographs_reads_as_before_and_one_of_photographs_alone_opens(tmp_path):
    from PIL import Image

    (tmp_path / "old.toml").write_text('[[step]]\nbone = "mandible"\nscale = 1.1\n')
    assert read_recipe_file(tmp_path / "old.toml")[1] == []
    Image.new("RGB", (64, 64)).save(tmp_path / "p.png")
    studio = Studio(Workspace(tmp_path))
    act(studio, action="photo_show", name="p.png", mode="side")
    act(studio, action="recipe_save", path="photos_only.toml")
    again = Studio(Workspace(tmp_path))
    act(again, action="recipe_open", path="photos_only.toml")
    assert again.snapshot()["backdrop"]["photos"][0]["angle"] == 90.0 and again.modelling.steps == []


@pytest.mark.parametrize("table, line, expected", [
    ('name = "p.png"\nopacity = 2.0', 5, "photo 1: opacity: expected an opacity in [0, 1], got 2.0"),
    ('name = "p.png"\nmode = "top"', 5, "photo 1: mode: expected one of: front, side"),
    ('name = "p.png"\npoints = [[1, 2], [3, 4]]', 3, "points and on go together"),
    ('name = "p.png"\nzoom = 2', 5, "photo 1: 'zoom' unknown"),
    ('opacity = 0.5', 3, "photo 1: missing name"),
    ('name = "p.png"\non = [[0, 0], [5, 0]]\npoints = [[1, 2], [3, 4]]', 5, "view positions in head units"),
])
def test_a_bad_photograph_in_a_recipe_names_file_line_and_what_was_expected(tmp_path, table, line, expected):
    path = tmp_path / "r.toml"
    path.write_text(f'[[step]]\nbone = "mandible"\n[[photo]]\n{table}\n')
    with pytest.raises(FileFormatError) as caught:
        read_recipe(path)
    assert caught.value.line == line and expected in str(caught.value), str(caught.value)


def test_a_recipe_naming_a_photograph_no_longer_there_opens_nothing(tmp_path):
    (tmp_path / "gone.toml").write_text('[[step]]\nbone = "mandible"\nscale = 1.1\n[[photo]]\nname = "gone.png"\n')
    studio = Studio(Workspace(tmp_path))
    with pytest.raises(UserError, match="gone.png"):
        act(studio, action="recipe_open", path="gone.toml")
    assert studio.modelling.steps == [] and studio.backdrop.photos == {}


def test_a_recipe_step_the_head_cannot_take_names_the_recipe_and_leaves_the_head(tmp_path):
    (tmp_path / "bad.toml").write_text('[[step]]\nbone = "mandible"\nscale = 1.1\n[[step]]\nbone = "nose"\n')
    studio = Studio(Workspace(tmp_path))
    before = studio.head.positions.copy()
    with pytest.raises(UserError, match=r"bad.toml:4: step 2"):
        act(studio, action="recipe_open", path="bad.toml")
    assert studio.modelling.steps == [] and np.array_equal(studio.head.positions, before)
    assert math.isfinite(float(before.sum()))


def test_a_photograph_stays_where_it_was_laid_while_the_head_is_reshaped_and_hides_on_request(tmp_path):
    from PIL import Image

    Image.new("RGB", (300, 300)).save(tmp_path / "p.png")
    studio = Studio(Workspace(tmp_path))
    act(studio, action="photo_show", name="p.png")
    act(studio, action="photo_align", name="p.png", points=[[100.0, 120.0], [200.0, 118.0]])
    laid = studio.snapshot()["backdrop"]["photos"][0]
    act(studio, action="construct", step={"feature": "eyes", "shift": [0.0, 0.02, 0.0], "side": "both"})
    assert studio.snapshot()["backdrop"]["photos"][0] == laid          # the head moved, not the photograph
    _, eyes_now = landmarks(studio.modelling.head, studio.modelling.engine, 0.0)
    assert not np.allclose(eyes_now, laid["on"])
    act(studio, action="photo_hide", hidden=True)
    assert studio.snapshot()["backdrop"]["hidden"] is True
    act(studio, action="photo_show", name="p.png", opacity=0.8)      # choosing it again shows them
    state = studio.snapshot()["backdrop"]
    assert state["hidden"] is False and state["photos"][0]["opacity"] == 0.8
    act(studio, action="photo_show", name="p.png", angle=20.0)       # another view: to be aligned again
    assert "points" not in studio.snapshot()["backdrop"]["photos"][0]
