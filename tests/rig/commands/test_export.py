"""Exports round-trip: glTF frames, USD time samples, PC2 bytes and the OpenFace CSV."""
from __future__ import annotations

import base64
import csv
import math
import struct

import numpy as np
import pytest

from faces_base.errors import UserError
from rig.cli import main

SCRIPT = """\
AU 12 Lip_Corner_Puller
START_FRAME 0
END_FRAME 6
START_TENSION 0.0
END_TENSION 1.0
SIDE left
LAW linear

AU 26 Jaw_Drop
START_FRAME 2
END_FRAME 6
START_TENSION 0.0
END_TENSION 0.8
LAW linear

AU 51 Turn_Left
START_FRAME 9
END_FRAME 11
START_TENSION 0.0
END_TENSION 0.5
LAW linear

GAZE both
START_FRAME 0
END_FRAME 11
START_TARGET 0 0 2
END_TARGET 0.4 0.2 2
LAW linear
"""
FRAMES = 12   # 0..11; frames 6..8 of AU12 and AU26 are held, but the gaze still moves


@pytest.fixture(scope="module")
def script(tmp_path_factory):
    path = tmp_path_factory.mktemp("export") / "perf.scr"
    path.write_text(SCRIPT)
    return path


@pytest.fixture(scope="module")
def animation(script):
    from faces_core.animate.animation import load_animation

    return load_animation(script)


@pytest.fixture(scope="module")
def baked(animation):
    from faces_core.export import bake

    return bake(animation)


def _accessor_array(gltf, blob: bytes, index: int) -> np.ndarray:
    """An accessor's values (float32 or int), sparse ones applied over zeros."""
    acc = gltf.accessors[index]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    kinds = {5126: "<f4", 5125: "<u4", 5123: "<u2"}

    def view(i, offset, dtype, count):
        bv = gltf.bufferViews[i]
        return np.frombuffer(blob, dtype=dtype, count=count, offset=bv.byteOffset + (offset or 0))

    if acc.bufferView is not None:
        out = view(acc.bufferView, acc.byteOffset, kinds[acc.componentType], acc.count * width).copy()
    else:
        out = np.zeros(acc.count * width, dtype=kinds[acc.componentType])
    if acc.sparse is not None:
        s = acc.sparse
        idx = view(s.indices.bufferView, s.indices.byteOffset, kinds[s.indices.componentType], s.count)
        vals = view(s.values.bufferView, s.values.byteOffset, kinds[acc.componentType], s.count * width)
        assert np.all(np.diff(idx.astype(np.int64)) > 0), "sparse indices must strictly increase"
        out = out.reshape(acc.count, width)
        out[idx] = vals.reshape(-1, width)
    return out.reshape(acc.count, width) if width > 1 else out


def _frames_from_gltf(gltf, blob):
    prim = gltf.meshes[0].primitives[0]
    rest = _accessor_array(gltf, blob, prim.attributes.POSITION)
    return rest, [rest + _accessor_array(gltf, blob, t["POSITION"]) for t in prim.targets]


def test_baked_frames_are_the_engines(animation, baked):
    from faces_core.engine.engine import Engine

    engine = Engine(animation.head)
    state = animation.state(4)
    direct = engine.evaluate(state.intensities, gaze=state.gaze, pupil=state.pupil)
    assert baked.frames == list(range(FRAMES))
    assert np.array_equal(baked.positions[4], direct.positions)
    assert not np.array_equal(baked.positions[0], baked.positions[4])


def test_glb_round_trip(baked, tmp_path):
    import pygltflib

    from faces_core.export import write_baked

    path = tmp_path / "perf.glb"
    assert write_baked(baked, path) == [path]
    gltf = pygltflib.GLTF2().load(str(path))
    blob = gltf.binary_blob()
    mesh = gltf.meshes[0]
    assert mesh.extras["targetNames"] == [f"frame_{t}" for t in range(FRAMES)]
    rest, frames = _frames_from_gltf(gltf, blob)
    assert np.array_equal(rest, baked.head.positions)
    assert len(frames) == FRAMES
    for i, frame in enumerate(frames):
        np.testing.assert_allclose(frame, baked.positions[i], rtol=0, atol=2e-7)
    # every primitive (one per material) shares the vertices and the targets
    assert len({p.attributes.POSITION for p in mesh.primitives}) == 1
    assert all(p.targets == mesh.primitives[0].targets for p in mesh.primitives)
    assert sum(_accessor_array(gltf, blob, p.indices).size for p in mesh.primitives) == baked.head.triangles.size
    # the weights channel: STEP, one keyframe per frame, target i alone on at keyframe i
    anim = gltf.animations[0]
    assert anim.channels[0].target.path == "weights" and anim.channels[0].target.node == 0
    sampler = anim.samplers[0]
    assert sampler.interpolation == "STEP"
    np.testing.assert_allclose(_accessor_array(gltf, blob, sampler.input), np.arange(FRAMES) / 25.0, atol=1e-7)
    weights = _accessor_array(gltf, blob, sampler.output).reshape(FRAMES, FRAMES)
    assert np.array_equal(weights, np.eye(FRAMES))
    assert gltf.accessors[sampler.output].sparse is not None
    # sparse where the deltas are few: frame 0 moves only the mouth corner and the eyes
    targets = mesh.primitives[0].targets
    assert gltf.accessors[targets[0]["POSITION"]].sparse is not None
    assert gltf.accessors[targets[0]["POSITION"]].sparse.count < baked.head.vertex_count // 4
    # the palette's colours, linear, per vertex (COLOR_0 under a white factor): the skin's
    # sRGB (0.91, 0.74, 0.63) away from any border
    skin = next(m for m in gltf.materials if m.name == "skin")
    assert skin.pbrMetallicRoughness.baseColorFactor == [1.0, 1.0, 1.0, 1.0]
    acc = gltf.accessors[mesh.primitives[0].attributes.COLOR_0]
    view = gltf.bufferViews[acc.bufferView]
    colors = np.frombuffer(blob, "<f4", acc.count * 4, view.byteOffset).reshape(-1, 4)
    forehead = baked.head.landmarks["forehead_mid"]
    assert colors[forehead, 0] == pytest.approx(((0.91 + 0.055) / 1.055) ** 2.4, abs=1e-6)
    assert {m.name for m in gltf.materials} >= {"skin", "lip", "iris", "sclera", "pupil"}
    assert all(m.doubleSided for m in gltf.materials)


def test_identical_frames_share_their_target(animation, tmp_path):
    import pygltflib

    from faces_core.export import bake, write_baked

    held = bake(animation, [10, 12, 13])      # after the last frame every action holds
    path = tmp_path / "held.glb"
    write_baked(held, path)
    targets = pygltflib.GLTF2().load(str(path)).meshes[0].primitives[0].targets
    assert targets[1] == targets[2] and targets[0] != targets[1]


def test_gltf_frames_must_increase(animation, tmp_path):
    from faces_core.export import bake, write_baked

    with pytest.raises(UserError, match="frames in increasing order"):
        write_baked(bake(animation, [3, 2]), tmp_path / "back.glb")
    assert list(tmp_path.iterdir()) == []


def test_gltf_json_embeds_its_buffer(baked, tmp_path):
    import pygltflib

    from faces_core.export import write_baked

    path = tmp_path / "perf.gltf"
    write_baked(baked, path)
    gltf = pygltflib.GLTF2().load(str(path))
    uri = gltf.buffers[0].uri
    assert uri.startswith(pygltflib.DATA_URI_HEADER)
    blob = base64.b64decode(uri[len(pygltflib.DATA_URI_HEADER):])
    assert len(blob) == gltf.buffers[0].byteLength
    _, frames = _frames_from_gltf(gltf, blob)
    np.testing.assert_allclose(frames[-1], baked.positions[-1], rtol=0, atol=2e-7)


@pytest.mark.parametrize("suffix", [".usda", ".usd"])
def test_usd_has_one_time_sample_per_frame(baked, tmp_path, suffix):
    from pxr import Usd, UsdGeom

    from faces_core.export import write_baked

    path = tmp_path / f"perf{suffix}"
    write_baked(baked, path)
    stage = Usd.Stage.Open(str(path))
    assert stage.GetTimeCodesPerSecond() == 25.0
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, FRAMES - 1.0)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Face/default"))
    assert mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
    points = mesh.GetPointsAttr()
    assert points.GetTimeSamples() == [float(t) for t in range(FRAMES)]
    for i in (0, 5, FRAMES - 1):
        assert np.array_equal(np.asarray(points.Get(Usd.TimeCode(i)), dtype=np.float32), baked.positions[i])
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    assert np.array_equal(indices, baked.head.triangles)
    if suffix == ".usda":
        assert path.read_text().startswith("#usda")
        # usd-core's own validators (geometry, stage metadata, schemas ...) find nothing
        from pxr import UsdValidation

        validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
        assert validators
        errors = UsdValidation.ValidationContext(validators).Validate(stage)
        assert [e.GetMessage() for e in errors] == []


def test_pc2_header_and_frames_are_exact(baked, tmp_path):
    from faces_core.export import write_baked
    from faces_core.export.pc2 import read_pc2
    from faces_core.head.files import read_head

    path = tmp_path / "perf.pc2"
    assert write_baked(baked, path) == [path, tmp_path / "perf.obj"]
    data = path.read_bytes()
    n = baked.head.vertex_count
    assert data[:12] == b"POINTCACHE2\0"
    assert struct.unpack("<iiffi", data[12:32]) == (1, n, 0.0, 1.0, FRAMES)
    assert len(data) == 32 + FRAMES * n * 12
    frames = np.frombuffer(data, dtype="<f4", offset=32).reshape(FRAMES, n, 3)
    assert np.array_equal(frames, baked.positions)
    start, sampling, again = read_pc2(path)
    assert (start, sampling) == (0.0, 1.0) and np.array_equal(again, baked.positions)
    rest = read_head(tmp_path / "perf.obj")
    assert np.array_equal(rest.positions, baked.head.positions)
    assert np.array_equal(rest.triangles, baked.head.triangles)


def test_pc2_reader_refuses_a_short_file(tmp_path):
    from faces_core.export.pc2 import pc2_header, read_pc2

    path = tmp_path / "cut.pc2"
    path.write_bytes(pc2_header(10, 0, 1, 2) + b"\0" * 100)
    with pytest.raises(UserError, match="promises 2 frames of 10 vertices"):
        read_pc2(path)


def test_openface_csv_reads_back(animation, baked, tmp_path):
    from faces_core.export import write_baked
    from faces_core.export.openface_csv import OPENFACE_C, OPENFACE_R

    path = tmp_path / "perf.csv"
    engine = animation.engine_at(0)
    write_baked(baked, path, engine=engine)
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    header = list(rows[0])
    assert header[:10] == ["frame", "face_id", "timestamp", "confidence", "success", "gaze_angle_x",
                           "gaze_angle_y", "pose_Rx", "pose_Ry", "pose_Rz"]
    assert header[10:] == [f"AU{n:02d}_r" for n in OPENFACE_R] + [f"AU{n:02d}_c" for n in OPENFACE_C]
    assert [int(r["frame"]) for r in rows] == list(range(1, FRAMES + 1))
    assert [float(r["timestamp"]) for r in rows] == pytest.approx(np.arange(FRAMES) / 25.0)
    for i, row in enumerate(rows):
        state = baked.states[i]
        au12 = 5.0 * state.intensities.get("AU12L", 0.0)
        assert float(row["AU12_r"]) == pytest.approx(au12, abs=1e-5)
        assert row["AU12_c"] == ("1" if au12 >= 1.0 else "0")
        assert float(row["AU26_r"]) == pytest.approx(5.0 * state.intensities.get("AU26", 0.0), abs=1e-5)
        assert float(row["AU01_r"]) == 0.0
    # gaze towards the subject's left and up: OpenFace's positive x and negative y
    assert float(rows[0]["gaze_angle_x"]) == pytest.approx(0.0, abs=0.06)
    assert float(rows[-1]["gaze_angle_x"]) > 0.1 and float(rows[-1]["gaze_angle_y"]) < -0.03
    # AU51 turns the head about the vertical axis only: camera-frame yaw, no pitch or roll
    last = rows[-1]
    assert float(last["pose_Ry"]) == pytest.approx(-0.5 * 0.7, abs=1e-5)
    assert float(last["pose_Rx"]) == pytest.approx(0.0, abs=1e-6)
    assert float(rows[0]["pose_Ry"]) == 0.0


def test_csv_can_carry_every_engine_action(animation, baked, tmp_path):
    from faces_core.export import write_baked

    path = tmp_path / "all.csv"
    write_baked(baked, path, engine=animation.engine_at(0), aus="all")
    header = path.read_text().splitlines()[0].split(",")
    assert "AU51_r" in header and "AU22_r" in header and "AU28_r" in header


def test_euler_angles_are_openfaces_order():
    from faces_core.export.openface_csv import euler_xyz

    def rx(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def ry(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    def rz(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    assert euler_xyz(rx(0.3) @ ry(-0.2) @ rz(0.1)) == pytest.approx((0.3, -0.2, 0.1))


def test_export_command(script, tmp_path, capsys):
    out = tmp_path / "cli.glb"
    assert main(["export", str(script), "--out", str(out), "--frames", "2:5"]) == 0
    assert "wrote 4 frames (2..5)" in capsys.readouterr().out
    import pygltflib

    assert len(pygltflib.GLTF2().load(str(out)).meshes[0].extras["targetNames"]) == 4
    take = tmp_path / "faces-take-1"
    take.mkdir()
    (take / "take.scr").write_text(SCRIPT)
    assert main(["export", str(take), "--out", str(tmp_path / "take.csv")]) == 0
    assert len((tmp_path / "take.csv").read_text().splitlines()) == FRAMES + 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cli.glb", "faces-take-1", "take.csv"]


@pytest.mark.parametrize("args, message", [
    (["{script}", "--out", "{tmp}/x.fbx"], "cannot export to .fbx; expected one of .glb"),
    (["{tmp}/missing.scr", "--out", "{tmp}/x.glb"], "no such script or take folder"),
    (["{tmp}", "--out", "{tmp}/x.glb"], "not a take folder: it has neither take.toml with its frames nor a take.scr"),
    (["{script}", "--out", "{tmp}/no/x.usd"], "folder"),
])
def test_export_errors_are_one_line(script, tmp_path, capsys, args, message):
    argv = ["export"] + [a.format(script=script, tmp=tmp_path) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and err.startswith("faces export: error:")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_leaves_no_file(baked, tmp_path, monkeypatch):
    from faces_core.export import write_baked
    from faces_core.export import pc2

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pc2, "pc2_header", broken)
    with pytest.raises(UserError, match="No space left"):
        write_baked(baked, tmp_path / "full.pc2")
    assert list(tmp_path.iterdir()) == []


def test_export_benchmark_times_every_format(capsys):
    import json

    assert main(["bench", "export", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["benchmark"] == "export" and figures["frames"] == 250
    n = figures["vertices"]
    assert figures["baseline_evaluate_frames_s"] > 0
    for kind in ("glb", "gltf", "usd", "usda", "pc2", "csv"):
        row = figures[kind]
        assert row["write_s"] > 0 and row["ratio_to_evaluate"] == pytest.approx(row["write_s"]
                                                                               / figures["baseline_evaluate_frames_s"])
    # the PC2's size is exact: header and 250 frames, plus the OBJ beside it
    assert figures["pc2"]["bytes"] > 32 + 250 * n * 12
    # sparse targets and shared frames make the glb smaller than its targets written dense
    assert figures["glb"]["bytes"] < figures["glb"]["dense_targets_bytes"]


VALIDATE_JS = """\
const validator = require(process.argv[2]);
const bytes = new Uint8Array(require('fs').readFileSync(process.argv[3]));
validator.validateBytes(bytes, {maxIssues: 100}).then(report => {
  console.log(JSON.stringify(report.issues));
}).catch(err => { console.error(String(err)); process.exit(1); });
"""


def _gltf_validator():
    """Khronos's glTF validator: $FACES_GLTF_VALIDATOR, else the one `make setup` installs."""
    import os
    import shutil
    from pathlib import Path

    if shutil.which("node") is None:
        pytest.skip("node is not installed: the Khronos glTF validator cannot run")
    from repo import ROOT as root
    where = os.environ.get("FACES_GLTF_VALIDATOR") or str(root / ".venv" / "node" / "node_modules" / "gltf-validator")
    if not Path(where).is_dir():
        pytest.skip(f"the Khronos glTF validator is not at {where} (make setup installs it with npm)")
    return where


@pytest.mark.parametrize("name, frames", [("perf.glb", None), ("perf.gltf", None), ("held.glb", [0, 10, 12, 13])])
def test_khronos_validator_finds_no_issue(animation, baked, tmp_path, name, frames):
    import json
    import subprocess

    from faces_core.export import bake, write_baked

    validator = _gltf_validator()
    script = tmp_path / "validate.js"
    script.write_text(VALIDATE_JS)
    path = tmp_path / name
    write_baked(baked if frames is None else bake(animation, frames), path)
    done = subprocess.run(["node", str(script), validator, str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    issues = json.loads(done.stdout)
    assert (issues["numErrors"], issues["numWarnings"]) == (0, 0), issues["messages"]


class _Take:
    """A take as read from its folder: frame numbers (one skipped) and target columns."""

    targets = ["AU12L", "AU26", "gaze.x", "pupil"]
    frames = np.array([5, 6, 8, 9])
    values = np.array([[0.0, 0.0, 0.0, 0.5], [0.4, 0.2, 0.3, 0.5], [0.8, 0.6, -0.2, 0.9], [1.0, 0.7, 0.0, 0.5]])
    fps = 30.0
    manifest: dict = {}


def test_a_take_exports_its_recorded_frames(animation, tmp_path):
    from faces_core.export import export_animation
    from faces_core.export.pc2 import read_pc2
    from rig.takes.frames import TakeAnimation

    take = TakeAnimation(_Take(), animation.head)
    assert (take.first_frame, take.last_frame, take.fps) == (5, 9, 30.0)
    assert take.state(7).intensities == take.state(6).intensities == {"AU12L": 0.4, "AU26": 0.2}
    assert take.state(8).pupil == 0.9 and take.state(8).gaze == (-0.2, 0.0, 2.0)
    export_animation(take, tmp_path / "take.pc2")
    start, _, frames = read_pc2(tmp_path / "take.pc2")
    assert start == 5.0 and len(frames) == 5
    engine = animation.engine_at(0)
    want = engine.evaluate({"AU12L": 0.8, "AU26": 0.6}, gaze=(-0.2, 0.0, 2.0), pupil=0.9).positions
    assert np.array_equal(frames[3], want)          # frame 8
    assert np.array_equal(frames[2], frames[1])     # frame 7 was skipped: frame 6 held
    export_animation(take, tmp_path / "take.csv")
    rows = list(csv.DictReader(open(tmp_path / "take.csv", newline="")))
    assert [r["AU12_r"] for r in rows] == ["0", "2", "2", "4", "5"]
    assert rows[1]["timestamp"] == "0.033"


def test_export_command_reads_a_recorded_take(tmp_path, capsys):
    import rig.takes.take as take_module

    folder = tmp_path / "faces-take-1"
    manifest = {"fps": 25.0, "t0": 0.0, "mapping": "", "devices": {}, "head": "default"}   # as faces perform writes
    with take_module.TakeRecorder.create(folder, manifest, ["AU12", "AU26"], []) as recorder:
        for i in range(6):
            recorder.write_frame(i, i / 25.0, {"AU12": i / 5.0, "AU26": 0.5}, {})
    assert main(["export", str(folder), "--out", str(tmp_path / "take.csv")]) == 0
    assert "wrote 6 frames (0..5)" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "take.csv", newline="")))
    assert [float(r["AU12_r"]) for r in rows] == pytest.approx([0, 1, 2, 3, 4, 5])


def test_the_openface_device_reads_our_csv(animation, baked, tmp_path):
    import devices.openface as openface
    from faces_core.export import write_baked

    path = tmp_path / "perf.csv"
    write_baked(baked, path, engine=animation.engine_at(0))
    decoder = openface.OpenFaceDecoder("openface")
    lines = path.read_bytes().splitlines(keepends=True)
    assert decoder.feed(lines[0]) == []
    current: dict[str, float] = {}
    for line, state in zip(lines[1:], baked.states):
        for event in decoder.feed(line):          # events only where a value changed
            current[event.control] = event.value
        assert current.get("openface:AU12_r", 0.0) == pytest.approx(state.intensities.get("AU12L", 0.0), abs=1e-5)
        assert current.get("openface:AU26_r", 0.0) == pytest.approx(state.intensities.get("AU26", 0.0), abs=1e-5)
    assert not any(decoder.take_dropped().values())
