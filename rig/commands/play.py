"""`faces play SCRIPT`: play an animation in a window (Frame-Rate or Single-Step mode)."""
from __future__ import annotations

from faces_base.wording import count
import argparse
import sys
from pathlib import Path

from faces_core.render.options import (add_fps_option, add_render_command, add_view_options,
                                        chosen_fps, load_inputs, make_renderer)
from faces_core.render.playback import PlaybackSettings, has_display, play_to_video, play_window
from faces_core.render.video import check_video_path

EPILOG = """\
examples:
  faces play smile.txt
  faces play smile.txt --fps 12 --pause 0.2 --reverse
  faces play smile.txt --single-step --frames 18:27
  faces play smile.txt --mode wire --cycles 3
  faces play smile.txt widen.txt      # a facial and a conformation script together

Frame-Rate mode cycles through the frames until the window is closed (Esc or q);
space pauses. Single-Step mode shows the next frame on space, right arrow, enter or a
mouse button, and the previous one on left arrow or backspace.
Without a display the playback is written to a video instead (--out, default
SCRIPT_playback.mp4 in the current folder), one cycle unless --cycles says more.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_render_command(
        sub, "play", help="play an animation script in a window to judge its motion",
        description="Play a facial animation script in near real time, or step through it frame by frame.",
        epilog=EPILOG)
    add_fps_option(parser)
    parser.add_argument("--pause", type=float, default=0.0, metavar="S",
                        help="extra seconds between frames (Frame-Rate mode)")
    parser.add_argument("--reverse", action="store_true",
                        help="at the last frame play back to the first (ping-pong)")
    parser.add_argument("--single-step", action="store_true",
                        help="advance one frame per key press or button instead of at the frame rate")
    parser.add_argument("--cycles", type=int, default=0, metavar="N",
                        help="stop after N cycles (default 0: until the window is closed)")
    parser.add_argument("--out", type=Path, default=None, metavar="FILE",
                        help="video to write when there is no display (.mp4 or .gif)")
    add_view_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    window = has_display()
    out = args.out or Path(f"{Path(args.scripts[0]).stem}_playback.mp4")
    if not window:
        check_video_path(out)
    head, source, frames = load_inputs(args)
    settings = PlaybackSettings(fps=chosen_fps(args, source),
                                pause=args.pause, reverse=args.reverse,
                                single_step=args.single_step, cycles=args.cycles)
    with make_renderer(args, head) as renderer:
        if window:
            caption = "FACES " + " + ".join(Path(p).name for p in args.scripts)
            shown = play_window(source, renderer, frames, settings, caption=caption)
            print(f"played {count(shown, 'frame')}")
            return 0
        print("no display (DISPLAY / WAYLAND_DISPLAY unset): writing the playback as a video instead",
              file=sys.stderr)
        path = play_to_video(source, renderer, frames, settings, out)
    print(f"wrote the playback to {path}")
    return 0
