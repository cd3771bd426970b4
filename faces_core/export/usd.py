"""USD (.usd binary crate, .usda text) of a baked animation: a mesh whose points are
time-sampled, one sample per frame at its frame number, timeCodesPerSecond = fps.

Blender's Mesh Sequence Cache modifier (added by its USD import) plays such points.
The mesh is not subdivided (USD's default scheme is Catmull-Clark), carries each vertex's
material colour as displayColor, and the stage says Y is up and one unit is 0.25 m.
The natural look's brows and lashes (faces_core/render/hair.py) are a second mesh,
"brows_and_lashes", of flat double-sided ribbons in the hair colour, as in the glTF
export: their points time-sampled with the face's, or with morphs one blend shape per
target, driven by the same animation.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from faces_core.export.baked import (METRES_PER_UNIT, BakedFrames, material_colors,
                                     write_atomically)
from faces_core.export.shapes import MorphAnimation


def _prim_name(name: str) -> str:
    cleaned = "".join(c if c.isalnum() or c == "_" else "_" for c in name) or "head"
    return cleaned if not cleaned[0].isdigit() else "_" + cleaned


def write_usd(baked: BakedFrames, path: str | Path, colors: dict | None = None,
              morphs: MorphAnimation | None = None) -> None:
    """Write the stage; the suffix (.usd or .usda) chooses binary or text. With `morphs` the
    mesh carries named UsdSkel blendShapes and a SkelAnimation of their weights instead."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

    path = Path(path)
    head = baked.head
    if baked.positions is None:
        raise ValueError("a USD export needs the frames' positions (bake with geometry)")
    palette = material_colors(head, colors)
    from faces_core.render.regions import blended_colors

    vertex_rgb = blended_colors(head, palette)   # smooth across the lip and brow borders

    def write(tmp: Path) -> None:
        stage = Usd.Stage.CreateNew(str(tmp))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(stage, METRES_PER_UNIT)
        stage.SetTimeCodesPerSecond(baked.fps)
        stage.SetFramesPerSecond(baked.fps)
        stage.SetStartTimeCode(baked.frames[0])
        stage.SetEndTimeCode(baked.frames[-1])
        root = UsdSkel.Root.Define(stage, "/Face") if morphs is not None else UsdGeom.Xform.Define(stage, "/Face")
        stage.SetDefaultPrim(root.GetPrim())
        mesh = UsdGeom.Mesh.Define(stage, Sdf.Path("/Face").AppendChild(_prim_name(head.name)))
        triangles = np.asarray(head.triangles, dtype=np.int32)
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(triangles), 3, dtype=np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(triangles.reshape(-1)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
        color = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
        color.Set(Vt.Vec3fArray.FromNumpy(vertex_rgb))
        strands = _strand_mesh(stage, head, palette)
        if morphs is not None:
            _blend_shapes(stage, mesh, morphs, strands)
            stage.GetRootLayer().Save()
            return
        points = mesh.CreatePointsAttr()
        extent = mesh.CreateExtentAttr()
        for t, frame in zip(baked.frames, baked.positions):
            code = Usd.TimeCode(float(t))
            points.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(frame, dtype=np.float32)), code)
            extent.Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, frame.min(axis=0))),
                                      Gf.Vec3f(*map(float, frame.max(axis=0)))]), code)
        if strands is not None:
            _time_sampled(strands[0], [strands[1](frame) for frame in baked.positions], baked.frames)
        stage.GetRootLayer().Save()

    write_atomically(path, write, "USD file")


def _strand_mesh(stage, head, palette: dict):
    """(the brows-and-lashes mesh, positions -> its ribbon corners, the strands), or None
    when the head grows no strands."""
    from pxr import Sdf, UsdGeom, Vt

    from faces_core.render.hair import flat_ribbons, head_strands, ribbon_indices

    strands = head_strands(head)
    if strands is None:
        return None
    mesh = UsdGeom.Mesh.Define(stage, Sdf.Path("/Face/brows_and_lashes"))
    index = ribbon_indices(strands.count)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(index) // 3, 3, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(index.astype(np.int32)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    hair = np.asarray(palette.get("hair", (0.22, 0.13, 0.08)), dtype=np.float32)
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray.FromNumpy(hair[None, :]))
    return mesh, (lambda positions: flat_ribbons(strands, positions)), strands


def _time_sampled(mesh, frames: list[np.ndarray], times) -> None:
    """A mesh's points and extent, one time sample per frame."""
    from pxr import Gf, Usd, Vt

    points, extent = mesh.CreatePointsAttr(), mesh.CreateExtentAttr()
    for t, frame in zip(times, frames):
        code = Usd.TimeCode(float(t))
        points.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(frame, dtype=np.float32)), code)
        extent.Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, frame.min(axis=0))),
                                  Gf.Vec3f(*map(float, frame.max(axis=0)))]), code)


def _blend_shapes(stage, mesh, morphs: MorphAnimation, strands=None) -> None:
    """UsdSkel: one BlendShape per target (sparse: pointIndices of the moved vertices), a
    two-joint skeleton at the neck pivot (a still base, a turning neck; each vertex weighted
    as the engine bends the neck) that carries the head's rotation, and a SkelAnimation
    with the weights and the rotation time-sampled once per frame."""
    from pxr import Gf, Sdf, Usd, UsdSkel, Vt

    from faces_core.export.avatar import quaternion

    rest = np.asarray(morphs.head.positions, dtype=np.float32)
    points = mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(rest))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, rest.min(axis=0))),
                                         Gf.Vec3f(*map(float, rest.max(axis=0)))]))
    del points
    tokens = [_prim_name(name) for name in morphs.names]
    shape_paths = []
    for token, delta in zip(tokens, morphs.deltas):
        shape = UsdSkel.BlendShape.Define(stage, mesh.GetPath().AppendChild(token))
        moved = np.flatnonzero(np.any(delta != 0.0, axis=1))
        if len(moved) == 0:
            moved = np.array([0])
        shape.CreateOffsetsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(delta[moved])))
        shape.CreatePointIndicesAttr(Vt.IntArray.FromNumpy(moved.astype(np.int32)))
        shape_paths.append(shape.GetPath())
    pivot = np.zeros(3) if morphs.pivot is None else np.asarray(morphs.pivot, dtype=np.float64)
    bind = Gf.Matrix4d().SetTranslate(Gf.Vec3d(*map(float, pivot)))
    joints = Vt.TokenArray(["neck_base", "neck_base/neck"])   # the neck base stays, the neck turns
    skeleton = UsdSkel.Skeleton.Define(stage, "/Face/Skeleton")
    skeleton.CreateJointsAttr(joints)
    skeleton.CreateBindTransformsAttr(Vt.Matrix4dArray([bind, bind]))
    skeleton.CreateRestTransformsAttr(Vt.Matrix4dArray([bind, Gf.Matrix4d(1.0)]))
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skeleton.GetPath()])
    binding.CreateBlendShapesAttr(Vt.TokenArray(tokens))
    binding.CreateBlendShapeTargetsRel().SetTargets(shape_paths)
    n = morphs.head.vertex_count
    share = np.ones(n, dtype=np.float32) if morphs.neck_weights is None else \
        np.asarray(morphs.neck_weights, dtype=np.float32)
    binding.CreateJointIndicesPrimvar(constant=False, elementSize=2).Set(
        Vt.IntArray.FromNumpy(np.tile(np.array([0, 1], dtype=np.int32), n)))
    binding.CreateJointWeightsPrimvar(constant=False, elementSize=2).Set(
        Vt.FloatArray.FromNumpy(np.ascontiguousarray(np.c_[1.0 - share, share].reshape(-1))))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    animation = UsdSkel.Animation.Define(stage, "/Face/Skeleton/Performance")
    animation.CreateJointsAttr(joints)
    animation.CreateBlendShapesAttr(Vt.TokenArray(tokens))
    animation.CreateTranslationsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, pivot)), Gf.Vec3f(0.0, 0.0, 0.0)]))
    animation.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1.0, 1.0, 1.0)] * 2))
    rotations = animation.CreateRotationsAttr()
    weights = animation.CreateBlendShapeWeightsAttr()
    for i, t in enumerate(morphs.frames):
        code = Usd.TimeCode(float(t))
        weights.Set(Vt.FloatArray.FromNumpy(np.ascontiguousarray(morphs.weights[i], dtype=np.float32)), code)
        x, y, z, w = quaternion(morphs.rotations[i]) if morphs.rotations is not None else (0.0, 0.0, 0.0, 1.0)
        rotations.Set(Vt.QuatfArray([Gf.Quatf(1.0), Gf.Quatf(float(w), float(x), float(y), float(z))]), code)
    UsdSkel.BindingAPI.Apply(skeleton.GetPrim()).CreateAnimationSourceRel().SetTargets(
        [Sdf.Path(animation.GetPath())])
    if strands is not None:
        _strand_blend_shapes(stage, strands, morphs, tokens, skeleton, share)


def _strand_blend_shapes(stage, strands, morphs: MorphAnimation, tokens: list[str], skeleton,
                         share: np.ndarray) -> None:
    """The brows and lashes under the face's skeleton: one blend shape per target (the
    ribbons rebuilt on the skin the target moves), each ribbon turning with the neck as
    the skin it grows on does."""
    from pxr import Gf, UsdSkel, Vt

    mesh, ribbons, grown = strands
    rest_skin = np.asarray(morphs.head.positions, dtype=np.float64)
    rest = ribbons(rest_skin)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(rest))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, rest.min(axis=0))),
                                         Gf.Vec3f(*map(float, rest.max(axis=0)))]))
    paths = []
    for token, delta in zip(tokens, morphs.deltas):
        moved = ribbons(rest_skin + delta) - rest
        keep = np.flatnonzero(np.abs(moved).max(axis=1) > 1e-6)
        keep = keep if len(keep) else np.array([0])
        shape = UsdSkel.BlendShape.Define(stage, mesh.GetPath().AppendChild(token))
        shape.CreateOffsetsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(moved[keep], dtype=np.float32)))
        shape.CreatePointIndicesAttr(Vt.IntArray.FromNumpy(keep.astype(np.int32)))
        paths.append(shape.GetPath())
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skeleton.GetPath()])
    binding.CreateBlendShapesAttr(Vt.TokenArray(tokens))
    binding.CreateBlendShapeTargetsRel().SetTargets(paths)
    per_strand = share[grown.triangles].mean(axis=1).astype(np.float32)
    neck = np.repeat(per_strand, len(rest) // grown.count)
    binding.CreateJointIndicesPrimvar(constant=False, elementSize=2).Set(
        Vt.IntArray.FromNumpy(np.tile(np.array([0, 1], dtype=np.int32), len(rest))))
    binding.CreateJointWeightsPrimvar(constant=False, elementSize=2).Set(
        Vt.FloatArray.FromNumpy(np.ascontiguousarray(np.c_[1.0 - neck, neck].reshape(-1))))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
