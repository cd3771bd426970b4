"""`faces render SCRIPT --out DIR`: render an animation script's frames to numbered PNGs."""
from __future__ import annotations

from faces_base.wording import count
import argparse
from pathlib import Path

from faces_core.render.frames import render_frames
from faces_core.render.images import PngSequenceWriter
from faces_core.render.options import (add_render_command, add_view_options, load_inputs,
                                        make_renderer)

EPILOG = """\
examples:
  faces render smile.txt --out frames/
  faces render smile.txt --out frames/ --frames 10:40 --size 256x256
  faces render smile.txt --out wire/ --mode wire
  faces render smile.txt --out side/ --orbit 45 --perspective
  faces render smile.txt --out pale/ --defaults faces.defaults --skin-color 0.9,0.75,0.6
  faces render smile.txt widen.txt --out morph/   # a facial and a conformation script together

Frames are written as DIR/frame_0000.png, frame_0001.png ... numbered by frame.
Several scripts play together: facial scripts merge, and a conformation script (FROM ...)
morphs the head the facial actions play on; heads it names are found beside it or in
--heads-dir.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_render_command(
        sub, "render", help="render an animation script's frames to numbered PNG files",
        description="Render frames of a facial animation script (Gouraud shaded, flat or "
                    "wireframe) to PNG files, one per frame.",
        epilog=EPILOG)
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the PNG frames")
    add_view_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    head, source, frames = load_inputs(args)
    with make_renderer(args, head) as renderer, PngSequenceWriter(args.out) as writer:
        for t, image in render_frames(source, renderer, frames):
            writer.write(t, image)
    print(f"wrote {count(len(frames), 'frame')} ({frames[0]}..{frames[-1]}) to {args.out}/")
    return 0
