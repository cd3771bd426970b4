"""Importing a full head (skull, ears, neck, shoulders, eyes and mouth already open, quads,
centimetres, +z up): the project's own sample from faces_core.head.sample_heads."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.data import DATA_DIR
from faces_core.head.importer import import_face_with_report, read_mesh
from faces_core.head.meshgraph import MeshGraph
from faces_core.head.rigging import REQUIRED_LANDMARKS, face_units
from faces_core.head.sample_heads import full_head_mesh, landmarks_text, obj_text, write_full_head
from rig.cli import main

POSE_ACTIONS = {f"AU{n}" for n in range(51, 59)}


@pytest.fixture(scope="module")
def sample():
    return full_head_mesh()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return write_full_head(tmp_path_factory.mktemp("full_head"))


@pytest.fixture(scope="module")
def imported(files):
    return import_face_with_report(*files)


@pytest.fixture(scope="module")
def engine(imported):
    return Engine(imported[0])


@pytest.fixture(scope="module")
def places(imported, sample):
    """Boolean masks over the imported head: the back of the skull (behind the ears, above
    the jaw pivots), the lower neck (its lowest third), the shoulders."""
    head = imported[0]
    p, lm = head.positions, head.landmarks
    skin = np.zeros(head.vertex_count, bool)
    skin[head.group("skin")] = True
    ears_z = 0.5 * (p[lm["ear_l"], 2] + p[lm["ear_r"], 2])
    back = skin & (p[:, 2] < ears_z) & (p[:, 1] > head.anchors["jaw_pivot_l"][1])
    lower, upper = p[head.group("neck_lower"), 1].mean(), p[head.group("neck_upper"), 1].mean()
    lower_neck = skin & (p[:, 1] < lower + 0.35 * (upper - lower))
    shoulders = np.zeros(head.vertex_count, bool)
    shoulders[sample.shoulders] = True         # the importer keeps the mesh's vertex order
    return {"back": back, "lower_neck": lower_neck, "shoulders": shoulders, "skin": skin}


def _jaw_actions() -> set[str]:
    with open(DATA_DIR / "au_table.toml", "rb") as fh:
        table = tomllib.load(fh)
    return {code for code, entry in table.items() if isinstance(entry, dict)
            and (entry.get("jaw") or entry.get("jaw_thrust") or entry.get("jaw_sideways"))}


def _close_openings(positions: np.ndarray, faces: list[tuple[int, ...]]) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with every hole except the shoulders' bottom filled by a fan round a new
    centre vertex: a full head whose eyes and mouth are closed surfaces."""
    tris = np.array([t for f in faces for t in ([f] if len(f) == 3 else [(f[0], f[1], f[2]), (f[0], f[2], f[3])])])
    directed = {(int(a), int(b)) for t in tris for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    following = {a: b for a, b in directed if (b, a) not in directed}
    new_p, new_t, seen = [positions], [tris], set()
    count = len(positions)
    for start in list(following):
        if start in seen:
            continue
        loop = [start]
        while following[loop[-1]] != start:
            loop.append(following[loop[-1]])
        seen.update(loop)
        if len(loop) > 40:               # the shoulders' bottom edge stays open
            continue
        new_p.append(positions[loop].mean(axis=0)[None, :])
        new_t.append(np.array([(loop[(i + 1) % len(loop)], loop[i], count) for i in range(len(loop))]))
        count += 1
    return np.concatenate(new_p), np.concatenate(new_t)


def test_the_sample_is_a_full_head_in_centimetres_with_open_eyes_and_mouth(sample, files):
    p = sample.positions
    assert sum(len(f) == 4 for f in sample.faces) > 0.6 * len(sample.faces)        # quads
    assert 25.0 < np.ptp(p[:, 2]) < 40.0                                             # cm, +z up
    assert p[sample.landmarks["nose_tip"], 1] < p[sample.landmarks["ear_l"], 1]      # faces -y
    assert len(sample.shoulders) > 100 and p[sample.shoulders, 2].max() < p[sample.neck, 2].min() + 1e-6
    assert np.ptp(p[sample.shoulders, 0]) > 2.0 * np.ptp(p[sample.neck, 0])          # wider than the neck
    raw, tris = read_mesh(files[0])
    loops = MeshGraph(raw, tris).boundary_loops()
    # two eyes, the mouth, the shoulders' bottom edge (and the ears' and brows' seams)
    assert len(loops) >= 4 and max(len(loop) for loop in loops) == len(sample.shoulders) // 6
    assert set(REQUIRED_LANDMARKS) <= set(sample.landmarks)


def test_facial_parts_stay_on_the_face(imported, places):
    """Lids, lips, brows, nose, cheeks and the face's bones: none on the back of the skull,
    the neck or the shoulders, each near its landmarks."""
    head, report = imported
    p, lm = head.positions, head.landmarks
    span = face_units(head).span
    away = places["back"] | places["lower_neck"] | places["shoulders"]
    for name in ("lid_upper_l", "lid_upper_r", "lid_lower_l", "lid_lower_r", "lips", "lip_upper",
                 "lip_lower", "brow_l", "brow_r", "nose_lower", "bone.zygomatic_l", "bone.zygomatic_r",
                 "bone.frontal_l", "bone.frontal_r", "bone.nasal", "mandible", "bone.mandible",
                 "face.upper", "face.middle", "face.lower"):
        group = head.group(name)
        assert len(group) > 0, name
        assert not away[group].any(), name
    for s in ("l", "r"):
        eye = 0.5 * (p[lm[f"eye_inner_{s}"]] + p[lm[f"eye_outer_{s}"]])
        for which in ("upper", "lower"):
            lid = head.group(f"lid_{which}_{s}")
            assert np.linalg.norm(p[lid] - eye, axis=1).max() < 0.5 * span
            assert head.weights[f"lid_{which}_{s}"][~places["skin"] | away].max() == 0.0
    mouth = 0.5 * (p[lm["mouth_corner_l"]] + p[lm["mouth_corner_r"]])
    assert np.linalg.norm(p[head.group("lips")] - mouth, axis=1).max() < 0.7 * span
    # the mandible ends at the jaw angles and the chin: nothing behind the angles or under the neck
    mandible = head.group("mandible")
    assert p[mandible, 2].min() > min(p[lm["jaw_angle_l"], 2], p[lm["jaw_angle_r"], 2]) - 0.15 * span
    assert p[mandible, 1].min() > p[lm["chin"], 1] - 0.5 * span
    assert not report.warnings, report.warnings


def test_lip_colour_only_on_the_lips(imported):
    head, _ = imported
    lip = head.material_names.index("lip")
    painted = np.flatnonzero(head.vertex_material == lip)
    assert len(painted) > 0 and set(painted.tolist()) == set(head.group("lips").tolist())


def test_openings_already_open_are_used_not_cut(imported, files):
    head, report = imported
    _, tris = read_mesh(files[0])
    skin = np.zeros(head.vertex_count, bool)
    skin[head.group("skin")] = True
    kept = head.triangles[skin[head.triangles].all(axis=1)]
    assert len(kept) == len(tris)
    for name in ("eye_l", "eye_r", "mouth"):
        assert report.openings[name].startswith("found"), report.openings


def test_a_closed_full_head_is_cut_only_at_its_openings(sample, tmp_path):
    """Eyes and mouth filled in: the cuts open them, and remove nothing anywhere else."""
    p, tris = _close_openings(sample.positions, sample.faces)
    mesh = tmp_path / "closed.obj"
    mesh.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in p)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tris))
    landmarks = tmp_path / "closed.toml"
    landmarks.write_text(landmarks_text(sample))
    head, report = import_face_with_report(mesh, landmarks)
    for name in ("eye_l", "eye_r", "mouth"):
        assert report.openings[name].startswith("cut"), report.openings
    kept = {tuple(sorted(t)) for t in head.triangles.tolist()}
    removed = np.array([t for t in tris.tolist() if tuple(sorted(t)) not in kept])
    assert len(removed) > 0
    q, lm = head.positions, head.landmarks
    span = face_units(head).span
    centres = q[removed].mean(axis=1)
    openings = np.array([0.5 * (q[lm[f"upper_lid_mid_{s}"]] + q[lm[f"lower_lid_mid_{s}"]]) for s in "lr"]
                        + [0.5 * (q[lm["upper_lip_inner"]] + q[lm["lower_lip_inner"]])])
    nearest = np.linalg.norm(centres[:, None, :] - openings[None, :, :], axis=2).min(axis=1)
    assert nearest.max() < 0.35 * span


def test_facial_actions_do_not_move_the_back_of_the_head_the_neck_or_the_shoulders(engine, imported, places):
    head, _ = imported
    span = face_units(head).span
    rest = engine.evaluate({}).positions
    jaw = _jaw_actions()
    neck = places["skin"] & (head.positions[:, 1] < head.positions[head.landmarks["chin"], 1] - 0.6 * span)
    actions = [n for n in engine.action_names() if n.startswith("AU") and n[2:].isdigit()
               and n not in POSE_ACTIONS]
    assert len(actions) > 40
    for action in actions:
        moved = np.linalg.norm(engine.evaluate({action: 1.0}).positions - rest, axis=1) / span
        assert moved.max() > 0.0 or action == "AU0", action
        still = places["back"] | places["shoulders"]
        if action not in jaw:
            still = still | neck
        assert moved[still].max() < 1e-6, (action, float(moved[still].max()))
        assert moved[places["lower_neck"]].max() < 1e-3, action      # the jaw's pull hardly reaches it


def test_a_blink_stays_in_the_eye(engine, imported):
    head, _ = imported
    p, lm = head.positions, head.landmarks
    span = face_units(head).span
    rest = engine.evaluate({}).positions
    for action in ("AU43", "AU45", "AU5", "AU6", "AU7"):
        moved = np.linalg.norm(engine.evaluate({action: 1.0}).positions - rest, axis=1)
        where = np.flatnonzero(moved > 1e-6)
        eyes = np.array([head.anchors["eye_center_l"], head.anchors["eye_center_r"]])
        reach = np.linalg.norm(p[where][:, None, :] - eyes[None, :, :], axis=2).min(axis=1)
        assert reach.max() < 1.2 * span, action
        assert moved.max() < 0.3 * span, action
    gap = lambda q: q[lm["upper_lid_mid_l"], 1] - q[lm["lower_lid_mid_l"], 1]   # noqa: E731
    assert gap(engine.evaluate({"AU43": 1.0}).positions) < 0.3 * gap(rest)


def test_actions_reach_the_default_heads_strength(engine, imported):
    """No smoothing spreads over the face and damps other actions."""
    head, _ = imported
    default = Engine(load_head())

    def move(e: Engine, h, action: str, landmark: str) -> float:
        rest = e.evaluate({}).positions[h.landmarks[landmark]]
        return float(np.linalg.norm(e.evaluate({action: 1.0}).positions[h.landmarks[landmark]] - rest)
                     / face_units(h).span)

    for action, landmark in (("AU1", "inner_brow_l"), ("AU4", "inner_brow_l"), ("AU17", "chin"),
                             ("AU12", "mouth_corner_l"), ("AU2", "outer_brow_l"), ("AU26", "chin")):
        assert move(engine, head, action, landmark) > 0.7 * move(default, default.head, action, landmark), action


def test_a_head_turn_holds_the_shoulders_and_fades_in_up_the_neck(engine, imported, places):
    head, _ = imported
    p, lm = head.positions, head.landmarks
    span = face_units(head).span
    rest = engine.evaluate({}).positions
    neck = head.weights["neck"]
    assert neck[places["shoulders"]].max() == 0.0 and neck[head.group("neck_lower")].max() == 0.0
    assert neck[head.group("neck_upper")].min() == 1.0 and neck[lm["nose_tip"]] == 1.0
    for action in ("AU51", "AU53", "AU55", "AU57"):
        moved = np.linalg.norm(engine.evaluate({action: 1.0}).positions - rest, axis=1) / span
        assert moved[places["shoulders"]].max() < 1e-6, action
        assert moved[lm["nose_tip"]] > 0.1, action
    turned = np.linalg.norm(engine.evaluate({"AU51": 1.0}).positions - rest, axis=1) / span
    lower = p[head.group("neck_lower"), 1].mean()
    upper = p[head.group("neck_upper"), 1].mean()
    between = places["skin"] & (p[:, 1] > lower + 0.3 * (upper - lower)) & (p[:, 1] < lower + 0.7 * (upper - lower))
    assert 0.0 < np.median(neck[between]) < 1.0
    assert 0.0 < np.median(turned[between]) < turned[lm["nose_tip"]]


def test_the_eye_seam_stays_round_the_eye(engine, imported):
    head, _ = imported
    span = face_units(head).span
    for eye in engine.eyes.values() if isinstance(engine.eyes, dict) else engine.eyes:
        assert len(eye.seam_skin) > 0
        far = np.linalg.norm(head.positions[eye.seam_skin] - eye.center, axis=1).max()
        assert far < 0.6 * span


def test_without_the_optional_landmarks_it_imports_the_same_way(sample, tmp_path, places):
    mesh, landmarks = tmp_path / "head.obj", tmp_path / "head.toml"
    mesh.write_text(obj_text(sample))
    landmarks.write_text("".join(f"{n} = {sample.landmarks[n]}\n" for n in REQUIRED_LANDMARKS))
    head, report = import_face_with_report(mesh, landmarks)
    away = places["back"] | places["shoulders"]
    for name in ("lid_upper_l", "lips", "brow_r", "mandible", "bone.frontal_l", "face.upper"):
        assert not away[head.group(name)].any(), name
    assert head.weights["neck"][places["shoulders"]].max() == 0.0
    assert report.neck["lower"] > 0 and not report.warnings


def test_a_landmark_far_off_is_warned_about(sample, tmp_path):
    mesh, landmarks = tmp_path / "head.obj", tmp_path / "head.toml"
    mesh.write_text(obj_text(sample))
    lm = dict(sample.landmarks)
    p = sample.positions
    lm["outer_brow_l"] = int(np.argmax(p[:, 1]))         # the back of the skull, not the brow
    landmarks.write_text("".join(f"{n} = {i}\n" for n, i in lm.items()))
    _, report = import_face_with_report(mesh, landmarks)
    assert any("brow_l" in w for w in report.warnings), report.warnings


def test_cli_prints_what_it_found(files, capsys):
    mesh, landmarks = files
    assert main(["import-face", str(mesh), "--landmarks", str(landmarks)]) == 0
    out = capsys.readouterr().out
    assert "imported in" in out
    assert "openings: eye_l found" in out and "mouth found" in out
    assert "neck rows: lower" in out and "lid_upper_l" in out and "lips" in out


def test_bench_import_reports_set_up_beside_the_default_head(capsys):
    import json

    assert main(["bench", "import", "--dense", "0", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["benchmark"] == "import"
    full = figures["full_head"]
    assert full["head_vertices"] > 4000 and full["engine_setup_s"] > 0 and full["import_s"] > 0
    assert full["ratio_per_vertex_to_default"] == pytest.approx(
        full["setup_us_per_vertex"] / figures["default_head"]["setup_us_per_vertex"])
    assert full["openings"] == "eye_l found, eye_r found, mouth found"
    assert full["neck_rows"].startswith("lower ")


def test_stray_lid_vertices_do_not_stretch_the_eye_seam(imported, places):
    """Even with a lid group holding a vertex on the back of the skull, the seam's region
    stays round the eye, so set-up and the smoothing stay local."""
    import copy

    head = copy.deepcopy(imported[0])
    stray = int(np.flatnonzero(places["back"])[0])
    head.groups["lid_upper_l"] = np.append(head.groups["lid_upper_l"], stray).astype(np.int32)
    head.weights["lid_upper_l"][stray] = 0.9
    eye = Engine(head).eyes[0]
    span = face_units(head).span
    assert np.linalg.norm(head.positions[eye.seam_skin] - eye.center, axis=1).max() < 0.6 * span
    assert len(eye.seam_skin) < 0.1 * len(head.group("skin"))


def test_optional_nasion_and_subnasale_bound_the_nose(sample, tmp_path):
    """The nasal bone starts at the nasion given; the lower nose ends at the subnasale."""
    p = sample.positions                                  # +z up, face towards -y
    lm = dict(sample.landmarks)
    midline = np.flatnonzero((np.abs(p[:, 0]) < 1e-3) & (p[:, 1] < p[lm["nose_tip"], 1] + 3.0))

    def on_midline(z: float) -> int:
        return int(midline[np.argmin(np.abs(p[midline, 2] - z))])

    tip, lip = p[lm["nose_tip"], 2], p[lm["upper_lip_mid"], 2]
    brow = 0.5 * (p[lm["inner_brow_l"], 2] + p[lm["inner_brow_r"], 2])
    lm["subnasale"] = on_midline(tip + 0.6 * (lip - tip))
    lm["nasion"] = on_midline(brow + 0.3 * (tip - brow))
    mesh, landmarks = tmp_path / "head.obj", tmp_path / "head.toml"
    mesh.write_text(obj_text(sample))
    landmarks.write_text("".join(f"{n} = {i}\n" for n, i in lm.items()))
    head, _ = import_face_with_report(mesh, landmarks)
    q, span = head.positions, face_units(head).span
    nasal, lower = head.group("bone.nasal"), head.group("nose_lower")
    assert len(nasal) > 0 and len(lower) > 0
    assert q[nasal, 1].max() < q[head.landmarks["nasion"], 1] + 1e-6
    assert q[lower, 1].min() > q[head.landmarks["subnasale"], 1] - 0.03 * span


def test_surface_distance_goes_round_not_through():
    """Two ends of a folded strip, close in space, are far apart along the surface."""
    angle = np.linspace(0.0, np.pi, 21)
    ring = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
    p = np.concatenate([ring, ring + [0.0, 0.0, 0.1]])
    n = len(ring)
    tris = np.array([t for i in range(n - 1) for t in ((i, i + 1, n + i), (i + 1, n + i + 1, n + i))])
    graph = MeshGraph(p, tris)
    d = graph.distance([0])
    assert d[n - 1] == pytest.approx(np.pi, rel=0.01)          # half round, not the 2.0 across
    assert np.isinf(graph.distance([0], limit=1.0)[n - 1])
    loops = graph.boundary_loops()
    assert len(loops) == 1 and len(loops[0]) == 2 * n
