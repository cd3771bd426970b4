"""`faces export TAKE --shapes arkit|aus` (named morph targets with weight curves) and
`faces export TAKE --avatar AVATAR.glb` (the take's ARKit weights onto a user's avatar)."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pygltflib as gl
import pytest

from rig.cli import main
from rig.takes.take import TakeRecorder
from test_export import VALIDATE_JS, _accessor_array, _gltf_validator


def recorded_take(folder):
    rec = TakeRecorder.create(folder, {"fps": 30, "t0": 0.0, "head": "default", "devices": {"faders": "sim+midi://a"}},
                              ["AU12L", "AU26", "AU51"], ["faders"])
    for i in range(8):
        rec.write_frame(i, i / 30, {"AU12L": i / 7, "AU26": (7 - i) / 7, "AU51": i / 14}, {"faders": i})
    rec.close()
    return folder


def validate(path, tmp_path):
    validator = _gltf_validator()
    script = tmp_path / "validate.js"
    script.write_text(VALIDATE_JS)
    done = subprocess.run(["node", str(script), validator, str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    issues = json.loads(done.stdout)
    assert issues["numErrors"] == 0, issues["messages"]


def test_arkit_shapes_carry_the_takes_weights(tmp_path, capsys):
    from devices.arkit import BLENDSHAPES

    take = recorded_take(tmp_path / "take")
    out = tmp_path / "arkit.glb"
    assert main(["export", str(take), "--out", str(out), "--shapes", "arkit"]) == 0
    text = capsys.readouterr().out
    assert "52 morph targets (arkit)" in text and "linear approximation: mean" in text
    gltf = gl.GLTF2.load(str(out))
    blob = gltf.binary_blob()
    assert gltf.meshes[0].extras["targetNames"] == list(BLENDSHAPES)
    sampler = gltf.animations[0].samplers[0]
    assert sampler.interpolation == gl.ANIM_LINEAR
    weights = _accessor_array(gltf, blob, sampler.output).reshape(8, 52)
    smile, jaw = BLENDSHAPES.index("mouthSmileLeft"), BLENDSHAPES.index("jawOpen")
    assert np.allclose(weights[:, smile], np.arange(8) / 7, atol=1e-6)
    assert np.allclose(weights[:, jaw], (7 - np.arange(8)) / 7, atol=1e-6)
    assert weights[:, BLENDSHAPES.index("mouthSmileRight")].max() == 0.0
    # the head's turn (AU51) goes onto the neck node as a rotation, not into a target
    neck = [n for n in gltf.nodes if n.name == "neck"]
    assert len(neck) == 1
    rotation = gltf.animations[0].channels[-1]
    assert rotation.target.path == gl.ROTATION and gltf.nodes[rotation.target.node].name == "neck"
    quats = _accessor_array(gltf, blob, gltf.animations[0].samplers[rotation.sampler].output).reshape(8, 4)
    assert np.allclose(quats[0], [0, 0, 0, 1]) and abs(quats[-1][1]) > 0.1
    validate(out, tmp_path)


def test_the_linear_sum_of_one_shape_is_the_engine_exactly(tmp_path):
    """A take that only ever uses one AU at a time at full intensity is reproduced exactly."""
    from faces_core.export.baked import bake
    from faces_core.export.shapes import approximation_error, named_morphs, shape_targets
    from faces_core.engine.engine import Engine
    from faces_core.head.load import load_head
    from rig.takes.frames import TakeAnimation

    class Take:
        targets = ["AU12L", "AU26"]
        frames = np.array([0, 1, 2])
        values = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        fps = 30.0

    head = load_head()
    animation = TakeAnimation(Take(), head)
    baked = bake(animation, normals=False)
    deltas = shape_targets(Engine(head), {"smile": {"AU12L": 1.0}, "jaw": {"AU26": 1.0}})
    morphs = named_morphs(baked, ["smile", "jaw"], deltas, Take.values)
    error = approximation_error(baked, morphs)
    assert error.max_mm < 1e-3
    # both at once is not their sum: the engine is not linear, and the error says so
    both = named_morphs(baked, ["smile", "jaw"], deltas, np.array([[0, 0], [1, 1], [0, 1]], dtype=np.float32))
    assert approximation_error(baked, both).max_mm > 0.1


def test_aus_shapes_and_correctives(tmp_path, capsys):
    take = recorded_take(tmp_path / "take")
    out = tmp_path / "aus.glb"
    assert main(["export", str(take), "--out", str(out), "--shapes", "aus"]) == 0
    names = gl.GLTF2.load(str(out)).meshes[0].extras["targetNames"]
    assert {"AU12L", "AU12R", "AU26"} <= set(names)
    assert "AU51" not in names          # the head's turn is the neck's rotation, not a shape
    capsys.readouterr()
    fixed = tmp_path / "fixed.glb"
    assert main(["export", str(take), "--out", str(fixed), "--shapes", "arkit", "--correctives", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    before = float(lines[1].split("mean ")[1].split(" mm")[0])
    after = float(lines[2].split("mean ")[1].split(" mm")[0])
    assert after < before
    assert gl.GLTF2.load(str(fixed)).meshes[0].extras["targetNames"][-2:] == ["corrective_1", "corrective_2"]
    validate(fixed, tmp_path)


def test_correctives_need_shapes(tmp_path, capsys):
    take = recorded_take(tmp_path / "take")
    assert main(["export", str(take), "--out", str(tmp_path / "x.glb"), "--correctives", "2"]) == 2
    assert "--correctives goes with --shapes" in capsys.readouterr().err


def build_avatar(path, names=("MouthSmileLeft", "jawopen", "eyeBlink_L")):
    """A quad with ARKit-named targets (by default three: PascalCase, camelCase, _L) and a head node."""
    gltf = gl.GLTF2(asset=gl.Asset(version="2.0"))
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype="<f4")
    index = np.array([0, 1, 2, 0, 2, 3], dtype="<u2")
    delta = np.full((4, 3), 0.1, dtype="<f4")
    n = len(names)
    blob = points.tobytes() + index.tobytes() + delta.tobytes() * n
    gltf.bufferViews = [gl.BufferView(buffer=0, byteOffset=0, byteLength=48),
                        gl.BufferView(buffer=0, byteOffset=48, byteLength=12)] + \
        [gl.BufferView(buffer=0, byteOffset=60 + 48 * k, byteLength=48) for k in range(n)]
    gltf.accessors = [gl.Accessor(bufferView=0, componentType=gl.FLOAT, count=4, type=gl.VEC3,
                                  min=[0, 0, 0], max=[1, 1, 0]),
                      gl.Accessor(bufferView=1, componentType=gl.UNSIGNED_SHORT, count=6, type=gl.SCALAR)] + \
        [gl.Accessor(bufferView=2 + k, componentType=gl.FLOAT, count=4, type=gl.VEC3,
                     min=[0.1] * 3, max=[0.1] * 3) for k in range(n)]
    gltf.meshes = [gl.Mesh(primitives=[gl.Primitive(attributes=gl.Attributes(POSITION=0), indices=1,
                                                    targets=[{"POSITION": 2 + k} for k in range(n)])],
                           weights=[0] * n, extras={"targetNames": list(names)})]
    gltf.nodes = [gl.Node(name="Hips", children=[1]), gl.Node(name="Head", children=[2]), gl.Node(name="Face", mesh=0)]
    gltf.scenes = [gl.Scene(nodes=[0])]
    gltf.scene = 0
    gltf.buffers = [gl.Buffer(byteLength=len(blob))]
    gltf.set_binary_blob(blob)
    gltf.save_binary(str(path))
    return path


def test_a_take_onto_an_avatar(tmp_path, capsys):
    take = recorded_take(tmp_path / "take")
    avatar = build_avatar(tmp_path / "avatar.glb")
    out = tmp_path / "animated.glb"
    assert main(["export", str(take), "--avatar", str(avatar), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 ARKit shapes matched, head rotation on node 'Head'" in text
    assert "missing on the avatar (49)" in text and "mouthSmileRight" in text
    gltf = gl.GLTF2.load(str(out))
    blob = gltf.binary_blob()
    animation = gltf.animations[0]
    by_path = {c.target.path: c for c in animation.channels}
    assert by_path["weights"].target.node == 2 and gltf.nodes[by_path["rotation"].target.node].name == "Head"
    weights = _accessor_array(gltf, blob, animation.samplers[by_path["weights"].sampler].output).reshape(8, 3)
    assert np.allclose(weights[:, 0], np.arange(8) / 7, atol=1e-6)         # MouthSmileLeft <- AU12L
    assert np.allclose(weights[:, 1], (7 - np.arange(8)) / 7, atol=1e-6)   # jawopen <- AU26
    assert np.allclose(weights[:, 2], 0.0)                                 # eyeBlink_L: no blink
    validate(out, tmp_path)


def test_an_avatar_without_arkit_names_or_head_is_one_line(tmp_path, capsys):
    take = recorded_take(tmp_path / "take")
    avatar = build_avatar(tmp_path / "avatar.glb")
    gltf = gl.GLTF2.load(str(avatar))
    gltf.meshes[0].extras = {"targetNames": ["a", "b", "c"]}
    gltf.nodes[1].name = "Spine"
    gltf.save_binary(str(avatar))
    out = tmp_path / "animated.glb"
    assert main(["export", str(take), "--avatar", str(avatar), "--out", str(out)]) == 2
    assert "no morph target named like an ARKit blendshape" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("name", ["PerfectSync", "eyeBlink_L", "EYEBLINKLEFT"])
def test_shape_names_match_across_conventions(name):
    from faces_core.export.avatar import shape_key

    assert shape_key(name if name != "PerfectSync" else "EyeBlinkLeft") == shape_key("eyeBlinkLeft")


def test_usd_blend_shapes_and_weights(tmp_path, capsys):
    from pxr import Usd, UsdSkel, UsdValidation

    from devices.arkit import BLENDSHAPES

    take = recorded_take(tmp_path / "take")
    out = tmp_path / "arkit.usda"
    assert main(["export", str(take), "--out", str(out), "--shapes", "arkit"]) == 0
    stage = Usd.Stage.Open(str(out))
    mesh = next(p for p in stage.Traverse() if p.GetTypeName() == "Mesh")
    binding = UsdSkel.BindingAPI(mesh)
    assert list(binding.GetBlendShapesAttr().Get()) == list(BLENDSHAPES)
    animation = UsdSkel.Animation(stage.GetPrimAtPath("/Face/Skeleton/Performance"))
    assert list(animation.GetBlendShapesAttr().Get()) == list(BLENDSHAPES)
    weights = animation.GetBlendShapeWeightsAttr()
    assert weights.GetTimeSamples() == [float(t) for t in range(8)]
    smile = BLENDSHAPES.index("mouthSmileLeft")
    assert [weights.Get(t)[smile] for t in range(8)] == pytest.approx(np.arange(8) / 7, abs=1e-6)
    # the jaw target holds what the engine makes of AU26 at full intensity, sparse
    from faces_core.engine.engine import Engine
    from faces_core.head.load import load_head

    head = load_head()
    jaw = UsdSkel.BlendShape(stage.GetPrimAtPath(mesh.GetPath().AppendChild("jawOpen")))
    idx = np.array(jaw.GetPointIndicesAttr().Get())
    expected = Engine(head).evaluate({"AU26": 1.0}).positions - head.positions
    assert 0 < len(idx) < head.vertex_count
    assert np.allclose(np.array(jaw.GetOffsetsAttr().Get()), expected[idx], atol=1e-6)
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Face"))
    cache.Populate(root, Usd.PrimDefaultPredicate)
    assert [t.HasBlendShapes() for b in cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)
            for t in b.GetSkinningTargets()] == [True, True]      # the face, its brows and lashes
    # the skeleton turns the head about the neck pivot as the engine does, the neck blended
    from pxr import UsdGeom

    from faces_core.engine.pose import HeadPose
    from faces_core.export.shapes import head_rotation, neck_weights

    engine = Engine(head)
    binding = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)[0]
    skeleton = cache.GetSkelQuery(binding.GetSkeleton())
    points = UsdGeom.Mesh(mesh).GetPointsAttr().Get()
    assert binding.GetSkinningTargets()[0].ComputeSkinnedPoints(skeleton.ComputeSkinningTransforms(7.0), points, 7.0)
    rest = np.asarray(head.positions, dtype=np.float64)
    r = HeadPose.rotation(head_rotation(engine, {"AU51": 0.5}))
    w = neck_weights(engine)[:, None]
    turned = (1 - w) * rest + w * ((rest - engine.pose.pivot) @ r.T + engine.pose.pivot)
    assert np.abs(turned).max() > 0 and np.allclose(np.array(points), turned, atol=1e-5)
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    assert not UsdValidation.ValidationContext(validators).Validate(stage)


def test_avatar_options_are_checked_before_any_work(tmp_path, capsys):
    take = recorded_take(tmp_path / "take")
    avatar = build_avatar(tmp_path / "avatar.glb")
    assert main(["export", str(take), "--avatar", str(avatar), "--out", str(tmp_path / "a.usd")]) == 2
    assert "written as .glb or .vrm" in capsys.readouterr().err
    assert main(["export", str(take), "--avatar", str(avatar), "--out", str(tmp_path / "a.glb"),
                 "--shapes", "arkit"]) == 2
    assert "--avatar takes the avatar's own shapes" in capsys.readouterr().err
    vrm = tmp_path / "avatar.vrm"
    vrm.write_bytes(avatar.read_bytes())      # a VRM is a .glb by another name
    assert main(["export", str(take), "--avatar", str(vrm), "--out", str(tmp_path / "a.vrm")]) == 0
    assert gl.GLTF2.load_binary(str(tmp_path / "a.vrm")).animations[0].name == "performance"


def test_baked_stays_the_default_and_can_be_asked_for(tmp_path):
    take = recorded_take(tmp_path / "take")
    for extra, name in (([], "default.glb"), (["--baked"], "baked.glb")):
        assert main(["export", str(take), "--out", str(tmp_path / name), *extra]) == 0
        gltf = gl.GLTF2.load(str(tmp_path / name))
        assert gltf.meshes[0].extras["targetNames"] == [f"frame_{t}" for t in range(8)]
        assert gltf.animations[0].samplers[0].interpolation == gl.ANIM_STEP


def test_a_script_exports_as_named_shapes(tmp_path, capsys):
    """A script (not a take) too: its gaze moves, so the eyes are where the sum misses."""
    from test_export import SCRIPT

    script = tmp_path / "perf.scr"
    script.write_text(SCRIPT)
    out = tmp_path / "perf.glb"
    assert main(["export", str(script), "--out", str(out), "--shapes", "arkit", "--frames", "0:11"]) == 0
    text = capsys.readouterr().out
    assert "wrote 12 frames (0..11)" in text and "52 morph targets (arkit)" in text
    mean = float(text.split("linear approximation: mean ")[1].split(" mm")[0])
    assert 0.0 < mean < 5.0
    validate(out, tmp_path)


GAZE_SCRIPT = """\
GAZE both
START_FRAME 0
END_FRAME 10
START_TARGET 0 0 2
END_TARGET 0.6 0.4 1.5
LAW linear
"""
EYE_LOOKS = [f"eyeLook{way}{side}" for side in ("Left", "Right") for way in ("Up", "Down", "In", "Out")]


def _expected_eye_looks(point):
    """eyeLook* of both eyes looking at `point`, worked out from the eye centres: yaw over
    AU61's 0.5 rad, pitch over AU63's 0.35 rad (the AU table), as ARKit input drives them."""
    from faces_core.engine.engine import Engine
    from faces_core.head.load import load_head

    engine = Engine(load_head(None))
    out = {}
    for eye, side, inward in zip(engine.eyes, ("Left", "Right"), (-1, 1)):
        d = np.asarray(point, dtype=float) - eye.center
        yaw, pitch = np.arctan2(d[0], d[2]), np.arctan2(d[1], np.hypot(d[0], d[2]))
        out[f"eyeLookUp{side}"], out[f"eyeLookDown{side}"] = (min(pitch / 0.35, 1.0), 0.0) if pitch > 0 \
            else (0.0, min(-pitch / 0.4, 1.0))
        turn = min(abs(yaw) / 0.5, 1.0)
        towards_nose = np.sign(yaw) == inward
        out[f"eyeLookIn{side}"], out[f"eyeLookOut{side}"] = (turn, 0.0) if towards_nose else (0.0, turn)
    return out


def test_gaze_goes_out_as_eye_look_shapes(tmp_path, capsys, monkeypatch):
    """The eyes focus on the script's gaze point: --shapes arkit and --avatar carry where they
    look as eyeLook* weights (the inverse of ARKit input), and the linear sum misses the eyes less."""
    from devices.arkit import BLENDSHAPES
    import rig.show.arkit_out as arkit_out

    script = tmp_path / "gaze.scr"
    script.write_text(GAZE_SCRIPT)
    out = tmp_path / "gaze.glb"
    assert main(["export", str(script), "--out", str(out), "--shapes", "arkit"]) == 0
    with_looks = float(capsys.readouterr().out.split("linear approximation: mean ")[1].split(" mm")[0])
    gltf = gl.GLTF2.load(str(out))
    weights = _accessor_array(gltf, gltf.binary_blob(), gltf.animations[0].samplers[0].output).reshape(11, 52)
    expected = _expected_eye_looks((0.6, 0.4, 1.5))
    for name in EYE_LOOKS:
        assert weights[-1, BLENDSHAPES.index(name)] == pytest.approx(expected[name], abs=1e-3), name
    # the subject's left and up: the left eye looks out, the right eye in, both up
    assert weights[-1, BLENDSHAPES.index("eyeLookOutLeft")] > 0.3
    assert weights[-1, BLENDSHAPES.index("eyeLookInRight")] > 0.3
    # at the start the eyes focus on a point 2 units ahead, below them: both turn in and down
    start = _expected_eye_looks((0.0, 0.0, 2.0))
    assert weights[0, [BLENDSHAPES.index(n) for n in EYE_LOOKS]] == pytest.approx([start[n] for n in EYE_LOOKS],
                                                                                  abs=1e-3)
    assert start["eyeLookInLeft"] > 0.05 and start["eyeLookInRight"] > 0.05
    validate(out, tmp_path)

    avatar = build_avatar(tmp_path / "avatar.glb", names=("EyeLookOutLeft", "eyeLookIn_R", "eyeLookUpLeft"))
    animated = tmp_path / "animated.glb"
    assert main(["export", str(script), "--avatar", str(avatar), "--out", str(animated)]) == 0
    assert "3 ARKit shapes matched" in capsys.readouterr().out
    gltf = gl.GLTF2.load(str(animated))
    sampler = [c for c in gltf.animations[0].channels if c.target.path == "weights"][0].sampler
    onto = _accessor_array(gltf, gltf.binary_blob(), gltf.animations[0].samplers[sampler].output).reshape(11, 3)
    assert onto[-1] == pytest.approx([expected["eyeLookOutLeft"], expected["eyeLookInRight"],
                                      expected["eyeLookUpLeft"]], abs=1e-3)

    monkeypatch.setattr(arkit_out.EyeLooks, "of_angles", lambda *args: {})     # the eyes left out
    assert main(["export", str(script), "--out", str(tmp_path / "still.glb"), "--shapes", "arkit"]) == 0
    without = float(capsys.readouterr().out.split("linear approximation: mean ")[1].split(" mm")[0])
    assert with_looks < 0.7 * without


def test_keys_fall_on_whole_frames_at_the_takes_rate(tmp_path):
    """One key per exported frame, the first at 0 s and then 1/fps apart (the take is 30 fps):
    Blender's importer puts a key at its time times the scene's frame rate, so with the
    scene at the take's rate every key lands on a whole frame, the first on frame 0."""
    take = recorded_take(tmp_path / "take")
    avatar = build_avatar(tmp_path / "avatar.glb")
    for name, extra in (("arkit.glb", ["--shapes", "arkit"]), ("baked.glb", ["--baked"]),
                        ("avatar.glb", ["--avatar", str(avatar)])):
        out = tmp_path / f"out-{name}"
        assert main(["export", str(take), "--out", str(out), "--frames", "2:7", *extra]) == 0
        gltf = gl.GLTF2.load(str(out))
        blob = gltf.binary_blob()
        for sampler in gltf.animations[0].samplers:
            times = _accessor_array(gltf, blob, sampler.input)
            assert np.allclose(times * 30, np.arange(6), atol=1e-4), name


def test_aus_shapes_turn_the_eyes_where_they_look(tmp_path, capsys):
    """--shapes aus: AU61L ... AU64R take where each eye looks, as the eyeLook* shapes do."""
    script = tmp_path / "gaze.scr"
    script.write_text(GAZE_SCRIPT)
    out = tmp_path / "aus.glb"
    assert main(["export", str(script), "--out", str(out), "--shapes", "aus"]) == 0
    mean = float(capsys.readouterr().out.split("linear approximation: mean ")[1].split(" mm")[0])
    gltf = gl.GLTF2.load(str(out))
    names = gltf.meshes[0].extras["targetNames"]
    weights = _accessor_array(gltf, gltf.binary_blob(), gltf.animations[0].samplers[0].output).reshape(11, -1)
    expected = _expected_eye_looks((0.6, 0.4, 1.5))
    for au, shape in (("AU61L", "eyeLookOutLeft"), ("AU61R", "eyeLookInRight"), ("AU63L", "eyeLookUpLeft"),
                      ("AU62L", "eyeLookInLeft"), ("AU64R", "eyeLookDownRight")):
        assert weights[-1, names.index(au)] == pytest.approx(expected[shape], abs=1e-3), au
    assert mean < 0.1


def test_too_many_correctives_for_threejs_is_one_line(tmp_path, capsys):
    take = recorded_take(tmp_path / "take")
    out = tmp_path / "many.glb"
    assert main(["export", str(take), "--out", str(out), "--shapes", "arkit", "--correctives", "149"]) == 2
    err = capsys.readouterr().err
    assert "ask for at most 148" in err and len(err.strip().splitlines()) == 1 and not out.exists()
