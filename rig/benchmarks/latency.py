"""Latency: event to frame ready through the performance loop, per device kind and frame clock, beside the wire time.

Each simulator (tablet on a pty, MIDI surface, SpaceNavigator over HID, CAN slider box
on python-can's virtual bus, a Live Link Face phone and a VMC sender over loopback
UDP) plays a control ramping over the whole run, mapped to
AU12; the loop runs at 60 fps with the default head rendered at 512x512, once with each
frame clock (`faces perform --latency fixed`: a frame every slot; `low`: a frame when an
event arrives, at most one a slot). Latency is
from the newest event a frame used (its arrival time on the host) to that frame being
rendered (p50/p95/p99 in ms). Beside it, the device's own wire time: how long one report
takes on its wire (tablet: 5 bytes at 9600 baud 8O1; MIDI: a 3-byte message at
31250 baud; HID: the 8 ms polling interval of a full-speed device at 125 Hz; CAN: a
frame of 8 data bytes at 500 kbit/s; Live Link Face and VMC: one datagram on a 54 Mbit/s
Wi-Fi link), which the host can never see, and the frame's own cost (engine + render);
`waiting` is each frame's latency less its own engine + render (how long the newest event
waited for its frame to start), in two parts: `waiting_busy`, while the loop was still
making the frame before (frames are made one at a time, so an event arriving mid-frame
waits for its end: this part grows with a loaded machine's slower renders), and
`waiting_start`, from then (or the arrival) to the frame's start (the slot's start under
either clock, and the loop waking).
Targets: fixed, p99 within 16.7 ms (one frame at 60 fps) beyond the wire time, and no
missed frames; low, p99 beyond the wire time within engine + render (p99) + 2 ms.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from faces_base.errors import UserError
from rig.show.loop import LATENCY_MODES

#: device kind -> (URL template, control, wire time in ms)
DEVICES = {
    "tablet": ("sim+summa://?scenario={scenario}", "x", 5 * 11 / 9600 * 1000.0),
    "midi": ("sim+midi://?scenario={scenario}&profile=generic", "cc:1:1", 3 * 10 / 31250 * 1000.0),
    "hid": ("sim+hid://?scenario={scenario}&profile=spacenavigator", "axis:x", 1000.0 / 125.0),
    "can": ("sim+can://?scenario={scenario}", "slider:1", 111 / 500_000 * 1000.0),
    # a Live Link Face packet (306 bytes + 28 of UDP/IP) and a VMC bundle of one blendshape
    # (about 100 bytes + 28) on a 54 Mbit/s 802.11g link
    "livelink": ("sim+livelink://?scenario={scenario}", "arkit:mouthSmileLeft", 334 * 8 / 54e6 * 1000.0),
    "osc": ("sim+osc://?scenario={scenario}&profile=vmc", "arkit:mouthSmileLeft", 128 * 8 / 54e6 * 1000.0),
}
SCENARIO_CONTROL = {"tablet": "x", "midi": "slider:1", "hid": "axis:x", "can": "slider:1",
                    "livelink": "arkit:mouthSmileLeft", "osc": "arkit:mouthSmileLeft"}
#: how far beyond engine + render a low-latency frame may be ready (ms)
LOW_MARGIN_MS = 2.0


def register(parser: argparse.ArgumentParser) -> None:
    parser.description = __doc__.split("\n\n")[0]
    parser.epilog = ("examples:\n  faces bench latency\n  faces bench latency --seconds 3 --json\n"
                     "  faces bench latency --modes low --devices midi,hid")
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--seconds", type=float, default=5.0, help="seconds of loop per device and mode (default 5)")
    parser.add_argument("--fps", type=float, default=60.0, help="frame rate (default 60)")
    parser.add_argument("--size", default="512x512", help="image size (default 512x512)")
    parser.add_argument("--devices", default=",".join(DEVICES), help="device kinds to run (default all)")
    parser.add_argument("--modes", default=",".join(LATENCY_MODES),
                        help=f"frame clocks to compare (default {','.join(LATENCY_MODES)})")


def mapping_text(kind: str, scenario: Path) -> str:
    url_template, control, _ = DEVICES[kind]
    url = url_template.format(scenario=scenario)
    return (f'[mapping]\nname = "latency {kind}"\n\n[devices]\n{kind} = "{url}"\n\n'
            f'[[control]]\ninput = "{kind}/{control}"\ntarget = "AU12"\nfilter = "none"\n')


def measure(kind: str, seconds: float, fps: float, size: tuple[int, int], workdir: Path,
            mode: str = "fixed") -> dict:
    """One device kind through the loop with one frame clock: its latency percentiles (also
    beyond the wire time), the frame's engine + render cost, frames and misses."""
    from rig.show.performance import PerformOptions, perform

    scenario = workdir / f"{kind}.scn"
    scenario.write_text(f"duration {seconds}\ncurve {SCENARIO_CONTROL[kind]} linear 0:0 {seconds}:1\n")
    mapping = workdir / f"{kind}.toml"
    mapping.write_text(mapping_text(kind, scenario))
    result = perform(mapping, PerformOptions(fps=fps, duration=seconds, headless=True, size=size, status=False,
                                             storyboard=False, script=False, samples=0, latency=mode))
    device = result.summary["devices"].get(kind, {})
    wire = DEVICES[kind][2]
    work = result.summary["engine_render"]
    figures = {k: device.get(k) for k in ("p50_ms", "p95_ms", "p99_ms")}
    return {**figures,
            **{f"{k[:3]}_beyond_wire_ms": None if figures[k] is None else figures[k] - wire
               for k in ("p50_ms", "p99_ms")},
            "engine_render_p50_ms": work["p50_ms"], "engine_render_p99_ms": work["p99_ms"],
            "waiting_p50_ms": result.summary["waiting"]["p50_ms"],
            "waiting_p99_ms": result.summary["waiting"]["p99_ms"],
            "waiting_busy_p99_ms": result.summary["waiting_busy"]["p99_ms"],
            "waiting_start_p99_ms": result.summary["waiting_start"]["p99_ms"],
            "frames": result.stats.frames, "missed_frames": result.stats.missed_frames,
            "events": result.summary["events"].get(kind, 0),
            "reports_per_second": result.summary["events"].get(kind, 0) / seconds,
            "render_p50_ms": result.summary["render"]["p50_ms"], "engine_p50_ms": result.summary["engine"]["p50_ms"]}


def run(args: argparse.Namespace) -> dict:
    from faces_core.render.frames import parse_size

    if not args.seconds >= 0.5:
        raise UserError(f"--seconds must be at least 0.5, not {args.seconds}")
    kinds = [k.strip() for k in args.devices.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in DEVICES]
    if unknown:
        raise UserError(f"--devices: unknown kind {unknown[0]!r}; expected some of {', '.join(DEVICES)}")
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    wrong = [m for m in modes if m not in LATENCY_MODES]
    if wrong or not modes:
        raise UserError(f"--modes: unknown frame clock {(wrong or [''])[0]!r}; expected some of "
                        f"{', '.join(LATENCY_MODES)}")
    size = parse_size(args.size)
    devices: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="faces-bench-latency-") as tmp:
        for kind in kinds:
            devices[kind] = {"wire_ms": DEVICES[kind][2]}
            for mode in modes:
                devices[kind][mode] = measure(kind, args.seconds, args.fps, size, Path(tmp), mode)
    summary: dict[str, dict] = {}
    for mode in modes:
        runs = [d[mode] for d in devices.values()]
        beyond = [r["p99_beyond_wire_ms"] for r in runs if r["p99_beyond_wire_ms"] is not None]
        work = [r["engine_render_p99_ms"] for r in runs if r["engine_render_p99_ms"] is not None]
        target = 1000.0 / args.fps if mode == "fixed" else (max(work) + LOW_MARGIN_MS if work else None)
        worst = max(beyond) if beyond else None
        missed = [] if target is None else sorted(
            kind for kind, d in devices.items()
            if d[mode]["p99_beyond_wire_ms"] is not None and d[mode]["p99_beyond_wire_ms"] > target)
        summary[mode] = {"frames": sum(r["frames"] for r in runs),
                         "missed_frames": sum(r["missed_frames"] for r in runs),
                         "worst_p99_beyond_wire_ms": worst, "target_p99_beyond_wire_ms": target,
                         "met": worst is not None and target is not None and not missed,
                         "missed_by": missed}
    return {"devices": devices, "modes": summary, "fps": args.fps, "size": f"{size[0]}x{size[1]}",
            "frames": sum(s["frames"] for s in summary.values()),
            "missed_frames": sum(s["missed_frames"] for s in summary.values()),
            "baseline": "fixed: one frame period (1000/fps ms); low: the frame's engine + render p99 "
                        f"+ {LOW_MARGIN_MS:g} ms"}
