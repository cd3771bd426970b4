"""An overdub pass: a script played frame by frame while a mapping's controls record onto
some of its targets, then merged into it (rig.takes.overdub) and written.

`faces overdub` (rig.commands.overdub) and the studio's overdub both run `overdub`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from faces_base.errors import UserError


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
