"""`faces take`: a recorded take made into a script, summarised, or replayed from its raw logs."""
from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

from faces_base.errors import UserError
from faces_base.wording import count

EPILOG = """examples:
  faces take script faces-take-1                       take.scr beside the take (tolerance 0.01)
  faces take script faces-take-1 --tolerance 0.005 --out smile.scr
  faces take info faces-take-1                         devices, duration, frames, events, gaps, markers
  faces take replay faces-take-1                       the raw logs through the mapping again: same frames?
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("take", help="make a script from a recorded take, summarise or replay it",
                            description="Work with a recorded take (a faces-take-N folder): make its FACES "
                                        "script, summarise it, or replay its raw device logs through its mapping.",
                            epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    actions = parser.add_subparsers(dest="take_command", metavar="ACTION")
    script = actions.add_parser("script", help="write the take as a FACES script", epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    script.add_argument("take", type=Path, metavar="TAKE_DIR")
    script.add_argument("--tolerance", type=float, default=0.01,
                        help="largest difference from the take at any frame, in intensity (default 0.01)")
    script.add_argument("--out", type=Path, help="the script to write (default TAKE_DIR/take.scr)")
    script.add_argument("--check", action="store_true",
                        help="play the script back at every frame and print its largest difference from the take")
    script.set_defaults(func=_script)
    info = actions.add_parser("info", help="summarise a take", epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    info.add_argument("take", type=Path, metavar="TAKE_DIR")
    info.set_defaults(func=_info)
    replay = actions.add_parser("replay", help="replay the raw logs through the mapping and compare",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    replay.add_argument("take", type=Path, metavar="TAKE_DIR")
    replay.set_defaults(func=_replay)
    parser.set_defaults(func=lambda args: parser.print_help())


def _script(args: argparse.Namespace) -> int:
    from faces_core.animate.script import write_script
    from rig.takes.fitting import key_count, moved_tracks, playback_error, take_to_sequence
    from rig.takes.take import read_take

    if not args.tolerance > 0:
        raise UserError(f"--tolerance {args.tolerance:g}: expected a positive number, like 0.01")
    take = read_take(args.take)
    seq = take_to_sequence(take, args.tolerance)
    out = args.out if args.out is not None else take.dir / "take.scr"
    write_script(seq, out)
    keys, moved = key_count(seq), moved_tracks(take, tolerance=args.tolerance)
    ratio = f"{len(take.frames) * moved / keys:.1f}x fewer keys than frames x moved tracks" if keys else "nothing moved"
    print(f"{out}: {count(len(seq), 'action')}, {count(keys, 'key')} for {count(len(take.frames), 'frame')} x "
          f"{count(moved, 'moved track')} "
          f"({ratio}), tolerance {args.tolerance:g}, {take.fps:g} fps")
    if take.truncated:
        print(f"note: {take.dir} was cut short (its recorder stopped mid-line); "
              "the script ends at its last whole frame")
    if args.check:
        print(f"largest difference from the take at any frame: {playback_error(seq, take):.6f}")
    return 0


def _info(args: argparse.Namespace) -> int:
    from rig.takes.take import read_take

    take = read_take(args.take)
    m = take.manifest
    n = len(take.frames)
    print(f"take {take.dir}")
    print(f"  started {m.get('start_time', '?')}, {take.fps:g} fps, {count(n, 'frame')}, {take.duration:.3f} s"
          + (" (cut short: the recorder was stopped mid-line)" if take.truncated else ""))
    if n > 1:
        expected = int(take.frames[-1] - take.frames[0]) + 1
        if expected != n:
            print(f"  {count(expected - n, 'frame number')} skipped (missed frames)")
    if m.get("head"):
        print(f"  head {m['head']}")
    mapping = m.get("mapping_path") or m.get("mapping_name")
    if mapping:
        print(f"  mapping {mapping}")
    print(f"  {count(len(take.targets), 'target')}: {', '.join(take.targets) or 'none'}")
    urls = take.device_urls
    gaps = _gaps(take)
    print(f"  {count(len(take.devices), 'device')}:" if take.devices else "  no devices")
    for d in take.devices:
        events = int(take.consumed[d][-1]) if n else 0
        raw = take.raw_log_path(d)
        log = "raw log" if raw.is_file() else "no raw log"
        device_gaps = gaps.get(d, [])
        lost = sum(b - a for a, b in device_gaps if b is not None)
        gap_text = (f", {count(len(device_gaps), 'gap')} ({lost:.2f} s" + (", still lost at the end" if any(
            b is None for _, b in device_gaps) else "") + ")") if device_gaps else ", no gaps"
        print(f"  - {d}: {urls.get(d, '?')}, {count(events, 'event')}, {log}{gap_text}")
    kinds = Counter(mark.kind for mark in take.marks)
    markers = [mark for mark in take.marks if mark.kind == "marker"]
    print(f"  {count(len(markers), 'marker')}" + (":" if markers else ""))
    for mark in markers:
        print(f"    frame {mark.frame} ({mark.time:.3f} s){' ' + mark.detail if mark.detail else ''}")
    other = {k: v for k, v in kinds.items() if k not in ("marker", "gap-start", "gap-end")}
    if other:
        print("  marks: " + ", ".join(f"{k} {v}" for k, v in other.items()))
    return 0


def _gaps(take) -> dict[str, list[tuple[float, float | None]]]:
    """Per device, (start, end) times of its gaps; end None when it never came back."""
    gaps: dict[str, list[tuple[float, float | None]]] = {}
    for mark in take.marks:
        if mark.kind == "gap-start":
            gaps.setdefault(mark.detail, []).append((mark.time, None))
        elif mark.kind == "gap-end" and gaps.get(mark.detail) and gaps[mark.detail][-1][1] is None:
            gaps[mark.detail][-1] = (gaps[mark.detail][-1][0], mark.time)
    return gaps


def _replay(args: argparse.Namespace) -> int:
    from rig.takes.replay import replay_to_surfaces

    result, feedback = replay_to_surfaces(args.take, warn=lambda m: print(f"warning: {m}", file=sys.stderr))
    for device, messages in (feedback.sent if feedback is not None else {}).items():
        print(f"{args.take}: {device} followed the replay ({count(messages, 'message')} sent)")
    n = len(result.frames)
    if result.exact:
        print(f"{args.take}: replay reproduces frames.tsv exactly "
              f"({count(n, 'frame')} x {count(len(result.targets), 'target')})")
        return 0
    print(f"{args.take}: replay differs from frames.tsv in {count(result.mismatch_count, 'value')} "
          f"over {count(n, 'frame')}")
    for mm in result.mismatches:
        print(f"  frame {mm.frame} {mm.target}: recorded {mm.recorded!r}, replayed {mm.replayed!r}")
    return 1
