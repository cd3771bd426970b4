"""Rigging the default head: muscles in place, each pulling its landmarks the FACS way."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from faces_core import load_head
from faces_core.engine.muscles import contract, prepare_head_muscles
from faces_core.head.rigging import (REQUIRED_LANDMARKS, face_units, read_muscle_data, rig_head)
from rig.benchmarks.muscle_reference import reference_apply
from faces_base.errors import FileFormatError, UserError

PAIRED = ["frontalis_medialis", "frontalis_lateralis", "corrugator", "depressor_supercilii",
          "orbicularis_oculi_orbital", "orbicularis_oculi_palpebral", "levator_labii_alaeque",
          "levator_labii", "zygomaticus_minor", "zygomaticus_major", "levator_anguli_oris",
          "buccinator", "risorius", "depressor_anguli_oris", "depressor_labii", "mentalis",
          "incisivus", "nasalis"]
SINGLE = ["procerus", "orbicularis_oris"]


@pytest.fixture(scope="module")
def head():
    return load_head()


@pytest.fixture(scope="module")
def prepared(head):
    return {pm.name: pm for pm in prepare_head_muscles(head)}


def pull(head, prepared, *names: str, tension: float = 1.0) -> np.ndarray:
    """Displacement (N, 3) of contracting the named muscles in the head's order."""
    pos = head.positions.astype(np.float64).copy()
    for pm in prepared.values():
        if pm.name in names:
            contract(pos, pm, tension, head.elasticity)
    return pos - head.positions


def moved(head, prepared, muscle: str, landmark: str) -> np.ndarray:
    """Displacement of one landmark, in eye spans."""
    return pull(head, prepared, muscle)[head.landmarks[landmark]] / face_units(head).span


def test_every_contract_muscle_exists_in_order(head):
    names = [m.name for m in head.muscles]
    expected = []
    for name in read_muscle_data().specs:
        n = name["name"]
        expected += [f"{n}_l", f"{n}_r"] if name.get("sides") else [n]
    assert names == expected
    for n in PAIRED:
        assert f"{n}_l" in names and f"{n}_r" in names, n
    for n in SINGLE:
        assert n in names
    sphincters = {m.name for m in head.muscles if m.kind == "sphincter"}
    assert {"orbicularis_oris", "orbicularis_oculi_orbital_l", "orbicularis_oculi_palpebral_r"} <= sphincters
    assert head.muscles[0].name.startswith("frontalis")


def test_muscles_run_from_inside_the_skin(head):
    """Linear and sheet origins lie behind their insertions (on the skull side)."""
    for m in head.muscles:
        if m.kind != "sphincter":
            assert m.origin[2] < m.insertion[2] + 1e-9, m.name
            assert np.linalg.norm(m.insertion - m.origin) > 0.01, m.name


@pytest.mark.parametrize("muscle,landmark,check", [
    ("zygomaticus_major_l", "mouth_corner_l", lambda d: d[1] > 0.05 and d[0] > 0.03),
    ("frontalis_medialis_l", "inner_brow_l", lambda d: d[1] > 0.05),
    ("frontalis_lateralis_l", "outer_brow_l", lambda d: d[1] > 0.03),
    ("corrugator_l", "inner_brow_l", lambda d: d[1] < -0.005 and d[0] < -0.005),
    ("depressor_supercilii_l", "inner_brow_l", lambda d: d[1] < -0.02),
    ("procerus", "inner_brow_l", lambda d: d[1] < 0),
    ("depressor_anguli_oris_l", "mouth_corner_l", lambda d: d[1] < -0.03),
    ("risorius_l", "mouth_corner_l", lambda d: d[0] > 0.03 and abs(d[1]) < 0.02),
    ("levator_anguli_oris_l", "mouth_corner_l", lambda d: d[1] > 0.03),
    ("levator_labii_l", "upper_lip_mid", lambda d: d[1] > 0.02),
    ("zygomaticus_minor_l", "mouth_corner_l", lambda d: d[1] > 0.03),
    ("depressor_labii_l", "lower_lip_mid", lambda d: d[1] < -0.005),
    ("mentalis_l", "chin", lambda d: d[1] > 0.02),
    ("incisivus_l", "mouth_corner_l", lambda d: d[0] < -0.01),
    ("buccinator_l", "mouth_corner_l", lambda d: d[2] < -0.01),
    ("orbicularis_oculi_palpebral_l", "lower_lid_mid_l", lambda d: d[1] > 0.005),
    ("orbicularis_oculi_palpebral_l", "upper_lid_mid_l", lambda d: d[1] < -0.005),
])
def test_contraction_moves_its_landmark_the_facs_way(head, prepared, muscle, landmark, check):
    d = moved(head, prepared, muscle, landmark)
    assert check(d), f"{muscle} moved {landmark} by {d} eye spans"


def test_orbicularis_oris_draws_the_lips_to_the_mouth_centre(head, prepared):
    d = pull(head, prepared, "orbicularis_oris")
    lm = head.landmarks
    centre = 0.5 * (head.positions[lm["upper_lip_inner"]] + head.positions[lm["lower_lip_inner"]])
    for name in ("mouth_corner_l", "mouth_corner_r", "upper_lip_mid", "lower_lip_mid"):
        p = head.positions[lm[name]]
        before = np.linalg.norm((p - centre)[:2])
        after = np.linalg.norm((p + d[lm[name]] - centre)[:2])
        assert after < before - 1e-4, name


def test_orbicularis_oculi_orbital_raises_the_cheek_and_lowers_the_brow(head, prepared):
    d = pull(head, prepared, "orbicularis_oculi_orbital_l")
    lm = head.landmarks
    assert d[lm["cheek_l"], 1] > 0
    assert d[lm["inner_brow_l"], 1] <= 0 and d[lm["outer_brow_l"], 1] <= 0
    assert np.abs(d[head.group("eyeball_l")]).max() == 0


def test_left_muscles_leave_the_right_side_alone(head, prepared):
    """Brow and eye muscles stop at the midline; the lips are one band, so a one-sided
    mouth muscle may drag them a little past it, but never into the right cheek."""
    x = head.positions[:, 0]
    span = face_units(head).span
    for pm in prepared.values():
        if pm.muscle.side == "l":
            d = pull(head, prepared, pm.name)
            upper_face = pm.muscle.group in ("domain.forehead", "domain.eye", "domain.lids")
            right = x < (-1e-6 if upper_face else -0.45 * span)
            assert np.abs(d[right]).max() < 1e-7, pm.name


def test_mirrored_muscles_give_mirrored_displacements(head, prepared):
    mirror = head.groups["mirror"]
    assert len(mirror) == head.vertex_count
    for pm in prepared.values():
        if pm.muscle.side != "l":
            continue
        left = pull(head, prepared, pm.name)
        right = pull(head, prepared, pm.name[:-2] + "_r")
        flipped = left[mirror] * np.array([-1.0, 1.0, 1.0])
        assert np.abs(right - flipped).max() < 1e-5, pm.name
        assert np.abs(left).max() > 1e-3, f"{pm.name} moves nothing"


def test_no_seams_where_a_muscle_domain_ends(head, prepared):
    """Across mesh edges leaving a muscle's domain the displacement is ~0 (the lip line aside)."""
    t = head.triangles
    edges = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1), axis=0)
    upper = np.zeros(head.vertex_count, bool)
    upper[head.group("lip_upper")] = True
    lower = np.zeros(head.vertex_count, bool)
    lower[head.group("lip_lower")] = True
    lip_line = (upper[edges[:, 0]] & lower[edges[:, 1]]) | (lower[edges[:, 0]] & upper[edges[:, 1]])
    for pm in prepared.values():
        inside = np.zeros(head.vertex_count, bool)
        inside[head.group(pm.muscle.group)] = True
        cut = edges[(inside[edges[:, 0]] != inside[edges[:, 1]]) & ~lip_line]
        mag = np.linalg.norm(pull(head, prepared, pm.name), axis=1)
        assert mag.max() > 0
        if len(cut):
            assert (mag[cut[:, 0]] + mag[cut[:, 1]]).max() < 0.02 * mag.max() + 1e-9, pm.name


def test_engine_order_matches_reference_on_the_head(head, prepared):
    tensions = {"zygomaticus_major_l": 0.8, "risorius_l": 0.5, "orbicularis_oris": 0.6,
                "depressor_labii_l": 0.7, "levator_labii_l": 0.9}
    pos = head.positions.copy()
    for pm in prepared.values():
        if pm.name in tensions:
            contract(pos, pm, tensions[pm.name], head.elasticity)
    domains = {m.group: head.group(m.group) for m in head.muscles}
    expected = reference_apply(head.positions, [(m, tensions[m.name]) for m in head.muscles
                                                if m.name in tensions],
                               head.elasticity, domains, head.weights)
    assert np.abs(pos - expected).max() < 1e-5


def test_jaw_weights(head):
    w = head.weights["jaw"]
    lm = head.landmarks
    assert w.dtype == np.float32 and w.shape == (head.vertex_count,)
    assert 0.0 <= w.min() and w.max() <= 1.0
    assert w[lm["chin"]] == pytest.approx(1.0, abs=1e-3)
    x = np.abs(head.positions[:, 0]) / abs(head.positions[lm["mouth_corner_l"], 0])
    mid_lower = np.intersect1d(head.group("lip_lower"), np.flatnonzero(x < 0.4))
    mid_upper = np.intersect1d(head.group("lip_upper"), np.flatnonzero(x < 0.4))
    assert len(mid_lower) > 3 and np.all(w[mid_lower] == 1.0)
    assert len(mid_upper) > 3 and np.all(w[mid_upper] == 0.0)
    assert np.all(w[head.group("lip_lower")] >= 0.5)
    assert np.all(w[head.group("teeth_lower")] == 1.0)
    assert np.all(w[head.group("teeth_upper")] == 0.0)
    for name in ("upper_lip_mid", "nose_tip", "forehead_mid", "inner_brow_l", "cheek_l", "pupil_l"):
        assert w[lm[name]] < 0.02, name
    assert np.all(w[head.group("lip_upper")] <= 0.5)
    assert np.all(w[head.group("neck_lower")] == 0.0)
    # smooth: away from the lips (where the lip line splits it) neighbours differ little
    t = head.triangles
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    skin = np.zeros(head.vertex_count, bool)
    skin[head.group("skin")] = True
    lips = head.positions[head.group("lips")]
    near = np.min(np.linalg.norm(head.positions[:, None, :] - lips[None, :, :], axis=2), axis=1)
    away = near > 0.25 * face_units(head).span
    keep = skin[edges].all(axis=1) & away[edges].all(axis=1)
    jump = np.abs(w[edges[keep, 0]] - w[edges[keep, 1]])
    assert keep.sum() > 1000
    assert jump.max() < 0.36   # the band beside a 52 mm mouth (40 mm before: 0.35) is a little narrower
    # the cheek between the mouth corner and the jaw pivot blends
    partial = (w > 0.05) & (w < 0.95) & skin
    assert partial.sum() > 20


def test_neck_weights(head):
    w = head.weights["neck"]
    assert w.shape == (head.vertex_count,) and w.dtype == np.float32
    assert np.all(w[head.group("neck_lower")] == 0.0)
    assert np.all(w[head.group("neck_upper")] == 1.0)
    above = head.positions[:, 1] > head.positions[head.group("neck_upper"), 1].max() + 1e-6
    assert np.all(w[above] == 1.0)
    assert 0.0 <= w.min() and w.max() <= 1.0


def test_rig_head_does_not_modify_its_input_and_load_head_copies(head):
    bare = copy.deepcopy(head)
    bare.muscles = []
    bare.weights.pop("jaw")
    before = bare.positions.copy()
    rigged = rig_head(bare)
    assert bare.muscles == [] and "jaw" not in bare.weights
    assert np.array_equal(bare.positions, before)
    assert len(rigged.muscles) == len(head.muscles)
    a = load_head()
    a.positions += 1.0
    a.muscles.clear()
    b = load_head()
    assert np.array_equal(b.positions, head.positions) and len(b.muscles) == len(head.muscles)


def test_missing_landmarks_are_named(head):
    bare = copy.deepcopy(head)
    for name in ("chin", "cheek_l", "jaw_angle_r"):
        del bare.landmarks[name]
    with pytest.raises(UserError) as err:
        rig_head(bare)
    for name in ("chin", "cheek_l", "jaw_angle_r"):
        assert name in str(err.value)
    assert set(REQUIRED_LANDMARKS) <= set(head.landmarks)


def test_rigging_scales_with_the_head(head):
    """A head twice as large gets the same muscles twice as large."""
    big = copy.deepcopy(head)
    big.muscles = []
    big.positions = big.positions * 2.0
    big.anchors = {k: v * 2.0 for k, v in big.anchors.items()}
    rigged = rig_head(big)
    for a, b in zip(head.muscles, rigged.muscles):
        assert np.allclose(b.origin, 2.0 * a.origin, atol=1e-5), a.name
        for key in ("rs", "rf", "lx", "ly", "width"):
            if key in a.params:
                assert b.params[key] == pytest.approx(2.0 * a.params[key], rel=1e-4)


def test_bad_muscle_file_names_file_line_and_muscle(tmp_path: Path):
    text = read_muscle_data().path.read_text()
    bad = text.replace('name = "risorius"                    '
                       '# AU20: from the masseter\'s fascia laterally to the corner\n'
                       'sides = ["l", "r"]\nkind = "linear"',
                       'name = "risorius"\nsides = ["l", "r"]\nkind = "springy"')
    assert bad != text
    path = tmp_path / "muscles.toml"
    path.write_text(bad)
    with pytest.raises(FileFormatError) as err:
        read_muscle_data(path)
    line = next(i for i, s in enumerate(bad.splitlines(), 1) if s.startswith('name = "risorius"'))
    assert f"{path}:{line}" in str(err.value) and "risorius" in str(err.value) and "springy" in str(err.value)
    path.write_text(text.replace("rs = 1.0\nrf = 1.4\nk = 0.6\nc = 0.4", "rs = 1.0\nrf = 0.5\nk = 0.6\nc = 0.4"))
    with pytest.raises(FileFormatError, match="rs < rf"):
        read_muscle_data(path)
    path.write_text("[[muscle]\nname =")
    with pytest.raises(FileFormatError, match="TOML"):
        read_muscle_data(path)
    for old, new, expected in [
        ('omega = 22.0', 'omega = 190.0', r"omega: expected an angle in degrees in \(0, 180\), got 190"),
        ('k = 0.6\nc = 0.4', 'k = "strong"\nc = 0.4', "k: expected a spring constant in \\(0, 1\\]"),
        ('origin = { at = { jaw_angle_l = 0.6, cheek_l = 0.4 }, depth = 0.06 }',
         'origin = { at = 3, depth = 0.06 }', "origin.at must be a landmark"),
        ('insertion = { at = "mouth_corner_l" }\nomega = 22.0',
         'insertion = { at = "mouth_corner_l", offset = [1, 2] }\nomega = 22.0', r"insertion.offset must be \[dx"),
    ]:
        risorius = text.index('name = "risorius"')
        end = text.index("[[muscle]]", risorius)
        changed = text[:risorius] + text[risorius:end].replace(old, new, 1) + text[end:]
        assert changed != text, old
        path.write_text(changed)
        with pytest.raises(FileFormatError, match=expected) as err:
            read_muscle_data(path)
        assert "risorius" in str(err.value)


def test_load_head_rigs_a_head_file_without_muscles(head, tmp_path):
    from faces_core.head.files import write_head

    bare = copy.deepcopy(head)
    bare.muscles = []
    for name in ("jaw", "neck", "domain.upper_lip", "domain.lower_lip"):
        bare.weights.pop(name)
    bare.groups = {k: v for k, v in bare.groups.items() if not k.startswith("domain.")}
    path = tmp_path / "bare.head"
    write_head(bare, path)
    loaded = load_head(path)
    assert [m.name for m in loaded.muscles] == [m.name for m in head.muscles]
    for a, b in zip(loaded.muscles, head.muscles):
        assert np.allclose(a.origin, b.origin) and np.allclose(a.insertion, b.insertion)
    assert np.allclose(loaded.weights["jaw"], head.weights["jaw"])
    del bare.landmarks["chin"]
    write_head(bare, path)
    with pytest.raises(UserError, match="chin"):
        load_head(path)
    with pytest.raises(UserError, match="not found"):
        load_head(tmp_path / "nowhere.head")


def test_conformed_head_keeps_muscles_on_its_landmarks(head):
    """A wider, shorter head (a conformation change) is rigged to its own landmarks."""
    wide = copy.deepcopy(head)
    wide.muscles = []
    stretch = np.array([1.25, 0.9, 1.1], dtype=np.float32)
    wide.positions = wide.positions * stretch
    wide.anchors = {k: v * stretch for k, v in wide.anchors.items()}
    rigged = rig_head(wide)
    zyg = next(m for m in rigged.muscles if m.name == "zygomaticus_major_l")
    assert np.allclose(zyg.insertion, rigged.positions[rigged.landmarks["mouth_corner_l"]], atol=1e-6)
    prepared = {pm.name: pm for pm in prepare_head_muscles(rigged)}
    d = moved(rigged, prepared, "zygomaticus_major_l", "mouth_corner_l")
    assert d[1] > 0.05 and d[0] > 0.03
    d = moved(rigged, prepared, "frontalis_medialis_l", "inner_brow_l")
    assert d[1] > 0.05


def test_opposing_muscles_average_out(head, prepared):
    """Zygomaticus major and depressor anguli oris together leave the corner in between."""
    corner = head.landmarks["mouth_corner_l"]
    up = pull(head, prepared, "zygomaticus_major_l")[corner, 1]
    down = pull(head, prepared, "depressor_anguli_oris_l")[corner, 1]
    both = pull(head, prepared, "zygomaticus_major_l", "depressor_anguli_oris_l")[corner, 1]
    assert down < both < up
    assert abs(both) < max(abs(up), abs(down))
