"""HID reports: decoding an input report into control events, building one (for simulators),
and building an output report (a motorised fader's position, an LED) for `HidDevice.write_report`.

`decode_report` turns one report into control events through a `HidLayout`
(devices.hid_descriptor). Values are normalised by the field's logical minimum and
maximum: unipolar [0, 1], or bipolar [-1, 1] when the minimum is negative (0 stays 0).
Values outside the logical range are clamped, or, when the field has a null state,
mean "no value" (a centred hat switch): that is reported as the control's release,
value 0.0 and ``pressed=False``. Array (selector) inputs (keyboards, foot pedals) give
``key:N`` / ``button:N`` presses, and through `HidDecoder` releases, as usages enter and
leave the list. `HidDecoder` keeps only what changed, report by report; relative fields
(a mouse's deltas) are movements, reported whenever they are not zero (and once on
falling back to zero).
"""
from __future__ import annotations

import time as _time
from collections.abc import Iterable

from devices.base import ControlEvent
from devices.hid_descriptor import HidField, HidLayout


def _report_bits(report: bytes, layout: HidLayout) -> tuple[int, int] | None:
    """(report ID, the report's payload as one little-endian integer), or None for a report
    of unknown ID or cut short."""
    if layout.numbered:
        if not report:
            return None
        report_id, payload = report[0], report[1:]
    else:
        report_id, payload = 0, report
    length = layout.report_lengths.get(report_id)
    if length is None or len(payload) < length:
        return None
    return report_id, int.from_bytes(payload[:length], "little")


def _field_events(layout: HidLayout, report_id: int, bits: int, device: str,
                  stamp: float) -> list[tuple[HidField, ControlEvent]]:
    """Each variable field of the report with its event."""
    events: list[tuple[HidField, ControlEvent]] = []
    for f in layout.report_fields(report_id):
        raw = (bits >> f.bit_offset) & ((1 << f.bit_size) - 1)
        if f.signed and raw >> (f.bit_size - 1):
            raw -= 1 << f.bit_size
        if f.null_state and not f.logical_min <= raw <= f.logical_max:
            # "no value" (a hat switch at rest, a sensor with nothing to say): a release
            event = ControlEvent(device, f.control, raw, 0.0, stamp, kind=f.kind, pressed=False)
        elif f.kind == "button":
            down = raw != 0
            event = ControlEvent(device, f.control, raw, 1.0 if down else 0.0, stamp, kind="button", pressed=down)
        else:
            event = ControlEvent(device, f.control, raw, f.normalise(raw), stamp)
        events.append((f, event))
    return events


def _held(layout: HidLayout, report_id: int, bits: int) -> list[str] | None:
    """The array-listed controls held in this report, in layout order; None in a phantom state."""
    held: set[str] = set()
    for array in layout.report_arrays(report_id):
        listed = array.held(bits)
        if listed is None:
            return None
        held |= listed
    order = [c for array in layout.report_arrays(report_id) for c in array.controls]
    return sorted(held, key=order.index)


def decode_report(report: bytes | bytearray | list[int], layout: HidLayout, device: str = "hid",
                  time: float | None = None) -> list[ControlEvent]:
    """Events for every input field of one report, then a press for each usage an array lists
    (one report cannot tell a release: `HidDecoder` can). A report of unknown ID or too
    short gives none."""
    stamp = _time.monotonic() if time is None else time
    decoded = _report_bits(bytes(report), layout)
    if decoded is None:
        return []
    report_id, bits = decoded
    events = [event for _, event in _field_events(layout, report_id, bits, device, stamp)]
    if layout.arrays:
        events.extend(ControlEvent.button(device, c, True, stamp) for c in _held(layout, report_id, bits) or ())
    return events


def raw_for(field: HidField, value: float) -> int:
    """The raw value whose normalised value is nearest `value` (the inverse of `normalise`)."""
    lo, hi = field.logical_min, field.logical_max
    if lo < 0:
        v = min(max(value, -1.0), 1.0)
        return round(v * hi) if v >= 0 else round(-v * lo)
    v = min(max(value, 0.0), 1.0)
    return lo + round(v * (hi - lo))


def encode_report(layout: HidLayout, report_id: int, raw: dict[str, int], held: Iterable[str] = ()) -> bytes:
    """One input report with the given raw field values (others 0) and, in its array inputs,
    the `held` controls (as many as there are slots), with its ID byte when numbered."""
    bits = 0
    for f in layout.report_fields(report_id):
        value = raw.get(f.control, 0) & ((1 << f.bit_size) - 1)
        bits |= value << f.bit_offset
    waiting = list(held)
    for array in layout.report_arrays(report_id):
        listed = [c for c in waiting if c in array.controls][:array.count]
        for n, control in enumerate(listed):
            index = array.controls.index(control) + array.logical_min
            bits |= (index & ((1 << array.bit_size) - 1)) << (array.bit_offset + n * array.bit_size)
        waiting = [c for c in waiting if c not in listed]
    payload = bits.to_bytes(layout.report_lengths[report_id], "little")
    return bytes((report_id,)) + payload if layout.numbered else payload


def output_report(layout: HidLayout, report_id: int, raw: dict[str, int]) -> bytes:
    """One output report as hidapi's ``write`` takes it: the report ID first (0 when the device
    numbers no reports), then the fields' raw values (others 0), little-endian."""
    packed = encode_report(layout, report_id, raw)
    return packed if layout.numbered else bytes((report_id,)) + packed


class HidDecoder:
    """Decodes a device's reports, keeping only the fields whose value changed.

    A slider box sends all eight sliders and its buttons in every report; the rig
    wants to hear about the one that moved, and a button only when it goes down or up.
    What changed is judged per report (a composite device's mouse, pen and gamepad may
    each have an ``axis:x``); relative fields (a mouse's deltas) are movements, reported
    in every report where they are not zero, and once when they fall back to zero. Keys
    listed by an array input are pressed when they appear in the list and released when
    they leave it. Reports of unknown ID or cut short are counted as "malformed reports"
    (`take_dropped`).
    """

    def __init__(self, layout: HidLayout, device: str = "hid"):
        self.layout = layout
        self.device = device
        self._malformed = 0
        self.reset()

    def reset(self) -> None:
        self._last: dict[tuple[int, str], int] = {}  # (report ID, control) -> last raw value
        self._held: dict[int, list[str]] = {}

    def take_dropped(self) -> dict[str, int]:
        """Reports thrown away since the last call (see devices.base)."""
        count, self._malformed = self._malformed, 0
        return {"malformed reports": count} if count else {}

    def feed(self, report: bytes, time: float | None = None) -> list[ControlEvent]:
        stamp = _time.monotonic() if time is None else time
        decoded = _report_bits(bytes(report), self.layout)
        if decoded is None:
            self._malformed += 1
            return []
        report_id, bits = decoded
        events = []
        for field, event in _field_events(self.layout, report_id, bits, self.device, stamp):
            key = (report_id, event.control)
            last = self._last.get(key)
            # a relative value is a movement: news whenever it is not zero (two equal deltas are two
            # movements), and once when it falls back to zero (a six-axis cap let go)
            news = (event.raw != 0 or last not in (None, 0)) if field.relative else last != event.raw
            if news:
                self._last[key] = event.raw
                events.append(event)
        if self.layout.arrays:
            before = self._held.get(report_id, [])
            now = _held(self.layout, report_id, bits)
            if now is None:  # phantom state: keep what was held
                return events
            events.extend(ControlEvent.button(self.device, c, False, stamp) for c in before if c not in now)
            events.extend(ControlEvent.button(self.device, c, True, stamp) for c in now if c not in before)
            self._held[report_id] = now
        return events
