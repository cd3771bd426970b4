"""One performance from start to finish: devices opened, the loop run, the take kept.

`perform(mapping_path, options)` opens the mapping's devices (each writing its raw log
into the take when recording), runs the `PerformanceLoop` until the duration, the end of
the simulated scenarios, Ctrl-C or the window closing, then closes everything and turns
the take into its script (rig.takes.fitting), writes a storyboard, and returns where it all is.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rig.show.loop import DEFAULT_FPS, LoopStats, PerformanceLoop, open_mapping_devices
from rig.mapping.state import PROJECT_ROOT, resolved_devices

DEMO_MAPPING = PROJECT_ROOT / "configs" / "demo.toml"
DEFAULT_SIZE = (384, 384)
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


def _mapping_text(mapping: Any) -> str:
    from faces_base.textfile import read_text_file

    return read_text_file(mapping.path, "mapping") if getattr(mapping, "path", None) else ""


def perform(mapping_path: str | Path, options: PerformOptions, *, max_frames: int | None = None,
            realtime: bool = True, on_report: Any = None, on_loop: Any = None) -> PerformResult:
    """Run one performance; see the module docstring. `max_frames`, `realtime` (False: frames
    as fast as they go), `on_report` (called with each FrameReport) and `on_loop` (called with
    the PerformanceLoop before it starts) serve benchmarks."""
    import time

    from faces_core import Engine, load_head
    from faces_core.head.load import SHOW_HEAD
    from rig.mapping.state import MappingState, load_mapping
    from rig.show.output import choose_sinks

    mapping = load_mapping(mapping_path)
    fps = float(options.fps or getattr(mapping, "fps", None) or DEFAULT_FPS)
    urls = resolved_devices(mapping)
    if options.host:
        from devices.udp import with_host

        urls = {name: with_host(url, options.host) for name, url in urls.items()}
    state = MappingState(mapping)
    head = load_head(options.head or SHOW_HEAD)
    engine = Engine(head)
    renderer = None
    if options.render:
        from faces_core.render.renderer import Renderer

        renderer = Renderer(head, options.size, samples=options.samples)
    warm_up(engine, renderer, state.targets)
    recorder = None
    raw_logs: dict[str, Path] = {}
    t0 = time.monotonic()
    existed = options.record is not None and Path(options.record).exists()
    if options.record is not None:
        from rig.takes.take import TakeRecorder

        manifest = {"mapping": _mapping_text(mapping), "mapping_path": str(Path(mapping_path).resolve()),
                    "devices": dict(urls), "head": options.head or SHOW_HEAD, "fps": fps, "t0": t0}
        recorder = TakeRecorder.create(Path(options.record), manifest, list(state.targets), list(urls))
        raw_logs = {name: recorder.raw_log_path(name) for name in urls}
    video = options.video
    if video is None and recorder is not None and (options.headless or not _display()):
        video = Path(options.record) / "take.mp4"
    sinks: list[Any] = []
    devices: dict[str, Any] = {}
    loop = None
    started = False
    sender = None
    if options.send:
        from rig.show.osc_out import OscSender

        sender = OscSender(options.send)
        reporting = on_report

        def on_report(report: Any) -> None:
            sender.send(report.values)
            if reporting is not None:
                reporting(report)
    try:
        devices = open_mapping_devices(urls, raw_logs=raw_logs, keep_going=options.keep_going,
                                       warn=lambda m: print(f"warning: {m}", file=sys.stderr))
        if renderer is not None:
            sinks = choose_sinks(headless=options.headless, size=options.size, fps=fps, video=video,
                                 status=options.status)
        ordered = {name: devices[name] for name in urls if name in devices}
        loop = PerformanceLoop(mapping, ordered, engine=engine, renderer=renderer, fps=fps, recorder=recorder,
                               sinks=sinks, state=state, t0=t0,
                               take_name=Path(options.record).name if options.record else "",
                               on_frame=on_report)
        started = True
        if on_loop is not None:
            on_loop(loop)
        if recorder is not None:
            loop.record_started = 0.0
            recorder.mark("record-start", 0.0, 0)
        simulated = all(getattr(d, "simulator", None) is not None for d in ordered.values()) and bool(ordered)
        stats = loop.run(duration=options.duration, max_frames=max_frames, realtime=realtime,
                         until_simulations_end=options.duration is None and simulated and max_frames is None,
                         handle_signals=True)
        for device in devices.values():
            device.close()
        loop.step(loop.clock())  # the last frame takes what the devices delivered before they closed
        if recorder is not None:
            recorder.mark("record-stop", loop.last_report.time if loop.last_report else 0.0, max(loop.frame, 0))
    except BaseException:
        if recorder is not None and not started:   # nothing performed: no take folder left behind
            recorder.close()
            _remove_take(Path(options.record), existed)
        raise
    finally:
        for device in devices.values():
            device.close()
        for sink in sinks:
            sink.close()
        if recorder is not None:
            recorder.close()
        if sender is not None:
            sender.close()
    result = PerformResult(stats=stats, summary=stats.summary())
    if sender is not None:
        result.summary["sent"] = {"url": sender.url, "frames": sender.sent, "errors": sender.errors}
    for sink in sinks:
        if hasattr(sink, "path") and Path(sink.path).is_file():
            result.video = Path(sink.path)
    if recorder is not None:
        result.take_dir = Path(options.record)
        if options.script:
            result.script, result.keys, result.moved_cells = write_take_script(result.take_dir, options.tolerance)
        if options.storyboard and loop.images:
            result.storyboard = write_storyboard(loop.images, result.take_dir / "storyboard.png")
    return result


def _remove_take(take_dir: Path, keep_folder: bool) -> None:
    for path in take_dir.iterdir():
        if path.is_file():
            path.unlink()
    if not keep_folder:
        take_dir.rmdir()


def warm_up(engine: Any, renderer: Any, targets: list[str]) -> None:
    """One frame with every target half on, before the show: the engine's compiled kernels
    and the renderer's buffers are made now rather than in the middle of the first frames."""
    from rig.mapping.targets import frame_state, rest_value

    values = {t: rest_value(t) + (0.1 if t.startswith("gaze") else 0.5) for t in targets}
    for chosen in (values, {t: rest_value(t) for t in targets}):
        fs = frame_state(chosen, 0)
        frame = engine.evaluate(fs.intensities, gaze=fs.gaze, pupil=fs.pupil)
        if renderer is not None:
            renderer.render(frame, tint=fs.tint)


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
