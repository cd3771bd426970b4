"""The default head: what it carries, its symmetry, its mesh and its shape."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core.head.default import build_default_head
from faces_core.geometry import vertex_normals
from faces_core.head.head import MATERIALS

LANDMARKS = [f"{n}_{s}" for n in ("inner_brow", "outer_brow", "upper_lid_mid", "lower_lid_mid",
                                  "eye_inner", "eye_outer", "pupil", "mouth_corner", "cheek",
                                  "jaw_angle") for s in "lr"] + [
    "nose_tip", "upper_lip_mid", "lower_lip_mid", "upper_lip_inner", "lower_lip_inner", "chin",
    "forehead_mid", "forehead_top"]
GROUPS = ["skin", "eyeball_l", "eyeball_r", "iris_l", "iris_r", "pupil_l", "pupil_r", "sclera_l",
          "sclera_r", "lid_upper_l", "lid_upper_r", "lid_lower_l", "lid_lower_r", "brow_l", "brow_r",
          "lips", "lip_upper", "lip_lower", "nose_lower", "mandible", "neck_upper", "neck_lower",
          "bone.frontal_l", "bone.frontal_r", "bone.nasal", "bone.zygomatic_l", "bone.zygomatic_r",
          "bone.mandible", "skull.upper", "skull.middle", "skull.lower", "face.upper", "face.middle",
          "face.lower", "ear_l", "ear_r"]


@pytest.fixture(scope="module")
def head():
    return build_default_head()


def test_carries_every_named_group_landmark_and_anchor(head):
    for name in GROUPS:
        assert len(head.group(name)) > 0, name
    for name in LANDMARKS:
        assert 0 <= head.landmarks[name] < head.vertex_count, name
    for name in ("eye_center_l", "eye_center_r", "jaw_pivot_l", "jaw_pivot_r", "neck_pivot",
                 "lid_close_l", "lid_close_r"):
        assert head.anchors[name].shape == (3,), name
    assert head.muscles == []
    assert head.elasticity == 1.0


def test_sizes(head):
    assert len(head.group("skin")) >= 1500
    assert 2000 <= head.vertex_count <= 4500


def test_fresh_copy_each_call(head):
    other = build_default_head()
    other.positions[0] += 1.0
    other.groups["skin"][0] = -1
    again = build_default_head()
    assert np.array_equal(again.positions, head.positions)
    assert again.groups["skin"][0] == head.groups["skin"][0]


def test_exact_mirror_symmetry(head):
    m = head.group("mirror")
    p = head.positions
    assert m.dtype == np.int32 and len(m) == head.vertex_count
    assert np.array_equal(m[m], np.arange(head.vertex_count))
    assert np.array_equal(p[m, 0], -p[:, 0])
    assert np.array_equal(p[m, 1:], p[:, 1:])
    assert np.array_equal(head.vertex_material[m], head.vertex_material)
    for side, other in (("_l", "_r"), ("_r", "_l")):
        for name in [g for g in head.groups if g.endswith(side)]:
            mirrored = np.sort(m[head.groups[name]])
            assert np.array_equal(mirrored, np.sort(head.groups[name[:-2] + other])), name
        for name in [k for k in head.landmarks if k.endswith(side)]:
            assert m[head.landmarks[name]] == head.landmarks[name[:-2] + other], name
    for name in ("lid_upper", "lid_lower"):
        assert np.array_equal(head.weights[name + "_l"][m], head.weights[name + "_r"])
    # Midline landmarks lie on the midline.
    for name in ("nose_tip", "chin", "upper_lip_mid", "lower_lip_mid", "forehead_mid"):
        assert p[head.landmarks[name], 0] == 0.0


def test_left_is_plus_x(head):
    p = head.positions
    assert p[head.landmarks["pupil_l"], 0] > 0 > p[head.landmarks["pupil_r"], 0]
    assert head.anchors["eye_center_l"][0] > 0


def test_inside_the_unit_box(head):
    assert np.all(np.abs(head.positions) <= 0.5)
    assert np.all(np.abs(head.skull_positions) <= 0.5)
    for name, point in head.anchors.items():
        if not name.startswith("lid_close"):  # angles, not points
            assert np.all(np.abs(point) <= 0.5), name


def test_mesh_sanity(head):
    p = head.positions.astype(np.float64)
    t = head.triangles
    assert t.min() >= 0 and t.max() < head.vertex_count
    area = 0.5 * np.linalg.norm(np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1)
    assert area.min() > 1e-9
    assert len(np.unique(np.sort(t, axis=1), axis=0)) == len(t)  # no duplicated triangles
    used = np.zeros(head.vertex_count, dtype=bool)
    used[t.ravel()] = True
    assert used.all()


def test_skin_faces_outwards(head):
    n = vertex_normals(head.positions, head.triangles)
    for name in ("nose_tip", "forehead_mid", "chin", "upper_lip_mid", "lower_lip_mid"):
        assert n[head.landmarks[name], 2] > 0.6, name
    for side, sign in (("l", 1), ("r", -1)):
        assert n[head.landmarks[f"cheek_{side}"], 2] > 0.5
        assert sign * n[head.landmarks[f"jaw_angle_{side}"], 0] > 0.5
    # Every skin edge is shared by at most two triangles, in opposite directions:
    # the winding is consistent.
    skin = np.zeros(head.vertex_count, dtype=bool)
    skin[head.group("skin")] = True
    tri = head.triangles[skin[head.triangles].all(axis=1)]
    directed = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    keys = directed[:, 0].astype(np.int64) * head.vertex_count + directed[:, 1]
    assert len(np.unique(keys)) == len(keys)


def test_every_vertex_has_a_material(head):
    vm = head.vertex_material
    assert vm is not None and len(vm) == head.vertex_count
    assert vm.min() >= 0 and vm.max() < len(MATERIALS)
    for part, material in (("pupil_l", "pupil"), ("iris_r", "iris"), ("sclera_l", "sclera"),
                           ("brow_l", "hair"), ("mouth", "mouth"), ("teeth_upper", "teeth")):
        assert np.all(vm[head.group(part)] == MATERIALS.index(material)), part
    assert np.all(vm[head.group("lips")] == MATERIALS.index("lip"))


def test_lip_line_is_split(head):
    p = head.positions
    up, low = head.landmarks["upper_lip_inner"], head.landmarks["lower_lip_inner"]
    assert up != low and np.array_equal(p[up], p[low])
    assert not np.any(np.isin(head.triangles, [up]).any(axis=1) & np.isin(head.triangles, [low]).any(axis=1))
    mandible = set(head.group("mandible").tolist())
    assert low in mandible and up not in mandible
    assert head.landmarks["chin"] in mandible and head.landmarks["lower_lip_mid"] in mandible
    assert head.landmarks["nose_tip"] not in mandible


def test_regions_partition_the_skin(head):
    skin = set(head.group("skin").tolist()) - set(head.group("brow_l").tolist()) - set(head.group("brow_r").tolist())
    parts = [set(head.group(f"skull.{r}").tolist()) for r in ("upper", "middle", "lower")]
    assert set().union(*parts) == skin
    assert sum(len(s) for s in parts) == len(skin)
    assert head.landmarks["forehead_mid"] in head.group("face.upper")
    assert head.landmarks["nose_tip"] in head.group("face.middle")
    assert head.landmarks["chin"] in head.group("face.lower")
    assert head.landmarks["nose_tip"] in head.group("nose_lower")


def test_neck_rows(head):
    p = head.positions
    lower, upper = head.group("neck_lower"), head.group("neck_upper")
    assert np.ptp(p[lower, 1]) < 0.02 and np.ptp(p[upper, 1]) < 0.03
    assert p[lower, 1].max() < p[upper, 1].min()
    assert p[lower, 1].min() == p[:, 1].min()


def test_face_proportions(head):
    p, lm = head.positions, head.landmarks
    y = {k: p[v, 1] for k, v in lm.items()}
    assert y["forehead_top"] > y["forehead_mid"] > y["inner_brow_l"] > y["pupil_l"] > y["nose_tip"] \
        > y["upper_lip_mid"] > y["upper_lip_inner"] > y["lower_lip_mid"] > y["chin"]
    assert p[lm["nose_tip"], 2] == p[head.group("skin"), 2].max()
    assert p[lm["eye_outer_l"], 0] > p[lm["pupil_l"], 0] > p[lm["eye_inner_l"], 0] > 0
    assert p[lm["upper_lid_mid_l"], 1] > p[lm["pupil_l"], 1] > p[lm["lower_lid_mid_l"], 1]


def test_eyebrows_stand_above_the_skin(head):
    from faces_core.head.generator.features import project_to_skin
    skin_only = np.setdiff1d(head.group("skin"), np.concatenate([head.group("brow_l"), head.group("brow_r")]))
    keep = np.isin(head.triangles, skin_only).all(axis=1)
    brow = head.positions[head.group("brow_l")].astype(np.float64)
    under, _ = project_to_skin(brow[:, :2], head.positions.astype(np.float64), head.triangles[keep])
    assert np.all(brow[:, 2] > under[:, 2])


def test_skull_lies_under_the_skin(head):
    s = head.skull_positions
    assert head.skull_triangles.max() < len(s)
    for name in ("nose_tip", "forehead_mid", "chin", "cheek_l"):
        q = head.positions[head.landmarks[name]]
        near = s[np.linalg.norm(s[:, :2] - q[:2], axis=1) < 0.02]
        front = near[near[:, 2] > 0]
        assert len(front) and front[:, 2].max() < q[2], name
    # The skull keeps clear of the eyeballs.
    for side in "lr":
        c = head.anchors[f"eye_center_{side}"]
        r = np.linalg.norm(head.positions[head.group(f"eyeball_{side}")] - c, axis=1).max()
        assert np.linalg.norm(s - c, axis=1).min() > r


def test_ears_stand_out_from_the_sides(head):
    from faces_core.head.generator.features import project_to_skin
    skin = head.group("skin")
    keep = np.isin(head.triangles, skin).all(axis=1)
    for side, sign in (("l", 1.0), ("r", -1.0)):
        ear = head.positions[head.group(f"ear_{side}")].astype(np.float64)
        assert np.all(sign * ear[:, 0] > 0.2)
        assert ear[:, 1].min() < head.positions[head.landmarks["nose_tip"], 1] + 0.05
        assert ear[:, 1].max() > head.positions[head.landmarks[f"pupil_{side}"], 1]
    # Everything but the bowl by the ear canal (the ear's first vertex) stands off the skin.
    ear = head.positions[head.group("ear_l")].astype(np.float64)
    under, _ = project_to_skin(ear[:, 1:], head.positions.astype(np.float64), head.triangles[keep], axis=0)
    assert ear[0, 0] < under[0, 0]
    assert np.all(ear[1:, 0] > under[1:, 0])
