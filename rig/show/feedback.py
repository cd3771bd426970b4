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
``note:CH:N`` LEDs; on a HID device, the fields of the output reports the mapping declares
([[devices.NAME.output]]), a report written whenever one of its fields changed;
docs/motor-faders.md. Another source may lead the surfaces for a while (`lead`: the
studio's script playback), the show's own frames then waiting until it `release`s them.
"""
from __future__ import annotations

import threading
from collections.abc import Mapping as MappingType
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from devices.hid_descriptor import HidField, HidLayout
from devices.hid_reports import output_report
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
    """A MIDI device the face can be sent back to (devices.midi.MidiDevice)."""

    def send(self, messages: list[bytes]) -> bool: ...


class ReportSurface(Protocol):
    """A HID device whose output reports the face is written to (devices.hid.HidDevice)."""

    def write_report(self, report: bytes) -> bool: ...


def can_follow(device: object) -> bool:
    """True for a device that takes the face back: a MIDI surface that knows its profile, or a
    HID device that writes output reports."""
    if callable(getattr(device, "write_report", None)):
        return True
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


def field_values(output: HidField) -> np.ndarray:
    """The value each raw position of a HID output field stands for, normalised as the device's
    input fields are (devices.hid_descriptor.HidField.normalise): [0, 1], or [-1, 1] when signed."""
    return np.array([output.normalise(raw) for raw in range(output.logical_min, output.logical_max + 1)])


@dataclass
class FaderPosition:
    """One [[control]] sent back: its message, and the target value each position gives."""

    entry: ControlEntry
    #: a MIDI message, or the HID output field the position is written in
    control: MidiControl | HidField
    steps: int
    #: the control's value at each position, as the decoder gives it
    values: np.ndarray
    #: what the mapping makes of each position (bipolar: the upper target minus the lower)
    shows: np.ndarray
    sent: int | None = None

    @classmethod
    def of(cls, entry: ControlEntry, control: MidiControl | HidField, steps: int) -> FaderPosition:
        values = field_values(control) if isinstance(control, HidField) else control_values(control, steps)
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
    #: a MIDI note, or the HID output field of the LED (its range's low: off, high: on)
    control: MidiControl | HidField
    lit: bool | None = None

    def on(self, shown: MappingType[str, float]) -> bool:
        half = abs(self.entry.value) / 2.0
        return any(abs(shown.get(t, 0.0)) >= half for t in self.entry.targets) if half else False


@dataclass
class SurfaceFeedback:
    """What is sent back to one MIDI device: its messages."""

    device: FeedbackSurface
    profile: MidiProfile
    faders: list[FaderPosition] = field(default_factory=list)
    lights: list[ButtonLight] = field(default_factory=list)

    @classmethod
    def of(cls, mapping: Mapping, name: str, device: FeedbackSurface) -> SurfaceFeedback:
        surface = cls(device, device.decoder.profile)  # type: ignore[attr-defined]
        for entry in mapping.controls:
            if entry.device == name:
                found = midi_control(entry.control, surface.profile)
                if found is not None:
                    surface.faders.append(FaderPosition.of(entry, *found))
        for button in mapping.buttons:
            kind, *parts = button.control.split(":")
            if button.device == name and button.targets and kind == "note" and len(parts) == 2:
                surface.lights.append(ButtonLight(button, MidiControl("note", int(parts[0]), int(parts[1]))))
        return surface

    def send(self, moved: list[FaderPosition], lit: list[ButtonLight]) -> int:
        """Send the faders moved and the LEDs changed; the messages sent."""
        messages: list[bytes] = []
        for fader in moved:
            messages += encode(self.profile, fader.control, float(fader.values[fader.sent]))
        for light in lit:
            messages += encode(self.profile, light.control, 1.0, pressed=bool(light.lit))
        return len(messages) if messages and self.device.send(messages) else 0


@dataclass
class HidReportFeedback:
    """What is written back to one HID device: output reports in the mapping's declared layout,
    each holding every field's latest raw value (a field no entry drives stays at its low)."""

    device: ReportSurface
    layout: HidLayout
    faders: list[FaderPosition] = field(default_factory=list)
    lights: list[ButtonLight] = field(default_factory=list)
    raw: dict[int, dict[str, int]] = field(default_factory=dict)

    @classmethod
    def of(cls, mapping: Mapping, name: str, device: ReportSurface) -> HidReportFeedback:
        layout = mapping.outputs[name]
        surface = cls(device, layout, raw={rid: {f.control: f.logical_min for f in layout.report_fields(rid)}
                                          for rid in layout.report_lengths})
        by_control = {f.control: f for f in layout.fields}
        for entry in mapping.controls:
            if entry.device == name and entry.control in by_control:
                output = by_control[entry.control]
                surface.faders.append(FaderPosition.of(entry, output, output.logical_max - output.logical_min))
        for button in mapping.buttons:
            if button.device == name and button.targets and button.control in by_control:
                surface.lights.append(ButtonLight(button, by_control[button.control]))
        return surface

    def send(self, moved: list[FaderPosition], lit: list[ButtonLight]) -> int:
        """Write every report one of whose fields changed; the reports written."""
        changed: list[int] = []
        for fader in moved:
            output = fader.control
            self.raw[output.report_id][output.control] = output.logical_min + int(fader.sent)
            changed.append(output.report_id)
        for light in lit:
            output = light.control
            self.raw[output.report_id][output.control] = output.logical_max if light.lit else output.logical_min
            changed.append(output.report_id)
        written = 0
        for report_id in sorted(set(changed)):
            if not self.device.write_report(output_report(self.layout, report_id, self.raw[report_id])):
                break
            written += 1
        return written


class FaderFeedback(ShowListener):
    """Sends what the face shows back to the mapping's feedback devices, each frame."""

    def __init__(self, mapping: Mapping, devices: MappingType[str, object], state: MappingState | None = None):
        self.state = state
        self.surfaces: dict[str, SurfaceFeedback | HidReportFeedback] = {}
        for name in sorted(mapping.feedback):
            device = devices.get(name)
            if device is None or not can_follow(device):
                continue
            if name in mapping.outputs:
                self.surfaces[name] = HidReportFeedback.of(mapping, name, device)  # type: ignore[arg-type]
            elif callable(getattr(device, "send", None)):
                self.surfaces[name] = SurfaceFeedback.of(mapping, name, device)  # type: ignore[arg-type]
        #: messages (MIDI) or output reports (HID) sent so far, per device (a count for the report)
        self.sent: dict[str, int] = {name: 0 for name in self.surfaces}
        #: False while another source leads the surfaces (`lead`): the show's frames are not sent
        self.follows_show = True
        self._lock = threading.Lock()   # the show's thread and a leading source's may both send

    def follow(self, shown: MappingType[str, float]) -> None:
        """Send every fader and LED whose position the face has changed."""
        with self._lock:
            self._send(shown)

    def lead(self, shown: MappingType[str, float]) -> None:
        """Send a face from elsewhere (a script the studio plays); the show's own frames are
        not sent until `release`."""
        with self._lock:
            self.follows_show = False
            self._send(shown)

    def release(self) -> None:
        """The show's frames lead the surfaces again (from its next frame)."""
        with self._lock:
            self.follows_show = True

    def frame_made(self, report: FrameReport, image: np.ndarray | None, loop: PerformanceLoop) -> None:
        with self._lock:     # judged under the lock: a frame never overtakes a face that leads
            if self.follows_show:
                self._send(report.shown or report.values)

    def _send(self, shown: MappingType[str, float]) -> None:
        for name, surface in self.surfaces.items():
            moved: list[FaderPosition] = []
            for fader in surface.faders:
                if self.state is not None and fader.entry.touch and self.state.touched(fader.entry.targets[0]):
                    fader.sent = None   # under the hand: the motor lets go, and is sent again after
                    continue
                position = fader.position(fader.wanted(shown))
                if position != fader.sent:
                    fader.sent = position
                    moved.append(fader)
            lit: list[ButtonLight] = []
            for light in surface.lights:
                on = light.on(shown)
                if on != light.lit:
                    light.lit = on
                    lit.append(light)
            if moved or lit:
                self.sent[name] += surface.send(moved, lit)


def feedback_for(mapping: Mapping, devices: MappingType[str, object], state: MappingState | None = None,
                 warn=None) -> FaderFeedback | None:
    """The feedback listener a mapping asks for (None when no device has `feedback = true`);
    a feedback device that cannot take messages back is said once through `warn`."""
    if not mapping.feedback:
        return None
    if warn is not None:
        for name in sorted(mapping.feedback):
            if name in devices and not can_follow(devices[name]):
                warn(f"device {name!r}: feedback = true, but only MIDI surfaces and HID devices can be "
                     "sent the face back")
    return FaderFeedback(mapping, devices, state)
