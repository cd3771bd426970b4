"""The engine on the default head: every action unit moves the face as FACS describes,
sides, symmetry, determinism, the rest pose, names and expressions."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.engine.actions import UnknownActionError
from faces_core.geometry import vertex_normals
from faces_base.errors import UserError

MOVES = 0.002   # head units (0.5 mm): "clearly moves"
STILL = 1e-6


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


class Face:
    """Displacements of one evaluation against the rest face, by landmark and group."""

    def __init__(self, engine: Engine, values: dict, **kw):
        self.head = engine.head
        self.rest = engine.head.positions.astype(np.float64)
        self.frame = engine.evaluate(values, **kw)
        self.pos = self.frame.positions.astype(np.float64)
        self.delta = self.pos - self.rest

    def d(self, landmark: str) -> np.ndarray:
        return self.delta[self.head.landmarks[landmark]]

    def group_mean(self, group: str) -> np.ndarray:
        return self.delta[self.head.groups[group]].mean(axis=0)

    def gap(self, upper: str, lower: str) -> float:
        lm = self.head.landmarks
        return float(np.linalg.norm(self.pos[lm[upper]] - self.pos[lm[lower]]))

    def rest_gap(self, upper: str, lower: str) -> float:
        lm = self.head.landmarks
        return float(np.linalg.norm(self.rest[lm[upper]] - self.rest[lm[lower]]))

    def lid_opening(self, side: str) -> float:
        return self.gap(f"upper_lid_mid_{side}", f"lower_lid_mid_{side}")

    def rest_lid_opening(self, side: str) -> float:
        return self.rest_gap(f"upper_lid_mid_{side}", f"lower_lid_mid_{side}")

    def mean_abs_x(self, group: str) -> float:
        idx = self.head.groups[group]
        return float(np.abs(self.pos[idx, 0]).mean() - np.abs(self.rest[idx, 0]).mean())

    def under_eye(self, side: str) -> np.ndarray:
        """Mean displacement of the skin between the lower lid and the cheek."""
        lm, p = self.head.landmarks, self.rest
        lid, cheek = p[lm[f"lower_lid_mid_{side}"]], p[lm[f"cheek_{side}"]]
        skin = self.head.groups["skin"]
        sel = skin[(p[skin, 1] < lid[1]) & (p[skin, 1] > cheek[1]) &
                   (np.abs(p[skin, 0] - lid[0]) < 0.04) & (p[skin, 2] > lid[2] - 0.1)]
        return self.delta[sel].mean(axis=0)

    def along_normal(self, landmark: str) -> float:
        idx = self.head.landmarks[landmark]
        normal = vertex_normals(self.head.positions, self.head.triangles)[idx]
        return float(self.delta[idx] @ normal)


def _mouth_gap(f: Face) -> float:
    return f.gap("upper_lip_inner", "lower_lip_inner")




# FACS descriptions as checks on one evaluation at intensity 1.0 (both sides).
EXPECT = {
    "AU0": lambda f: np.abs(f.delta).max() == 0.0,
    "AU1": lambda f: f.d("inner_brow_l")[1] > 0.01 and f.d("inner_brow_r")[1] > 0.01
    and f.d("inner_brow_l")[1] > f.d("outer_brow_l")[1],
    "AU2": lambda f: f.d("outer_brow_l")[1] > 0.005 and f.d("outer_brow_r")[1] > 0.005,
    "AU4": lambda f: f.group_mean("brow_l")[1] < -MOVES and f.group_mean("brow_l")[0] < -MOVES
    and f.group_mean("brow_r")[0] > MOVES,
    "AU5": lambda f: f.d("upper_lid_mid_l")[1] > 0.005 and f.lid_opening("l") > f.rest_lid_opening("l"),
    "AU6": lambda f: 0.5 * (f.under_eye("l")[1] + f.d("cheek_l")[1]) > MOVES
    and 0.5 * (f.under_eye("r")[1] + f.d("cheek_r")[1]) > MOVES and f.d("lower_lid_mid_l")[1] > MOVES,
    "AU7": lambda f: f.d("lower_lid_mid_l")[1] > 0.004 and f.d("upper_lid_mid_l")[1] < 0,
    "AU8": lambda f: f.d("mouth_corner_l")[0] < -0.005 and f.d("mouth_corner_r")[0] > 0.005,
    "AU9": lambda f: f.group_mean("nose_lower")[1] > MOVES,
    "AU10": lambda f: f.d("upper_lip_mid")[1] > 0.005,
    "AU11": lambda f: f.d("mouth_corner_l")[1] > 0.005 and f.d("mouth_corner_l")[0] > 0,
    "AU12": lambda f: f.d("mouth_corner_l")[1] > 0.01 and f.d("mouth_corner_l")[0] > 0.01
    and f.d("mouth_corner_r")[0] < -0.01,
    "AU13": lambda f: f.d("mouth_corner_l")[1] > 0.008 and f.d("mouth_corner_l")[1] > 2 * abs(f.d("mouth_corner_l")[0]),
    "AU14": lambda f: f.d("mouth_corner_l")[2] < -0.005 and f.d("mouth_corner_r")[2] < -0.005,
    "AU15": lambda f: f.d("mouth_corner_l")[1] < -0.008 and f.d("mouth_corner_r")[1] < -0.008,
    "AU16": lambda f: f.d("lower_lip_mid")[1] < -MOVES,
    "AU17": lambda f: f.d("chin")[1] > 0.005,
    "AU18": lambda f: f.d("mouth_corner_l")[0] < -0.005 and f.group_mean("lips")[2] > MOVES,
    "AU20": lambda f: f.d("mouth_corner_l")[0] > 0.008 and f.d("mouth_corner_r")[0] < -0.008,
    "AU22": lambda f: f.group_mean("lips")[2] > 0.0005 and f.d("mouth_corner_l")[0] < -0.005
    and _mouth_gap(f) > 0.003,
    "AU23": lambda f: f.d("mouth_corner_l")[0] < -0.008 and _mouth_gap(f) < 0.002,
    "AU24": lambda f: f.d("upper_lip_mid")[1] < -MOVES and f.d("lower_lip_mid")[1] > MOVES
    and _mouth_gap(f) < 0.002,
    "AU25": lambda f: _mouth_gap(f) > 0.01 and f.d("upper_lip_inner")[1] >= -STILL,
    "AU26": lambda f: f.d("chin")[1] < -0.04 and _mouth_gap(f) > 0.03,
    "AU27": lambda f: f.d("chin")[1] < -0.08,
    "AU28": lambda f: f.group_mean("lips")[2] < -0.004,
    "AU29": lambda f: f.d("chin")[2] > 0.02 and abs(f.d("chin")[1]) < STILL,
    "AU30": lambda f: f.d("chin")[0] > 0.02 and abs(f.d("chin")[1]) < STILL,      # unqualified: the left
    "AU34": lambda f: f.along_normal("cheek_l") > 0.01 and f.d("cheek_l")[0] > 0 and f.d("cheek_r")[0] < 0,
    "AU35": lambda f: f.along_normal("cheek_l") < -0.008 and f.d("cheek_l")[0] < 0,
    "AU38": lambda f: f.mean_abs_x("nose_lower") > 0.001,
    "AU39": lambda f: f.mean_abs_x("nose_lower") < -0.0005,
    "AU41": lambda f: f.d("upper_lid_mid_l")[1] < -0.005 and f.lid_opening("l") > 0.4 * f.rest_lid_opening("l"),
    "AU42": lambda f: 0.05 < f.lid_opening("l") / f.rest_lid_opening("l") < 0.6,
    "AU43": lambda f: f.lid_opening("l") < 0.002 and f.lid_opening("r") < 0.002,
    "AU44": lambda f: f.d("lower_lid_mid_l")[1] > 0.004 and f.d("upper_lid_mid_l")[1] < -0.004
    and f.lid_opening("l") > 0.25 * f.rest_lid_opening("l"),
    "AU45": lambda f: f.lid_opening("l") < 0.002 and f.lid_opening("r") < 0.002,
    "AU46": lambda f: f.lid_opening("l") < 0.002 and abs(f.lid_opening("r") - f.rest_lid_opening("r")) < 1e-6,
    "AU51": lambda f: f.d("nose_tip")[0] > 0.05,
    "AU52": lambda f: f.d("nose_tip")[0] < -0.05,
    "AU53": lambda f: f.d("nose_tip")[1] > 0.05,
    "AU54": lambda f: f.d("nose_tip")[1] < -0.05,
    "AU55": lambda f: f.d("forehead_top")[0] > 0.03 and f.d("chin")[0] < f.d("forehead_top")[0],
    "AU56": lambda f: f.d("forehead_top")[0] < -0.03,
    "AU57": lambda f: f.d("nose_tip")[2] > 0.03,
    "AU58": lambda f: f.d("nose_tip")[2] < -0.03,
    "AU61": lambda f: f.d("pupil_l")[0] > 0.005 and f.d("pupil_r")[0] > 0.005,
    "AU62": lambda f: f.d("pupil_l")[0] < -0.005 and f.d("pupil_r")[0] < -0.005,
    "AU63": lambda f: f.d("pupil_l")[1] > 0.005 and f.d("pupil_r")[1] > 0.005,
    "AU64": lambda f: f.d("pupil_l")[1] < -0.005 and f.d("pupil_r")[1] < -0.005,
    "AU65": lambda f: f.d("pupil_l")[0] > 0.004 and f.d("pupil_r")[0] < -0.004,
    "AU66": lambda f: f.d("pupil_l")[0] < -0.004 and f.d("pupil_r")[0] > 0.004,
    "AU68": lambda f: _pupil_size(f, "l", moved=True) > 1.2 * _pupil_size(f, "l", moved=False),
}


def _pupil_size(f: Face, side: str, moved: bool) -> float:
    head = f.head
    idx = head.groups[f"pupil_{side}"]
    centre = head.landmarks[f"pupil_{side}"]
    p = f.pos if moved else f.rest
    return float(np.linalg.norm(p[idx] - p[centre], axis=1).max())


def test_every_action_of_the_table_has_an_expectation(engine):
    assert set(EXPECT) == set(engine.codes)


@pytest.mark.parametrize("code", sorted(EXPECT, key=lambda c: int(c[2:])))
def test_action_moves_the_face_as_facs_describes(engine, code):
    face = Face(engine, {code: 1.0})
    assert EXPECT[code](face), f"{code} {engine.table.get(code).name}"


@pytest.mark.parametrize("code", [c for c in EXPECT if c not in ("AU0",)])
def test_half_intensity_moves_less_than_full(engine, code):
    half = Face(engine, {code: 0.5})
    full = Face(engine, {code: 1.0})
    assert 0.0 < np.abs(half.delta).max() <= np.abs(full.delta).max() + 1e-7


BILATERAL = ["AU1", "AU2", "AU4", "AU5", "AU6", "AU7", "AU9", "AU10", "AU11", "AU12", "AU13",
             "AU14", "AU15", "AU16", "AU17", "AU18", "AU20", "AU34", "AU35", "AU38", "AU39",
             "AU41", "AU42", "AU43", "AU44", "AU45", "AU46", "AU61", "AU62", "AU63", "AU64", "AU68"]


@pytest.mark.parametrize("code", BILATERAL)
def test_left_only_moves_only_the_left_side(engine, code):
    assert engine.table.get(code).bilateral
    face = Face(engine, {code + "L": 1.0})
    moved = np.linalg.norm(face.delta, axis=1) > STILL
    assert moved.any()
    assert face.rest[moved, 0].min() >= -0.0101  # the midline band excepted


ASYMMETRIC = ("AU30", "AU51", "AU52", "AU55", "AU56", "AU61", "AU62")   # one side by nature


@pytest.mark.parametrize("code", [c for c in EXPECT if c not in ASYMMETRIC])
def test_both_sides_are_mirror_symmetric(engine, code):
    mirror = engine.head.groups["mirror"]
    values = {code + "L": 1.0, code + "R": 1.0} if code == "AU46" else {code: 1.0}
    p = engine.evaluate(values).positions.astype(np.float64)
    assert np.abs(p[mirror] * (-1.0, 1.0, 1.0) - p).max() < 1e-5


def test_right_side_mirrors_the_left_side(engine):
    mirror = engine.head.groups["mirror"]
    left = engine.evaluate({"AU12L": 0.8, "AU2L": 0.6}).positions.astype(np.float64)
    right = engine.evaluate({"AU12R": 0.8, "AU2R": 0.6}).positions.astype(np.float64)
    assert np.abs(left[mirror] * (-1.0, 1.0, 1.0) - right).max() < 1e-5


def test_zero_intensities_give_the_rest_face_exactly(engine):
    rest = engine.head.positions.astype(np.float32)
    for values in ({}, {"AU12": 0.0, "happiness": 0.0}, {c: 0.0 for c in engine.codes}):
        frame = engine.evaluate(values)
        assert np.array_equal(frame.positions, rest)
        assert frame.positions.dtype == np.float32 and frame.normals.dtype == np.float32


def test_evaluation_is_deterministic(engine):
    values = {"AU12": 0.7, "AU26": 0.4, "AU1L": 0.3, "surprise": 0.5, "AU51": 0.2}
    a = engine.evaluate(values, gaze=(0.2, 0.1, 1.0), pupil=0.3)
    b = engine.evaluate(dict(reversed(list(values.items()))), gaze=(0.2, 0.1, 1.0), pupil=0.3)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.normals, b.normals)
    again = Engine(load_head()).evaluate(values, gaze=(0.2, 0.1, 1.0), pupil=0.3)
    assert np.array_equal(a.positions, again.positions)


def test_frames_do_not_share_memory(engine):
    a = engine.evaluate({"AU12": 1.0})
    keep = a.positions.copy()
    engine.evaluate({"AU15": 1.0})
    assert np.array_equal(a.positions, keep)


def test_normals_are_the_area_weighted_vertex_normals(engine):
    frame = engine.evaluate({"AU12": 1.0, "AU26": 0.5, "AU51": 0.3})
    expected = vertex_normals(frame.positions, engine.head.triangles)
    assert np.abs(frame.normals - expected).max() < 1e-4
    assert np.allclose(np.linalg.norm(frame.normals, axis=1), 1.0, atol=1e-5)


def test_live_input_is_clamped(engine):
    full = engine.evaluate({"AU12": 1.0}).positions
    assert np.array_equal(engine.evaluate({"AU12": 7.5}).positions, full)
    rest = engine.head.positions.astype(np.float32)
    assert np.array_equal(engine.evaluate({"AU12": -2.0}).positions, rest)
    with pytest.raises(UserError, match="finite"):
        engine.evaluate({"AU12": float("nan")})
    with pytest.raises(UserError, match="must be a number"):
        engine.evaluate({"AU12": "lots"})
    with pytest.raises(UserError, match="must be strings"):
        engine.evaluate({12: 1.0})
    with pytest.raises(UserError, match="pupil"):
        engine.evaluate({}, pupil=float("nan"))
    with pytest.raises(UserError, match="pupil"):
        engine.evaluate({}, pupil="wide")
    assert np.array_equal(engine.evaluate({}, pupil=5.0).positions, engine.evaluate({}, pupil=1.0).positions)


def test_unknown_names_list_the_nearest(engine):
    with pytest.raises(UnknownActionError) as err:
        engine.evaluate({"hapiness": 1.0})
    assert "happiness" in str(err.value)
    with pytest.raises(KeyError):
        engine.evaluate({"Lip_Corner_Pusher": 1.0})
    with pytest.raises(UnknownActionError, match="Lip-Corner-Puller"):
        engine.evaluate({"Lip_Corner_Pusher": 1.0})


def test_names_in_every_form_give_the_same_face(engine):
    base = engine.evaluate({"AU12": 0.6}).positions
    for name in ("Lip-Corner-Puller", "Lip_Corner_Puller", "au12"):
        assert np.array_equal(engine.evaluate({name: 0.6}).positions, base)
    both = engine.evaluate({"AU12L": 0.6, "AU12R": 0.6}).positions
    assert np.array_equal(both, base)


def test_expressions_expand_to_their_actions_and_add_to_explicit_ones(engine):
    happiness = engine.expressions.get("happiness").actions
    direct = engine.evaluate(dict(happiness)).positions
    assert np.array_equal(engine.evaluate({"happiness": 1.0}).positions, direct)
    scaled = {k: 0.5 * v for k, v in happiness.items()}
    assert np.allclose(engine.evaluate({"happiness": 0.5}).positions, engine.evaluate(scaled).positions, atol=1e-7)
    combined = engine.evaluate({"happiness": 1.0, "AU12": 1.0, "AU26": 0.5}).positions
    assert np.array_equal(combined, engine.evaluate({**happiness, "AU12": 1.0, "AU26": 0.5}).positions)
    assert engine.expand("wink") == {"AU46L": 1.0, "AU6L": 0.3, "AU12L": 0.2}


def test_a_committed_expression_is_usable_at_once():
    engine = Engine(load_head())
    engine.expressions.add("smirk", {"AU12L": 0.8, "AU14L": 0.3})
    assert "smirk" in engine.action_names()
    assert np.array_equal(engine.evaluate({"smirk": 1.0}).positions,
                          engine.evaluate({"AU12L": 0.8, "AU14L": 0.3}).positions)


EXPRESSION_READS = {
    "happiness": lambda f: f.d("mouth_corner_l")[1] > 0.01 and f.d("mouth_corner_l")[0] > 0.005,
    "sadness": lambda f: f.d("mouth_corner_l")[1] < -0.005 and f.d("inner_brow_l")[1] > 0.005
    and f.d("pupil_l")[1] < -0.002,
    "disgust": lambda f: f.d("upper_lip_mid")[1] > 0.005 and f.group_mean("brow_l")[1] < 0,
    "anger": lambda f: f.group_mean("brow_l")[1] < -MOVES and f.group_mean("brow_l")[0] < 0
    and _mouth_gap(f) < 0.002 and f.d("upper_lid_mid_l")[1] > 0.002,
    "surprise": lambda f: f.d("inner_brow_l")[1] > 0.01 and f.d("outer_brow_l")[1] > 0.005
    and f.d("chin")[1] < -0.03 and f.d("upper_lid_mid_l")[1] > 0.004,
    "fear": lambda f: f.d("inner_brow_l")[1] > 0.005 and f.d("mouth_corner_l")[0] > 0.005
    and f.d("upper_lid_mid_l")[1] > 0.004,
    "wink": lambda f: f.lid_opening("l") < 0.002 and f.lid_opening("r") > 0.9 * f.rest_lid_opening("r"),
}


@pytest.mark.parametrize("name", list(EXPRESSION_READS))
def test_generic_expressions_read_on_the_default_head(engine, name):
    assert EXPRESSION_READS[name](Face(engine, {name: 1.0})), name


def test_action_names_cover_codes_names_and_expressions(engine):
    names = engine.action_names()
    for name in ("AU12", "AU12L", "AU12R", "Lip-Corner-Puller", "happiness", "wink", "AU26"):
        assert name in names
    assert "AU26L" not in names


def test_a_head_without_muscles_is_refused():
    head = load_head()
    head.muscles = []
    with pytest.raises(UserError, match="rig"):
        Engine(head)


def test_a_head_missing_a_muscle_of_the_table_is_refused():
    head = load_head()
    head.muscles = [m for m in head.muscles if not m.name.startswith("zygomaticus_major")]
    with pytest.raises(UserError, match="zygomaticus_major") as err:
        Engine(head)
    assert "frontalis_medialis_l" in str(err.value)  # the head's muscles are listed


def test_one_sided_surface_drives_share_the_midline(engine):
    """A push centred on the midline (the lip funnel of AU18) is shared there, not doubled."""
    a = engine.codes.index("AU18")
    zones = [z for z in engine._zones if z.action == a]
    assert sorted(z.side for z in zones) == [0, 1]
    centre = engine.head.landmarks["upper_lip_inner"]
    total = np.zeros(3)
    for zone in zones:
        hit = np.flatnonzero(zone.indices == centre)
        assert len(hit) == 1
        total += zone.offsets[hit[0]]
    depth = engine.table.get("AU18").push.depth
    normal = engine._rest_normals[centre].astype(np.float64)
    assert np.allclose(total, depth * normal, atol=1e-9)


@pytest.mark.parametrize("name", ["happiness", "sadness", "disgust", "anger", "surprise", "fear"])
def test_generic_expressions_are_mirror_symmetric(engine, name):
    mirror = engine.head.groups["mirror"]
    p = engine.evaluate({name: 1.0}, gaze=(0.0, 0.1, 1.5)).positions.astype(np.float64)
    assert np.abs(p[mirror] * (-1.0, 1.0, 1.0) - p).max() < 1e-5
