"""`faces perform [MAPPING]`: puppeteer the face live; with no mapping, the built-in demo rig."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from faces_base.errors import UserError
from faces_base.wording import count

EPILOG = """\
examples:
  faces perform                                   # the built-in demo rig, recorded into ./faces-take-N/
  faces perform configs/midi_faders.toml          # a window with the face and the HUD, until closed
  faces perform rig.toml --record take1 --headless --duration 30
  faces perform configs/midi_faders.toml --latency low   # a frame as soon as a fader moves
  faces perform --list-targets
  faces perform rig.toml --learn AU12             # move a control: it is mapped to AU12
  faces perform configs/livelink.toml --calibrate 6   # neutral face, then full range: written into the mapping
  faces perform configs/livelink.toml --host 0.0.0.0  # hear a phone on the network (not only this machine)
  faces perform configs/openface.toml --send "osc://127.0.0.1:39540?profile=vmc"   # VSeeFace follows the face
  faces perform configs/midi_faders.toml --send "livelink://127.0.0.1:11111?subject=MetaHuman"   # so does Unreal

Without a display (or with --headless) the frames go to a video as they are made
(--video; else take.mp4 in the take, or ./faces-perform-N.mp4) and a one-line status
goes to stderr. Ctrl-C, or
closing the window, stops cleanly and keeps the take. A recorded take also gets its
script (take.scr, within --tolerance of every frame) and a storyboard.
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "perform", help="puppeteer the face live from the mapping's devices (no mapping: the demo rig)",
        description="Run the performance loop: every control of the mapping's devices drives its targets, "
                    "the face is rendered at a fixed frame rate, and the take can be recorded.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mapping", nargs="?", type=Path, help="mapping file (default: the built-in demo rig)")
    parser.add_argument("--fps", type=float, help="frame rate (default: the mapping's, else 60)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="seconds to run (default: the simulated scenarios' length, or until stopped)")
    parser.add_argument("--headless", action="store_true", help="no window: frames to a video, status on stderr")
    parser.add_argument("--record", type=Path, metavar="DIR", help="record the take into DIR (a new folder)")
    parser.add_argument("--tolerance", type=float, default=0.01,
                        help="how far the take's script may stray from the take, in intensity (default 0.01)")
    parser.add_argument("--video", type=Path, metavar="FILE", help="also write the frames to this .mp4 or .gif")
    parser.add_argument("--size", default="384x384", metavar="WxH", help="image size (default 384x384)")
    parser.add_argument("--head", help="head file, or a built-in head: default or realistic "
                                         "(default: realistic)")
    parser.add_argument("--keep-going", action="store_true",
                        help="go on without a device that cannot be opened (default: stop with an error)")
    parser.add_argument("--list-targets", action="store_true", help="print every target name and stop")
    parser.add_argument("--learn", metavar="TARGET",
                        help="wait for the first control that moves and map it to TARGET in MAPPING")
    parser.add_argument("--timeout", type=float, default=30.0, help="--learn: seconds to wait (default 30)")
    parser.add_argument("--calibrate", type=float, metavar="SECONDS",
                        help="record a neutral face (the first third) and each channel's range (the rest), "
                             "and write them into MAPPING as [calibration.DEVICE] (the eyes are left out)")
    parser.add_argument("--host", metavar="HOST",
                        help="network trackers (livelink://, osc://) listen on HOST instead of 127.0.0.1: "
                             "anyone who can reach it can drive the face")
    parser.add_argument("--send", metavar="URL",
                        help="send each frame: osc://HOST:PORT?profile=vmc (ARKit blendshapes over OSC, then "
                             "Apply) or profile=faces (/faces/AU12L f); livelink://HOST:PORT?subject=NAME "
                             "(Live Link Face packets for Unreal: blendshapes, head and eyes)")
    parser.add_argument("--latency", choices=("fixed", "low"), default="fixed",
                        help="fixed: a frame at every tick of the frame rate (default); low: a frame as soon as "
                             "an event arrives (at most one a frame period), for the least delay")
    parser.set_defaults(func=run)


def _writable_mapping(mapping: Path | None, option: str) -> Path:
    """The mapping --learn or --calibrate writes into: a file of the user's own, never the
    installed copy of a shipped one."""
    from faces_base.shipped import local_or_shipped

    if mapping is None:
        raise UserError(f"{option} needs the mapping file to write into")
    shipped = local_or_shipped(mapping)
    if shipped != mapping:
        raise UserError(f"{mapping}: not in this folder; {option} writes into the mapping, so start from a "
                        f"copy of the shipped one: mkdir -p {mapping.parent} && cp {shipped} {mapping}")
    return mapping


def run(args: argparse.Namespace) -> int:
    if args.list_targets:
        from rig.mapping.targets import list_targets

        for name in list_targets():
            print(name)
        from rig.mapping.face_table import load_face_table

        unmapped = load_face_table().unmapped
        print(f"# unmapped ARKit channels (no action unit in configs/arkit_to_facs.toml): {' '.join(unmapped)}")
        return 0
    if args.calibrate is not None:
        from rig.mapping.calibrate import calibrate

        found = calibrate(_writable_mapping(args.mapping, "--calibrate"), args.calibrate, host=args.host)
        print(f"{args.mapping}: calibrated {count(len(found), 'control')}")
        for (device, control), (neutral, top) in sorted(found.items()):
            print(f"  {device}/{control}: neutral {neutral:g}, maximum {top:g}")
        return 0
    if args.learn:
        from rig.mapping.learn import learn

        entry = learn(_writable_mapping(args.mapping, "--learn"), args.learn, timeout=args.timeout)
        print(f"{args.mapping}: learnt\n{entry}")
        return 0
    from faces_base.shipped import local_or_shipped
    from faces_core.render.frames import parse_size
    from faces_core.render.playback import has_display
    from rig.show.performance import DEMO_MAPPING, PerformOptions, perform
    from rig.takes.take import next_take_dir

    if args.fps is not None and not (args.fps > 0 and math.isfinite(args.fps)):
        raise UserError(f"--fps must be a positive number, got {args.fps}")
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise UserError(f"--duration must be a positive number of seconds, got {args.duration}")
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise UserError(f"--tolerance must be a positive number, got {args.tolerance}")
    demo = args.mapping is None
    # a shipped mapping named as the docs do (configs/midi_faders.toml) plays from any folder
    mapping = DEMO_MAPPING if demo else local_or_shipped(args.mapping)
    record = args.record
    if demo and record is None:
        record = next_take_dir(Path.cwd())
    video = args.video
    if video is None and demo:
        video = record / "take.mp4"           # the demo's video, beside a window when there is one
    if video is None and record is None and (args.headless or not has_display()):
        video = next_video_path(Path.cwd())   # no window: the frames go to a video
    options = PerformOptions(fps=args.fps, duration=args.duration, headless=args.headless,
                             record=record, tolerance=args.tolerance, video=video,
                             size=parse_size(args.size), keep_going=args.keep_going, head=args.head,
                             host=args.host, send=args.send, latency=args.latency)
    if demo:
        print(f"faces perform: the built-in demo rig ({mapping}), recording into {record}/", file=sys.stderr)
    result = perform(mapping, options)
    print_result(result)
    return 0


def next_video_path(folder: Path) -> Path:
    """folder/faces-perform-N.mp4, never an existing file."""
    n = 1
    while (folder / f"faces-perform-{n}.mp4").exists():
        n += 1
    return folder / f"faces-perform-{n}.mp4"


def print_result(result) -> None:
    """Where the take, script, video and storyboard are, and the latency summary."""
    summary = result.summary
    if result.take_dir is not None:
        print(f"take:        {result.take_dir}/")
    if result.script is not None:
        ratio = f" ({result.keys} keys for {result.moved_cells} moved frame x target values)" \
            if result.keys is not None else ""
        print(f"script:      {result.script}{ratio}")
    if result.video is not None:
        print(f"video:       {result.video}")
    if result.storyboard is not None:
        print(f"storyboard:  {result.storyboard}")
    lat = summary.get("latency", {})

    def ms(v):
        return "-" if v is None else f"{v:.1f}"

    print(f"frames:      {summary.get('frames', 0)} at {summary.get('fps', 0.0):.1f} fps, "
          f"{summary.get('missed_frames', 0)} missed")
    print(f"latency:     event to frame ready p50 {ms(lat.get('p50_ms'))} ms, p95 {ms(lat.get('p95_ms'))} ms, "
          f"p99 {ms(lat.get('p99_ms'))} ms")
    sent = summary.get("sent")
    if sent:
        print(f"sent:        {sent['frames']} frames to {sent['url']}, {sent['errors']} failed")
    for name, figures in summary.get("devices", {}).items():
        print(f"  {name:<10} p50 {ms(figures.get('p50_ms'))} ms, p99 {ms(figures.get('p99_ms'))} ms, "
              f"{summary.get('events', {}).get(name, 0)} events")
