"""Control surfaces that follow the face: motorised faders moved, LEDs lit, each frame.

A device the mapping marks `feedback = true` is sent what the face shows: each
[[control]] of it gets the position whose value its mapping turns into the target's
shown value (the inverse of range, invert, dead zone and curve, found over the control's
own steps: exact for a linear range to the control's resolution, the nearest step for
any other curve), and each [[button]] with targets gets its LED lit (note on, velocity
127) while its targets are on. A position is sent only when it moved by a whole step of
the control's resolution (14-bit Mackie faders, 7-bit or 14-bit CC), so a still face
sends nothing; a fader being touched is left to the hand. Controls of these devices are
marked motorised by the mapping file (rig.mapping.file), so they never wait for a soft
takeover: the motor has taken them to the value.

Fed back: Mackie faders (``fader:N``, pitch bend on channel N), ``pitchbend:CH``,
``cc:CH:N`` (14-bit where the profile pairs N) and ``nrpn:CH:0xMMLL`` positions, and
``note:CH:N`` LEDs; docs/motor-faders.md.
"""
from __future__ import annotations

from collections.abc import Mapping as MappingType
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from devices.midi_messages import encode, pitch_value
from devices.midi_profiles import MidiControl, MidiProfile
from rig.show.listener import ShowListener

if TYPE_CHECKING:
    from rig.mapping.entries import ButtonEntry, ControlEntry, Mapping
    from rig.mapping.state import MappingState
    from rig.show.loop import FrameReport, PerformanceLoop

FOURTEEN_BIT = 16383
SEVEN_BIT = 127
LED_ON, LED_OFF = 127, 0


class FeedbackSurface(Protocol):
    """A device the face can be sent back to (devices.midi.MidiDevice)."""

    def send(self, messages: list[bytes]) -> bool: ...


def can_follow(device: object) -> bool:
    """True for a device that takes messages back (a MIDI surface) and knows its profile."""
    return callable(getattr(device, "send", None)) and getattr(getattr(device, "decoder", None), "profile", None) \
        is not None


def midi_control(control: str, profile: MidiProfile) -> tuple[MidiControl, int] | None:
    """The message a control name is sent back as, and its steps (16383 or 127); None when
    the control has no position to send (buttons, program changes...)."""
    kind, *parts = control.split(":")
    try:
        if kind == "fader" and len(parts) == 1:
            return MidiControl("fader", int(parts[0])), FOURTEEN_BIT
        if kind == "pitchbend" and len(parts) == 1:
            return MidiControl("pitchbend", int(parts[0])), FOURTEEN_BIT
        if kind == "cc" and len(parts) == 2:
            channel, number = int(parts[0]), int(parts[1])
            steps = FOURTEEN_BIT if number in profile.cc14.get(channel, ()) else SEVEN_BIT
            return MidiControl("cc", channel, number), steps
        if kind == "nrpn" and len(parts) == 2:
            param = parts[1]
            return MidiControl("nrpn", int(parts[0]), (int(param[2:4], 16) << 7) | int(param[4:], 16)), FOURTEEN_BIT
    except ValueError:
        return None
    return None


def control_values(control: MidiControl, steps: int) -> np.ndarray:
    """The value the decoder gives for each position 0..steps of the control."""
    raw = np.arange(steps + 1)
    if control.type == "pitchbend":
        return np.array([pitch_value(int(r)) for r in raw])
    return raw / steps


@dataclass
class FaderPosition:
    """One [[control]] sent back: its message, and the target value each position gives."""

    entry: ControlEntry
    control: MidiControl
    steps: int
    #: the control's value at each position, as the decoder gives it
    values: np.ndarray
    #: what the mapping makes of each position (bipolar: the upper target minus the lower)
    shows: np.ndarray
    sent: int | None = None

    @classmethod
    def of(cls, entry: ControlEntry, control: MidiControl, steps: int) -> FaderPosition:
        values = control_values(control, steps)
        shows = np.array([_shown_by(entry, entry.outputs(entry.normalise(float(v)))) for v in values])
        return cls(entry, control, steps, values, shows)

    def wanted(self, shown: MappingType[str, float]) -> float:
        """The value the face shows for this control's targets (bipolar: upper minus lower)."""
        return _shown_by(self.entry, shown)

    def position(self, target_value: float) -> int:
        """The position whose mapped value is nearest `target_value`."""
        error = np.abs(self.shows - target_value)
        nearest = np.flatnonzero(error <= error.min() + 1e-12)
        if len(nearest) == 1:
            return int(nearest[0])
        # as near (a dead zone, the travel beyond the range): the one nearest the last sent,
        # else nearest the middle of the travel (the edge of the range, not the end stop)
        towards = self.sent if self.sent is not None else self.steps / 2
        return int(nearest[np.argmin(np.abs(nearest - towards))])

    def step(self, position: int) -> float:
        """The target values one position apart, about `position` (the feedback's resolution)."""
        lo, hi = max(0, position - 1), min(self.steps, position + 1)
        return float(max(abs(self.shows[hi] - self.shows[position]), abs(self.shows[position] - self.shows[lo])))


def _shown_by(entry: ControlEntry, values: MappingType[str, float]) -> float:
    if entry.bipolar:
        neg, pos = entry.targets
        return float(values.get(pos, 0.0) - values.get(neg, 0.0))
    return float(values.get(entry.targets[0], 0.0))


@dataclass
class ButtonLight:
    """One [[button]] with targets whose LED shows them on."""

    entry: ButtonEntry
    control: MidiControl
    lit: bool | None = None

    def on(self, shown: MappingType[str, float]) -> bool:
        half = abs(self.entry.value) / 2.0
        return any(abs(shown.get(t, 0.0)) >= half for t in self.entry.targets) if half else False


@dataclass
class SurfaceFeedback:
    """What is sent back to one device."""

    device: FeedbackSurface
    profile: MidiProfile
    faders: list[FaderPosition] = field(default_factory=list)
    lights: list[ButtonLight] = field(default_factory=list)


class FaderFeedback(ShowListener):
    """Sends what the face shows back to the mapping's feedback devices, each frame."""

    def __init__(self, mapping: Mapping, devices: MappingType[str, object], state: MappingState | None = None):
        self.state = state
        self.surfaces: dict[str, SurfaceFeedback] = {}
        for name in sorted(mapping.feedback):
            device = devices.get(name)
            if device is None or not can_follow(device):
                continue
            surface = SurfaceFeedback(device, device.decoder.profile)  # type: ignore[attr-defined]
            for entry in mapping.controls:
                if entry.device == name:
                    found = midi_control(entry.control, surface.profile)
                    if found is not None:
                        surface.faders.append(FaderPosition.of(entry, *found))
            for button in mapping.buttons:
                kind, *parts = button.control.split(":")
                if button.device == name and button.targets and kind == "note" and len(parts) == 2:
                    surface.lights.append(ButtonLight(button, MidiControl("note", int(parts[0]), int(parts[1]))))
            self.surfaces[name] = surface
        #: messages sent so far, per device (a count for the report)
        self.sent: dict[str, int] = {name: 0 for name in self.surfaces}

    def follow(self, shown: MappingType[str, float]) -> None:
        """Send every fader and LED whose position the face has changed."""
        for name, surface in self.surfaces.items():
            messages: list[bytes] = []
            for fader in surface.faders:
                if self.state is not None and fader.entry.touch and self.state.touched(fader.entry.targets[0]):
                    fader.sent = None   # under the hand: the motor lets go, and is sent again after
                    continue
                position = fader.position(fader.wanted(shown))
                if position != fader.sent:
                    fader.sent = position
                    messages += encode(surface.profile, fader.control, float(fader.values[position]))
            for light in surface.lights:
                lit = light.on(shown)
                if lit != light.lit:
                    light.lit = lit
                    messages += encode(surface.profile, light.control, 1.0, pressed=lit)
            if messages and surface.device.send(messages):
                self.sent[name] += len(messages)

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        self.follow(report.shown or report.values)


def feedback_for(mapping: Mapping, devices: MappingType[str, object], state: MappingState | None = None,
                 warn=None) -> FaderFeedback | None:
    """The feedback listener a mapping asks for (None when no device has `feedback = true`);
    a feedback device that cannot take messages back is said once through `warn`."""
    if not mapping.feedback:
        return None
    if warn is not None:
        for name in sorted(mapping.feedback):
            if name in devices and not can_follow(devices[name]):
                warn(f"device {name!r}: feedback = true, but only MIDI surfaces can be sent the face back")
    return FaderFeedback(mapping, devices, state)
