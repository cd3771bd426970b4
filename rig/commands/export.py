"""`faces export SCRIPT|TAKE_DIR --out FILE`: a script or a take for Blender, three.js and
OpenFace tools, the format chosen by the file's suffix (faces_core.export)."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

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
  faces export faces-take-3 --out take3.glb --shapes arkit         # 52 ARKit shape keys + weights
  faces export faces-take-3 --out take3.glb --shapes arkit --correctives 8
  faces export faces-take-3 --out take3.usda --shapes aus          # UsdSkel blend shapes per AU
  faces export faces-take-3 --avatar avatar.vrm --out animated.glb # onto an ARKit-named avatar

.glb/.gltf: the head with one colour per material and the animation as one morph target
per frame, switched on one at a time (STEP weights); target names in
mesh.extras.targetNames; past 200 frames, meshes of at most 200 targets, each shown
during its own frames (three.js on any WebGL2 device). .usd/.usda: mesh points time-sampled once per frame at
timeCodesPerSecond = fps. .pc2: import the .obj written beside it into Blender with its
vertex order kept, then add a Mesh Cache modifier. .csv: frame, face_id, timestamp,
confidence, success, gaze_angle_x/y, pose_Rx/Ry/Rz, AUxx_r (0-5) and AUxx_c columns.
--shapes arkit|aus (.glb/.gltf/.usd/.usda): one target per ARKit blendshape or action unit
(the engine's shape at full intensity), LINEAR weight curves read off the ARKit -> FACS
table, the head's turn on a "neck" node; the linear approximation's error is printed.
--baked (the default) keeps one exact target per frame.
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
    shape = parser.add_mutually_exclusive_group()
    shape.add_argument("--shapes", choices=("arkit", "aus"), default=None,
                       help="glTF: one morph target per ARKit blendshape (or per action unit) and the "
                            "take's weights as curves, instead of one target per frame")
    shape.add_argument("--baked", action="store_true",
                       help="glTF: one exact morph target per frame, switched on one at a time (the default)")
    parser.add_argument("--correctives", type=int, default=0, metavar="N",
                        help="with --shapes: add up to N sparse corrective targets where the linear "
                             "sum of shapes lands far from the muscle engine")
    parser.add_argument("--avatar", type=Path, default=None, metavar="AVATAR.glb",
                        help="write the take's ARKit weights onto this glTF/VRM avatar's "
                             "ARKit-named morph targets (and its head node) instead of exporting the head")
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

    if args.avatar is not None:                  # a wrong suffix or option fails before any work
        if args.out.suffix.lower() not in (".glb", ".vrm"):
            raise UserError(f"{args.out}: an animated avatar is written as .glb or .vrm")
        if args.shapes or args.baked or args.correctives:
            raise UserError("--avatar takes the avatar's own shapes: leave out --shapes, --baked and --correctives")
    else:
        export_format(args.out)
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
    span = f"{count(len(frames), 'frame')} ({frames[0]}..{frames[-1]}) at {animation.fps:g} fps"
    if args.avatar is not None:
        return _onto_avatar(animation, list(frames), args)
    if args.shapes is None:
        if args.correctives:
            raise UserError("--correctives goes with --shapes arkit (or aus)")
        written = export_animation(animation, args.out, list(frames), colors=colors, aus=args.aus)
        print(f"wrote {span} to {' and '.join(str(p) for p in written)}")
        _note_blocks(args.out, len(frames))
        return 0
    return _named_shapes(animation, list(frames), colors, args, span)


def _note_blocks(out: Path, frames: int) -> None:
    """Say so when a baked glTF went out in blocks (faces_core.export.gltf.MAX_MORPH_TARGETS)."""
    from faces_core.export.gltf import MAX_MORPH_TARGETS, morph_blocks

    if export_format(out) == "gltf" and frames > MAX_MORPH_TARGETS:
        print(f"{frames} frames are more morph targets than three.js plays on one mesh on every WebGL2 "
              f"device ({MAX_MORPH_TARGETS}): written as {len(morph_blocks(frames))} meshes of at most "
              f"{MAX_MORPH_TARGETS} frames, each shown during its own frames; --shapes arkit writes 52 targets "
              "for the whole take")


def _frame_levels(animation, frames: list[int]) -> tuple[object, list[dict[str, float]]]:
    """The engine and, per frame, the action units its intensities come to."""
    from faces_core.engine.engine import Engine
    from faces_core.export.shapes import resolved_levels

    engine = animation.engine_at(frames[0]) if hasattr(animation, "engine_at") else Engine(animation.head)
    return engine, [resolved_levels(engine, animation.state(t).intensities) for t in frames]


def _arkit_weights(engine, levels: list[dict[str, float]], states: list) -> np.ndarray:
    """(F, 52) ARKit weights: the ARKit -> FACS table read backwards (rig.show.arkit_out);
    the eyeLook* shapes from where each eye looks (its gaze target and AU61-AU66)."""
    from devices.arkit import BLENDSHAPES
    from rig.mapping.face_table import load_face_table
    from rig.show.arkit_out import EyeLooks, blendshape_values

    inverse = load_face_table().inverse()
    eye_looks = EyeLooks(inverse, engine.table.actions)
    rows = []
    for values, state in zip(levels, states):
        row = blendshape_values(values, inverse)
        row.update(eye_looks.of_angles(engine.eye_angles(state.intensities, state.gaze)))
        rows.append(row)
    return np.array([[row.get(name, 0.0) for name in BLENDSHAPES] for row in rows], dtype=np.float32)


def _eye_columns(engine, names: list[str], states: list, weights: np.ndarray) -> None:
    """--shapes aus: the eye-turning units' weights (in place) from where each eye looks, as
    the eyeLook* shapes are: AU61L = the left eye's yaw / AU61's turn ..., within 0..1; the
    eyes' angles carry AU65/AU66's turn too, so those are 0."""
    from rig.show.arkit_out import EyeLooks

    actions = engine.table.actions
    code = {name: name[:-1] if name[-1:] in ("L", "R") and name[:-1] in actions else name for name in names}
    turning = {name: [name] for name in names if code[name] in actions and name != code[name]
               and (actions[code[name]].gaze_yaw or actions[code[name]].gaze_pitch)}
    outward = [i for i, name in enumerate(names) if code[name] in actions and actions[code[name]].gaze_outward]
    column = {name: i for i, name in enumerate(names)}
    eye_looks = EyeLooks(turning, actions)
    for f, state in enumerate(states):
        looks = eye_looks.of_angles(engine.eye_angles(state.intensities, state.gaze))
        for name, w in looks.items():
            weights[f, column[name]] = w
        weights[f, outward] = 0.0


def _named_shapes(animation, frames: list[int], colors: dict, args: argparse.Namespace, span: str) -> int:
    from devices.arkit import BLENDSHAPES
    from faces_core.export import export_format, write_baked
    from faces_core.export.baked import bake
    from faces_core.export.shapes import (add_correctives, approximation_error, moves_the_head, named_morphs,
                                          shape_targets)
    from rig.mapping.face_table import load_face_table

    if export_format(args.out) not in ("gltf", "usd"):
        raise UserError(f"{args.out}: --shapes writes .glb, .gltf, .usd or .usda (PC2 and CSV carry the frames)")
    if args.correctives < 0:
        raise UserError(f"--correctives must be 0 or more, got {args.correctives}")
    baked = bake(animation, frames, normals=False)
    engine, levels = _frame_levels(animation, baked.frames)
    if args.shapes == "arkit":
        routes = load_face_table().routes()
        aus = {}
        for name in BLENDSHAPES:
            route = routes.get(name)
            au = route.targets[0] if route is not None and route.targets and not route.bipolar else None
            aus[name] = {au: 1.0} if au is not None and au in engine.action_names() else {}
        names = list(BLENDSHAPES)
        weights = _arkit_weights(engine, levels, baked.states)
    else:
        names = [name for name in levels[0] if not moves_the_head(engine, name)]
        aus = {name: {name: 1.0} for name in names}
        weights = np.array([[row[name] for name in names] for row in levels], dtype=np.float32)
        _eye_columns(engine, names, baked.states, weights)
    from faces_core.export.gltf import MAX_MORPH_TARGETS
    from faces_core.export.shapes import head_rotation, neck_weights

    if export_format(args.out) == "gltf" and len(names) + args.correctives > MAX_MORPH_TARGETS:
        raise UserError(f"--correctives {args.correctives}: {len(names)} {args.shapes} targets and the correctives "
                        f"come to more than the {MAX_MORPH_TARGETS} morph targets three.js plays on one mesh "
                        f"on every WebGL2 device; ask for at most {MAX_MORPH_TARGETS - len(names)}")

    rotations = np.array([head_rotation(engine, animation.state(t).intensities) for t in baked.frames])
    morphs = named_morphs(baked, names, shape_targets(engine, aus), weights, rotations, engine.pose.pivot,
                          neck_weights(engine))
    error = approximation_error(baked, morphs)
    morphs = add_correctives(baked, morphs, args.correctives)
    corrected = approximation_error(baked, morphs) if args.correctives else None
    write_baked(baked, args.out, colors=colors, morphs=morphs)
    empty = [name for name in names if not aus[name]]
    print(f"wrote {span} to {args.out} as {count(len(morphs.names), 'morph target')} "
          f"({args.shapes}{f', {len(morphs.names) - len(names)} corrective' if args.correctives else ''}), "
          f"{args.out.stat().st_size / 1e6:.2f} MB")
    print(f"linear approximation: mean {error.mean_mm:.3f} mm, max {error.max_mm:.2f} mm "
          f"(frame {error.worst_frame}) from the muscle engine")
    if corrected is not None:
        print(f"with correctives:     mean {corrected.mean_mm:.3f} mm, max {corrected.max_mm:.2f} mm "
              f"(frame {corrected.worst_frame})")
    if empty:
        print(f"shapes the engine has no action unit for (targets left at rest): {', '.join(empty)}")
    return 0


def _onto_avatar(animation, frames: list[int], args: argparse.Namespace) -> int:
    from faces_core.export.avatar import animate_avatar
    from faces_core.export.baked import bake
    from faces_core.export.shapes import head_rotation
    from devices.arkit import BLENDSHAPES

    baked = bake(animation, frames, geometry=False)
    engine, levels = _frame_levels(animation, baked.frames)
    weights = _arkit_weights(engine, levels, baked.states)
    rotations = [head_rotation(engine, animation.state(t).intensities) for t in baked.frames]
    report = animate_avatar(args.avatar, args.out, list(BLENDSHAPES), baked.times, weights, rotations)
    print(f"wrote {count(len(frames), 'frame')} at {animation.fps:g} fps onto {args.avatar} as {args.out}: "
          f"{count(len(report.matched), 'ARKit shape')} matched"
          + (", head rotation on node " + repr(report.head_node) if report.head_node else ", no head node"))
    if report.missing:
        print(f"missing on the avatar ({len(report.missing)}): {', '.join(report.missing)}")
    return 0
