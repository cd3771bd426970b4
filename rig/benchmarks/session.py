"""Session: a long recorded performance through all four simulators, for leaks and lost events.

A 20-minute session by default: 72,000 frames at 60 fps, run as fast as the loop goes
(frames follow one another without waiting for their slot), rendered at 128x128, with
the simulated tablet, MIDI surface, SpaceNavigator and CAN slider box all playing and the
take recorded. Figures: events sent (what each device's raw log decodes to) = events
received (what the loop consumed); the resident memory growth over the last three
quarters of the run (the last 15 minutes of 20; target <= 5 MB); frames per second; and
the take -> script time and key ratio (frames x moved targets per script key). Baseline:
the frame rate the session stands for (60 fps), beside the rate reached.
"""
from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from faces_base.errors import UserError

MAPPING = """\
[mapping]
name = "session benchmark"

[devices]
puck = "sim+summa://?scenario={dir}/puck.scn"
faders = "sim+midi://?scenario={dir}/faders.scn&profile=generic"
box = "sim+can://?scenario={dir}/box.scn"
spacenav = "sim+hid://?scenario={dir}/head.scn&profile=spacenavigator"

[[control]]
input = "puck/x"
target = "gaze.x"
output = [-0.6, 0.6]

[[control]]
input = "faders/cc:1:1"
target = "AU12"

[[control]]
input = "box/slider:1"
target = "AU26"

[[control]]
input = "spacenav/axis:ry"
bipolar = ["AU52", "AU51"]
range = [-1.0, 1.0]
"""


def register(parser: argparse.ArgumentParser) -> None:
    parser.description = __doc__.split("\n\n")[0]
    parser.epilog = "examples:\n  faces bench session\n  faces bench session --minutes 1 --json"
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--minutes", type=float, default=20.0,
                        help="session length in minutes of frames at 60 fps (default 20: 72,000 frames)")
    parser.add_argument("--size", default="128x128", help="image size (default 128x128)")


def rss_mb() -> float:
    """Resident memory now, in MB (from /proc; the peak where /proc is missing)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * resource.getpagesize() / 1e6
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def scenarios(folder: Path, seconds: float) -> None:
    """Slow back-and-forth moves on every device, lasting at least `seconds`."""
    period = 4.0
    def wave(control: str, low: float, high: float) -> str:
        keys = " ".join(f"{i * period / 2:g}:{low if i % 2 == 0 else high}"
                        for i in range(int(seconds / (period / 2)) + 2))
        return f"curve {control} smooth {keys}\n"

    duration = f"duration {seconds + period:g}\n"
    (folder / "puck.scn").write_text(duration + wave("x", 0.2, 0.8))
    (folder / "faders.scn").write_text(duration + wave("slider:1", 0.0, 1.0))
    (folder / "box.scn").write_text(duration + wave("slider:1", 0.0, 0.6))
    (folder / "head.scn").write_text(duration + wave("axis:ry", -0.5, 0.5))


def run(args: argparse.Namespace) -> dict:
    from faces_core.render.frames import parse_size
    from rig.show.listener import ShowListener
    from rig.show.performance import PerformOptions, perform, write_take_script
    from rig.takes.replay import device_events
    from sim.simulator import simulator_of
    from rig.takes.take import read_take

    if not args.minutes > 0:
        raise UserError(f"--minutes must be positive, not {args.minutes}")
    frames = max(10, int(round(args.minutes * 60 * 60)))
    size = parse_size(args.size)
    samples: list[tuple[int, float]] = []

    class Sampler(ShowListener):
        def frame_made(self, report, image, loop) -> None:
            if report.frame % max(1, frames // 40) == 0:
                # what the simulators keep of what they sent (for the delay benchmark) is theirs,
                # not the rig's: let it go so the memory figure is the rig's own
                for device in loop.devices.values():
                    sent = getattr(simulator_of(device), "sent", None)
                    if sent is not None:
                        sent.clear()
                samples.append((report.frame, rss_mb()))

    with tempfile.TemporaryDirectory(prefix="faces-bench-session-") as tmp:
        folder = Path(tmp)
        # the simulators play in real time: their scenarios last as long as the run may
        scenarios(folder, max(30.0, frames / 60.0))
        mapping = folder / "session.toml"
        mapping.write_text(MAPPING.format(dir=folder))
        take_dir = folder / "take"
        options = PerformOptions(fps=60.0, headless=True, record=take_dir, size=size, status=False,
                                 storyboard=False, script=False, samples=0)
        started = time.perf_counter()
        result = perform(mapping, options, max_frames=frames, realtime=False, listeners=[Sampler()])
        seconds = time.perf_counter() - started
        take = read_take(take_dir)
        sent = {d: len(device_events(take, d)) for d in take.devices}
        received = {d: int(take.consumed[d][-1]) if len(take.consumed[d]) else 0 for d in take.devices}
        t_script = time.perf_counter()
        _, keys, moved = write_take_script(take_dir, 0.01)
        script_s = time.perf_counter() - t_script
    quarter = [mb for frame, mb in samples if frame >= frames // 4]
    growth = (quarter[-1] - quarter[0]) if len(quarter) >= 2 else 0.0
    fps = result.stats.frames / result.stats.seconds if result.stats.seconds > 0 else 0.0
    return {"frames": result.stats.frames, "minutes_of_frames": result.stats.frames / 3600.0,
            "seconds": seconds, "frames_per_s": fps, "baseline_fps": 60.0, "speed_vs_realtime": fps / 60.0,
            "events_sent": sent, "events_received": received, "events_equal": sent == received,
            "rss_start_mb": samples[0][1] if samples else None, "rss_end_mb": samples[-1][1] if samples else None,
            "rss_growth_mb": growth, "script_s": script_s, "script_keys": keys,
            "key_ratio": moved / keys if keys else None}
