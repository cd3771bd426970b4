"""Learn mode: move a control and it is mapped to the target, as control-surface users expect.

`learn(mapping, "AU12")` opens the mapping's devices, waits for the first control that
moves (a fader or axis travelling more than LEARN_THRESHOLD from where it was first seen,
or a button pressed; connection and proximity events are noise here) and writes a
[[control]] (or [[button]], action "hold") entry for it into the mapping file. The file
is edited with tomlkit so its comments and order stay as they were, checked as a mapping,
and written through a temporary file renamed into place. Re-learning a control that
already has an entry retargets that entry. A target another control drives already is
learnt all the same, with a warning naming that control and its line.
"""
from __future__ import annotations

import sys
import time
import tomllib
from dataclasses import replace
from collections.abc import Callable
from pathlib import Path

import tomlkit

from faces_base.errors import UserError
from faces_base.textfile import read_text_file, write_text_atomic
from devices.base import CONNECTION, PROXIMITY
from rig.mapping.entries import Mapping
from rig.mapping.file import load_mapping, parse_mapping, resolve_device_url
from rig.mapping.targets import check_target

LEARN_THRESHOLD = 0.05          # travel (of a 0..1 or -1..1 control) that counts as moved


TOUCH_SUFFIX = ":touch"


def first_moved(events, threshold: float = LEARN_THRESHOLD):
    """The first event of a control that moved (or a button pressed) among `events`, else None.

    Each control's baseline is the first value seen (devices send their state when opened).
    A fader's touch note (Mackie `fader:1:touch`) is not a button here: the fader it belongs
    to moves next. Connection and proximity events are noise."""
    baseline: dict[tuple[str, str], float] = {}
    for event in events:
        if event.control in (CONNECTION, PROXIMITY) or event.kind == "status":
            continue
        if event.control.endswith(TOUCH_SUFFIX):
            continue
        if event.kind == "button" or event.pressed is not None:
            if event.pressed:
                return event
            continue
        key = (event.device, event.control)
        start = baseline.setdefault(key, event.value)
        if abs(event.value - start) > threshold:
            return event
    return None


def _events_of(devices: dict, deadline: float):
    """The devices' events as they come, each named by its mapping name, until the deadline."""
    while time.monotonic() < deadline:
        for name, device in devices.items():
            for event in device.poll():
                yield event if event.device == name else replace(event, device=name)
        time.sleep(0.002)


def entry_for(event, target: str, name: str, seen: set[tuple[str, str]] = frozenset()) -> tuple[str, dict]:
    """('control' or 'button', the entry's keys) for the control that moved. A bipolar axis
    (it went below 0) driving the gaze is read about its centre; a fader with a touch
    control seen gets it as `touch`."""
    if event.kind == "button" or event.pressed is not None:
        return "button", {"input": f"{name}/{event.control}", "action": "hold", "target": target}
    entry = {"input": f"{name}/{event.control}", "target": target}
    if target.startswith("gaze") and event.value < 0.0:
        entry["range"] = [-1.0, 1.0]
        entry["output"] = [-0.5, 0.5]
    if (event.device, event.control + TOUCH_SUFFIX) in seen:
        entry["touch"] = event.control + TOUCH_SUFFIX
    return "control", entry


def _entry_text(table: str, entry: dict) -> str:
    item = tomlkit.table()
    for key, value in entry.items():
        item.add(key, value)
    return f"[[{table}]]\n" + tomlkit.dumps(item).strip() + "\n"


def _insert_after_last(text: str, table: str, block: str) -> str:
    """`block` placed after the last [[table]] entry (before the comments that introduce
    whatever follows it), or at the end of the file when there is none."""
    lines = text.splitlines(keepends=True)
    header = f"[[{table}]]"
    last = max((i for i, line in enumerate(lines) if line.strip().split("#")[0].strip() == header),
               default=None)
    if last is None:
        body = text if not text or text.endswith("\n") else text + "\n"
        return body + ("\n" if body.strip() else "") + block
    end = next((i for i in range(last + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines))
    while end > last + 1 and (not lines[end - 1].strip() or lines[end - 1].lstrip().startswith("#")):
        end -= 1
    before = "".join(lines[:end])
    if not before.endswith("\n"):
        before += "\n"
    after = "".join(lines[end:])
    return before + "\n" + block + ("\n" + after.lstrip("\n") if after.strip() else "")


def write_entry(mapping_path: Path, table: str, entry: dict) -> str:
    """Add (or retarget) the entry in the mapping file, comments and order kept; returns its TOML.

    A new entry goes after the last entry of its kind; a control that has an entry already
    gets its keys changed in place (tomlkit keeps every comment and the order)."""
    text = read_text_file(mapping_path, "mapping")
    doc = tomlkit.parse(text)
    entries = doc.get(table)
    existing = None
    if entries is not None:
        existing = next((e for e in entries if e.get("input") == entry["input"]), None)
    if existing is not None:
        for key, value in entry.items():
            existing[key] = value
        new_text = tomlkit.dumps(doc)
        written = f"[[{table}]]\n" + tomlkit.dumps(existing).strip() + "\n"
    else:
        written = _entry_text(table, entry)
        expected = doc.unwrap()
        expected.setdefault(table, []).append(dict(entry))
        new_text = _insert_after_last(text, table, written)
        if tomllib.loads(new_text) != expected:   # an unusual layout: let tomlkit place it
            item = tomlkit.table()
            for key, value in entry.items():
                item.add(key, value)
            if entries is None:
                doc.add(table, tomlkit.aot())
            doc[table].append(item)
            new_text = tomlkit.dumps(doc)
    parse_mapping(mapping_path, new_text, tomllib.loads(new_text))  # still a good mapping
    write_text_atomic(mapping_path, new_text, "mapping")
    return written


def already_driving(mapping: Mapping, target: str, new_input: str) -> list[str]:
    """One warning line for each other entry of the mapping that drives `target` already."""
    lines = []
    for other in mapping.drivers_of(target):
        if other.input == new_input:
            continue   # the control being learnt again: its entry is retargeted
        where = f"{mapping.path}:{other.line}" if other.line is not None else str(mapping.path)
        lines.append(f"{where}: warning: {target} is already driven by {other.input}; "
                     f"{new_input} now drives it too (the control moved last leads)")
    return lines


def learn(mapping_path: str | Path, target: str, *, timeout: float = 30.0,
          opener: Callable[..., object] | None = None,
          say: Callable[[str], object] = lambda line: print(line, file=sys.stderr)) -> str:
    """Wait for the first control of the mapping's devices that moves and map it to `target`;
    returns the entry written. `opener` opens a device (default devices.open_device); `say`
    is told, one line each, of the other controls that drive the target already."""
    mapping_path = Path(mapping_path)
    mapping = load_mapping(mapping_path)
    target = check_target(target)
    if opener is None:
        from devices import open_device as opener
    base = mapping_path.resolve().parent
    devices: dict[str, object] = {}
    try:
        for name, url in mapping.devices.items():
            devices[name] = opener(resolve_device_url(url, base))
        seen: set[tuple[str, str]] = set()

        def watched():
            for e in _events_of(devices, time.monotonic() + timeout):
                seen.add((e.device, e.control))
                yield e
        event = first_moved(watched())
    finally:
        for device in devices.values():
            device.close()
    if event is None:
        raise UserError(f"no control moved within {timeout:g} s on {', '.join(mapping.devices)}: "
                        f"move a fader or press a button, or check the devices with `faces devices`")
    table, entry = entry_for(event, target, event.device, seen)
    written = write_entry(mapping_path, table, entry)
    for line in already_driving(mapping, target, entry["input"]):
        say(line)
    return written
