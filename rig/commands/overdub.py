"""`faces overdub SCRIPT MAPPING --targets AU12,AU6 --out NEW.scr`: perform over a script.

The script plays frame by frame (its FrameState each frame) while the mapping's controls
are recorded onto the chosen targets. Until a control takes over (its soft takeover mode:
pickup, scale or jump) its targets follow the script: each frame the script's values are
handed to the mapping (MappingState.set_values), so a pickup fader is caught where the
script is. When the script ends, the recorded tracks are merged into it (rig.takes.overdub:
write, touch, latch or trim, only inside --punch when given) and fitted again; every
other action of the script is kept as it was.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from faces_base.errors import UserError

EPILOG = """\
examples:
  faces overdub take.scr configs/generic_midi.toml --targets AU12,AU6 --out take2.scr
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
    from faces_core.render.frames import parse_size
    from rig.takes.overdub import parse_punch

    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise UserError(f"--tolerance must be a positive number, got {args.tolerance}")
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    punch = parse_punch(args.punch) if args.punch else None
    result = overdub(args.script, args.mapping, targets, mode=args.mode, punch=punch, out=args.out,
                     tolerance=args.tolerance, headless=args.headless, video=args.video,
                     size=parse_size(args.size), keep_going=args.keep_going)
    print(f"{args.out}: {', '.join(result['targets'])} overdubbed ({args.mode}"
          + (f", frames {punch[0]}..{punch[1]}" if punch else "") + f") over {result['frames']} frames; "
          f"{result['frames_played']} played, {result['missed_frames']} missed")
    return 0


def script_values(state: Any, gaze_names: list[str]) -> dict[str, float]:
    """A script's FrameState as target values (what rig.mapping.targets.frame_state turns back into it)."""
    from rig.takes.overdub import target_values

    values: dict[str, float] = dict(state.intensities)
    values.update(state.tint)
    for name in gaze_names + ["pupil"]:
        values[name] = target_values(state, name)
    return values


def overdub(script: Path, mapping_path: Path, targets: list[str], *, mode: str = "write",
            punch: tuple[int, int] | None = None, out: Path, tolerance: float = 0.01, headless: bool = True,
            video: Path | None = None, size: tuple[int, int] = (256, 256), keep_going: bool = False,
            render: bool = True, on_values: Any = None, on_loop: Any = None) -> dict[str, Any]:
    """Play `script`, record `targets` from the mapping's controls, merge, write `out`.
    `on_values` is called with each frame's shown target values and `on_loop` with the
    PerformanceLoop (the studio shows the face with the one and stops the pass with the other)."""
    from faces_core import Engine, load_head
    from faces_core.animate.script import read_facial_script, write_script
    from rig.show.loop import PerformanceLoop, open_mapping_devices
    from rig.mapping.state import MappingState, load_mapping
    from rig.show.output import choose_sinks
    from rig.takes.overdub import HOLD_FRAMES, check_mode, overdub_sequence, touched_frames
    from rig.show.performance import resolved_devices, warm_up
    from rig.mapping.targets import check_target, gaze_targets

    check_mode(mode)
    chosen = [check_target(t) for t in targets]
    if not chosen:
        raise UserError("--targets: name at least one target, e.g. AU12")
    base = read_facial_script(script)
    mapping = load_mapping(mapping_path)
    state = MappingState(mapping)
    undriven = [t for t in chosen if t not in state.targets]
    if undriven:
        raise UserError(f"{mapping_path}: no control of the mapping drives {', '.join(undriven)}; "
                        f"it drives: {', '.join(state.targets)}")
    n = base.last_frame + 1
    if punch is not None and punch[0] >= n:
        raise UserError(f"--punch {punch[0]}:{punch[1]} starts after the script's last frame {n - 1}")
    fps = float(base.fps)
    gaze_names = gaze_targets()
    head = load_head()
    engine = Engine(head)
    renderer = None
    if render:
        from faces_core.render.renderer import Renderer

        renderer = Renderer(head, size, samples=0)
    warm_up(engine, renderer, state.targets)
    script_at = [script_values(base.state(k), gaze_names) for k in range(n)]
    recorded = {t: np.zeros(n) for t in chosen}
    engaged = {t: np.zeros(n, dtype=bool) for t in chosen}
    touched = {t: np.zeros(n, dtype=bool) for t in chosen}
    filled = np.zeros(n, dtype=bool)

    def before_frame(frame: int, t: float, loop: PerformanceLoop) -> None:
        if mode == "trim":
            return  # trim records the control's own value: an offset from rest
        k = min(frame, n - 1)
        # until a control takes over, its targets are where the script is
        waiting = {tgt: script_at[k].get(tgt, 0.0) for tgt in state.targets if not state.engaged(tgt)}
        if waiting:
            state.set_values(waiting)

    def on_frame(report) -> None:
        k = report.frame
        if k >= n:
            return
        for tgt in chosen:
            recorded[tgt][k] = report.values[tgt]
            engaged[tgt][k] = state.engaged(tgt)
            touched[tgt][k] = state.touched(tgt)
        filled[k] = True

    def shown(frame: int, values: dict[str, float]) -> dict[str, float]:
        merged = dict(script_at[min(frame, n - 1)])
        for tgt in chosen:
            merged[tgt] = merged.get(tgt, 0.0) + values[tgt] if mode == "trim" else values[tgt]
        if on_values is not None:
            on_values(frame, merged)
        return merged

    devices = open_mapping_devices(resolved_devices(mapping), keep_going=keep_going, mapping=mapping)
    sinks: list[Any] = []
    try:
        if renderer is not None:
            sinks = choose_sinks(headless=headless, size=size, fps=fps, video=video, status=False)
        loop = PerformanceLoop(mapping, devices, engine=engine, renderer=renderer, fps=fps, sinks=sinks,
                               state=state, before_frame=before_frame, on_frame=on_frame, shown=shown,
                               keep_images_every=None)
        if on_loop is not None:
            on_loop(loop)
        loop.run(duration=n / fps, handle_signals=True)
    finally:
        for device in devices.values():
            device.close()
        for sink in sinks:
            sink.close()
    # frames the loop missed hold the value of the frame before
    for tgt in chosen:
        last = (script_at[0].get(tgt, 0.0), False, False)
        for k in range(n):
            if filled[k]:
                last = (recorded[tgt][k], engaged[tgt][k], touched[tgt][k])
            else:
                recorded[tgt][k], engaged[tgt][k], touched[tgt][k] = last
    # a control is moving where it drives its target and its value changes (and a few frames
    # after: a hand resting on a fader), or while its touch sensor is held
    moving = {t: engaged[t] & (touched_frames(recorded[t], HOLD_FRAMES) | touched[t]) for t in chosen}
    if mode == "trim":
        # trim records offsets: the control's value beyond its rest (a centred control: 0)
        from rig.mapping.targets import rest_value

        recorded = {t: v - rest_value(t) for t, v in recorded.items()}
    merged = overdub_sequence(base, recorded, chosen, mode, punch, tolerance, moving=moving)
    write_script(merged, out)
    return {"targets": chosen, "frames": n, "frames_played": loop.stats.frames,
            "missed_frames": loop.stats.missed_frames, "recorded": recorded, "moving": moving, "sequence": merged}
