"""One performance from start to finish: devices opened, the loop run, the take kept.

`perform(mapping_path, options)` sets the show up (rig.show.show.Show: the mapping's
devices, each writing its raw log into the take when recording, the outputs), runs it
until the duration, the end of the simulated scenarios, Ctrl-C or the window closing,
then turns the take into its script (rig.takes.fitting), writes a storyboard, and
returns where it all is.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from faces_base.shipped import shipped_path
from rig.show.listener import ShowListener
from rig.show.loop import LoopStats
from rig.show.show import DEFAULT_SIZE, Show

DEMO_MAPPING = shipped_path("configs/demo.toml")
STORYBOARD_FRAMES = 8


@dataclass
class PerformOptions:
    fps: float | None = None                  # None: the mapping's, else 60
    duration: float | None = None             # None: the scenarios' length, or until stopped
    headless: bool = False
    record: Path | None = None                # the take folder to make
    tolerance: float = 0.01
    video: Path | None = None                 # None: the take's take.mp4 when headless and recording
    size: tuple[int, int] = DEFAULT_SIZE
    keep_going: bool = False
    status: bool = True                       # the one-line status on stderr when headless
    storyboard: bool = True
    script: bool = True
    render: bool = True
    samples: int = 0                          # anti-aliasing samples of the live renderer
    head: str | None = None
    host: str | None = None                   # listen for network trackers on this host (deliberately)
    send: str | None = None                   # osc://HOST:PORT?profile=vmc|faces: each frame sent out
    latency: str = "fixed"                    # the frame clock: "fixed" (every slot) or "low" (on arrival)


@dataclass
class PerformResult:
    stats: LoopStats
    take_dir: Path | None = None
    script: Path | None = None
    video: Path | None = None
    storyboard: Path | None = None
    keys: int | None = None
    moved_cells: int | None = None
    summary: dict[str, Any] = field(default_factory=dict)


def perform(mapping_path: str | Path, options: PerformOptions, *, max_frames: int | None = None,
            realtime: bool = True, listeners: Sequence[ShowListener] = ()) -> PerformResult:
    """Run one performance; see the module docstring. `listeners` follow the show after
    its own outputs (the studio's rig, benchmarks); `max_frames` and `realtime` (False:
    frames as fast as they go) serve benchmarks."""
    from rig.show.output import VideoOutput

    video = options.video
    if video is None and options.record is not None and (options.headless or not _display()):
        video = Path(options.record) / "take.mp4"
    with Show.open(mapping_path, head=options.head, fps=options.fps, size=options.size, render=options.render,
                   samples=options.samples, host=options.host, keep_going=options.keep_going,
                   record=options.record, headless=options.headless, video=video, status=options.status,
                   send=options.send, storyboard=options.storyboard and options.record is not None,
                   listeners=listeners, latency=options.latency) as show:
        stats = show.run(duration=options.duration, max_frames=max_frames, realtime=realtime)
    result = PerformResult(stats=stats, summary=stats.summary())
    if show.sender is not None:
        result.summary["sent"] = show.sender.figures()
    for output in show.outputs:
        if isinstance(output, VideoOutput) and output.written:
            result.video = output.path
    if show.take_dir is not None:
        result.take_dir = show.take_dir
        if options.script:
            result.script, result.keys, result.moved_cells = write_take_script(result.take_dir, options.tolerance)
        if show.storyboard is not None and show.storyboard.images:
            result.storyboard = write_storyboard(show.storyboard.images, result.take_dir / "storyboard.png")
    return result


def _display() -> bool:
    from faces_core.render.playback import has_display

    return has_display()


def write_take_script(take_dir: Path, tolerance: float) -> tuple[Path, int, int]:
    """take.scr from the take's frames (rig.takes.fitting); returns its path, its key count and
    frames x the tracks that moved (what the keys stand for)."""
    from faces_core.animate.script import write_script
    from rig.takes.fitting import key_count, moved_tracks, take_to_sequence
    from rig.takes.take import read_take

    take = read_take(take_dir)
    sequence = take_to_sequence(take, tolerance=tolerance)
    path = take_dir / "take.scr"
    write_script(sequence, path)
    return path, key_count(sequence), len(take.frames) * moved_tracks(take, tolerance=tolerance)


def write_storyboard(images: list[tuple[int, Any]], path: Path, count: int = STORYBOARD_FRAMES) -> Path:
    """A labelled sheet of frames picked evenly from the ones the loop kept."""
    from faces_core.render.images import write_png
    from faces_core.render.storyboard import contact_sheet

    if len(images) > count:
        step = (len(images) - 1) / (count - 1)
        images = [images[round(i * step)] for i in range(count)]
    sheet = contact_sheet([image for _, image in images], [f"frame {frame}" for frame, _ in images])
    return write_png(path, sheet)
