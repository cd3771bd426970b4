"""`faces head`: write the default head, describe a head file, convert between head formats,
reshape a head by a conformation recipe."""
from __future__ import annotations

from faces_base.wording import count
import argparse

import numpy as np

EPILOG = """examples:
  faces head default default.head                 # the project's head, no muscles
  faces head default rigged.head --rigged         # with muscles and jaw/neck weights
  faces head default fine.obj --subdivide 1       # about 16,800 vertices, as Wavefront OBJ
  faces head realistic realistic.head             # the realistic head, rigged (docs/realistic-head.md)
  faces head arkit-sheet sheet.png                # its muscles beside its own ARKit blendshapes
  faces head picture realistic_head.png           # a head at a glance: eight poses and views
  faces head info scan.head
  faces head convert mask.pts mask.head           # the thesis data file to the project's format
  faces head convert mask.head mask.obj --subdivide 2
  faces head conform default man.head --recipe man.toml   (see: faces head conform --help)
  faces head fit subject.pts --to realistic --out me.head   # a whole head on digitised points (docs/head-fit.md)

formats (by suffix): .head (the project's own, lossless), .pts (the thesis head data
file: points then facets), .obj (Wavefront; geometry only)"""


CONFORM_EPILOG = """examples:
  faces head conform default man.head --recipe man.toml
  faces head conform scan.head wide.head --recipe wider_cheeks.toml

a recipe (each [[step]] makes one change; paired bones and features take side = "l",
"r" or "both"; shifts in head units, rotations in degrees):
  [[step]]
  skull_proportions = [1.0, 1.06, 1.0]
  [[step]]
  bone = "zygomatic"          # frontal, nasal, zygomatic, mandible
  shift = [0.01, 0.0, 0.0]
  [[step]]
  skull_region = "middle"     # upper, middle, lower; also face_region
  axis = "y"
  at = 0.5
  to = 0.6
  [[step]]
  feature = "eyes"            # eyebrows, eyes, eyelids, lower_nose, upper_lip, lower_lip, neck
  scale = 1.05
  [[step]]
  face_proportions = 1.1      # soft-tissue thickness over the skull (or [fx, fy, fz])
  keep = false                # proportions only: tried and ignored (default true: kept)"""


def _add_subdivide(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--subdivide", type=_levels, default=0, metavar="N",
                        help="split every triangle into 4, N times (default 0)")


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "head", help="write the default head, describe a head file, convert head formats, fit a head to points",
        description="Heads: the default head, head files (.head, .pts, .obj) and subdivision.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    what = parser.add_subparsers(dest="head_command", metavar="ACTION")

    default = what.add_parser("default", help="write the default head to a file",
                              epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    default.add_argument("out", help="the file to write (.head, .pts or .obj)")
    default.add_argument("--rigged", action="store_true", help="place the muscles and weights first")
    _add_subdivide(default)
    default.set_defaults(func=_default)

    realistic = what.add_parser("realistic", help="write the realistic head, rigged, to a file",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    realistic.add_argument("out", help="the file to write (.head keeps the rig; .pts and .obj the geometry)")
    realistic.set_defaults(func=_realistic)

    sheet = what.add_parser("arkit-sheet", help="the realistic head's muscles beside its own ARKit blendshapes",
                            description="Render neutral and the six generic expressions on the realistic head "
                                        "twice: by its muscles, and through the ARKit -> FACS table backwards "
                                        "on its own 52 ARKit blendshapes; one labelled PNG, muscles above.",
                            epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sheet.add_argument("out", help="the PNG to write")
    sheet.add_argument("--size", default="320x320", metavar="WxH", help="each image's size (default 320x320)")
    sheet.set_defaults(func=_arkit_sheet)

    picture = what.add_parser("picture", help="a head at a glance: expressions, a blink, a gaze, turned",
                              description="Render a head in the natural look: neutral, happiness, surprise, "
                                          "a blink, a near gaze, disgust, then neutral and fear turned 40 "
                                          "degrees; one PNG of two rows.",
                              epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    picture.add_argument("out", help="the PNG to write")
    picture.add_argument("--head", default="realistic", metavar="HEAD",
                         help="'realistic' (default), 'default' or a head file")
    picture.add_argument("--size", default="250x250", metavar="WxH", help="each image's size (default 250x250)")
    picture.set_defaults(func=_picture)

    info = what.add_parser("info", help="describe a head file",
                           epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    info.add_argument("path", help="a head file (.head, .pts or .obj)")
    info.set_defaults(func=_info)

    convert = what.add_parser("convert", help="read a head file and write it in another format",
                              epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    convert.add_argument("source", help="the head file to read")
    convert.add_argument("out", help="the file to write; its suffix picks the format")
    _add_subdivide(convert)
    convert.set_defaults(func=_convert)

    conform = what.add_parser("conform", help="reshape a head by a conformation recipe (bones, regions, features)",
                              epilog=CONFORM_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    conform.add_argument("source", help="the head file to reshape, or 'default' or 'realistic' for a built-in head")
    conform.add_argument("out", help="the file to write (.head keeps muscles and groups)")
    conform.add_argument("--recipe", required=True, help="a TOML file of [[step]] tables, applied in order")
    conform.set_defaults(func=_conform)

    fit = what.add_parser("fit", help="warp a whole rigged head onto digitised points (faces digitise merge)",
                          epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    fit.add_argument("points", help="the digitised points (.pts, .head or .obj: the half face in number order first)")
    fit.add_argument("--to", default="realistic", metavar="HEAD",
                     help="the head to fit: 'realistic' (default), 'default' or a head file")
    fit.add_argument("--out", required=True, help="the head file to write (.head keeps the rig)")
    fit.add_argument("--muscles", choices=("place", "carry"), default="place",
                     help="place: muscles placed afresh on the fitted face (default); carry: the head's own "
                          "muscles moved by the warp. Either way calibrated to the action-unit magnitudes")
    fit.add_argument("--views", nargs="+", metavar="VIEW",
                     help="the view files the points were merged from: report how far the fitted points, "
                          "reprojected into each photograph, land from the clicks (tablet counts)")
    fit.add_argument("--overlay", metavar="PNG",
                     help="also render the fitted head front and side with the digitised points over it")
    fit.set_defaults(func=_fit)
    parser.set_defaults(func=lambda args: parser.print_help() or 0)


def _levels(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of levels, got {text!r}") from None
    if not 0 <= n <= 3:
        raise argparse.ArgumentTypeError(f"expected 0 to 3 levels (each multiplies the vertices by 4), got {n}")
    return n


def _check_suffix(path: str) -> None:
    """Refuse an unknown output format before any work is done."""
    from pathlib import Path

    from faces_core.head.files import SUFFIXES
    from faces_base.errors import UserError

    if Path(path).suffix.lower() not in SUFFIXES:
        raise UserError(f"{path}: unknown head file type {Path(path).suffix!r}; expected one of "
                        f"{', '.join(SUFFIXES)}")


def _default(args: argparse.Namespace) -> int:
    from faces_core.head.default import build_default_head
    from faces_core.head.files import write_head
    from faces_core.head.subdivide import subdivide

    _check_suffix(args.out)
    if args.rigged:
        from faces_core.head.load import load_head
        head = load_head()
    else:
        head = build_default_head()
    head = subdivide(head, args.subdivide)
    write_head(head, args.out)
    print(f"wrote {args.out}: {_summary(head)}")
    return 0


def _realistic(args: argparse.Namespace) -> int:
    from faces_core.head.files import write_head
    from faces_core.head.load import load_head

    _check_suffix(args.out)
    head = load_head("realistic")
    write_head(head, args.out)
    print(f"wrote {args.out}: {_summary(head)}")
    return 0


def _arkit_sheet(args: argparse.Namespace) -> int:
    from faces_core.render.frames import parse_size
    from rig.show.arkit_sheet import write_arkit_vs_muscles

    from faces_base.errors import UserError

    if not str(args.out).lower().endswith(".png"):
        raise UserError(f"{args.out}: expected a .png file to write")
    path = write_arkit_vs_muscles(args.out, parse_size(args.size))
    print(f"wrote {path}: the realistic head by its muscles (above) and its ARKit blendshapes (below)")
    return 0


def _picture(args: argparse.Namespace) -> int:
    from pathlib import Path

    from faces_base.errors import UserError
    from faces_core.head.load import BUILT_IN_HEADS, is_built_in_head, load_head
    from faces_core.render.demo import head_page
    from faces_core.render.frames import parse_size
    from faces_core.render.images import write_png

    if not str(args.out).lower().endswith(".png"):
        raise UserError(f"{args.out}: expected a .png file to write")
    if not is_built_in_head(args.head) and not Path(args.head).is_file():
        raise UserError(f"--head {args.head}: unknown head; expected {' or '.join(BUILT_IN_HEADS)} or a head file")
    head = load_head(args.head)
    path = write_png(args.out, head_page(head, parse_size(args.size)))
    print(f"wrote {path}: {head.name} at a glance (eight poses and views)")
    return 0


def _convert(args: argparse.Namespace) -> int:
    from faces_core.head.files import read_head, write_head
    from faces_core.head.subdivide import subdivide

    _check_suffix(args.out)
    head = subdivide(read_head(args.source), args.subdivide)
    write_head(head, args.out)
    print(f"wrote {args.out}: {_summary(head)}")
    return 0


def _conform(args: argparse.Namespace) -> int:
    from pathlib import Path

    from faces_core.construct.conformation import Conformer, apply_recipe, read_recipe
    from faces_core.head.default import build_default_head
    from faces_core.head.files import read_head, write_head

    _check_suffix(args.out)
    steps = read_recipe(args.recipe)
    if args.source == "realistic" and not Path(args.source).is_file():
        from faces_core.head.load import load_head

        head = load_head("realistic")
    else:
        head = build_default_head() if args.source == "default" else read_head(args.source)
    conformer = Conformer(head)
    apply_recipe(conformer, steps, args.recipe)
    write_head(conformer.head, args.out)
    print(f"wrote {args.out}: {count(len(steps), 'change')} applied; {_summary(conformer.head)}")
    return 0


def _fit(args: argparse.Namespace) -> int:
    from pathlib import Path

    from faces_base.errors import UserError
    from faces_core.head.files import write_head
    from faces_core.head.fit import fit_head_with_report, read_digitised_points, view_misses
    from faces_core.head.load import BUILT_IN_HEADS, is_built_in_head, load_head
    from faces_core.head.photographs import read_view

    _check_suffix(args.out)
    if args.overlay and Path(args.overlay).suffix.lower() != ".png":
        raise UserError(f"--overlay {args.overlay}: expected a .png file")
    if not is_built_in_head(args.to) and not Path(args.to).is_file():
        raise UserError(f"--to {args.to}: unknown head; expected {' or '.join(BUILT_IN_HEADS)} or a head file")
    views = [read_view(v) for v in args.views or ()]
    points = read_digitised_points(args.points)
    head, report = fit_head_with_report(load_head(args.to), points, name=Path(args.out).stem,
                                        muscles=args.muscles)
    overlay = None
    if args.overlay:
        from faces_core.render.points_overlay import points_overlay

        overlay = points_overlay(head, points)
    write_head(head, args.out)
    print(f"wrote {args.out}: {_summary(head)}")
    for line in report.lines():
        print(f"  {line}")
    for view in views:
        misses = view_misses(head, view)
        if misses:
            worst = max(misses, key=misses.get)
            print(f"  view {view.name}: reprojected points land within {misses[worst]:.2f} tablet counts "
                  f"of the clicks (point {worst} the farthest)")
    if overlay is not None:
        from faces_core.render.images import write_png

        write_png(args.overlay, overlay)
        print(f"wrote {args.overlay}")
    return 0


def _info(args: argparse.Namespace) -> int:
    from faces_core.head.files import read_head

    head = read_head(args.path)
    p = head.positions
    print(f"{args.path}: head {head.name!r}")
    print(f"  {_summary(head)}")
    if len(p):
        lo, hi = p.min(axis=0), p.max(axis=0)
        print(f"  extent: x {lo[0]:.3f}..{hi[0]:.3f}  y {lo[1]:.3f}..{hi[1]:.3f}  z {lo[2]:.3f}..{hi[2]:.3f}")
    mirror = head.groups.get("mirror")
    if mirror is not None and len(mirror) == head.vertex_count:
        exact = bool(np.array_equal(p[mirror, 0], -p[:, 0]) and np.array_equal(p[mirror, 1:], p[:, 1:]))
        print(f"  mirror map: {'exact' if exact else 'present, not exact'}")
    groups = sorted(g for g in head.groups if g != "mirror")
    if groups:
        print(f"  groups ({len(groups)}): {', '.join(groups)}")
    if head.landmarks:
        print(f"  landmarks ({len(head.landmarks)}): {', '.join(sorted(head.landmarks))}")
    if head.anchors:
        print(f"  anchors: {', '.join(sorted(head.anchors))}")
    if head.weights:
        print(f"  weights: {', '.join(sorted(head.weights))}")
    if head.muscles:
        print(f"  muscles ({len(head.muscles)}): {', '.join(m.name for m in head.muscles)}")
    print(f"  elasticity: {head.elasticity}")
    return 0


def _summary(head) -> str:
    skull = 0 if head.skull_positions is None else len(head.skull_positions)
    skin = len(head.groups.get("skin", ()))
    return (f"{head.vertex_count} vertices ({skin} skin), {len(head.triangles)} triangles, "
            f"{skull} skull vertices, {len(head.muscles)} muscles")
