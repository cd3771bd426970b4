"""USD (.usd binary crate, .usda text) of a baked animation: a mesh whose points are
time-sampled, one sample per frame at its frame number, timeCodesPerSecond = fps.

Blender's Mesh Sequence Cache modifier (added by its USD import) plays such points.
The mesh is not subdivided (USD's default scheme is Catmull-Clark), carries each vertex's
material colour as displayColor, and the stage says Y is up and one unit is 0.25 m.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from faces_core.export.baked import (METRES_PER_UNIT, BakedFrames, material_colors,
                                     write_atomically)


def _prim_name(name: str) -> str:
    cleaned = "".join(c if c.isalnum() or c == "_" else "_" for c in name) or "head"
    return cleaned if not cleaned[0].isdigit() else "_" + cleaned


def write_usd(baked: BakedFrames, path: str | Path, colors: dict | None = None) -> None:
    """Write the stage; the suffix (.usd or .usda) chooses binary or text."""
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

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
        root = UsdGeom.Xform.Define(stage, "/Face")
        stage.SetDefaultPrim(root.GetPrim())
        mesh = UsdGeom.Mesh.Define(stage, Sdf.Path("/Face").AppendChild(_prim_name(head.name)))
        triangles = np.asarray(head.triangles, dtype=np.int32)
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(triangles), 3, dtype=np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(triangles.reshape(-1)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
        color = mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
        color.Set(Vt.Vec3fArray.FromNumpy(vertex_rgb))
        points = mesh.CreatePointsAttr()
        extent = mesh.CreateExtentAttr()
        for t, frame in zip(baked.frames, baked.positions):
            code = Usd.TimeCode(float(t))
            points.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(frame, dtype=np.float32)), code)
            extent.Set(Vt.Vec3fArray([Gf.Vec3f(*map(float, frame.min(axis=0))),
                                      Gf.Vec3f(*map(float, frame.max(axis=0)))]), code)
        stage.GetRootLayer().Save()

    write_atomically(path, write, "USD file")
