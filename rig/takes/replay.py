"""A take's raw input logs fed through its mapping again, frame by frame.

Each device's raw log decodes to the very events the live device gave (devices.replay);
consumed.tsv says how many of them each frame had taken, and frames.tsv the frame's time
since t0. Feeding the same events in the same order (devices in the take's order) to a
fresh MappingState and asking it for ``values(t0 + time)`` gives the same numbers bit
for bit, so `replay_take` checks frames.tsv exactly.

When the take's mapping has `feedback = true` on a device, `replay_to_surfaces` plays the
replay at the take's own pace to that surface too: its motorised faders and LEDs go
through the take again (rig.show.feedback).
"""
from __future__ import annotations

import dataclasses
import tempfile
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from faces_base.errors import UserError
from faces_base.wording import count

if TYPE_CHECKING:
    from rig.show.feedback import FaderFeedback

MAX_MISMATCHES = 10

#: told of each replayed frame: its time since t0 and the targets' values
FrameFollower = Callable[[float, dict[str, float]], None]


@dataclass(frozen=True)
class Mismatch:
    frame: int
    target: str
    recorded: float
    replayed: float


@dataclass
class ReplayResult:
    """What the replay made: `values` (frames x targets) and how it compares with the take."""

    take_dir: Path
    targets: list[str]
    frames: np.ndarray
    values: np.ndarray
    mismatches: list[Mismatch] = field(default_factory=list)
    mismatch_count: int = 0
    events: dict[str, int] = field(default_factory=dict)

    @property
    def exact(self) -> bool:
        return self.mismatch_count == 0


def take_mapping(take) -> object:
    """The mapping the take was performed with, from the text its manifest keeps."""
    from rig.mapping.state import load_mapping

    text = take.manifest.get("mapping")
    if not isinstance(text, str) or not text.strip():
        raise UserError(f"{take.dir}/take.toml keeps no mapping text, so the take cannot be replayed")
    with tempfile.TemporaryDirectory(prefix="faces-replay-") as tmp:
        path = Path(tmp) / "mapping.toml"
        path.write_text(text, encoding="utf-8")
        return load_mapping(path)


def device_events(take, device: str) -> list:
    """The events of one device's raw log, named as the mapping names the device."""
    from devices.replay import replay_file

    path = take.raw_log_path(device)
    if not path.is_file():
        raise UserError(f"{take.dir}: device {device!r} has no raw log {path.name}, so the take cannot be replayed")
    events = replay_file(path).events
    return [e if e.device == device else dataclasses.replace(e, device=device) for e in events]


def replay_take(take_dir: str | Path, follow: FrameFollower | None = None) -> ReplayResult:
    """Replay a take's raw logs through its mapping and compare with frames.tsv; `follow`
    is told of each frame's values as it is made."""
    from rig.mapping.state import MappingState
    from rig.takes.take import read_take

    take = read_take(Path(take_dir))
    mapping = take_mapping(take)
    state = MappingState(mapping)
    missing = [t for t in take.targets if t not in state.targets]
    if missing:
        raise UserError(f"{take.dir}: the take's targets {', '.join(missing)} are not driven by its mapping")
    events = {d: device_events(take, d) for d in take.devices}
    used = {d: 0 for d in take.devices}
    t0 = take.t0
    out = np.zeros((len(take.frames), len(take.targets)), dtype=np.float64)
    for row in range(len(take.frames)):
        for d in take.devices:
            upto = int(take.consumed[d][row])
            if upto > len(events[d]):
                raise UserError(f"{take.dir}: frame {int(take.frames[row])} consumed {upto} events from {d!r} "
                                f"but its raw log gives {len(events[d])}")
            for event in events[d][used[d]:upto]:
                state.feed(event)
            used[d] = upto
        values = state.values(t0 + float(take.times[row]))
        out[row] = [values[t] for t in take.targets]
        if follow is not None:
            follow(float(take.times[row]), values)
    result = ReplayResult(take.dir, list(take.targets), take.frames.copy(), out, events=used)
    differ = out != take.values
    result.mismatch_count = int(differ.sum())
    for row, col in zip(*np.nonzero(differ)):
        if len(result.mismatches) >= MAX_MISMATCHES:
            break
        result.mismatches.append(Mismatch(int(take.frames[row]), take.targets[col], float(take.values[row, col]),
                                          float(out[row, col])))
    return result


def replay_to_surfaces(take_dir: str | Path, *, realtime: bool = True,
                       warn: Callable[[str], None] | None = None) -> tuple[ReplayResult, FaderFeedback | None]:
    """`replay_take`, its frames sent to the mapping's feedback devices (`feedback = true`)
    at the take's pace (`realtime`); also the feedback (its `sent` counts the messages of
    each device), None when the mapping asks for none: the replay is then as fast as it goes."""
    from rig.show.feedback import feedback_for
    from rig.show.loop import open_mapping_devices
    from rig.takes.take import read_take
    take = read_take(Path(take_dir))
    mapping = take_mapping(take)
    if not mapping.feedback:
        return replay_take(take_dir), None
    recorded = take.manifest.get("devices")
    urls = recorded if isinstance(recorded, dict) else mapping.devices
    chosen = {name: str(urls.get(name, mapping.devices[name])) for name in sorted(mapping.feedback)}
    devices = open_mapping_devices(chosen, keep_going=True, warn=warn, mapping=mapping)
    try:
        feedback = feedback_for(mapping, devices, warn=warn)
        start = _time.monotonic()

        def follow(t: float, values: dict[str, float]) -> None:
            if realtime:   # the motors move at the take's pace
                _time.sleep(max(0.0, start + t - _time.monotonic()))
            feedback.follow(values)

        result = replay_take(take_dir, follow if feedback is not None else None)
    finally:
        for device in devices.values():
            device.close()
    return result, feedback


def describe(result: ReplayResult) -> str:
    """One line when exact; the first mismatches otherwise."""
    events = sum(result.events.values())
    if result.exact:
        return (f"{result.take_dir}: replay exact: {count(len(result.frames), 'frame')} x "
                f"{count(len(result.targets), 'target')} reproduced from {count(events, 'event')}")
    lines = [f"{result.take_dir}: replay differs in {count(result.mismatch_count, 'value')}; first ones:"]
    lines += [f"  frame {m.frame} {m.target}: recorded {m.recorded!r}, replayed {m.replayed!r}"
              for m in result.mismatches]
    return "\n".join(lines)
