"""`faces video SCRIPT --out FILE.mp4|FILE.gif`: render an animation script as a video."""
from __future__ import annotations

from faces_base.wording import count
import argparse
from pathlib import Path

from faces_core.render.frames import render_frames
from faces_core.render.options import (add_fps_option, add_render_command, add_view_options,
                                        chosen_fps, load_inputs, make_renderer)
from faces_core.render.video import VideoWriter, check_video_path

EPILOG = """\
examples:
  faces video smile.txt --out smile.mp4
  faces video smile.txt --out smile.gif --size 256x256 --fps 12
  faces video smile.txt --out preview.mp4 --mode wire --frames 10:30
  faces video smile.txt widen.txt --out morph.mp4   # the smile on a head that changes

MP4 is H.264 (through ffmpeg); GIF frames that repeat are merged into one longer frame.
The frame rate defaults to the script's own (25 fps when it names none).
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_render_command(
        sub, "video", help="render an animation script to an MP4 or GIF video",
        description="Render the frames of a facial animation script into one video file.",
        epilog=EPILOG)
    parser.add_argument("--out", type=Path, required=True, metavar="FILE", help="video to write (.mp4 or .gif)")
    add_fps_option(parser)
    add_view_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_video_path(args.out)
    head, source, frames = load_inputs(args)
    fps = chosen_fps(args, source)
    with make_renderer(args, head) as renderer, VideoWriter(args.out, fps) as writer:
        for _, image in render_frames(source, renderer, frames):
            writer.append(image)
    print(f"wrote {count(len(frames), 'frame')} ({frames[0]}..{frames[-1]}) at {fps:g} fps to {args.out}")
    return 0
