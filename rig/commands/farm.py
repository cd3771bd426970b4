"""`faces farm render SCRIPT|TAKE_DIR... --out DIR`: render frames over Ray actors, on
this machine's cores or a Ray cluster, then assemble the video."""
from __future__ import annotations

import argparse
from pathlib import Path

from faces_base.errors import UserError
from faces_core.render.options import add_fps_option, add_head_options, add_view_options

EPILOG = """\
examples:
  faces farm render smile.txt --out frames/
  faces farm render smile.txt --out frames/ --size 256x256 --chunk 16 --workers 2
  faces farm render take_003 --out take3/ --video take3.mp4
  faces farm render smile.txt --out frames/ --resume
  faces farm render smile.txt --out frames/ --address 10.0.0.5:6379

Frames are DIR/frame_0000.png ... (as `faces render` writes them, pixel for pixel), with
DIR/farm.json listing each frame's checksum: --resume skips the chunks already finished.
The video is DIR/video.mp4 unless --video names another file (.mp4 or .gif).
Without --address (or RAY_ADDRESS) Ray runs locally on this machine's cores.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("farm", help="render over Ray: this machine's cores or a cluster",
                            description="Batch rendering on Ray actors (one OpenGL context each).")
    farm_sub = parser.add_subparsers(dest="farm_command", metavar="ACTION")
    render = farm_sub.add_parser(
        "render", help="render a script's or a take's frames over Ray actors, then the video",
        description="Split the frames into chunks over Ray actors, write numbered PNGs and a "
                    "manifest of checksums, then assemble the video.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    render.add_argument("scripts", type=Path, nargs="+", metavar="SCRIPT|TAKE_DIR",
                        help="animation scripts played together, or one take folder")
    add_head_options(render)
    render.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the PNG frames")
    render.add_argument("--chunk", type=int, default=8, metavar="FRAMES",
                        help="frames per chunk, the unit of work and of resuming (default 8)")
    add_cluster_options(render)
    render.add_argument("--resume", action="store_true",
                        help="keep the finished chunks listed in DIR/farm.json; render the rest")
    render.add_argument("--video", type=Path, default=None, metavar="FILE",
                        help="video to assemble (default DIR/video.mp4)")
    render.add_argument("--no-video", action="store_true", help="write the frames only")
    add_fps_option(render)
    add_view_options(render)
    render.set_defaults(func=run_render)
    parser.set_defaults(func=lambda args: parser.print_help())


def add_cluster_options(parser: argparse.ArgumentParser) -> None:
    """--workers and --address, shared with `faces dataset`."""
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="Ray actors to run (default: one per CPU of the cluster)")
    parser.add_argument("--address", default=None, metavar="A",
                        help="Ray cluster to join (HOST:PORT, auto, ray://HOST:10001); "
                             "default RAY_ADDRESS, else Ray on this machine")


def run_render(args: argparse.Namespace) -> int:
    from faces_core.render.video import check_video_path
    from rig.farm.cluster import ray_session
    from rig.farm.render_farm import render_on_farm
    from rig.farm.render_job import RenderJob

    video = None if args.no_video else (args.video or args.out / "video.mp4")
    if video is not None:
        check_video_path(video)
    if args.workers is not None and args.workers <= 0:
        raise UserError(f"--workers must be at least 1, got {args.workers}")
    if args.chunk <= 0:
        raise UserError(f"--chunk must be a positive number of frames, got {args.chunk}")
    job = RenderJob.from_args(args)
    job.load()                                   # bad inputs fail before Ray starts
    with ray_session(args.address, workers=args.workers):
        result = render_on_farm(job, args.out, chunk=args.chunk, workers=args.workers,
                                resume=args.resume, video=video, fps=args.fps)
    frames = result.frames
    print(f"wrote {len(frames)} frames ({frames[0]}..{frames[-1]}) to {args.out}/ "
          f"({result.rendered} rendered now)" + (f" and {result.video}" if result.video else ""))
    return 0
