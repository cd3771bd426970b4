"""`faces export SCRIPT|TAKE_DIR --out FILE`: a script or a take for Blender, three.js and
OpenFace tools, the format chosen by the file's suffix (faces_core.export)."""
from __future__ import annotations

import argparse
from pathlib import Path

from faces_base.errors import UserError
from faces_base.wording import count
from faces_core.export import SUFFIXES, export_format
from faces_core.render.frames import parse_frame_range
from faces_core.render.options import COLOR_OPTIONS, add_head_options, load_palette

TAKE_MANIFEST = "take.toml"   # a take folder's manifest (rig.takes.take), beside its frames.tsv
TAKE_SCRIPT = "take.scr"      # a take's fitted script (`faces take script`), used without frames

EPILOG = """\
examples:
  faces export smile.scr --out smile.glb        # glTF 2.0 for three.js / Blender
  faces export smile.scr --out smile.usda       # USD point cache (Mesh Sequence Cache)
  faces export smile.scr --out smile.pc2        # Blender point cache + smile.obj
  faces export smile.scr --out smile.csv        # OpenFace-style action unit CSV
  faces export faces-take-3 --out take3.glb     # a recorded take, every frame of it
  faces export smile.scr widen.scr --out morph.usd --frames 0:100

.glb/.gltf: the head with one colour per material and the animation as one morph target
per frame, switched on one at a time (STEP weights); target names in
mesh.extras.targetNames. .usd/.usda: mesh points time-sampled once per frame at
timeCodesPerSecond = fps. .pc2: import the .obj written beside it into Blender with its
vertex order kept, then add a Mesh Cache modifier. .csv: frame, face_id, timestamp,
confidence, success, gaze_angle_x/y, pose_Rx/Ry/Rz, AUxx_r (0-5) and AUxx_c columns.
A take folder gives its recorded frames (frames.tsv, on the head its manifest names), or
its script take.scr when it has no frames.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "export", help="export a script or a take as glTF, USD, PC2 or an OpenFace CSV",
        description="Evaluate an animation script (or a recorded take) frame by frame and write it "
                    f"for other tools; the suffix of --out chooses the format ({', '.join(SUFFIXES)}).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("inputs", type=Path, nargs="+", metavar="SCRIPT|TAKE_DIR",
                        help="animation scripts played together (facial scripts merge, a conformation "
                             "script morphs the head), or one take folder")
    parser.add_argument("--out", type=Path, required=True, metavar="FILE",
                        help=f"file to write: {', '.join(SUFFIXES)}")
    add_head_options(parser)
    parser.add_argument("--aus", choices=("openface", "all"), default="openface",
                        help="CSV columns: OpenFace's action units (default) or every one the engine has")
    parser.add_argument("--defaults", type=Path, default=None, metavar="FILE",
                        help="defaults file whose colours the glTF and USD materials take [SPEC 8]")
    for name, what in COLOR_OPTIONS:
        if name != "background":
            parser.add_argument(f"--{name}-color", default=None, metavar="R,G,B",
                                help=f"colour of the {what}, components in [0, 1]")
    parser.set_defaults(func=run, background_color=None)


def _recorded_take(folder: Path):
    """The take in `folder` when it holds recorded frames, else None."""
    if not (folder / TAKE_MANIFEST).is_file():
        return None
    from rig.takes.take import read_take

    return read_take(folder)


def script_paths(inputs: list[Path]) -> list[Path]:
    """The scripts to play: the inputs themselves, or a take folder's script."""
    scripts = []
    for path in inputs:
        if path.is_dir():
            if len(inputs) > 1:
                raise UserError(f"{path}: a take folder is exported on its own, not with other inputs")
            script = path / TAKE_SCRIPT
            if not script.is_file():
                raise UserError(f"{path}: not a take folder: it has neither {TAKE_MANIFEST} with its frames "
                                f"nor a {TAKE_SCRIPT} script")
            scripts.append(script)
        elif path.is_file():
            scripts.append(path)
        else:
            raise UserError(f"{path}: no such script or take folder")
    return scripts


def run(args: argparse.Namespace) -> int:
    from faces_core.animate.animation import load_animation
    from faces_core.export import export_animation
    from faces_core.head.load import BUILT_IN_HEADS, is_built_in_head, load_head

    export_format(args.out)                      # a wrong suffix fails before any work
    inputs = list(args.inputs)
    take = _recorded_take(inputs[0]) if len(inputs) == 1 and inputs[0].is_dir() else None
    scripts = script_paths(inputs) if take is None else []
    head_file = args.head
    if head_file is None and take is not None and take.manifest.get("head"):
        head_file = Path(take.manifest["head"])
    if head_file is not None and not head_file.is_file() and not is_built_in_head(head_file):
        raise UserError(f"{head_file}: head file not found (built-in heads: {', '.join(BUILT_IN_HEADS)})")
    palette = load_palette(args)
    head = load_head(head_file)
    if take is not None:
        from rig.takes.frames import TakeAnimation

        animation = TakeAnimation(take, head)
    else:
        animation = load_animation(scripts, head=head, heads_dir=args.heads_dir)
    frames = parse_frame_range(args.frames, int(animation.first_frame), int(animation.last_frame))
    colors = {name: palette.color(name) for name in head.material_names}
    written = export_animation(animation, args.out, list(frames), colors=colors, aus=args.aus)
    names = " and ".join(str(p) for p in written)
    print(f"wrote {count(len(frames), 'frame')} ({frames[0]}..{frames[-1]}) at {animation.fps:g} fps to {names}")
    return 0
