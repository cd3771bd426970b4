"""Reading a mapping file: the format of rig.mapping.schema checked, the entries built.

Every mistake is a FileFormatError of one line naming the file, the line, the key and
what is allowed. Lines are found in one pass over the text (`LineIndex`), so a file of
thousands of controls reads in time proportional to its length; a file larger than
the caps of the schema is refused with the cap named.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from devices.base import CONNECTION, PROXIMITY
from devices.hid_descriptor import HidLayout
from devices.hid_outputs import OutputError, output_layout
from devices.url import parse_url
from faces_base.errors import FileFormatError, UserError
from faces_base.fields import FieldError, NumberPair, shown, unknown_key
from faces_base.textfile import read_toml_file
from rig.mapping import schema as sc
from rig.mapping import targets as tg
from rig.mapping.curves import make_curve
from rig.mapping.entries import (DEFAULT_RAMP_SECONDS, DEFAULT_TRIGGER_SECONDS, ButtonEntry, ControlEntry,
                                 Mapping)
from rig.mapping.filters import OneEuro

_DEVICE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")
_SCHEMA_DEFAULT = object()


# ------------------------------------------------------------------ the file's lines
class LineIndex:
    """Where each table and key of a TOML text is (tomllib keeps no lines), found in one pass.

    `line("control", 3, "range")` is the line of `range` in the fourth [[control]], or of
    that table's header when the key is not written; `line("", 0, "devices")` a top-level
    key or table."""

    _HEADER = re.compile(r'^\s*\[\[?\s*([A-Za-z_"][^\[\],#=]*?)\s*\]\]?\s*(?:#.*)?$')
    _KEY = re.compile(r'^\s*("[^"]*"|[A-Za-z0-9_\-]+)\s*=')

    def __init__(self, text: str):
        self.headers: dict[str, list[int]] = {}
        self.keys: dict[tuple[str, int], dict[str, int]] = {}
        section: dict[str, int] = self.keys.setdefault(("", 0), {})
        for number, line in enumerate(text.splitlines(), 1):
            header = self._HEADER.match(line)
            if header:
                name = ".".join(part.strip().strip('"') for part in header.group(1).split("."))
                found = self.headers.setdefault(name, [])
                found.append(number)
                section = self.keys.setdefault((name, len(found) - 1), {})
                continue
            key = self._KEY.match(line)
            if key:
                section.setdefault(key.group(1).strip('"'), number)

    def line(self, table: str, index: int = 0, key: str | None = None) -> int | None:
        if not table:
            if key is None:
                return None
            found = self.headers.get(key)
            return found[0] if found else self.keys[("", 0)].get(key)
        if key is not None:
            found = self.keys.get((table, index), {}).get(key)
            if found is not None:
                return found
        headers = self.headers.get(table, [])
        return headers[index] if index < len(headers) else None


class _Reader:
    """The file being read: its path and lines, for errors."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = LineIndex(text)

    def fail(self, table: str, index: int, key: str | None, message: str) -> FileFormatError:
        where = f"key {key!r}: " if key else ""
        return FileFormatError(self.path, self.lines.line(table, index, key), where + message)

    def value(self, table: str, index: int, row: dict, key: str, default: object = _SCHEMA_DEFAULT) -> object:
        """row[key] (or the schema's default, or `default`) checked by the schema's spec for the key."""
        spec = sc.TABLES[table][key]
        value = row.get(key, spec.default if default is _SCHEMA_DEFAULT else default)
        try:
            return spec.check(list(value) if isinstance(value, tuple) else value)
        except FieldError as exc:
            raise self.fail(table, index, key, str(exc)) from None


# ------------------------------------------------------------------ devices
def resolve_device_url(url: str, mapping_dir: Path) -> str:
    """A simulated device's relative scenario path found in the current folder, beside the
    mapping, or among the shipped scenarios (sim/scenarios/..., so the demo runs from anywhere)."""
    from faces_base.shipped import local_or_shipped

    parsed = parse_url(url)
    if not parsed.simulated or not parsed.has("scenario"):
        return url
    scenario = Path(str(parsed.options["scenario"]))
    if scenario.is_absolute() or scenario.is_file():
        return url
    for candidate in (mapping_dir / scenario, local_or_shipped(scenario)):
        if candidate.is_file():
            return parsed.with_options(scenario=str(candidate.resolve())).text
    return url


def resolved_devices(mapping: Mapping) -> dict[str, str]:
    """The mapping's device URLs with simulators' scenarios found (resolve_device_url)."""
    base = Path(mapping.path).resolve().parent if getattr(mapping, "path", None) else Path.cwd()
    return {name: resolve_device_url(url, base) for name, url in mapping.devices.items()}


def _protocol(url: str) -> str:
    try:
        return parse_url(url).protocol
    except UserError:
        return ""   # the device's own open says what is wrong with its URL


# ------------------------------------------------------------------ loading
def load_mapping(path: str | Path) -> Mapping:
    """Read and check a mapping file; every mistake is a FileFormatError naming its line."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError:
        size = 0            # reading it says what is wrong
    if size > sc.MAX_FILE_BYTES:
        raise FileFormatError(path, None, f"{size} bytes is larger than a mapping may be "
                                          f"({sc.MAX_FILE_BYTES} bytes)")
    text, data = read_toml_file(path, "mapping")
    return parse_mapping(path, text, data)


def _check_caps(path: Path, text: str, data: dict) -> None:
    if len(text) > sc.MAX_FILE_BYTES:
        raise FileFormatError(path, None, f"{len(text)} characters is larger than a mapping may be "
                                          f"({sc.MAX_FILE_BYTES} bytes)")
    entries = sum(len(data[t]) for t in ("control", "button") if isinstance(data.get(t), list))
    if entries > sc.MAX_ENTRIES:
        raise FileFormatError(path, None, f"{entries} [[control]] and [[button]] entries; a mapping holds "
                                          f"at most {sc.MAX_ENTRIES}")
    devices = data.get("devices")
    if isinstance(devices, dict) and len(devices) > sc.MAX_DEVICES:
        raise FileFormatError(path, None, f"{len(devices)} devices; a mapping holds at most {sc.MAX_DEVICES}")


def parse_mapping(path: Path, text: str, data: dict) -> Mapping:
    """The Mapping of a file's text and its TOML tables, checked against the schema."""
    _check_caps(path, text, data)
    r = _Reader(path, text)
    for key in data:
        if key not in sc.TOP_LEVEL:
            raise r.fail("", 0, key, "not a mapping table; expected one of: [mapping], [devices], [[control]], "
                         "[[button]], [[tracker]], [calibration.DEVICE]")
    head = data.get("mapping", {})
    if not isinstance(head, dict):
        raise r.fail("", 0, "mapping", "expected a table [mapping]")
    for key in head:
        if key not in sc.TABLES["mapping"]:
            raise r.fail("mapping", 0, key, unknown_key(key, sc.keys_of("mapping"), "[mapping]"))
    name = r.value("mapping", 0, head, "name", path.stem)
    fps = r.value("mapping", 0, head, "fps") if "fps" in head else None
    rest = r.value("mapping", 0, head, "rest_seconds")
    if "description" in head:
        r.value("mapping", 0, head, "description")

    devices = data.get("devices", {})
    if not isinstance(devices, dict) or not devices:
        raise r.fail("devices", 0, "devices", "missing or empty; expected a table [devices] of "
                     "NAME = \"DEVICE URL\"")
    devices, feedback, outputs = _devices(r, devices)
    protocols = {dname: _protocol(url) for dname, url in devices.items()}

    rows = {}
    for table in ("control", "button", "tracker"):
        rows[table] = data.get(table, [])
        if not isinstance(rows[table], list):
            raise r.fail("", 0, table, f"expected [[{table}]] entries")
    controls = [_control(r, i, row, protocols) for i, row in enumerate(rows["control"])]
    buttons = [_button(r, i, row, protocols) for i, row in enumerate(rows["button"])]
    combined: set[str] = set()
    for i, row in enumerate(rows["tracker"]):
        entries, shared = _tracker(r, i, row, devices)
        controls += entries
        combined |= shared
    if not controls and not buttons:
        raise FileFormatError(path, None, "no [[control]], [[button]] or [[tracker]] entries: nothing is mapped")
    if len(controls) + len(buttons) > sc.MAX_ENTRIES:
        raise FileFormatError(path, None, f"{len(controls) + len(buttons)} controls and buttons with the "
                              f"trackers' channels; a mapping holds at most {sc.MAX_ENTRIES}")
    calibration = _calibration(r, data.get("calibration", {}), devices)
    controls = [_calibrated(c, calibration) for c in controls]
    controls = [dataclasses.replace(c, motorised=True) if c.device in feedback else c for c in controls]
    return Mapping(path, name, fps, rest, dict(devices), controls, buttons, text, frozenset(combined),
                   calibration, device_lines={d: _device_line(r, d) for d in devices}, feedback=feedback,
                   outputs=outputs)


def _device_line(r: _Reader, name: str) -> int | None:
    table = f"devices.{name}"
    return r.lines.line(table, 0) if table in r.lines.headers else r.lines.line("devices", 0, name)


def _devices(r: _Reader, devices: dict) -> tuple[dict[str, str], frozenset[str], dict[str, HidLayout]]:
    """[devices]: NAME = URL, or NAME = { url = URL, feedback = true } ([devices.NAME]), a HID
    device's output report fields in [[devices.NAME.output]]."""
    urls: dict[str, str] = {}
    feedback: set[str] = set()
    outputs: dict[str, HidLayout] = {}
    table = "devices.NAME"
    for dname, value in devices.items():
        if not _DEVICE_NAME.fullmatch(dname):
            raise r.fail("devices", 0, dname, "a device name is a word (letters, digits, _ and -)")
        where = f"devices.{dname}" if f"devices.{dname}" in r.lines.headers else "devices"
        url, on, declared = value, False, None
        if isinstance(value, dict):
            for key in value:
                if key not in sc.TABLES[table]:
                    raise r.fail(where, 0, key if where != "devices" else dname,
                                 unknown_key(key, sc.keys_of(table), f"device {dname!r}"))
            url = value.get("url")
            try:
                on = sc.TABLES[table]["feedback"].check(value.get("feedback", False))
            except FieldError as exc:
                raise r.fail(where, 0, "feedback" if where != "devices" else dname,
                             f"feedback: {exc}") from None
            declared = value.get("output")
        if not isinstance(url, str) or "://" not in url:
            raise r.fail(where, 0, "url" if where != "devices" else dname,
                         f"expected a device URL like \"midi://NAME?profile=generic\", got {shown(url)}")
        protocol = _protocol(url)
        shown_as = {k: k if where != "devices" else dname for k in ("output", "feedback")}
        if declared is not None:
            header = f"devices.{dname}.output"
            at = (header, 0, None) if header in r.lines.headers else (where, 0, shown_as["output"])
            if protocol != "hid":
                raise r.fail(*at, f"output reports are for HID devices (hid://, sim+hid://), not "
                             f"{url.split('://')[0]}://")
            if not on:
                raise r.fail(*at, "output reports are written only with feedback = true")
            outputs[dname] = _output_layout(r, dname, where, declared)
        if on and protocol == "hid" and dname not in outputs:
            profiled = _profile_output(r, where, shown_as, url)
            if profiled is None:
                raise r.fail(where, 0, shown_as["feedback"], "feedback = true on a HID device needs its output "
                             f"report declared: [[devices.{dname}.output]] with control, report, byte, width, "
                             "range (or output tables in its HID profile)")
            outputs[dname] = profiled
        if on:
            if protocol not in ("midi", "hid"):
                raise r.fail(where, 0, shown_as["feedback"], "feedback = true is for MIDI surfaces (midi://, "
                             f"sim+midi://) and HID devices (hid://, sim+hid://), not {url.split('://')[0]}://")
            feedback.add(dname)
        urls[dname] = url
    return urls, frozenset(feedback), outputs


def _profile_output(r: _Reader, where: str, shown_as: dict[str, str], url: str) -> HidLayout | None:
    """The output fields the HID profile of `url` declares (its ``output`` tables), or None."""
    from devices.hid import url_profile

    try:
        profile = url_profile(parse_url(url))
    except FileFormatError:
        raise                                   # the profile's own file and line
    except UserError as exc:
        raise r.fail(where, 0, "url" if where != "devices" else shown_as["feedback"], str(exc)) from None
    return profile.output if profile is not None else None


def _output_layout(r: _Reader, dname: str, where: str, declared: object) -> HidLayout:
    """A HID device's [[devices.NAME.output]] fields as the layout its output reports are built
    with (devices.hid_outputs: the terms a report descriptor places input fields in)."""
    header = f"devices.{dname}.output"
    try:
        return output_layout(declared, f"[[{header}]]")
    except OutputError as exc:
        if header in r.lines.headers:
            raise r.fail(header, exc.index, exc.key, exc.message) from None
        named = f" {exc.key!r}" if exc.key else ""
        raise r.fail(where, 0, "output" if where != "devices" else dname,
                     f"output {exc.index + 1}{named}: {exc.message}") from None


def _entry_table(r: _Reader, table: str, i: int, row: object) -> dict:
    """The i-th [[table]] of the file, checked to be a table holding only the schema's keys."""
    if not isinstance(row, dict):
        raise r.fail(table, i, None, f"expected a [[{table}]] table")
    known = sc.TABLES[table]
    for key in row:
        if key not in known:
            raise r.fail(table, i, key, unknown_key(key, sc.keys_of(table), f"[[{table}]]"))
    return row


def _smoothing(r: _Reader, table: str, i: int, row: dict) -> OneEuro | None:
    """The entry's One Euro settings, or None for no filter: the filter is off unless asked for
    (filter = "one-euro", or any of its settings given)."""
    given = [key for key in sc.ONE_EURO_KEYS if key in row]
    default = "one-euro" if given else "none"
    filt = r.value(table, i, row, "filter", default)
    if filt == "none":
        if given:
            raise r.fail(table, i, given[0], "goes with filter = \"one-euro\"")
        return None
    return OneEuro(*(r.value(table, i, row, key) for key in sc.ONE_EURO_KEYS))


def _tracker(r: _Reader, i: int, row: object, devices: dict) -> tuple[list[ControlEntry], set[str]]:
    """One [[tracker]]: a [[control]] per channel of the ARKit table that drives something."""
    from rig.mapping.face_table import load_face_table

    t = "tracker"
    row = _entry_table(r, t, i, row)
    device = row.get("device")
    if device not in devices:
        raise r.fail(t, i, "device", f"expected a device of [devices] ({', '.join(devices)}), got {shown(device)}")
    table_path = r.value(t, i, row, "table") if "table" in row else None
    if table_path is not None and not Path(table_path).is_absolute():
        table_path = r.path.parent / table_path
    source = r.value(t, i, row, "source") if "source" in row else None
    try:
        table = load_face_table(table_path)
        routes = table.routes(source)
    except UserError as exc:
        raise r.fail(t, i, "source" if source and "source" in str(exc) else "table", str(exc)) from None
    lists = {}
    for key in ("invert", "skip"):
        names = row.get(key, [])
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise r.fail(t, i, key, f"expected a list of ARKit channel names, got {shown(names)}")
        unknown = [n for n in names if n not in routes]
        if unknown:
            raise r.fail(t, i, key, f"{unknown[0]!r} is not an ARKit channel")
        lists[key] = set(names)
    smoothing = _smoothing(r, t, i, row)
    line = r.lines.line(t, i)
    entries = []
    for channel, route in routes.items():
        if not route.targets or channel in lists["skip"]:
            continue
        control = "arkit:" + channel
        entries.append(ControlEntry(input=f"{device}/{control}", device=device, control=control,
                                    targets=route.targets, bipolar=route.bipolar,
                                    range=(-1.0, 1.0) if route.bipolar else (0.0, 1.0),
                                    invert=channel in lists["invert"], smoothing=smoothing, takeover="jump",
                                    line=line))
    counts: dict[str, int] = {}
    for e in entries:
        if not e.bipolar:
            counts[e.targets[0]] = counts.get(e.targets[0], 0) + 1
    return entries, {tgt for tgt, n in counts.items() if n > 1}


def _calibration(r: _Reader, raw: object, devices: dict) -> dict[str, dict[str, tuple[float, float]]]:
    if not isinstance(raw, dict):
        raise r.fail("", 0, "calibration", "expected [calibration.DEVICE] tables of \"CONTROL\" = [neutral, maximum]")
    spec = sc.TABLES["calibration.DEVICE"]['"CONTROL"']
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for device, rows in raw.items():
        table = f"calibration.{device}"
        if device not in devices:
            raise r.fail(table, 0, None, f"[{table}]: {device!r} is not in [devices]")
        if not isinstance(rows, dict):
            raise r.fail(table, 0, None, f"[{table}]: expected \"CONTROL\" = [neutral, maximum] lines")
        out[device] = {}
        for control, value in rows.items():
            try:
                out[device][control] = (_own_units_pair(value, spec.field.noun) if sc.in_own_units(control)
                                        else spec.check(value))
            except FieldError as exc:
                raise r.fail(table, 0, control, str(exc)) from None
    return out


def _own_units_pair(value: object, noun: str) -> tuple[float, float]:
    """A pair in a sender's own units (faceosc: controls): any numbers, low < high."""
    return NumberPair(noun=noun).check(value)


def _calibrated(entry: ControlEntry, calibration: dict[str, dict[str, tuple[float, float]]]) -> ControlEntry:
    """A control's range from its calibration: neutral (where the tracker rests) to its maximum.
    A centred control keeps its centre at the neutral value."""
    found = calibration.get(entry.device, {}).get(entry.control)
    if found is None:
        return entry
    neutral, top = found
    if entry.centred:
        reach = max(abs(top - neutral), 1e-6)
        return dataclasses.replace(entry, range=(-reach, reach), offset=neutral)
    return dataclasses.replace(entry, range=(neutral, top))


def _input(r: _Reader, table: str, i: int, row: dict, protocols: dict[str, str]) -> tuple[str, str, str]:
    value = row.get("input")
    if value is None:
        raise r.fail(table, i, "input", f"missing; every [[{table}]] needs input = \"DEVICE/CONTROL\"")
    if not isinstance(value, str) or "/" not in value:
        raise r.fail(table, i, "input", f"expected \"DEVICE/CONTROL\" like \"faders/cc:1:7\", got {shown(value)}")
    device, control = value.split("/", 1)
    if device not in protocols:
        raise r.fail(table, i, "input", f"device {device!r} is not in [devices]; expected one of: "
                     f"{', '.join(protocols)}")
    if not control or control in (CONNECTION, PROXIMITY):
        raise r.fail(table, i, "input", f"expected a control of device {device!r} (like cc:1:7, slider:1, "
                     f"x, axis:rx, button:1), got {control!r}")
    _check_control_name(r, table, i, "input", device, control, protocols)
    return value, device, control


def _check_control_name(r: _Reader, table: str, i: int, key: str, device: str, control: str,
                        protocols: dict[str, str]) -> None:
    if protocols.get(device) == "midi":
        try:
            sc.check_midi_control(control)
        except FieldError as exc:
            raise r.fail(table, i, key, f"not a control of MIDI device {device!r}: {exc}") from None


def _target_list(r: _Reader, table: str, i: int, key: str, value: object) -> tuple[str, ...]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names:
        raise r.fail(table, i, key, "expected a target name like \"AU12\" or a list of them")
    out = []
    for name in names:
        try:
            out.append(tg.check_target(name))
        except UserError as exc:
            raise r.fail(table, i, key, str(exc)) from None
    return tuple(out)


def _within_targets(r: _Reader, table: str, i: int, key: str, values: tuple[float, ...],
                    targets: tuple[str, ...]) -> None:
    """Each value within every target's range: a value the target clamps away is a mistake."""
    for target in targets:
        lo, hi = sc.output_limits(target)
        for v in values:
            if not lo <= v <= hi:
                shown_values = "[" + ", ".join(f"{x:g}" for x in values) + "]" if len(values) > 1 else f"{v:g}"
                raise r.fail(table, i, key, f"{shown_values} goes outside {target}'s range "
                             f"[{lo:g}, {hi:g}]; expected values within it")


def _curve(r: _Reader, i: int, row: dict):
    t = "control"
    gamma = row.get("gamma", sc.TABLES[t]["gamma"].default)
    if "gamma" in row and row.get("curve") != "gamma":
        raise r.fail(t, i, "gamma", "goes with curve = \"gamma\"")
    if "gamma" in row:
        gamma = r.value(t, i, row, "gamma")
    spec = row.get("curve", sc.TABLES[t]["curve"].default)
    try:
        return make_curve(spec, gamma)
    except UserError as exc:
        raise r.fail(t, i, "curve", str(exc)) from None


def _control(r: _Reader, i: int, row: object, protocols: dict[str, str]) -> ControlEntry:
    t = "control"
    row = _entry_table(r, t, i, row)
    inp, device, control = _input(r, t, i, row, protocols)
    if ("target" in row) == ("bipolar" in row):
        raise r.fail(t, i, "bipolar" if "bipolar" in row else "target",
                     "a [[control]] takes either target = \"AU12\" (or a list) or "
                     "bipolar = [\"AU51\", \"AU52\"], one of the two")
    bipolar = "bipolar" in row
    if bipolar:
        targets = _target_list(r, t, i, "bipolar", row["bipolar"])
        if len(targets) != 2 or targets[0] == targets[1]:
            raise r.fail(t, i, "bipolar", "expected two different targets [negative half, positive half]")
    else:
        targets = _target_list(r, t, i, "target", row["target"])
    range_default = [-1.0, 1.0] if bipolar else [0.0, 1.0]
    if sc.in_own_units(control):
        value = row.get("range", range_default)
        try:
            rng = _own_units_pair(value, sc.TABLES[t]["output"].field.noun)
        except FieldError as exc:
            raise r.fail(t, i, "range", str(exc)) from None
    else:
        rng = r.value(t, i, row, "range", range_default)
    out = r.value(t, i, row, "output")
    _within_targets(r, t, i, "output", out, targets)
    touch = row.get("touch")
    if touch is not None:
        if not isinstance(touch, str) or not touch or "/" in touch:
            raise r.fail(t, i, "touch", f"expected the touch control of the same device, like "
                         f"\"fader:1:touch\", got {shown(touch)}")
        _check_control_name(r, t, i, "touch", device, touch, protocols)
    return ControlEntry(input=inp, device=device, control=control, targets=targets, bipolar=bipolar,
                        range=rng, output=out, dead_zone=r.value(t, i, row, "dead_zone"),
                        invert=r.value(t, i, row, "invert"), curve=_curve(r, i, row),
                        smoothing=_smoothing(r, t, i, row), takeover=r.value(t, i, row, "takeover"),
                        proximity=r.value(t, i, row, "proximity"), touch=touch, line=r.lines.line(t, i))


def _button(r: _Reader, i: int, row: object, protocols: dict[str, str]) -> ButtonEntry:
    t = "button"
    row = _entry_table(r, t, i, row)
    inp, device, control = _input(r, t, i, row, protocols)
    if "action" not in row:
        raise r.fail(t, i, "action", f"missing; expected one of: {', '.join(sc.ACTIONS)}")
    action = r.value(t, i, row, "action")
    line = r.lines.line(t, i)
    if action in sc.COMMAND_ACTIONS:
        for key in ("target", "duration", "law", "value"):
            if key in row:
                raise r.fail(t, i, key, f"a {action} button takes only input and action")
        return ButtonEntry(input=inp, device=device, control=control, action=action, line=line)
    if "target" not in row:
        raise r.fail(t, i, "target", f"missing; a {action} button needs target = \"AU45\" (or a list)")
    targets = _target_list(r, t, i, "target", row["target"])
    duration = r.value(t, i, row, "duration", DEFAULT_TRIGGER_SECONDS if action == "trigger"
                       else DEFAULT_RAMP_SECONDS)
    if action == "trigger" and duration <= 0.0:
        raise r.fail(t, i, "duration", f"expected a number of seconds > 0 for a trigger, got {duration:g}")
    value = r.value(t, i, row, "value")
    _within_targets(r, t, i, "value", (value,), targets)
    return ButtonEntry(input=inp, device=device, control=control, action=action, targets=targets,
                       duration=duration, law=r.value(t, i, row, "law"), value=value, line=line)
