"""glTF 2.0 (.glb, .gltf) of a baked animation, for three.js, Blender and other viewers.

The head is one mesh (and its brows and lashes a second one, flat ribbons that follow
it through the same morph targets): one vertex array in the engine's vertex order (so a frame read back
is the engine's frame), one primitive per material sharing it, coloured from the palette and double-sided (the
renderer draws both sides of every triangle too: lids and lash lines are seen from behind).
The animation is baked: one morph target per frame (POSITION and NORMAL deltas from the
rest head) and a `weights` channel with STEP interpolation that turns exactly one target
on per frame. Per-action targets would be wrong here: the engine is not linear, and a
viewer adds targets up linearly. Target names go in mesh.extras.targetNames (glTF 2.0
spec, morph targets implementation note). A target whose deltas touch few vertices is a
sparse accessor (its zeros are implied), and identical frames share one accessor. A take
longer than MAX_MORPH_TARGETS frames is written as several meshes (blocks of frames)
sharing the vertex array, each shown only during its frames by a STEP `scale` channel, so
three.js plays it on any WebGL2 device.
Positions stay in head units; the node's scale makes them metres.
"""
from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pygltflib as gl

from faces_base.errors import UserError

from faces_core.export.baked import (METRES_PER_UNIT, BakedFrames, material_colors, triangle_materials,
                                     write_atomically)
from faces_core.export.shapes import MorphAnimation, baked_morphs

GENERATOR = "faces-rig"
#: a normal turned by less than this (radians, about 0.06 degrees) is left out of a target
NORMAL_TOLERANCE = 1e-3
#: a named shape's vertex moved by less than this (head units: 10 micrometres, a twentieth
#: of the linear approximation's mean error) is left out of its target
SHAPE_TOLERANCE = 4e-5
#: a strand vertex moved by less than this (head units: 0.25 micrometres, float noise of the
#: ribbons rebuilt on the moved skin) counts as unmoved
STRAND_TOLERANCE = 1e-6
#: morph targets per mesh that three.js plays on any WebGL2 device. three.js (r187,
#: WebGLMorphtargets.js) keeps a mesh's targets as the layers of one texture array and
#: declares `uniform float morphTargetInfluences[MORPHTARGETS_COUNT]` in its vertex
#: shader; WebGL2 promises only 256 texture layers and 256 vertex uniform vectors, of which
#: three's own vertex uniforms (matrices, skinning, morph texture size) take a share. A
#: longer baked take is written as several meshes of at most this many targets, each shown
#: (scaled to metres) only during its frames.
MAX_MORPH_TARGETS = 200


def morph_blocks(count: int, size: int = MAX_MORPH_TARGETS) -> list[tuple[int, int]]:
    """(start, stop) of each block of at most `size` targets, in order, covering `count`."""
    return [(start, min(start + size, count)) for start in range(0, max(count, 1), size)]


def srgb_to_linear(c: float) -> float:
    """glTF's baseColorFactor is linear; the palette's colours are sRGB like the images."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


class _Blob:
    """The binary buffer being built: views appended at 4-byte boundaries."""

    def __init__(self, gltf: gl.GLTF2):
        self.gltf = gltf
        self.parts: list[bytes] = []
        self.size = 0

    def view(self, data: np.ndarray, target: int | None = None) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        pad = (-self.size) % 4
        if pad:
            self.parts.append(b"\0" * pad)
            self.size += pad
        self.gltf.bufferViews.append(gl.BufferView(buffer=0, byteOffset=self.size, byteLength=len(raw),
                                                   target=target))
        self.parts.append(raw)
        self.size += len(raw)
        return len(self.gltf.bufferViews) - 1

    def accessor(self, accessor: gl.Accessor) -> int:
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    def vec3(self, values: np.ndarray, name: str | None = None) -> int:
        values = np.asarray(values, dtype="<f4")
        return self.accessor(gl.Accessor(
            bufferView=self.view(values, gl.ARRAY_BUFFER), componentType=gl.FLOAT, count=len(values),
            type=gl.VEC3, min=values.min(axis=0).tolist(), max=values.max(axis=0).tolist(), name=name))

    def delta(self, values: np.ndarray, name: str, tolerance: float = 0.0) -> int:
        """A VEC3 delta accessor: sparse when listing the moved vertices is smaller; deltas
        shorter than `tolerance` count as unmoved."""
        values = np.asarray(values, dtype="<f4")
        if tolerance:
            values = np.where(np.linalg.norm(values, axis=1, keepdims=True) < tolerance, 0.0, values).astype("<f4")
        moved = np.flatnonzero(np.any(values != 0.0, axis=1))
        if len(moved) == 0:
            moved = np.array([0])       # a sparse accessor lists at least one element
        n = len(values)
        index_type, index_dtype = (gl.UNSIGNED_SHORT, "<u2") if n <= 0xFFFF else (gl.UNSIGNED_INT, "<u4")
        sparse_bytes = len(moved) * (12 + np.dtype(index_dtype).itemsize)
        lo, hi = values.min(axis=0).tolist(), values.max(axis=0).tolist()
        if sparse_bytes >= n * 12:
            return self.vec3(values, name)
        sparse = gl.Sparse(
            count=len(moved),
            indices=gl.AccessorSparseIndices(bufferView=self.view(moved.astype(index_dtype)),
                                             componentType=index_type),
            values=gl.AccessorSparseValues(bufferView=self.view(values[moved])))
        return self.accessor(gl.Accessor(byteOffset=None, componentType=gl.FLOAT, count=n, type=gl.VEC3, sparse=sparse,
                                         min=lo, max=hi, name=name))

    def bytes(self) -> bytes:
        data = b"".join(self.parts)
        return data + b"\0" * ((-len(data)) % 4)


def build_gltf(baked: BakedFrames, colors: dict | None = None,
               morphs: MorphAnimation | None = None) -> tuple[gl.GLTF2, bytes]:
    """The glTF document and its binary buffer for `baked`: its frames as baked targets, or
    `morphs` (named targets and weight curves over the same frames) when given."""
    head = baked.head
    if baked.positions is None or (morphs is None and baked.normals is None):
        raise ValueError("a glTF export needs the frames' positions and normals (bake with both)")
    if any(b <= a for a, b in zip(baked.frames, baked.frames[1:])):
        raise UserError("a glTF animation needs its frames in increasing order (its keyframe times increase)")
    exact = morphs is None          # baked frames are the engine's to the bit
    target_normals = baked.normals if exact else None
    morphs = morphs if morphs is not None else baked_morphs(baked)
    gltf = gl.GLTF2(asset=gl.Asset(generator=GENERATOR, version="2.0"))
    blob = _Blob(gltf)
    rest = np.asarray(head.positions, dtype=np.float32)
    from faces_core.engine.normals import SurfaceNormals

    normals_of = SurfaceNormals(head.triangles, head.vertex_count)
    rest_normals = normals_of.compute(rest)
    position = blob.vec3(rest, "rest positions")
    normal = blob.vec3(rest_normals, "rest normals")

    names = morphs.names
    target_positions = morphs.positions
    seen: dict[bytes, tuple[int, int]] = {}
    targets = []
    for i, name in enumerate(names):
        dp = (target_positions[i].astype(np.float64) - rest).astype(np.float32)
        shape_normals = target_normals[i] if target_normals is not None else normals_of.compute(target_positions[i])
        dn = (shape_normals.astype(np.float64) - rest_normals).astype(np.float32)
        key = dp.tobytes() + dn.tobytes()
        if key not in seen:
            seen[key] = (blob.delta(dp, f"{name} positions", 0.0 if exact else SHAPE_TOLERANCE),
                         blob.delta(dn, f"{name} normals", NORMAL_TOLERANCE))
        p, q = seen[key]
        targets.append({gl.POSITION: p, gl.NORMAL: q})

    palette = material_colors(head, colors)
    # Colours per vertex, blended across the lip and brow borders, so a viewer shows a
    # smooth border instead of the zigzag of the triangles (COLOR_0 times a white factor).
    from faces_core.render.regions import blended_colors

    linear = np.vectorize(srgb_to_linear)(blended_colors(head, palette).astype(np.float64)).astype(np.float32)
    color = blob.accessor(gl.Accessor(bufferView=blob.view(np.c_[linear, np.ones(len(linear), np.float32)],
                                                           gl.ARRAY_BUFFER),
                                      componentType=gl.FLOAT, count=len(linear), type=gl.VEC4,
                                      name="vertex colours"))
    tri_material = triangle_materials(head)
    triangles = np.asarray(head.triangles, dtype=np.int64)
    index_dtype, index_type = ("<u2", gl.UNSIGNED_SHORT) if head.vertex_count <= 0xFFFF else ("<u4", gl.UNSIGNED_INT)
    parts = []          # (indices accessor, material) of each primitive, shared by every block
    for m, material in enumerate(head.material_names):
        chosen = triangles[tri_material == m]
        if not len(chosen):
            continue
        gltf.materials.append(gl.Material(
            name=material, doubleSided=True, pbrMetallicRoughness=gl.PbrMetallicRoughness(
                baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=0.25 if material in
                ("sclera", "iris", "pupil", "teeth") else 0.6)))
        flat = chosen.reshape(-1).astype(index_dtype)
        parts.append((blob.accessor(gl.Accessor(
            bufferView=blob.view(flat, gl.ELEMENT_ARRAY_BUFFER), componentType=index_type, count=len(flat),
            type=gl.SCALAR, min=[int(flat.min())], max=[int(flat.max())], name=f"{material} triangles")),
            len(gltf.materials) - 1))

    blocks = morph_blocks(len(names))
    if len(blocks) > 1 and not exact:
        raise UserError(f"{len(names)} morph targets: three.js on WebGL2 takes at most {MAX_MORPH_TARGETS} "
                        "per mesh; ask for fewer --correctives")
    block_nodes: list[list[int]] = []     # per block: its head node, and its brows and lashes node
    strand_parts: dict = {}
    for start, stop in blocks:
        shown = start == 0      # without the animation a viewer shows the first frame
        weights = [float(w) for w in morphs.weights[0, start:stop]]
        label = head.name or "head"
        if len(blocks) > 1:
            label += f" frames {morphs.frames[start]}-{morphs.frames[stop - 1]}"
        gltf.meshes.append(gl.Mesh(name=label, weights=weights, extras={"targetNames": names[start:stop]}, primitives=[
            gl.Primitive(attributes=gl.Attributes(POSITION=position, NORMAL=normal, COLOR_0=color), indices=indices,
                         material=material, targets=[dict(t) for t in targets[start:stop]])
            for indices, material in parts]))
        gltf.nodes.append(gl.Node(name=label, mesh=len(gltf.meshes) - 1,
                                  scale=[METRES_PER_UNIT if shown else 0.0] * 3))
        nodes = [len(gltf.nodes) - 1]
        if _add_strands(gltf, blob, head, target_positions[start:stop], names[start:stop], weights, colors,
                        STRAND_TOLERANCE if exact else SHAPE_TOLERANCE, strand_parts, shown):
            nodes.append(len(gltf.nodes) - 1)
        block_nodes.append(nodes)
    meshes = block_nodes[0]
    posed = morphs.rotations is not None and morphs.pivot is not None
    if posed:
        _add_neck(gltf, blob, morphs, meshes)
    gltf.scenes.append(gl.Scene(nodes=[0, len(gltf.nodes) - 3] if posed else
                                [node for nodes in block_nodes for node in nodes]))
    gltf.scene = 0

    interpolation = gl.ANIM_STEP if morphs.interpolation == "STEP" else gl.ANIM_LINEAR
    animation = gl.Animation(name="performance")
    gltf.animations.append(animation)
    time_acc = None
    for (start, stop), nodes in zip(blocks, block_nodes):
        time_acc, out_acc = weight_curves(blob, morphs.times, morphs.weights[:, start:stop], time_acc)
        animation.samplers.append(gl.AnimationSampler(input=time_acc, output=out_acc, interpolation=interpolation))
        animation.channels += [gl.AnimationChannel(sampler=len(animation.samplers) - 1,
                                                   target=gl.AnimationChannelTarget(node=node, path=gl.WEIGHTS))
                               for node in nodes]
    if len(blocks) > 1:         # each block's nodes are shown (scaled to metres) only during its frames
        for (start, stop), nodes in zip(blocks, block_nodes):
            scale = np.zeros((len(morphs.times), 3), dtype="<f4")
            scale[start:stop] = METRES_PER_UNIT
            shown = blob.accessor(gl.Accessor(bufferView=blob.view(scale), componentType=gl.FLOAT, count=len(scale),
                                              type=gl.VEC3, name=f"frames {morphs.frames[start]}- shown"))
            animation.samplers.append(gl.AnimationSampler(input=time_acc, output=shown, interpolation=gl.ANIM_STEP))
            animation.channels += [gl.AnimationChannel(sampler=len(animation.samplers) - 1,
                                                       target=gl.AnimationChannelTarget(node=node, path=gl.SCALE))
                                   for node in nodes]
    if posed:
        from faces_core.export.avatar import quaternion

        quats = np.array([quaternion(r) for r in morphs.rotations], dtype="<f4")
        rotation = blob.accessor(gl.Accessor(bufferView=blob.view(quats), componentType=gl.FLOAT,
                                             count=len(quats), type=gl.VEC4, name="head rotation"))
        animation.samplers.append(gl.AnimationSampler(input=time_acc, output=rotation, interpolation=gl.ANIM_LINEAR))
        animation.channels.append(gl.AnimationChannel(sampler=len(animation.samplers) - 1,
                                                      target=gl.AnimationChannelTarget(
            node=len(gltf.nodes) - 1, path=gl.ROTATION)))
    data = blob.bytes()
    gltf.buffers.append(gl.Buffer(byteLength=len(data)))
    return gltf, data


def _add_neck(gltf: gl.GLTF2, blob: _Blob, morphs: MorphAnimation, meshes: list[int]) -> None:
    """The head turns about the neck as the engine turns it: a skin of two joints at the
    neck pivot, `neck base` (still) and `neck` (turning, animated), each vertex weighted by
    the head's neck weights (0 on the lowest neck row, 1 on the head, between on the neck);
    the brows and lashes follow the head. Nodes: face (metres) > neck base > neck."""
    pivot = [float(c) for c in morphs.pivot]
    inverse_bind = np.eye(4, dtype="<f4")
    inverse_bind[3, :3] = [-c for c in pivot]       # column-major: translate by -pivot
    ibm = blob.accessor(gl.Accessor(bufferView=blob.view(np.stack([inverse_bind, inverse_bind])),
                                    componentType=gl.FLOAT, count=2, type=gl.MAT4, name="neck bind"))
    weights = np.ones(morphs.head.vertex_count, dtype=np.float32) if morphs.neck_weights is None \
        else np.asarray(morphs.neck_weights, dtype=np.float32)
    first = len(gltf.nodes)
    gltf.nodes.append(gl.Node(name="face", scale=[METRES_PER_UNIT] * 3, children=[first + 1]))
    gltf.nodes.append(gl.Node(name="neck base", translation=pivot, children=[first + 2]))
    gltf.nodes.append(gl.Node(name="neck"))
    gltf.skins.append(gl.Skin(name="neck", joints=[first + 1, first + 2], inverseBindMatrices=ibm,
                              skeleton=first + 1))
    n = morphs.head.vertex_count
    weights = np.rint(weights * 255.0).astype(np.uint8)
    joints = np.zeros((n, 4), dtype=np.uint8)           # unused slots: joint 0 at weight 0
    share = np.zeros((n, 4), dtype=np.uint8)
    head, still = weights == 255, weights == 0
    bend = ~head & ~still
    joints[head, 0], share[head, 0] = 1, 255
    share[still, 0] = 255
    joints[bend, 1] = 1
    share[bend, 0], share[bend, 1] = 255 - weights[bend], weights[bend]
    joint_acc = blob.accessor(gl.Accessor(bufferView=blob.view(joints, gl.ARRAY_BUFFER),
                                          componentType=gl.UNSIGNED_BYTE, count=n, type=gl.VEC4, name="neck joints"))
    share_acc = blob.accessor(gl.Accessor(bufferView=blob.view(share, gl.ARRAY_BUFFER), normalized=True,
                                          componentType=gl.UNSIGNED_BYTE, count=n, type=gl.VEC4, name="neck weights"))
    gltf.nodes[meshes[0]].scale = None
    gltf.nodes[meshes[0]].skin = 0
    for primitive in gltf.meshes[gltf.nodes[meshes[0]].mesh].primitives:
        primitive.attributes.JOINTS_0 = joint_acc
        primitive.attributes.WEIGHTS_0 = share_acc
    for node in meshes[1:]:             # the brows and lashes turn with the head, rigidly
        gltf.nodes[node].scale = None
        gltf.nodes[node].translation = [-c for c in pivot]
        gltf.nodes[first + 2].children = [*(gltf.nodes[first + 2].children or []), node]


def _add_strands(gltf: gl.GLTF2, blob: _Blob, head, target_positions: np.ndarray, names: list[str],
                 weights: list[float], colors: dict | None, tolerance: float = STRAND_TOLERANCE,
                 shared: dict | None = None, shown: bool = True) -> bool:
    """The natural look's brows and lashes (faces_core/render/hair.py) as a mesh of flat
    ribbons in the hair colour, with the head's morph targets, so they ride on the skin in
    the viewer too; `shared` keeps the ribbons' rest, triangles and material for the next
    block of targets. False when the head grows none."""
    from faces_core.render.hair import flat_ribbons, head_strands, ribbon_indices

    shared = {} if shared is None else shared
    if "strands" not in shared:
        shared["strands"] = head_strands(head)
    strands = shared["strands"]
    if strands is None:
        return False
    rest = flat_ribbons(strands, head.positions)
    first_block = "position" not in shared
    if first_block:
        shared["position"] = blob.vec3(rest, "strand rest positions")
    targets = [{gl.POSITION: blob.delta(flat_ribbons(strands, target_positions[i]) - rest, f"{name} strands",
                                         tolerance)}
               for i, name in enumerate(names)]
    if first_block:
        index = ribbon_indices(strands.count).astype("<u4")
        indices = blob.accessor(gl.Accessor(bufferView=blob.view(index, gl.ELEMENT_ARRAY_BUFFER),
                                            componentType=gl.UNSIGNED_INT, count=len(index), type=gl.SCALAR,
                                            min=[int(index.min())], max=[int(index.max())],
                                            name="strand triangles"))
        hair = material_colors(head, colors).get("hair", (0.22, 0.13, 0.08))
        r, g, b = (srgb_to_linear(float(c)) for c in hair)
        gltf.materials.append(gl.Material(name="strands", doubleSided=True,
                                          pbrMetallicRoughness=gl.PbrMetallicRoughness(
                                              baseColorFactor=[r, g, b, 1.0], metallicFactor=0.0,
                                              roughnessFactor=0.5)))
        shared["indices"], shared["material"] = indices, len(gltf.materials) - 1
    _add_strand_mesh(gltf, shared, names, weights, targets, shown)
    return True


def _add_strand_mesh(gltf: gl.GLTF2, shared: dict, names: list[str], weights: list[float], targets: list[dict],
                     shown: bool) -> None:
    gltf.meshes.append(gl.Mesh(name="brows and lashes", weights=list(weights), extras={"targetNames": names},
                               primitives=[gl.Primitive(attributes=gl.Attributes(POSITION=shared["position"]),
                                                        indices=shared["indices"], material=shared["material"],
                                                        targets=targets)]))
    gltf.nodes.append(gl.Node(name="brows and lashes", mesh=len(gltf.meshes) - 1,
                              scale=[METRES_PER_UNIT if shown else 0.0] * 3))


def weight_curves(blob: _Blob, times: np.ndarray, weights: np.ndarray,
                  time_acc: int | None = None) -> tuple[int, int]:
    """The keyframe times (`time_acc` when already written) and weights accessors of a
    `weights` channel (F x T values, frame by frame); sparse when most weights are zero
    (baked frames: one target on per frame)."""
    times = np.asarray(times, dtype="<f4")
    f = len(times)
    if time_acc is None:
        time_acc = blob.accessor(gl.Accessor(bufferView=blob.view(times), componentType=gl.FLOAT, count=f,
                                             type=gl.SCALAR, min=[float(times[0])], max=[float(times[-1])],
                                             name="frame times"))
    flat = np.asarray(weights, dtype="<f4").reshape(-1)
    nonzero = np.flatnonzero(flat)
    if 0 < len(nonzero) and len(nonzero) * 8 < len(flat) * 4:
        out_acc = blob.accessor(gl.Accessor(
            byteOffset=None, componentType=gl.FLOAT, count=len(flat), type=gl.SCALAR, name="target weights",
            sparse=gl.Sparse(count=len(nonzero), indices=gl.AccessorSparseIndices(
                bufferView=blob.view(nonzero.astype("<u4")), componentType=gl.UNSIGNED_INT),
                values=gl.AccessorSparseValues(bufferView=blob.view(flat[nonzero])))))
    else:
        out_acc = blob.accessor(gl.Accessor(bufferView=blob.view(flat), componentType=gl.FLOAT, count=len(flat),
                                            type=gl.SCALAR, name="target weights"))
    return time_acc, out_acc


def write_gltf(baked: BakedFrames, path: str | Path, colors: dict | None = None,
               morphs: MorphAnimation | None = None) -> None:
    """Write a .glb (one binary file) or .gltf (JSON with the buffer as a data URI)."""
    path = Path(path)
    gltf, data = build_gltf(baked, colors, morphs)
    if path.suffix.lower() == ".glb":
        gltf.set_binary_blob(data)
        write_atomically(path, lambda tmp: gltf.save_binary(str(tmp)), "glTF file")
    else:
        gltf.buffers[0].uri = gl.DATA_URI_HEADER + base64.b64encode(data).decode("ascii")
        write_atomically(path, lambda tmp: gltf.save_json(str(tmp)), "glTF file")
