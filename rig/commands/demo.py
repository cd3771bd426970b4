"""`faces demo --out DIR`: render the expression library and a short animation."""
from __future__ import annotations

import argparse
from pathlib import Path

from faces_core.render.frames import parse_size

EPILOG = """\
examples:
  faces demo --out out/demo
  faces demo --out /tmp/faces-demo --size 512x512

Writes, in DIR: expressions/*.png (neutral and each expression of the library),
expressions.png (a labelled contact sheet), animation.mp4 and animation.gif (the demo
script rendered), storyboard.png, and demo_script.txt (the script, to edit and re-render
with 'faces video').
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "demo", help="render the expression library and a short animation on the show head",
        description="Render neutral and every library expression on the show head (realistic), plus a "
                    "short animation from a script, and say where the files are.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the outputs")
    parser.add_argument("--size", default="384x384", metavar="WxH", help="image size (default 384x384)")
    parser.add_argument("--head", default=None, metavar="H",
                        help="a built-in head (default or realistic) or a head file; default: realistic")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from faces_core.render.demo import run_demo

    paths = run_demo(args.out, parse_size(args.size), head=args.head)
    print(f"demo outputs in {args.out}/:")
    for path in paths:
        print(f"  {path}")
    return 0
