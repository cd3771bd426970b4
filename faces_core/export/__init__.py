"""Exporting an animation for other tools, format by suffix [issue: face data out].

    from faces_core.animate.animation import load_animation
    from faces_core.export import export_animation
    export_animation(load_animation("smile.scr"), "smile.glb")

| suffix          | what is written                                                  |
|-----------------|------------------------------------------------------------------|
| .glb, .gltf     | glTF 2.0: the head, one baked morph target per frame, STEP weights;
|                 | or named targets (ARKit, AUs) and weight curves (faces_core.export.shapes) |
| .usd, .usda     | USD mesh with time-sampled points, one sample per frame          |
| .pc2            | Blender point cache, and the rest head as an OBJ beside it       |
| .csv            | OpenFace-style CSV of the action units, gaze and head pose       |
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from faces_base.errors import UserError
from faces_core.export.baked import BakedFrames, FrameSource, bake, frame_numbers, frame_positions
from faces_core.export.shapes import MorphAnimation

SUFFIXES = (".glb", ".gltf", ".usd", ".usda", ".pc2", ".csv")


def export_format(path: str | Path) -> str:
    """The format a file name asks for ("gltf", "usd", "pc2" or "csv"); else a clear error."""
    suffix = Path(path).suffix.lower()
    kinds = {".glb": "gltf", ".gltf": "gltf", ".usd": "usd", ".usda": "usd", ".pc2": "pc2", ".csv": "csv"}
    if suffix not in kinds:
        raise UserError(f"{path}: cannot export to {suffix or 'a file without a suffix'}; "
                        f"expected one of {', '.join(SUFFIXES)}")
    return kinds[suffix]


def write_baked(baked: BakedFrames, path: str | Path, *, colors: dict | None = None,
                engine=None, aus: str = "openface", morphs: MorphAnimation | None = None) -> list[Path]:
    """Write baked frames to `path` in the format its suffix names; returns the files written.
    With `morphs` a glTF file carries those named targets and weights instead of the frames."""
    path = Path(path)
    kind = export_format(path)
    if morphs is not None and kind not in ("gltf", "usd"):
        raise UserError(f"{path}: named shapes are written to .glb, .gltf, .usd or .usda, not {path.suffix}")
    if kind == "gltf":
        from faces_core.export.gltf import write_gltf

        write_gltf(baked, path, colors, morphs)
    elif kind == "usd":
        from faces_core.export.usd import write_usd

        write_usd(baked, path, colors, morphs)
    elif kind == "pc2":
        from faces_core.export.pc2 import write_pc2

        return [path, write_pc2(baked, path)]
    else:
        from faces_core.export.openface_csv import write_openface_csv

        write_openface_csv(baked, path, engine, aus)
    return [path]


def export_animation(source: FrameSource, path: str | Path, frames: Sequence[int] | None = None, *,
                     colors: dict | None = None, aus: str = "openface") -> list[Path]:
    """Evaluate `frames` of `source` (default: all) and write them to `path`."""
    kind = export_format(path)        # a wrong suffix or folder fails before any frame is evaluated
    folder = Path(path).parent
    if not folder.is_dir():
        raise UserError(f"cannot write {path}: folder {folder} does not exist")
    if kind == "pc2":       # written frame by frame: a long take is never held whole
        from faces_core.export.pc2 import write_pc2_frames

        chosen = frame_numbers(source, frames)
        return [Path(path), write_pc2_frames(source.head, chosen, frame_positions(source, chosen), path)]
    # glTF needs the normals too, USD the positions, the CSV only what each frame asks
    baked = bake(source, frames, geometry=kind != "csv", normals=kind == "gltf")
    engine = source.engine_at(baked.frames[0]) if kind == "csv" and hasattr(source, "engine_at") else None
    return write_baked(baked, path, colors=colors, engine=engine, aus=aus)


__all__ = ["SUFFIXES", "BakedFrames", "bake", "export_animation", "export_format", "write_baked"]
