"""`faces storyboard SCRIPT --out SHEET.png`: consecutive frames side by side, labelled."""
from __future__ import annotations

import argparse
from pathlib import Path

from faces_core.render.images import write_png
from faces_core.render.options import (add_render_command, add_view_options, load_inputs,
                                        make_renderer)
from faces_core.render.storyboard import storyboard
from faces_base.errors import UserError
from faces_base.wording import count

EPILOG = """\
examples:
  faces storyboard smile.txt --out smile_board.png
  faces storyboard smile.txt --out board.png --frames 18:27 --columns 5
  faces storyboard smile.txt --out wire_board.png --mode wire --size 160x160
  faces storyboard smile.txt wink.txt widen.txt --out board.png

Each cell is one frame, labelled with its frame number, in order along the rows.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_render_command(
        sub, "storyboard", help="lay consecutive frames of a script side by side on one sheet",
        description="Render a run of consecutive frames and lay them out in a labelled grid, "
                    "to inspect what changes from one frame to the next.",
        epilog=EPILOG)
    parser.add_argument("--out", type=Path, required=True, metavar="SHEET.png", help="storyboard image to write")
    parser.add_argument("--columns", type=int, default=None, metavar="N",
                        help="cells per row (default: about square)")
    add_view_options(parser, size="192x192")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.out.suffix.lower() != ".png":
        raise UserError(f"{args.out}: the storyboard is written as PNG; name it SHEET.png")
    head, source, frames = load_inputs(args)
    with make_renderer(args, head) as renderer:
        sheet = storyboard(source, renderer, frames, args.columns)
    write_png(args.out, sheet)
    print(f"wrote a storyboard of {count(len(frames), 'frame')} ({frames[0]}..{frames[-1]}) to {args.out}")
    return 0
