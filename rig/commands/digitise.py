"""`faces digitise`: digitise photographs of a face with the tablet, then merge them into a head."""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from faces_base.errors import UserError

EPILOG = """\
examples:
  faces digitise capture summa:///dev/ttyUSB0 --view front --out front.view
  faces digitise capture summa:///dev/ttyUSB0 --view side --angle 90 --out side.view
  faces digitise capture "sim+summa://?scenario=sim/scenarios/digitise_front.scn" --view front --out front.view
  faces digitise capture summa:///dev/ttyUSB0 --resume front.view --out front.view
  faces digitise merge front.view side.view --facets mask.facets --out subject.pts
  faces digitise merge front.view side.view --facets mask.facets --out subject.head --camera-distance 6

Capture: lay the photograph on the tablet; click frame corner 1 and 2 (the half face's
bounding box: for the front, corner 1 on the symmetry line at the top, corner 2 at the
outer bottom; for the side, corner 1 at the front top, corner 2 at the back bottom), then
each mesh point in order. Puck buttons: 1 record, 2 undo, 3 point hidden here, 4 finish.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "digitise",
        help="digitise front and side photographs with the tablet and merge them into a head",
        description="Digitise a face from two photographs laid on the tablet [SPEC 11]: capture each "
                    "view with the puck, then merge the views into a mirrored head data file.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    steps = parser.add_subparsers(dest="step", metavar="STEP")
    capture = steps.add_parser("capture", help="click a photograph's points with the puck into a view file",
                               epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    capture.add_argument("url", help="the tablet's device URL, e.g. summa:///dev/ttyUSB0")
    capture.add_argument("--view", default="front", help="the view's name (default front)")
    capture.add_argument("--angle", type=float, default=None,
                         help="degrees about the vertical axis: 0 front (default), 90 side")
    capture.add_argument("--h-range", type=float, nargs=2, metavar=("AT_1", "AT_2"),
                         help="model coordinate across the photo at frame corners 1 and 2 "
                              "(default: 0 0.5 for a front view, 0.5 -0.5 for a side view)")
    capture.add_argument("--points", type=int, metavar="N", help="stop after N mesh points")
    capture.add_argument("--seconds", type=float, metavar="S", help="stop after S seconds")
    capture.add_argument("--resume", metavar="VIEW",
                         help="go on with a view file begun before (on screen in the studio, or on another "
                              "tablet): press its two frame corners again, then the points after its last")
    capture.add_argument("--out", required=True, help="the view file to write")
    capture.set_defaults(func=run_capture)
    merge = steps.add_parser("merge", help="merge two view files into a mirrored head (.pts, .head or .obj)",
                             epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    merge.add_argument("views", nargs=2, metavar="VIEW", help="two view files (front and side)")
    merge.add_argument("--facets", required=True, help="the facets of the drawn half mesh, by point number")
    merge.add_argument("--out", required=True, help="the head file to write (.pts, .head or .obj)")
    merge.add_argument("--name", help="the head's name (default: the output file's stem)")
    merge.add_argument("--tolerance", type=float, default=0.02,
                       help="report points whose two heights differ by more (model units, default 0.02)")
    merge.add_argument("--camera-distance", type=float, metavar="D",
                       help="correct perspective: camera distance from the head's centre, model units")
    merge.set_defaults(func=run_merge)
    parser.set_defaults(func=lambda args: parser.print_help())


def run_capture(args: argparse.Namespace) -> int:
    from devices import open_device
    from devices.digitiser import Digitiser
    from faces_core.head.photographs import View, photo_to_model, read_view, reframe, write_view

    angle = args.angle if args.angle is not None else (90.0 if args.view.lower().startswith("side") else 0.0)
    view = View(args.view, angle, tuple(args.h_range) if args.h_range else None)
    begun = read_view(args.resume) if args.resume else None
    if begun is not None:
        if begun.frame is None:
            raise UserError(f"{args.resume}: its frame is not set; capture the view afresh")
        view = View(begun.name, begun.angle, begun.h_range, begun.v_range)

    def place(frame, point):
        return photo_to_model(point, frame, view.h_range, view.v_range)

    digitiser = Digitiser(view.name, place)
    if args.points is not None and args.points < 1:
        raise UserError("--points must be at least 1")
    if args.seconds is not None and not args.seconds > 0:
        raise UserError(f"--seconds must be a positive number of seconds, not {args.seconds:g}")
    out_dir = Path(args.out).parent
    if not out_dir.is_dir() or not os.access(out_dir, os.W_OK):
        # found out now, not after the whole photograph has been clicked
        raise UserError(f"cannot write view file {args.out}: {out_dir} is not a directory that can be written")
    deadline = None if args.seconds is None else time.monotonic() + args.seconds
    interrupted = False
    with open_device(args.url) as tablet:
        print(f"digitising view {args.view} ({angle:g} deg) on {tablet.name}")
        print(digitiser.prompt(), flush=True)
        try:
            while not digitiser.finished and (deadline is None or time.monotonic() < deadline):
                for event in tablet.events(timeout=0.2):
                    message = digitiser.feed(event)
                    if message:
                        print(f"  {message}", flush=True)
                    if begun is not None and digitiser.frame is not None:
                        # the begun view's frame pressed again: its points carried onto this tablet
                        resumed = Digitiser.resume(view.name, digitiser.frame,
                                                   reframe(begun.points, begun.frame, digitiser.frame), place)
                        resumed.x, resumed.y = digitiser.x, digitiser.y
                        digitiser = resumed
                        print(f"  {len(begun.points)} points of {args.resume} carried onto this frame", flush=True)
                        begun = None
                        if not digitiser.finished:
                            print(digitiser.prompt(), flush=True)
                    if args.points is not None and len(digitiser.points) >= args.points:
                        digitiser.finished = True
                    if digitiser.finished or (deadline is not None and time.monotonic() >= deadline):
                        break
        except KeyboardInterrupt:
            interrupted = True
    view.frame, view.points = digitiser.frame, digitiser.points
    write_view(view, args.out)
    seen = sum(1 for p in view.points.values() if p is not None)
    hidden = len(view.points) - seen
    print(f"wrote {args.out}: {seen} points, {hidden} hidden" + (" (interrupted)" if interrupted else ""))
    if view.frame is None:
        print("warning: the frame was not set (the first two clicks); the view cannot be merged",
              file=sys.stderr)
    return 0


def run_merge(args: argparse.Namespace) -> int:
    from faces_core.head.files import write_head
    from faces_core.head.photographs import build_head, merge_views, read_facets, read_view

    if not args.tolerance >= 0:
        raise UserError(f"--tolerance must be a distance of 0 or more (model units), not {args.tolerance:g}")
    a, b = (read_view(p) for p in args.views)
    facets = read_facets(args.facets)
    half = merge_views(a, b, tolerance=args.tolerance, camera_distance=args.camera_distance)
    head = build_head(args.name or Path(args.out).stem, half, facets)
    write_head(head, args.out)
    for number, ya, yb in half.disagreements:
        print(f"point {number}: heights disagree, {a.name} {ya:.4f} vs {b.name} {yb:.4f}")
    if half.estimated:
        print("estimated (hidden in one view): " + ", ".join(map(str, half.estimated)))
    print(f"wrote {args.out}: {head.vertex_count} points, {len(head.triangles)} triangles "
          f"from {len(half.points)} digitised points and {len(facets)} facets")
    return 0
