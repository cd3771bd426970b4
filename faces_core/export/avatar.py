"""A take's ARKit weights written onto a user's glTF/VRM avatar as an animation.

An avatar with ARKit-named morph targets (Ready Player Me's camelCase, PerfectSync's
PascalCase, or "_L"/"_R" suffixes) gets one `weights` channel per node of a mesh with such
targets, LINEAR over the take's times; its head node, when it has one, gets the head's
rotation on top of its rest rotation. Names are read from mesh.extras.targetNames (the glTF
convention) and matched case-insensitively. Nothing else of the file changes.
"""
from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pygltflib as gl

from faces_base.errors import UserError
from faces_core.export.baked import write_atomically

#: node names taken for the head when the file names no VRM humanoid head bone
HEAD_NODE_NAMES = ("head", "j_bip_c_head", "mixamorig:head", "bip01_head", "head_jnt")


@dataclass
class AvatarReport:
    matched: list[str] = field(default_factory=list)    # ARKit names found on the avatar
    missing: list[str] = field(default_factory=list)    # ARKit names it lacks
    head_node: str | None = None


def shape_key(name: str) -> str:
    """The name compared: lower case, '_L'/'_R' read as Left/Right, separators dropped."""
    name = re.sub(r"[_.\-\s]([LR])$", lambda m: "left" if m.group(1) in "Ll" else "right", name.strip())
    return re.sub(r"[^0-9a-z]", "", name.lower())


def quaternion(rotation_vector: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of a rotation vector (radians about its axis)."""
    v = np.asarray(rotation_vector, dtype=np.float64)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    return np.r_[np.sin(angle / 2) * v / angle, np.cos(angle / 2)]


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quaternion product a * b, (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def _head_node(gltf: gl.GLTF2) -> int | None:
    for ext in (gltf.extensions or {}).values():      # VRM 1.0 humanBones.head.node, VRM 0 list
        humanoid = ext.get("humanoid", {}) if isinstance(ext, dict) else {}
        bones = humanoid.get("humanBones", {})
        if isinstance(bones, dict) and isinstance(bones.get("head"), dict) and "node" in bones["head"]:
            return int(bones["head"]["node"])
        if isinstance(bones, list):
            for bone in bones:
                if isinstance(bone, dict) and bone.get("bone") == "head" and "node" in bone:
                    return int(bone["node"])
    for i, node in enumerate(gltf.nodes):
        if (node.name or "").lower() in HEAD_NODE_NAMES:
            return i
    return None


def animate_avatar(avatar: str | Path, out: str | Path, names: Sequence[str], times: np.ndarray,
                   weights: np.ndarray, head_rotations: Sequence[np.ndarray] | None = None,
                   animation_name: str = "performance") -> AvatarReport:
    """Write `avatar` with the weights (F x len(names)) and head rotations (rotation vectors,
    radians) as an animation to `out`; report which names it has and lacks."""
    avatar, out = Path(avatar), Path(out)
    if not avatar.is_file():
        raise UserError(f"{avatar}: avatar file not found")
    try:
        with open(avatar, "rb") as f:
            binary = f.read(4) == b"glTF"      # .glb and .vrm are the binary container
        gltf = gl.GLTF2.load_binary(str(avatar)) if binary else gl.GLTF2.load_json(str(avatar))
    except Exception as exc:      # pygltflib raises whatever its parser met
        raise UserError(f"{avatar}: not a glTF/VRM file ({exc})") from None
    if gltf is None or not gltf.meshes:
        raise UserError(f"{avatar}: not a glTF/VRM file with a mesh")
    if len(gltf.buffers) > 1 or any(b.uri for b in gltf.buffers):
        raise UserError(f"{avatar}: expected a binary .glb/.vrm with its one buffer inside")
    blob = bytearray(gltf.binary_blob() or b"")
    weights = np.asarray(weights, dtype=np.float32)
    times = np.asarray(times, dtype="<f4")
    index = {shape_key(name): i for i, name in enumerate(names)}

    def add(data: np.ndarray, type_: str, **extra) -> int:
        blob.extend(b"\0" * ((-len(blob)) % 4))
        raw = np.ascontiguousarray(data, dtype="<f4").tobytes()
        gltf.bufferViews.append(gl.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(raw)))
        blob.extend(raw)
        count = len(data) if type_ == gl.SCALAR and np.ndim(data) == 1 else len(data)
        gltf.accessors.append(gl.Accessor(bufferView=len(gltf.bufferViews) - 1, componentType=gl.FLOAT,
                                          count=count, type=type_, **extra))
        return len(gltf.accessors) - 1

    time_acc = add(times, gl.SCALAR, min=[float(times[0])], max=[float(times[-1])])
    report = AvatarReport()
    found: set[int] = set()
    samplers, channels = [], []
    for m, mesh in enumerate(gltf.meshes):
        targets = (mesh.extras or {}).get("targetNames") if isinstance(mesh.extras, dict) else None
        if not targets:
            continue
        columns = [index.get(shape_key(str(t))) for t in targets]
        if not any(c is not None for c in columns):
            continue
        found.update(c for c in columns if c is not None)
        values = np.zeros((len(times), len(targets)), dtype=np.float32)
        for j, c in enumerate(columns):
            if c is not None:
                values[:, j] = weights[:, c]
        output = add(values.reshape(-1), gl.SCALAR)
        samplers.append(gl.AnimationSampler(input=time_acc, output=output, interpolation=gl.ANIM_LINEAR))
        for n, node in enumerate(gltf.nodes):
            if node.mesh == m:
                channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                                    target=gl.AnimationChannelTarget(node=n, path=gl.WEIGHTS)))
    head = _head_node(gltf)
    if head is not None and head_rotations is not None:
        rest = np.asarray(gltf.nodes[head].rotation or [0.0, 0.0, 0.0, 1.0], dtype=np.float64)
        quats = np.array([multiply(rest, quaternion(r)) for r in head_rotations])
        samplers.append(gl.AnimationSampler(input=time_acc, output=add(quats, gl.VEC4),
                                            interpolation=gl.ANIM_LINEAR))
        channels.append(gl.AnimationChannel(sampler=len(samplers) - 1,
                                            target=gl.AnimationChannelTarget(node=head, path=gl.ROTATION)))
        report.head_node = gltf.nodes[head].name or f"node {head}"
    report.matched = [names[i] for i in sorted(found)]
    report.missing = [name for i, name in enumerate(names) if i not in found]
    if not channels:
        raise UserError(f"{avatar}: no morph target named like an ARKit blendshape (mesh.extras.targetNames) "
                        "and no head node to animate")
    gltf.animations.append(gl.Animation(name=animation_name, samplers=samplers, channels=channels))
    blob.extend(b"\0" * ((-len(blob)) % 4))
    gltf.buffers[0].byteLength = len(blob)
    gltf.set_binary_blob(bytes(blob))
    write_atomically(out, lambda tmp: gltf.save_binary(str(tmp)), "animated avatar")
    return report
