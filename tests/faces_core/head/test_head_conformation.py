"""Conformation: bone changes move skull, skin and muscles together; face changes move the
skin only; paired bones act in mirror; every change can be undone."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core.construct.conformation import Conformer
from faces_core.head.default import build_default_head
from faces_core.head.head import Muscle
from faces_base.errors import UserError


@pytest.fixture(scope="module")
def base():
    h = build_default_head()
    cheek = h.positions[h.landmarks["cheek_l"]].astype(np.float64)
    chin = h.positions[h.landmarks["chin"]].astype(np.float64)
    h.muscles = [
        Muscle("zygomaticus_major_l", "linear", cheek - [0, 0, 0.02], cheek + [0, -0.01, 0.0]),
        Muscle("mentalis", "linear", chin - [0, 0, 0.02], chin),
    ]
    return h


@pytest.fixture
def conformer(base):
    return Conformer(base)


def test_skull_proportions_scale_everything(conformer, base):
    conformer.skull_proportions((1.0, 1.1, 0.9))
    h = conformer.head
    s = np.array([1.0, 1.1, 0.9], dtype=np.float32)
    assert np.allclose(h.positions[h.group("skin")], base.positions[base.group("skin")] * s, atol=1e-6)
    assert np.allclose(h.skull_positions, base.skull_positions * s, atol=1e-6)
    assert np.allclose(h.muscles[0].origin, base.muscles[0].origin * s)
    assert np.allclose(h.muscles[0].insertion, base.muscles[0].insertion * s)
    assert np.allclose(h.anchors["jaw_pivot_l"], base.anchors["jaw_pivot_l"] * s)
    assert np.array_equal(h.anchors["lid_close_l"], base.anchors["lid_close_l"])


def test_eyes_stay_spheres_about_their_moved_centres(conformer):
    conformer.skull_proportions((1.0, 1.2, 1.0))
    conformer.skull_region("middle", "y", 0.5, 0.6)
    h = conformer.head
    for side in "lr":
        c = h.anchors[f"eye_center_{side}"]
        r = np.linalg.norm(h.positions[h.group(f"eyeball_{side}")] - c, axis=1)
        assert np.ptp(r) < 1e-5


def test_undo_restores_exactly(conformer, base):
    conformer.bone("zygomatic", shift=(0.01, 0.0, 0.0))
    conformer.skull_region("upper", "y", 0.5, 0.7)
    assert conformer.undo_depth == 2
    assert conformer.undo() and conformer.undo()
    assert not conformer.undo()
    h = conformer.head
    assert np.array_equal(h.positions, base.positions)
    assert np.array_equal(h.skull_positions, base.skull_positions)
    assert np.array_equal(h.muscles[0].origin, base.muscles[0].origin)


def test_region_bar_stretches_one_side_and_compresses_the_other(conformer, base):
    conformer.skull_region("middle", "y", 0.5, 0.6)
    h = conformer.head
    eyes = np.concatenate([base.group(f"{part}_{side}") for part in ("eyeball", "lid_upper", "lid_lower")
                           for side in "lr"])
    rest = np.setdiff1d(np.arange(base.vertex_count), eyes)   # eyes move rigidly
    y0, y1 = base.positions[rest, 1], h.positions[rest, 1]
    mid = base.positions[base.group("skull.middle"), 1]
    lo, hi = mid.min(), mid.max()
    bar = lo + 0.5 * (hi - lo)
    outside = (y0 <= lo) | (y0 >= hi)
    assert np.array_equal(y1[outside], y0[outside])
    below = (y0 > lo) & (y0 < bar)
    above = (y0 > bar) & (y0 < hi)
    assert np.allclose(y1[below] - lo, (y0[below] - lo) * 1.2, atol=1e-6)   # stretched
    assert np.allclose(hi - y1[above], (hi - y0[above]) * 0.8, atol=1e-6)   # compressed
    order = np.argsort(y0)
    assert np.all(np.diff(y1[order]) >= -1e-6)   # heights keep their order: nothing folds


def test_bone_change_moves_skull_skin_and_muscle_ends_together(conformer, base):
    conformer.bone("mandible", shift=(0.0, -0.01, 0.0))
    h = conformer.head
    chin = h.landmarks["chin"]
    assert h.positions[chin, 1] == pytest.approx(base.positions[chin, 1] - 0.01, abs=1e-6)
    assert h.muscles[1].origin[1] == pytest.approx(base.muscles[1].origin[1] - 0.01, abs=1e-3)
    assert h.muscles[1].insertion[1] == pytest.approx(base.muscles[1].insertion[1] - 0.01, abs=1e-6)
    moved_skull = np.abs(h.skull_positions[:, 1] - base.skull_positions[:, 1]) > 1e-4
    assert moved_skull.any()
    forehead = h.landmarks["forehead_top"]
    assert np.array_equal(h.positions[forehead], base.positions[forehead])


def test_paired_bones_act_in_mirror(conformer, base):
    conformer.bone("zygomatic", shift=(0.01, 0.0, 0.0), side="both")
    h = conformer.head
    left, r = h.landmarks["cheek_l"], h.landmarks["cheek_r"]
    assert h.positions[left, 0] - base.positions[left, 0] == pytest.approx(0.01, abs=1e-6)
    assert h.positions[r, 0] - base.positions[r, 0] == pytest.approx(-0.01, abs=1e-6)
    m = h.group("mirror")
    assert np.allclose(h.positions[m, 0], -h.positions[:, 0], atol=1e-6)
    assert np.allclose(h.positions[m, 1:], h.positions[:, 1:], atol=1e-6)


def test_rotating_both_about_depth_turns_them_opposite_ways(conformer, base):
    conformer.bone("frontal", rotate=(0.0, 0.0, 10.0), side="both")
    h = conformer.head
    m = h.group("mirror")
    assert np.allclose(h.positions[m, 0], -h.positions[:, 0], atol=1e-6)
    outer = h.group("bone.frontal_l")[np.argmax(base.positions[h.group("bone.frontal_l"), 0])]
    # The left forehead turns anticlockwise seen from the front (its outer edge rises), the
    # right one clockwise: its outer edge rises too.
    assert h.positions[outer, 1] > base.positions[outer, 1]
    assert h.positions[m[outer], 1] > base.positions[m[outer], 1]


def test_one_side_only(conformer, base):
    conformer.bone("zygomatic", shift=(0.01, 0.0, 0.0), side="l")
    h = conformer.head
    assert np.array_equal(h.positions[h.landmarks["cheek_r"]], base.positions[base.landmarks["cheek_r"]])
    assert h.positions[h.landmarks["cheek_l"], 0] > base.positions[base.landmarks["cheek_l"], 0]


def test_face_changes_leave_the_skull_and_muscle_origins(conformer, base):
    conformer.face_proportions(1.3)
    conformer.face_region("lower", "y", 0.5, 0.4)
    conformer.feature("lower_nose", scale=1.2)
    h = conformer.head
    assert np.array_equal(h.skull_positions, base.skull_positions)
    assert np.array_equal(h.muscles[0].origin, base.muscles[0].origin)
    assert not np.array_equal(h.muscles[0].insertion, base.muscles[0].insertion)
    tip = h.landmarks["nose_tip"]
    assert h.positions[tip, 2] != base.positions[tip, 2]


def test_face_proportions_scale_the_tissue_thickness(conformer, base):
    conformer.face_proportions(1.5)
    h = conformer.head
    tip = h.landmarks["forehead_mid"]
    skull = base.skull_positions.astype(np.float64)
    p0 = base.positions[tip].astype(np.float64)
    near = skull[np.argmin(np.linalg.norm(skull - p0, axis=1))]
    assert np.linalg.norm(h.positions[tip] - near) == pytest.approx(1.5 * np.linalg.norm(p0 - near), rel=1e-4)


def test_eyes_scale_about_their_centres(conformer, base):
    conformer.feature("eyes", scale=1.1, side="l")
    h = conformer.head
    c = h.anchors["eye_center_l"]
    assert np.array_equal(c, base.anchors["eye_center_l"])
    r0 = np.linalg.norm(base.positions[base.group("eyeball_l")] - c, axis=1)
    r1 = np.linalg.norm(h.positions[h.group("eyeball_l")] - c, axis=1)
    assert np.allclose(r1, 1.1 * r0, rtol=1e-5)
    assert np.array_equal(h.positions[h.group("eyeball_r")], base.positions[base.group("eyeball_r")])
    with pytest.raises(UserError):
        conformer.feature("eyes", scale=(1.0, 1.2, 1.0))


@pytest.mark.parametrize("call", [
    lambda c: c.bone("femur", shift=(0, 0, 0)),
    lambda c: c.bone("nasal", side="middle"),
    lambda c: c.skull_region("top", "y", 0.5, 0.6),
    lambda c: c.skull_region("upper", "w", 0.5, 0.6),
    lambda c: c.skull_region("upper", "y", 0.5, 1.2),
    lambda c: c.skull_proportions(0.0),
    lambda c: c.bone("nasal", scale=(1, 2)),
    lambda c: c.feature("ears", scale=2.0),
])
def test_bad_requests_are_user_errors(conformer, call):
    with pytest.raises(UserError):
        call(conformer)
    assert conformer.undo_depth == 0


def write_recipe(tmp_path, text):
    path = tmp_path / "recipe.toml"
    path.write_text(text)
    return path


def test_recipe_applies_its_steps_in_order(tmp_path, base):
    from faces_core.construct.conformation import apply_recipe, read_recipe
    path = write_recipe(tmp_path, '[[step]]\nskull_proportions = [1.0, 1.1, 1.0]\n\n'
                                  '[[step]]\nbone = "zygomatic"\nshift = [0.01, 0.0, 0.0]\nside = "l"\n')
    c = Conformer(base)
    apply_recipe(c, read_recipe(path), path)
    assert c.undo_depth == 2
    by_hand = Conformer(base)
    by_hand.skull_proportions((1.0, 1.1, 1.0))
    by_hand.bone("zygomatic", shift=(0.01, 0.0, 0.0), side="l")
    assert np.array_equal(c.head.positions, by_hand.head.positions)


@pytest.mark.parametrize("text,line,words", [
    ('[[step]]\nbone = "femur"\n', 1, "unknown bone"),
    ('[[step]]\nskull_proportions = 1.1\n\n[[step]]\nbone = "nasal"\nface_proportions = 2\n', 4, "exactly one"),
    ('[[step]]\nbone = "nasal"\nwobble = 2\n', 1, "does not take wobble"),
    ('[[step]]\nskull_region = "middle"\naxis = "y"\n', 1, "needs at, to"),
    ('[[step]\n', 1, "not valid TOML"),
])
def test_bad_recipes_name_file_and_line(tmp_path, base, text, line, words):
    from faces_core.construct.conformation import apply_recipe, read_recipe
    from faces_base.errors import FileFormatError
    path = write_recipe(tmp_path, text)
    with pytest.raises(FileFormatError) as err:
        apply_recipe(Conformer(base), read_recipe(path), path)
    assert err.value.line == line and words in err.value.message


def test_conform_command(tmp_path):
    from faces_core.head.files import read_head
    from rig.cli import main
    recipe = write_recipe(tmp_path, '[[step]]\nfeature = "eyes"\nscale = 1.1\n')
    out = tmp_path / "big_eyes.head"
    assert main(["head", "conform", "default", str(out), "--recipe", str(recipe)]) == 0
    head, before = read_head(out), build_default_head()
    c = head.anchors["eye_center_l"]
    r = np.linalg.norm(head.positions[head.group("eyeball_l")] - c, axis=1)
    r0 = np.linalg.norm(before.positions[before.group("eyeball_l")] - c, axis=1)
    assert np.allclose(r, 1.1 * r0, rtol=1e-5)


def test_eyelids_scale_about_the_eye_centre_and_the_eyeball_stays(conformer, base):
    conformer.feature("eyelids", scale=1.06, side="l")
    h = conformer.head
    c = base.anchors["eye_center_l"]
    for lid in ("lid_upper_l", "lid_lower_l"):
        r0 = np.linalg.norm(base.positions[base.group(lid)] - c, axis=1)
        r1 = np.linalg.norm(h.positions[h.group(lid)] - c, axis=1)
        assert np.allclose(r1, 1.06 * r0, rtol=1e-4)       # still on spheres about the centre
    for same in ("eyeball_l", "eyeball_r", "lid_upper_r", "lid_lower_r"):
        assert np.array_equal(h.positions[h.group(same)], base.positions[base.group(same)])
    assert np.array_equal(h.anchors["eye_center_l"], c)
    skin_near = np.linalg.norm(base.positions - c, axis=1) < 0.06
    skin = base.material_mask("skin") & skin_near
    assert np.abs(h.positions[skin] - base.positions[skin]).max() > 1e-4   # the skin round them follows
    conformer.undo()
    assert np.array_equal(conformer.head.positions, base.positions)


def test_eyelids_never_go_into_the_eyeball(conformer, base):
    with pytest.raises(UserError, match="inside the eyeball"):
        conformer.feature("eyelids", scale=0.8, side="both")
    assert np.array_equal(conformer.head.positions, base.positions) and conformer.undo_depth == 0
    with pytest.raises(UserError, match="one number"):
        conformer.feature("eyelids", scale=(1.0, 1.1, 1.0))


def test_global_changes_can_be_kept_or_ignored(conformer, base):
    conformer.face_proportions((1.0, 1.2, 1.0), keep=False)
    assert conformer.pending and not np.array_equal(conformer.head.positions, base.positions)
    conformer.ignore()
    assert not conformer.pending and np.array_equal(conformer.head.positions, base.positions)
    assert conformer.undo_depth == 0
    conformer.skull_proportions(1.05, keep=False)
    conformer.keep()
    assert not conformer.pending and conformer.undo_depth == 1
    with pytest.raises(UserError, match="no global change"):
        conformer.ignore()
    conformer.face_proportions(1.1, keep=False)
    conformer.feature("lower_nose", scale=1.1)        # another change keeps the one on trial
    assert conformer.undo_depth == 3 and not conformer.pending


def test_recipes_take_eyelids_and_keep(tmp_path, base):
    from faces_core.construct.conformation import apply_recipe, read_recipe

    path = tmp_path / "r.toml"
    path.write_text('[[step]]\nface_proportions = [1.0, 1.1, 1.0]\nkeep = false\n\n'
                    '[[step]]\nfeature = "eyelids"\nscale = 1.05\nside = "r"\n\n'
                    '[[step]]\nskull_proportions = 1.02\nkeep = true\n')
    c = Conformer(base)
    apply_recipe(c, read_recipe(path), path)
    d = Conformer(base)
    d.feature("eyelids", scale=1.05, side="r")
    d.skull_proportions(1.02)
    assert np.array_equal(c.head.positions, d.head.positions) and c.undo_depth == 2
    path.write_text('[[step]]\nface_proportions = 1.1\nkeep = "maybe"\n')
    with pytest.raises(UserError, match=r"r.toml:1: step 1: keep must be true or false"):
        apply_recipe(Conformer(base), read_recipe(path), path)
