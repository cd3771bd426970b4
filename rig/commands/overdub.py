"""`faces overdub SCRIPT MAPPING --targets AU12,AU6 --out NEW.scr`: perform over a script.

The pass itself (the script played under the controls, the recorded moves merged in) is
rig.show.overdub_pass.overdub; this command reads its arguments and says what it did.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from faces_base.errors import UserError
from faces_base.wording import count

EPILOG = """\
examples:
  faces overdub take.scr configs/midi_faders.toml --targets AU12,AU6 --out take2.scr
  faces overdub take.scr rig.toml --targets AU12 --mode touch --punch 120:360 --out take2.scr
  faces overdub take.scr rig.toml --targets gaze.x --mode trim --headless --video over.mp4 --out take2.scr

Modes: write replaces the script's curve; touch replaces it while the control moves and
glides back when it stops; latch replaces it from the first touch on; trim adds the
control's value to the curve. --punch A:B limits the change to frames A..B.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "overdub", help="play a script while recording new control moves onto some of its targets",
        description="Play SCRIPT while MAPPING's controls record onto --targets, then merge the new moves "
                    "into the script (write, touch, latch or trim) and write the result.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("script", type=Path, help="the FACES script to play")
    parser.add_argument("mapping", type=Path, help="the mapping whose controls are recorded")
    parser.add_argument("--targets", required=True, help="comma-separated targets to record, e.g. AU12,AU6")
    parser.add_argument("--mode", default="write", choices=("write", "touch", "latch", "trim"),
                        help="how the new moves join the script (default write)")
    parser.add_argument("--punch", metavar="A:B", help="change only frames A..B (script frames)")
    parser.add_argument("--out", type=Path, required=True, metavar="NEW.scr", help="the merged script")
    parser.add_argument("--tolerance", type=float, default=0.01, help="fitting tolerance (default 0.01)")
    parser.add_argument("--headless", action="store_true", help="no window (default when there is no display)")
    parser.add_argument("--video", type=Path, metavar="FILE", help="write what is shown to this .mp4 or .gif")
    parser.add_argument("--size", default="256x256", metavar="WxH", help="image size (default 256x256)")
    parser.add_argument("--keep-going", action="store_true", help="go on without a device that cannot be opened")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from faces_base.shipped import local_or_shipped
    from faces_core.render.frames import parse_size
    from rig.show.overdub_pass import overdub
    from rig.takes.overdub import parse_punch

    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise UserError(f"--tolerance must be a positive number, got {args.tolerance}")
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    punch = parse_punch(args.punch) if args.punch else None
    result = overdub(args.script, local_or_shipped(args.mapping), targets, mode=args.mode, punch=punch, out=args.out,
                     tolerance=args.tolerance, headless=args.headless, video=args.video,
                     size=parse_size(args.size), keep_going=args.keep_going)
    print(f"{args.out}: {', '.join(result.targets)} overdubbed ({args.mode}"
          + (f", frames {punch[0]}..{punch[1]}" if punch else "") + f") over {result.frames} frames; "
          f"{result.frames_played} played, {result.missed_frames} missed")
    for device, sent in result.feedback_sent.items():
        print(f"{args.out}: {device} followed the script ({count(sent, 'message')} sent)")
    return 0
