"""Neutral calibration: where a tracker's channels rest on this face, and how far they reach.

Trackers never rest at zero (a relaxed jaw reads jawOpen 0.05, a brow 0.1), and nobody
reaches 1.0 on every channel. `calibrate(mapping, seconds)` opens the mapping's devices
and samples every control the mapping uses: for the first third of the time the
performer holds a neutral face (its median is the neutral), for the rest they pull every
face they can (the farthest value from neutral is the maximum). The result is written
into the mapping as ``[calibration.DEVICE]`` tables of ``"CONTROL" = [neutral, maximum]``
(rig.mapping.file reads them as each control's range), replacing any earlier calibration of
that device. The eyes are left out (blinks, gaze: a neutral gaze is wherever the
performer happened to look), as are controls that did not move enough to measure.
"""
from __future__ import annotations

import re
import statistics
import sys
import time as _time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from faces_base.errors import UserError
from faces_base.textfile import read_text_file, write_text_atomic

#: a control must travel this far from neutral (in its own units) to be calibrated
MIN_TRAVEL = 0.02
SAMPLE_S = 0.01
_EYES = re.compile(r"eye|gaze|AU4[1-6]_", re.IGNORECASE)


def is_eye(control: str) -> bool:
    """Eye channels, left out of calibration: ARKit eye*, left/rightEye*, OpenFace gaze and blinks."""
    return bool(_EYES.search(control))


def measure(samples: dict[tuple[str, str], list[tuple[float, float]]], neutral_until: float,
            centred: set[tuple[str, str]]) -> dict[tuple[str, str], tuple[float, float]]:
    """(device, control) -> (neutral, maximum) from time-stamped samples of each control."""
    out = {}
    for key, series in samples.items():
        still = [v for t, v in series if t < neutral_until]
        moving = [v for t, v in series if t >= neutral_until]
        if not still or not moving:
            continue
        neutral = statistics.median(still)
        if key in centred:
            far = max(moving, key=lambda v: abs(v - neutral))
        else:
            far = max(moving)
        if abs(far - neutral) < MIN_TRAVEL:
            continue
        out[key] = (round(neutral, 4), round(neutral + abs(far - neutral), 4))
    return out


def calibration_text(found: dict[tuple[str, str], tuple[float, float]]) -> dict[str, str]:
    """Each device's [calibration.DEVICE] block."""
    blocks: dict[str, list[str]] = {}
    for (device, control), (neutral, top) in sorted(found.items()):
        blocks.setdefault(device, [f"[calibration.{device}]   # faces perform --calibrate: [neutral, maximum]"])
        blocks[device].append(f'"{control}" = [{neutral:g}, {top:g}]')
    return {device: "\n".join(lines) + "\n" for device, lines in blocks.items()}


def write_calibration(path: Path, blocks: dict[str, str]) -> str:
    """The mapping's text with each device's calibration block replaced (or appended), written atomically."""
    text = read_text_file(path, "mapping")
    for device, block in blocks.items():
        header = re.compile(rf"^\[calibration\.{re.escape(device)}\][^\n]*\n(?:(?!\[)[^\n]*\n?)*", re.MULTILINE)
        if header.search(text):
            text = header.sub(lambda _, block=block: block + "\n", text, count=1)
        else:
            text = text.rstrip("\n") + "\n\n" + block
    write_text_atomic(path, text, "mapping")
    return text


def calibrate(mapping_path: str | Path, seconds: float, *, host: str | None = None,
              say: Callable[[str], Any] = lambda m: print(m, file=sys.stderr),
              ) -> dict[tuple[str, str], tuple[float, float]]:
    """Sample the mapping's devices for `seconds`, write the calibration; returns what was found."""
    from rig.show.loop import open_mapping_devices
    from rig.mapping.file import load_mapping, resolved_devices

    if not seconds >= 1.0:
        raise UserError(f"--calibrate needs at least 1 second, got {seconds}")
    path = Path(mapping_path)
    mapping = load_mapping(path)
    wanted = {(c.device, c.control) for c in mapping.controls if not is_eye(c.control)}
    centred = {(c.device, c.control) for c in mapping.controls if c.centred}
    if not wanted:
        raise UserError(f"{path}: no controls to calibrate (the eyes are left out)")
    urls = resolved_devices(mapping)
    if host:
        from devices.udp import with_host

        urls = {name: with_host(url, host) for name, url in urls.items()}
    neutral_s = seconds / 3.0
    samples: dict[tuple[str, str], list[tuple[float, float]]] = {}
    current: dict[tuple[str, str], float] = {}
    devices = open_mapping_devices(urls, mapping=mapping)
    try:
        say(f"calibrating {path.name}: hold a neutral face for {neutral_s:.1f} s ...")
        start = _time.monotonic()
        told = False
        while (now := _time.monotonic()) - start < seconds:
            if not told and now - start >= neutral_s:
                say(f"... now pull every face you can for {seconds - neutral_s:.1f} s (the eyes are left out)")
                told = True
            t = now - start
            # every value a device gave is a sample, also each of a burst that arrived at once
            # (after a stall of this process): the farthest may be any of them; a control that
            # gave nothing since the last look is sampled at the value it holds
            given = set()
            for name, device in devices.items():
                for event in device.poll():
                    key = (name, event.control)
                    if key in wanted:
                        current[key] = float(event.value)
                        samples.setdefault(key, []).append((t, current[key]))
                        given.add(key)
            for key, value in current.items():
                if key not in given:
                    samples.setdefault(key, []).append((t, value))
            _time.sleep(SAMPLE_S)
    finally:
        for device in devices.values():
            device.close()
    found = measure(samples, neutral_s, centred)
    if not found:
        raise UserError(f"{path}: nothing moved enough to calibrate in {seconds:g} s; the mapping is unchanged")
    write_calibration(path, calibration_text(found))
    load_mapping(path)   # the written file reads back
    return found
