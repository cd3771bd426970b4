"""`faces script`: check animation scripts, show what they ask for at a frame, tidy them."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from faces_core.construct.metamorphosis import ConformationSequence
from faces_core.animate.script import read_script, write_script
from faces_base.errors import UserError
from faces_base.wording import count

EPILOG = """examples:
  faces script check take.scr morph.scr       check scripts, print what each holds
  faces script state take.scr --frame 20      the intensities, gaze, pupil and tint at frame 20
  faces script state take.scr --frames 0:30   one JSON line per frame
  faces script state morph.scr --frames 0:8   which heads, how far between them
  faces script merge a.scr b.scr --out ab.scr merge scripts of one kind into one
"""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("script", help="check animation scripts and show their frames",
                            description="Check FACES animation scripts (facial or conformation), show the "
                                        "state a facial script gives at frames, merge scripts.",
                            epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    actions = parser.add_subparsers(dest="script_command", metavar="ACTION")
    check = actions.add_parser("check", help="read scripts and summarise them", epilog=EPILOG,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
    check.add_argument("scripts", nargs="+", type=Path, metavar="SCRIPT")
    check.set_defaults(func=_check)
    state = actions.add_parser("state", help="print the state (or the heads) at frames as JSON", epilog=EPILOG,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
    state.add_argument("script", type=Path)
    group = state.add_mutually_exclusive_group()
    group.add_argument("--frame", type=float, help="one frame (default: the first)")
    group.add_argument("--frames", metavar="A:B", help="every whole frame from A to B inclusive")
    state.set_defaults(func=_state)
    merge = actions.add_parser("merge", help="merge scripts of one kind into one", epilog=EPILOG,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
    merge.add_argument("scripts", nargs="+", type=Path, metavar="SCRIPT")
    merge.add_argument("--out", type=Path, required=True, help="the merged script to write")
    merge.set_defaults(func=_merge)
    parser.set_defaults(func=lambda args: parser.print_help())


def _check(args: argparse.Namespace) -> int:
    for path in args.scripts:
        seq = read_script(path)
        if isinstance(seq, ConformationSequence):
            print(f"{path}: conformation script, {count(len(seq), 'metamorphosis', 'metamorphoses')}, frames "
                  f"{seq.first_frame}-{seq.last_frame}, heads: {', '.join(seq.head_names)}")
            continue
        kinds: dict[str, int] = {}
        for a in seq.actions:
            kinds[a.kind] = kinds.get(a.kind, 0) + 1
        held = ", ".join(f"{k} {n}" for k, n in kinds.items()) or "none"
        print(f"{path}: facial animation script, actions: {held}; frames {seq.first_frame}-{seq.last_frame} "
              f"at {seq.fps:g} fps")
    return 0


def _frames(spec: str) -> range:
    try:
        a, b = (int(x) for x in spec.split(":"))
    except ValueError:
        raise UserError(f"--frames {spec!r}: expected A:B with whole frame numbers, like 0:30") from None
    if b < a:
        raise UserError(f"--frames {spec!r}: the last frame is before the first")
    return range(a, b + 1)


def _state(args: argparse.Namespace) -> int:
    seq = read_script(args.script)
    frames = _frames(args.frames) if args.frames else [args.frame if args.frame is not None else seq.first_frame]
    for t in frames:
        if isinstance(seq, ConformationSequence):
            a, b, u = seq.step_at(t)
            print(json.dumps({"frame": float(t), "from": a, "to": b, "fraction": u}))
            continue
        s = seq.state(t)
        print(json.dumps({"frame": s.frame, "intensities": s.intensities, "gaze": s.gaze,
                          "pupil": s.pupil, "tint": s.tint}))
    return 0


def _merge(args: argparse.Namespace) -> int:
    merged = None
    for path in args.scripts:
        merged = read_script(path) if merged is None else read_script(path, into=merged, mode="merge")
    if merged is None:
        raise UserError("no scripts given")
    write_script(merged, args.out)
    print(f"wrote {args.out} ({count(len(merged), 'entry', 'entries')})")
    return 0
