"""A show set up, run and taken down: the one place the rig builds the face for a mapping.

`faces perform`, `faces overdub` and the studio's rig all go through `Show.open`:

    with Show.open("rig.toml", head=None, record=Path("take1"), headless=True,
                   video=Path("take1/take.mp4")) as show:
        show.run(duration=30)
    show.stats.summary()

Opening loads the mapping, makes the head's engine and renderer and warms them up (so the
first frames are not the slow ones), creates the take when recording (each device writes
its raw log into it), opens the mapping's devices and the outputs (window or video and
status line, OSC or Live Link out), and joins them in a `PerformanceLoop` whose listeners are, in
order: the take, the HUD and outputs, the sender (--send), the storyboard, then the caller's
(`listeners=`, or `show.listen(...)` before `run`). `run` runs the loop, closes the
devices and makes one last frame of what they delivered before closing. Leaving the block
tells every listener the show stopped (the video is finished, the take closed) and closes
the devices, also on an error; a take nothing was performed into is removed.
"""
from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from faces_base.errors import UserError
from rig.show.listener import ShowListener
from rig.show.loop import DEFAULT_FPS, LATENCY_MODES, LoopStats, PerformanceLoop, open_mapping_devices

if TYPE_CHECKING:
    from devices.base import Device
    from faces_core.engine.engine import Engine
    from faces_core.render.renderer import Renderer
    from rig.mapping.state import Mapping, MappingState
    from rig.show.feedback import FaderFeedback
    from rig.show.livelink_out import LiveLinkSender
    from rig.show.osc_out import OscSender
    from rig.show.output import Storyboard
    from rig.show.recording import TakeRecording

DEFAULT_SIZE = (384, 384)


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


class Show:
    """One show of a mapping; see the module docstring. Made by `Show.open`."""

    mapping: Mapping
    head_name: str | None
    fps: float
    urls: dict[str, str]
    state: MappingState
    engine: Engine
    renderer: Renderer | None
    take: TakeRecording | None
    take_dir: Path | None
    devices: dict[str, Device]
    outputs: list[ShowListener]
    sender: OscSender | LiveLinkSender | None
    storyboard: Storyboard | None
    feedback: FaderFeedback | None
    loop: PerformanceLoop
    latency: str

    @classmethod
    @contextmanager
    def open(cls, mapping: str | os.PathLike | Mapping, *, head: str | None = None, fps: float | None = None,
             size: tuple[int, int] = DEFAULT_SIZE, render: bool = True, samples: int = 0,
             host: str | None = None, keep_going: bool = False, record: Path | None = None,
             headless: bool = True, video: Path | None = None, status: bool = False,
             send: str | None = None, storyboard: bool = False, listeners: Sequence[ShowListener] = (),
             warn: Callable[[str], None] = _warn, latency: str = "fixed") -> Iterator[Show]:
        """A show set up (see the module docstring); it is taken down when the block ends.

        `fps` None: the mapping's, else 60. `record`: the take folder to make (a new one).
        `headless`, `video`, `status`: the outputs, when `render` (rig.show.output.choose_outputs).
        `send`: an osc:// or livelink:// URL each frame is sent to (rig.show.senders).
        `storyboard`: keep frame images. `latency`: the frame clock, "fixed" (a frame every
        slot) or "low" (a frame when an event arrives; rig.show.loop)."""
        show = cls()
        with ExitStack() as undo:
            show._build(undo, mapping, head=head, fps=fps, size=size, render=render, samples=samples, host=host,
                        keep_going=keep_going, record=record, headless=headless, video=video, status=status,
                        send=send, storyboard=storyboard, listeners=listeners, warn=warn, latency=latency)
            undo.pop_all()
        try:
            yield show
        except BaseException:
            show._take_down(failed=True)
            raise
        show._take_down(failed=False)

    # -- setting up ---------------------------------------------------------------------
    def _build(self, undo: ExitStack, mapping: str | os.PathLike | Mapping, *, head: str | None,
               fps: float | None, size: tuple[int, int], render: bool, samples: int, host: str | None,
               keep_going: bool, record: Path | None, headless: bool, video: Path | None, status: bool,
               send: str | None, storyboard: bool, listeners: Sequence[ShowListener],
               warn: Callable[[str], None], latency: str = "fixed") -> None:
        from faces_core import Engine, load_head
        from rig.mapping.state import MappingState, load_mapping, resolved_devices

        self.mapping = load_mapping(mapping) if isinstance(mapping, (str, os.PathLike)) else mapping
        self.fps = float(fps or self.mapping.fps or DEFAULT_FPS)
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise UserError(f"--fps must be a positive number, got {self.fps:g}")
        if latency not in LATENCY_MODES:
            raise UserError(f"--latency must be one of {', '.join(LATENCY_MODES)}, got {latency!r}")
        self.latency = latency
        urls = resolved_devices(self.mapping)
        if host:
            from devices.udp import with_host

            urls = {name: with_host(url, host) for name, url in urls.items()}
        self.urls = dict(urls)
        self.sender = None
        if send:
            from rig.show.senders import open_sender

            self.sender = open_sender(send)  # type: ignore[assignment]
            undo.callback(self.sender.close)
        self.state = MappingState(self.mapping)
        from faces_core.head.load import SHOW_HEAD

        self.head_name = head or SHOW_HEAD
        face = load_head(self.head_name)
        self.engine = Engine(face)
        self.renderer = None
        if render:
            from faces_core.render.renderer import Renderer

            self.renderer = Renderer(face, size, samples=samples)
        warm_up(self.engine, self.renderer, self.state.targets)
        t0 = time.monotonic()
        self.take, self.take_dir = None, None
        raw_logs: dict[str, Path] = {}
        if record is not None:
            raw_logs = self._create_take(undo, Path(record), t0, latency)
        self.devices = open_mapping_devices(self.urls, raw_logs=raw_logs, keep_going=keep_going, warn=warn,
                                            mapping=self.mapping)
        undo.callback(self._close_devices)
        self.outputs = []
        if self.renderer is not None:
            from rig.show.output import choose_outputs

            self.outputs = choose_outputs(headless=headless, size=size, fps=self.fps, video=video, status=status,
                                          take=self.take)
        self.storyboard = None
        if storyboard and self.renderer is not None:
            from rig.show.output import Storyboard

            self.storyboard = Storyboard(self.fps)
        from rig.show.feedback import feedback_for
        #: the surfaces the face is sent back to (`feedback = true` on a device), or None
        self.feedback = feedback_for(self.mapping, self.devices, self.state, warn=warn)
        own: list[ShowListener] = [x for x in (self.take, *self.outputs, self.sender, self.storyboard)
                                   if x is not None]
        ordered = {name: self.devices[name] for name in self.urls if name in self.devices}
        followers = [self.feedback] if self.feedback is not None else []
        self.loop = PerformanceLoop(self.mapping, ordered, engine=self.engine, renderer=self.renderer,
                                    fps=self.fps, state=self.state, listeners=[*own, *listeners, *followers],
                                    t0=t0 if record is not None else None,   # else: the first frame's time
                                    latency=latency)

    def _create_take(self, undo: ExitStack, take_dir: Path, t0: float, latency: str) -> dict[str, Path]:
        """The take folder and its recorder; removed again should the show not get going."""
        from faces_base.textfile import read_text_file
        from rig.show.recording import TakeRecording
        from rig.takes.take import TakeRecorder

        existed = take_dir.exists()
        path = getattr(self.mapping, "path", None)
        manifest = {"mapping": read_text_file(path, "mapping") if path else "",
                    "mapping_path": str(Path(path).resolve()) if path else "",
                    "devices": dict(self.urls), "head": self.head_name, "fps": self.fps, "t0": t0,
                    "latency": latency}
        recorder = TakeRecorder.create(take_dir, manifest, list(self.state.targets), list(self.urls))
        undo.callback(_remove_take, take_dir, existed)
        undo.callback(recorder.close)
        self.take, self.take_dir = TakeRecording(recorder, take_dir.name), take_dir
        self._take_existed = existed
        return {name: recorder.raw_log_path(name) for name in self.urls}

    # -- running ------------------------------------------------------------------------
    def listen(self, listener: ShowListener) -> None:
        """Add a listener after the show's own (before `run`)."""
        self.loop.listeners.append(listener)

    @property
    def simulated(self) -> bool:
        """Every device is a simulator (the show may end with their scenarios)."""
        devices = self.loop.devices.values()
        from sim.simulator import simulator_of

        return bool(devices) and all(simulator_of(d) is not None for d in devices)

    def run(self, *, duration: float | None = None, max_frames: int | None = None, realtime: bool = True,
            until_simulations_end: bool | None = None, handle_signals: bool = True) -> LoopStats:
        """Run the loop until `duration`, `max_frames`, a stop, or (by default, when neither
        is given and every device is simulated) the scenarios' end; then close the devices
        and make a last frame of what they delivered before closing."""
        if until_simulations_end is None:
            until_simulations_end = duration is None and max_frames is None and self.simulated
        stats = self.loop.run(duration=duration, max_frames=max_frames, realtime=realtime,
                              until_simulations_end=until_simulations_end, handle_signals=handle_signals)
        self._close_devices()
        self.loop.last_step()
        return stats

    def stop(self) -> None:
        """Ask the running show to stop after its current frame (from any thread)."""
        self.loop.stop()

    @property
    def stats(self) -> LoopStats:
        return self.loop.stats

    # -- taking down --------------------------------------------------------------------
    def _close_devices(self) -> None:
        for device in self.devices.values():
            device.close()

    def _take_down(self, *, failed: bool) -> None:
        try:
            self._close_devices()
        finally:
            try:
                self.loop.finish()
            finally:
                if failed and self.take_dir is not None and self.loop.frame < 0:
                    _remove_take(self.take_dir, self._take_existed)   # nothing performed: no take left


def _remove_take(take_dir: Path, keep_folder: bool) -> None:
    if not take_dir.is_dir():
        return
    for path in take_dir.iterdir():
        if path.is_file():
            path.unlink()
    if not keep_folder:
        take_dir.rmdir()


def warm_up(engine: Engine, renderer: Renderer | None, targets: list[str]) -> None:
    """One frame with every target half on, before the show: the engine's compiled kernels
    and the renderer's buffers are made now rather than in the middle of the first frames."""
    from rig.mapping.targets import frame_state, rest_value

    values = {t: rest_value(t) + (0.1 if t.startswith("gaze") else 0.5) for t in targets}
    for chosen in (values, {t: rest_value(t) for t in targets}):
        fs = frame_state(chosen, 0)
        frame = engine.evaluate(fs.intensities, gaze=fs.gaze, pupil=fs.pupil)
        if renderer is not None:
            renderer.render(frame, tint=fs.tint)
