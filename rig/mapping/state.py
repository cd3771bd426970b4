"""Mappings: which control of which device drives which target, and how.

A mapping file (TOML; shipped ones in configs/) names its devices by URL and maps their
controls to targets (rig.mapping.targets):

    [mapping]
    name = "Generic eight-fader MIDI controller"
    fps = 60                  # frame rate for `faces perform` (optional)
    rest_seconds = 0.5        # a lost device's targets ease to rest over this time
    [devices]
    faders = "midi://nanoKONTROL2?profile=generic"
    [[control]]
    input = "faders/cc:1:7"   # DEVICE/CONTROL, CONTROL as the device's events name it
    target = "AU12"           # or a list ["AU1", "AU2"]; or bipolar = ["AU51", "AU52"]
    range = [0.0, 1.0]        # the control's travel used; output = [0.0, 1.0]
    dead_zone = 0.02          # fraction of travel near rest that gives rest
    invert = false
    curve = "linear"          # rig.mapping.curves: linear | gamma | ease-in | ease-out | ease-in-out
                              #   | s-curve | [[x, y], ...]; gamma = 2.2
    filter = "one-euro"       # or "none"; min_cutoff = 1.0, beta = 0.0, d_cutoff = 1.0
    takeover = "pickup"       # pickup | jump | scale
    [[tracker]]                 # a face tracker's channels through the ARKit -> FACS table
    device = "phone"          #   (rig.mapping.face_table; configs/arkit_to_facs.toml by default)
    source = "livelink"       #   the table's [sources.NAME]: how the sender names sides
    invert = ["headYaw"]      #   angles that turn the wrong way; skip = [...] channels unused
    [calibration.phone]       # written by `faces perform MAPPING --calibrate SECONDS`:
    "arkit:jawOpen" = [0.04, 0.71]   # a control's [neutral, maximum] becomes its range
    [[button]]
    input = "faders/note:1:41"
    action = "trigger"        # trigger | hold | toggle | record | marker | punch
    target = "wink"
    duration = 0.3            # trigger: the whole rise and fall; hold/toggle: the ramp
    law = "accelerate-decelerate"
    value = 1.0

How a control's value becomes a target's: the value is placed in its input range (0..1,
or -1..1 around the range's centre for a bipolar split or a range spanning 0), inverted,
filtered (One Euro on the events' own times), the dead zone cut off near rest, shaped by
the curve and scaled to the output range. A mistake in a file is one line naming the
file, the line, the key and what is allowed.

`MappingState` runs a mapping: `feed` it the devices' events in order, ask `values(t)`
for every target at time t. It is a pure function of the events and the times asked, so
the same events replayed give the same values, bit for bit.
"""
from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterable
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass, field
from pathlib import Path

from faces_base.errors import FileFormatError, UserError
from faces_base.textfile import read_toml_file, toml_line
from faces_core.animate import laws
from rig.mapping import targets as tg
from rig.mapping.curves import ALLOWED as CURVES_ALLOWED
from rig.mapping.curves import ResponseCurve, make_curve
from rig.mapping.filters import NoFilter, OneEuroFilter

CONNECTION = "connection"
PROXIMITY = "proximity"
TAKEOVERS = ("pickup", "jump", "scale")
FILTERS = ("one-euro", "none")
ACTIONS = ("trigger", "hold", "toggle", "record", "marker", "punch")
COMMAND_ACTIONS = ("record", "marker", "punch")
PROXIMITY_MODES = ("rest", "hold")

MAPPING_KEYS = {"name": "a text", "fps": "a positive number (frames per second)",
                "rest_seconds": "a number of seconds >= 0", "description": "a text"}
CONTROL_KEYS = ("input", "target", "bipolar", "range", "output", "dead_zone", "invert", "curve",
                "gamma", "filter", "min_cutoff", "beta", "d_cutoff", "takeover", "proximity",
                "touch")
BUTTON_KEYS = ("input", "action", "target", "duration", "law", "value")
TRACKER_KEYS = ("device", "table", "source", "invert", "skip", "filter", "min_cutoff", "beta", "d_cutoff")
TABLES = ("mapping", "devices", "control", "button", "tracker", "calibration")

DEFAULT_REST_SECONDS = 0.5
#: the folder holding configs/ and sim/scenarios/ (beside the installed packages)
PROJECT_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_TRIGGER_SECONDS = 0.3
DEFAULT_RAMP_SECONDS = 0.05
PICKUP_TOLERANCE = 0.01   # fraction of the output range: near enough counts as crossing


# ------------------------------------------------------------------ the file's lines
class KeyLines:
    """Where a table or key of a TOML file is (tomllib keeps no lines), for one-line errors,
    found by faces_base.textfile.toml_line like every other TOML file's errors."""

    def __init__(self, text: str):
        self.text = text

    def line(self, table: str, index: int = 0, key: str | None = None) -> int | None:
        if not table:                       # a top-level key, or a whole top-level table
            if key is None:
                return None
            return toml_line(self.text, table=key) or toml_line(self.text, key=key)
        if key is not None:
            found = toml_line(self.text, table=table, key=key, nth=index)
            if found is not None:
                return found
        return toml_line(self.text, table=table, nth=index)


# ------------------------------------------------------------------ entries
@dataclass(frozen=True)
class ControlEntry:
    """One [[control]]: a continuous control driving one or more targets."""

    input: str
    device: str
    control: str
    targets: tuple[str, ...]
    bipolar: bool = False
    range: tuple[float, float] = (0.0, 1.0)
    output: tuple[float, float] = (0.0, 1.0)
    dead_zone: float = 0.0
    invert: bool = False
    curve: ResponseCurve = field(default_factory=ResponseCurve)
    filter: str = "one-euro"
    min_cutoff: float = 1.0
    beta: float = 0.0
    d_cutoff: float = 1.0
    takeover: str = "pickup"
    proximity: str = "rest"
    touch: str | None = None
    line: int | None = None
    #: subtracted from every value first: a calibrated tracker's neutral, for a centred control
    offset: float = 0.0

    @property
    def centred(self) -> bool:
        """Read around a centre (-1..1): a bipolar split, or an input range spanning 0."""
        return self.bipolar or self.range[0] < 0.0 < self.range[1]

    def normalise(self, value: float) -> float:
        """The control's value as travel: 0..1, or -1..1 about the centre when centred."""
        a, b = self.range
        value -= self.offset
        if self.centred:
            c = 0.0 if a < 0.0 < b else (a + b) / 2.0
            s = (value - c) / (b - c) if value >= c else (value - c) / (c - a)
            s = -1.0 if s < -1.0 else 1.0 if s > 1.0 else s
            return -s if self.invert else s
        u = (value - a) / (b - a)
        u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
        return 1.0 - u if self.invert else u

    def _shape(self, m: float) -> float:
        dz = self.dead_zone
        m = 0.0 if m <= dz else (m - dz) / (1.0 - dz)
        return self.curve(m)

    def outputs(self, n: float) -> dict[str, float]:
        """Every target's value for travel n (filtered, from `normalise`)."""
        lo, hi = self.output
        if self.bipolar:
            c = self._shape(abs(n))
            neg, pos = self.targets
            return {neg: lo + (hi - lo) * c if n < 0.0 else lo,
                    pos: lo + (hi - lo) * c if n > 0.0 else lo}
        if self.centred:
            c = self._shape(abs(n))
            y = lo + (hi - lo) * (1.0 + math.copysign(c, n)) / 2.0
        else:
            y = lo + (hi - lo) * self._shape(n)
        return {t: y for t in self.targets}

    def make_filter(self) -> OneEuroFilter | NoFilter:
        if self.filter == "none":
            return NoFilter()
        return OneEuroFilter(self.min_cutoff, self.beta, self.d_cutoff)


@dataclass(frozen=True)
class ButtonEntry:
    """One [[button]]: a button that triggers, holds or toggles targets, or gives a Command."""

    input: str
    device: str
    control: str
    action: str
    targets: tuple[str, ...] = ()
    duration: float = DEFAULT_TRIGGER_SECONDS
    law: str = "accelerate-decelerate"
    value: float = 1.0
    line: int | None = None


@dataclass(frozen=True)
class Command:
    """What a record, marker or punch button asks of the loop (record and marker buttons
    give one on press; a punch button gives pressed=True on press (punch in) and
    pressed=False on release (punch out))."""

    kind: str
    time: float
    device: str
    control: str
    pressed: bool


@dataclass
class Mapping:
    """A loaded mapping file."""

    path: Path
    name: str
    fps: float | None
    rest_seconds: float
    devices: dict[str, str]
    controls: list[ControlEntry]
    buttons: list[ButtonEntry]
    text: str = ""
    #: targets several tracker channels drive together (mouthPressLeft and Right -> AU24): the larger leads
    combined: frozenset[str] = frozenset()
    #: device -> {control: (neutral, maximum)} from [calibration.DEVICE]
    calibration: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)
    #: device -> the line of its entry in [devices], for errors about opening it
    device_lines: dict[str, int | None] = field(default_factory=dict)

    @property
    def targets(self) -> list[str]:
        """Every target the mapping drives, canonical order."""
        names = [t for c in self.controls for t in c.targets] + [t for b in self.buttons for t in b.targets]
        return tg.sort_targets(names)


# ------------------------------------------------------------------ loading
class _Reader:
    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = KeyLines(text)

    def fail(self, table: str, index: int, key: str | None, message: str) -> FileFormatError:
        where = f"key {key!r}: " if key else ""
        return FileFormatError(self.path, self.lines.line(table, index, key), where + message)


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def resolve_device_url(url: str, mapping_dir: Path) -> str:
    """A simulated device's relative scenario path found in the current folder, beside the
    mapping, or beside the installed package (so the shipped demo runs from anywhere)."""
    from devices.url import parse_url

    parsed = parse_url(url)
    if not parsed.simulated or not parsed.has("scenario"):
        return url
    scenario = Path(str(parsed.options["scenario"]))
    if scenario.is_absolute() or scenario.is_file():
        return url
    for base in (mapping_dir, PROJECT_ROOT):
        candidate = base / scenario
        if candidate.is_file():
            return parsed.with_options(scenario=str(candidate.resolve())).text
    return url


def resolved_devices(mapping: Mapping) -> dict[str, str]:
    """The mapping's device URLs with simulators' scenarios found (resolve_device_url)."""
    base = Path(mapping.path).resolve().parent if getattr(mapping, "path", None) else Path.cwd()
    return {name: resolve_device_url(url, base) for name, url in mapping.devices.items()}


def load_mapping(path: str | Path) -> Mapping:
    """Read and check a mapping file; every mistake is a FileFormatError naming its line."""
    path = Path(path)
    text, data = read_toml_file(path, "mapping")
    return parse_mapping(path, text, data)


def parse_mapping(path: Path, text: str, data: dict) -> Mapping:
    r = _Reader(path, text)
    for key in data:
        if key not in TABLES:
            raise r.fail("", 0, key, "not a mapping table; expected one of: "
                         "[mapping], [devices], [[control]], [[button]], [[tracker]], [calibration.DEVICE]")
    head = data.get("mapping", {})
    if not isinstance(head, dict):
        raise r.fail("", 0, "mapping", "expected a table [mapping]")
    for key in head:
        if key not in MAPPING_KEYS:
            raise r.fail("mapping", 0, key, f"unknown; [mapping] takes {', '.join(MAPPING_KEYS)}")
    name = head.get("name", path.stem)
    if not isinstance(name, str):
        raise r.fail("mapping", 0, "name", MAPPING_KEYS["name"] + " is expected")
    fps = head.get("fps")
    if fps is not None and (not _is_number(fps) or fps <= 0):
        raise r.fail("mapping", 0, "fps", f"expected {MAPPING_KEYS['fps']}, got {fps!r}")
    rest = head.get("rest_seconds", DEFAULT_REST_SECONDS)
    if not _is_number(rest) or rest < 0:
        raise r.fail("mapping", 0, "rest_seconds", f"expected {MAPPING_KEYS['rest_seconds']}, got {rest!r}")

    devices = data.get("devices", {})
    if not isinstance(devices, dict) or not devices:
        raise r.fail("devices", 0, "devices", "missing or empty; expected a table [devices] of "
                     "NAME = \"DEVICE URL\"")
    for dname, url in devices.items():
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", dname):
            raise r.fail("devices", 0, dname, "a device name is a word (letters, digits, _ and -)")
        if not isinstance(url, str) or "://" not in url:
            raise r.fail("devices", 0, dname, f"expected a device URL like \"midi://NAME?profile=generic\", "
                         f"got {url!r}")

    controls_raw = data.get("control", [])
    buttons_raw = data.get("button", [])
    if not isinstance(controls_raw, list):
        raise r.fail("", 0, "control", "expected [[control]] entries")
    if not isinstance(buttons_raw, list):
        raise r.fail("", 0, "button", "expected [[button]] entries")
    controls = [_control(r, i, row, devices) for i, row in enumerate(controls_raw)]
    buttons = [_button(r, i, row, devices) for i, row in enumerate(buttons_raw)]
    trackers_raw = data.get("tracker", [])
    if not isinstance(trackers_raw, list):
        raise r.fail("", 0, "tracker", "expected [[tracker]] entries")
    combined: set[str] = set()
    for i, row in enumerate(trackers_raw):
        entries, shared = _tracker(r, i, row, devices)
        controls += entries
        combined |= shared
    if not controls and not buttons:
        raise FileFormatError(path, None, "no [[control]], [[button]] or [[tracker]] entries: nothing is mapped")
    calibration = _calibration(r, data.get("calibration", {}), devices)
    controls = [_calibrated(c, calibration) for c in controls]
    return Mapping(path, name, None if fps is None else float(fps), float(rest), dict(devices),
                   controls, buttons, text, frozenset(combined), calibration,
                   device_lines={d: r.lines.line("devices", 0, d) for d in devices})


def _entry_table(r: _Reader, table: str, i: int, row: object, keys: tuple[str, ...]) -> dict:
    """The i-th [[table]] of the file, checked to be a table holding only `keys`."""
    if not isinstance(row, dict):
        raise r.fail(table, i, None, f"expected a [[{table}]] table")
    for key in row:
        if key not in keys:
            raise r.fail(table, i, key, f"unknown; [[{table}]] takes {', '.join(keys)}")
    return row


def _tracker(r: _Reader, i: int, row: object, devices: dict) -> tuple[list[ControlEntry], set[str]]:
    """One [[tracker]]: a [[control]] per channel of the ARKit table that drives something."""
    from rig.mapping.face_table import load_face_table

    t = "tracker"
    row = _entry_table(r, t, i, row, TRACKER_KEYS)
    device = row.get("device")
    if device not in devices:
        raise r.fail(t, i, "device", f"expected a device of [devices] ({', '.join(devices)}), got {device!r}")
    table_path = row.get("table")
    if table_path is not None and not isinstance(table_path, str):
        raise r.fail(t, i, "table", f"expected the path of an ARKit to FACS table, got {table_path!r}")
    if table_path is not None and not Path(table_path).is_absolute():
        table_path = r.path.parent / table_path
    source = row.get("source")
    if source is not None and not isinstance(source, str):
        raise r.fail(t, i, "source", f"expected the name of one of the table's [sources], got {source!r}")
    try:
        table = load_face_table(table_path)
        routes = table.routes(source)
    except UserError as exc:
        raise r.fail(t, i, "source" if source and "source" in str(exc) else "table", str(exc)) from None
    lists = {}
    for key in ("invert", "skip"):
        names = row.get(key, [])
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise r.fail(t, i, key, f"expected a list of ARKit channel names, got {names!r}")
        unknown = [n for n in names if n not in routes]
        if unknown:
            raise r.fail(t, i, key, f"{unknown[0]!r} is not an ARKit channel")
        lists[key] = set(names)
    filt = _choice(r, t, i, row, "filter", FILTERS, "one-euro")
    min_cutoff = _number(r, t, i, row, "min_cutoff", 1.0, lo_open=True, what="a cutoff in Hz")
    beta = _number(r, t, i, row, "beta", 0.0, what="a speed coefficient")
    d_cutoff = _number(r, t, i, row, "d_cutoff", 1.0, lo_open=True, what="a cutoff in Hz")
    line = r.lines.line(t, i)
    entries = []
    for channel, route in routes.items():
        if not route.targets or channel in lists["skip"]:
            continue
        control = "arkit:" + channel
        entries.append(ControlEntry(f"{device}/{control}", device, control, route.targets, route.bipolar,
                                    (-1.0, 1.0) if route.bipolar else (0.0, 1.0), invert=channel in lists["invert"],
                                    filter=filt, min_cutoff=min_cutoff, beta=beta, d_cutoff=d_cutoff,
                                    takeover="jump", line=line))
    counts: dict[str, int] = {}
    for e in entries:
        if not e.bipolar:
            counts[e.targets[0]] = counts.get(e.targets[0], 0) + 1
    return entries, {tgt for tgt, n in counts.items() if n > 1}


def _calibration(r: _Reader, raw: object, devices: dict) -> dict[str, dict[str, tuple[float, float]]]:
    if not isinstance(raw, dict):
        raise r.fail("", 0, "calibration", "expected [calibration.DEVICE] tables of \"CONTROL\" = [neutral, maximum]")
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for device, rows in raw.items():
        table = f"calibration.{device}"
        if device not in devices:
            raise r.fail(table, 0, None, f"[{table}]: {device!r} is not in [devices]")
        if not isinstance(rows, dict):
            raise r.fail(table, 0, None, f"[{table}]: expected \"CONTROL\" = [neutral, maximum] lines")
        out[device] = {control: _pair(r, table, 0, control, value) for control, value in rows.items()}
    return out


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


def _input(r: _Reader, table: str, i: int, row: dict, devices: dict) -> tuple[str, str, str]:
    value = row.get("input")
    if value is None:
        raise r.fail(table, i, "input", f"missing; every [[{table}]] needs input = \"DEVICE/CONTROL\"")
    if not isinstance(value, str) or "/" not in value:
        raise r.fail(table, i, "input", f"expected \"DEVICE/CONTROL\" like \"faders/cc:1:7\", got {value!r}")
    device, control = value.split("/", 1)
    if device not in devices:
        raise r.fail(table, i, "input", f"device {device!r} is not in [devices]; expected one of: "
                     f"{', '.join(devices)}")
    if not control or control in (CONNECTION, PROXIMITY):
        raise r.fail(table, i, "input", f"expected a control of device {device!r} (like cc:1:7, slider:1, "
                     f"x, axis:rx, button:1), got {control!r}")
    return value, device, control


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


def _pair(r: _Reader, table: str, i: int, key: str, value: object) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2 or not all(_is_number(v) for v in value)
            or value[0] >= value[1]):
        raise r.fail(table, i, key, f"expected [low, high] numbers with low < high (invert = true "
                     f"reverses), got {value!r}")
    return float(value[0]), float(value[1])


def _number(r: _Reader, table: str, i: int, row: dict, key: str, default: float, lo: float = 0.0,
            hi: float = math.inf, lo_open: bool = False, what: str = "") -> float:
    value = row.get(key, default)
    ok = _is_number(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        bound = f"> {lo:g}" if lo_open else f">= {lo:g}"
        limit = "" if hi == math.inf else f" and <= {hi:g}"
        raise r.fail(table, i, key, f"expected {what or 'a number'} {bound}{limit}, got {value!r}")
    return float(value)


def _choice(r: _Reader, table: str, i: int, row: dict, key: str, allowed: tuple[str, ...],
            default: str) -> str:
    value = row.get(key, default)
    if not isinstance(value, str) or value.strip().lower() not in allowed:
        raise r.fail(table, i, key, f"expected one of: {', '.join(allowed)}; got {value!r}")
    return value.strip().lower()


def _control(r: _Reader, i: int, row: object, devices: dict) -> ControlEntry:
    t = "control"
    row = _entry_table(r, t, i, row, CONTROL_KEYS)
    inp, device, control = _input(r, t, i, row, devices)
    if ("target" in row) == ("bipolar" in row):
        raise r.fail(t, i, "bipolar" if "bipolar" in row else "target",
                     "a [[control]] takes either target = \"AU12\" (or a list) or "
                     "bipolar = [\"AU51\", \"AU52\"], one of the two")
    if "bipolar" in row:
        targets = _target_list(r, t, i, "bipolar", row["bipolar"])
        if len(targets) != 2 or targets[0] == targets[1]:
            raise r.fail(t, i, "bipolar", "expected two different targets [negative half, positive half]")
        rng_default = [-1.0, 1.0]
    else:
        targets = _target_list(r, t, i, "target", row["target"])
        rng_default = [0.0, 1.0]
    rng = _pair(r, t, i, "range", row.get("range", rng_default))
    out = _pair(r, t, i, "output", row.get("output", [0.0, 1.0]))
    dead = _number(r, t, i, row, "dead_zone", 0.0, hi=0.99, what="a fraction of travel")
    invert = row.get("invert", False)
    if not isinstance(invert, bool):
        raise r.fail(t, i, "invert", f"expected true or false, got {invert!r}")
    gamma = row.get("gamma", 2.2)
    if "gamma" in row and row.get("curve") != "gamma":
        raise r.fail(t, i, "gamma", "goes with curve = \"gamma\"")
    try:
        curve = make_curve(row.get("curve", "linear"), gamma)
    except UserError as exc:
        key = "gamma" if "gamma" in str(exc) and "curve" not in str(exc) else "curve"
        raise r.fail(t, i, key, str(exc) if key == "gamma" else f"expected {CURVES_ALLOWED}; "
                     f"{exc}") from None
    filt = _choice(r, t, i, row, "filter", FILTERS, "one-euro")
    if filt == "none":
        for key in ("min_cutoff", "beta", "d_cutoff"):
            if key in row:
                raise r.fail(t, i, key, "goes with filter = \"one-euro\"")
    min_cutoff = _number(r, t, i, row, "min_cutoff", 1.0, lo_open=True, what="a cutoff in Hz")
    beta = _number(r, t, i, row, "beta", 0.0, what="a speed coefficient")
    d_cutoff = _number(r, t, i, row, "d_cutoff", 1.0, lo_open=True, what="a cutoff in Hz")
    takeover = _choice(r, t, i, row, "takeover", TAKEOVERS, "pickup")
    proximity = _choice(r, t, i, row, "proximity", PROXIMITY_MODES, "rest")
    touch = row.get("touch")
    if touch is not None:
        if not isinstance(touch, str) or not touch or "/" in touch:
            raise r.fail(t, i, "touch", f"expected the touch control of the same device, like "
                         f"\"fader:1:touch\", got {touch!r}")
    return ControlEntry(inp, device, control, targets, "bipolar" in row, rng, out, dead, invert, curve,
                        filt, min_cutoff, beta, d_cutoff, takeover, proximity, touch,
                        r.lines.line(t, i))


def _button(r: _Reader, i: int, row: object, devices: dict) -> ButtonEntry:
    t = "button"
    row = _entry_table(r, t, i, row, BUTTON_KEYS)
    inp, device, control = _input(r, t, i, row, devices)
    if "action" not in row:
        raise r.fail(t, i, "action", f"missing; expected one of: {', '.join(ACTIONS)}")
    action = _choice(r, t, i, row, "action", ACTIONS, "trigger")
    if action in COMMAND_ACTIONS:
        for key in ("target", "duration", "law", "value"):
            if key in row:
                raise r.fail(t, i, key, f"a {action} button takes only input and action")
        return ButtonEntry(inp, device, control, action, line=r.lines.line(t, i))
    if "target" not in row:
        raise r.fail(t, i, "target", f"missing; a {action} button needs target = \"AU45\" (or a list)")
    targets = _target_list(r, t, i, "target", row["target"])
    default = DEFAULT_TRIGGER_SECONDS if action == "trigger" else DEFAULT_RAMP_SECONDS
    duration = _number(r, t, i, row, "duration", default, lo_open=action == "trigger", what="seconds")
    law = row.get("law", "accelerate-decelerate")
    try:
        law = laws.canonical_law(law) if isinstance(law, str) else laws.canonical_law("?")
    except UserError:
        raise r.fail(t, i, "law", f"expected one of: {', '.join(laws.LAW_NAMES)}; got {row.get('law')!r}") \
            from None
    value = row.get("value", 1.0)
    if not _is_number(value):
        raise r.fail(t, i, "value", f"expected a number (the targets' value when on), got {value!r}")
    return ButtonEntry(inp, device, control, action, targets, duration, law, float(value),
                       r.lines.line(t, i))


# ------------------------------------------------------------------ running
def _ease(start: float, end: float, since: float, seconds: float, law: str) -> float:
    if seconds <= 0.0:
        return end
    return laws.interpolate(start, end, since / seconds, law)


class _ControlState:
    def __init__(self, entry: ControlEntry):
        self.entry = entry
        self.filter = entry.make_filter()
        self.last_event: float | None = None
        self.moved: float | None = None
        self.raw_prev: float | None = None
        self.touched = False
        self.out_prev: dict[str, float] = {}       # outputs at the last event (soft takeover)
        self.diff_prev: dict[str, float | None] = {}
        self.engaged = {t: True for t in entry.targets}
        self.away_since: float | None = None       # device lost / puck out of proximity
        self.away_from: dict[str, float] = {}

    def outputs_at(self, t: float, rest_seconds: float) -> dict[str, float]:
        """Every target's value from this control at time t (easing to rest while away)."""
        if self.away_since is not None:
            return {tgt: _ease(self.away_from.get(tgt, tg.rest_value(tgt)), tg.rest_value(tgt),
                               t - self.away_since, rest_seconds, "accelerate-decelerate")
                    for tgt in self.entry.targets}
        n = self.filter.at(t)
        if n is None:
            return {tgt: tg.rest_value(tgt) for tgt in self.entry.targets}
        return self.entry.outputs(n)

    def output(self, target: str, t: float, rest_seconds: float) -> float:
        return self.outputs_at(t, rest_seconds)[target]


class _ButtonState:
    def __init__(self, entry: ButtonEntry):
        self.entry = entry
        self.pressed_at: float | None = None      # trigger
        self.on = False                            # hold / toggle
        self.ramp = (-math.inf, 0.0, 0.0)          # (since, from, to) of hold/toggle level

    def level(self, t: float) -> float:
        e = self.entry
        if e.action == "trigger":
            if self.pressed_at is None or t < self.pressed_at:
                return 0.0
            u = (t - self.pressed_at) / e.duration
            if u >= 1.0:
                return 0.0
            return e.value * laws.fraction(2.0 * u if u < 0.5 else 2.0 * (1.0 - u), e.law)
        since, start, goal = self.ramp
        return _ease(start, goal, t - since, e.duration, e.law)

    def set(self, on: bool, t: float) -> None:
        self.ramp = (t, self.level(t), self.entry.value if on else 0.0)
        self.on = on


class MappingState:
    """A mapping running: events in (in order), target values out at any time t.

    Pure: the values depend only on the events fed and the times asked, never on a clock.
    Several controls on one target: the one moved last drives it (tracker channels that
    share a target, `Mapping.combined`: the larger); buttons add on top."""

    def __init__(self, mapping: Mapping):
        self.mapping = mapping
        self.targets: list[str] = mapping.targets
        self._controls = [_ControlState(e) for e in mapping.controls]
        self._buttons = [_ButtonState(b) for b in mapping.buttons]
        self._by_input: dict[tuple[str, str], list[_ControlState]] = {}
        self._by_touch: dict[tuple[str, str], list[_ControlState]] = {}
        self._buttons_by_input: dict[tuple[str, str], list[_ButtonState]] = {}
        for c in self._controls:
            self._by_input.setdefault((c.entry.device, c.entry.control), []).append(c)
            if c.entry.touch:
                self._by_touch.setdefault((c.entry.device, c.entry.touch), []).append(c)
        for b in self._buttons:
            self._buttons_by_input.setdefault((b.entry.device, b.entry.control), []).append(b)
        self._source: dict[str, _ControlState | None] = {t: None for t in self.targets}
        self._held: dict[str, float] = {t: tg.rest_value(t) for t in self.targets}
        self._limits = {t: tg.limits(t) for t in self.targets}
        self._lost: set[str] = set()
        self._button_moved: dict[str, float] = {}
        combined = getattr(mapping, "combined", frozenset())
        self._combined: dict[str, list[_ControlState]] = {
            tgt: [c for c in self._controls if tgt in c.entry.targets] for tgt in combined}

    # -- events -----------------------------------------------------------------------
    def feed(self, event) -> list[Command]:
        """Take one ControlEvent (event.device is the mapping's device name); returns the
        Commands a record, marker or punch button gives."""
        device, control, t = event.device, event.control, float(event.time)
        if control == CONNECTION:
            self._away(device, t, lost=event.value < 0.5, reason=CONNECTION)
            return []
        if control == PROXIMITY:
            self._away(device, t, lost=event.value < 0.5, reason=PROXIMITY)
            return []
        commands: list[Command] = []
        for c in self._by_input.get((device, control), ()):
            self._control_event(c, float(event.value), t)
        for c in self._by_touch.get((device, control), ()):
            c.touched = bool(event.pressed) if event.pressed is not None else event.value >= 0.5
            c.moved = t
        for b in self._buttons_by_input.get((device, control), ()):
            pressed = bool(event.pressed) if event.pressed is not None else event.value >= 0.5
            commands += self._button_event(b, pressed, t, control)
        return commands

    def _away(self, device: str, t: float, lost: bool, reason: str) -> None:
        if reason == CONNECTION:
            if lost:
                self._lost.add(device)
            else:
                self._lost.discard(device)
        if not lost:
            return   # back: each control resumes with its next event
        for c in self._controls:
            if c.entry.device != device or c.away_since is not None:
                continue
            if reason == PROXIMITY and c.entry.proximity != "rest":
                continue
            c.away_from = {tgt: c.output(tgt, t, self.mapping.rest_seconds) for tgt in c.entry.targets}
            c.away_since = t
            c.filter.reset()
            c.raw_prev = None
            c.touched = False
        if reason == CONNECTION:
            for b in self._buttons:
                if b.entry.device == device and b.entry.action in ("hold", "toggle") and b.on:
                    b.set(False, t)

    def _control_event(self, c: _ControlState, value: float, t: float) -> None:
        e = c.entry
        resumed = c.away_since is not None
        if resumed:
            c.away_since = None
            c.engaged = {tgt: True for tgt in e.targets}   # back from a gap: the control leads again
        n = c.filter(e.normalise(value), t)
        outs = e.outputs(n)
        if value != c.raw_prev:   # the control itself moved (not its filter settling)
            c.moved = t
        c.raw_prev = value
        c.last_event = t
        for tgt, y in outs.items():
            if not c.engaged[tgt]:
                self._take_over(c, tgt, y, t)
            if c.engaged[tgt] and (c.moved == t or resumed or self._source[tgt] is None):
                self._source[tgt] = c
        c.out_prev = outs

    def _take_over(self, c: _ControlState, tgt: str, y: float, t: float) -> None:
        e = c.entry
        lo, hi = e.output
        tol = PICKUP_TOLERANCE * (hi - lo)
        current = self._base(tgt, t)
        if e.takeover == "jump":
            c.engaged[tgt] = True
            return
        if e.takeover == "scale":
            yp = c.out_prev.get(tgt)
            if yp is not None and y != yp:
                bound = hi if y > yp else lo
                current = y if bound == yp else current + (y - yp) * (bound - current) / (bound - yp)
                self._held[tgt] = current
                self._source[tgt] = None
        diff = y - current
        before = c.diff_prev.get(tgt)
        if abs(diff) <= tol or (before is not None and before * diff < 0.0):
            c.engaged[tgt] = True
            c.diff_prev[tgt] = None
        else:
            c.diff_prev[tgt] = diff

    def _button_event(self, b: _ButtonState, pressed: bool, t: float, control: str) -> list[Command]:
        e = b.entry
        for tgt in e.targets:
            self._button_moved[tgt] = t
        if e.action in COMMAND_ACTIONS:
            if pressed or e.action == "punch":
                return [Command(e.action, t, e.device, control, pressed)]
            return []
        if e.action == "trigger":
            if pressed:
                b.pressed_at = t
        elif e.action == "hold":
            if pressed != b.on:
                b.set(pressed, t)
        elif e.action == "toggle" and pressed:
            b.set(not b.on, t)
        return []

    # -- values -----------------------------------------------------------------------
    def _base(self, target: str, t: float) -> float:
        source = self._source.get(target)
        if source is None:
            return self._held[target]
        return source.output(target, t, self.mapping.rest_seconds)

    def values(self, t: float) -> dict[str, float]:
        """Every target's value at time t (clamped to the target's range)."""
        rest_seconds = self.mapping.rest_seconds
        from_control: dict[int, dict[str, float]] = {}
        out: dict[str, float] = {}
        for tgt in self.targets:
            source = self._source[tgt]
            if source is None:
                out[tgt] = self._held[tgt]
                continue
            outs = from_control.get(id(source))
            if outs is None:
                outs = from_control[id(source)] = source.outputs_at(t, rest_seconds)
            out[tgt] = outs[tgt]
        for tgt, states in self._combined.items():
            out[tgt] = max(c.output(tgt, t, rest_seconds) for c in states)
        for b in self._buttons:
            if b.entry.targets:
                level = b.level(t)
                if level:
                    for tgt in b.entry.targets:
                        out[tgt] += level
        limits = self._limits
        for tgt, v in out.items():
            lo, hi = limits[tgt]
            if v < lo:
                out[tgt] = lo
            elif v > hi:
                out[tgt] = hi
        return out

    def set_values(self, values: MappingABC[str, float]) -> None:
        """Targets take these values from elsewhere (a script being overdubbed, the previous
        mapping); absolute controls then take over by their `takeover` mode (pickup: once
        the control crosses the value; scale: converging; jump: on their next move)."""
        for name, value in values.items():
            if name not in self._held:
                continue
            v = float(value)
            self._held[name] = v
            self._source[name] = None
            for c in self._controls:
                if name in c.engaged:
                    y = c.out_prev.get(name)
                    lo, hi = c.entry.output
                    near = y is not None and abs(y - v) <= PICKUP_TOLERANCE * (hi - lo)
                    c.engaged[name] = near
                    c.diff_prev[name] = None
                    if near and c.last_event is not None:
                        self._source[name] = c

    def last_moved(self, target: str) -> float | None:
        """The time a control of the target last moved or was touched/released (None: never)."""
        times = [c.moved for c in self._controls if target in c.entry.targets and c.moved is not None]
        if target in self._button_moved:
            times.append(self._button_moved[target])
        return max(times) if times else None

    def touched(self, target: str) -> bool:
        """True while a touch-sensitive control of the target is being touched."""
        return any(c.touched for c in self._controls if target in c.entry.targets)

    def engaged(self, target: str) -> bool:
        """True when a control drives the target (False while a soft takeover waits)."""
        return self._source.get(target) is not None

    @property
    def lost_devices(self) -> set[str]:
        """The mapping's devices whose connection is gone."""
        return set(self._lost)


def controls_of(mapping: Mapping) -> Iterable[tuple[str, str]]:
    """(device, control) of every entry of a mapping, touch controls included."""
    for c in mapping.controls:
        yield c.device, c.control
        if c.touch:
            yield c.device, c.touch
    for b in mapping.buttons:
        yield b.device, b.control
