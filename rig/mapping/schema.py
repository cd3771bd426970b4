"""The mapping file format, declared: its tables, their keys, what each may hold, the caps.

A mapping file (TOML; shipped ones in configs/) names its devices by URL and maps their
controls to targets (rig.mapping.targets); docs/reference/mapping-files.md is the reference page, its key
tables made by `reference` from the specs below (a test keeps the two alike):

    [mapping]
    name = "Generic eight-fader MIDI controller"
    [devices]
    faders = "midi://nanoKONTROL2?profile=generic"
    [[control]]
    input = "faders/cc:1:7"   # DEVICE/CONTROL, CONTROL as the device's events name it
    target = "AU12"           # or a list ["AU1", "AU2"]; or bipolar = ["AU51", "AU52"]
    [[button]]
    input = "faders/note:1:41"
    action = "trigger"
    target = "wink"
    [[tracker]]               # a face tracker's channels through the ARKit -> FACS table
    device = "phone"
    [calibration.phone]       # written by `faces perform MAPPING --calibrate SECONDS`
    "arkit:jawOpen" = [0.04, 0.71]

Each key is a `Key` (faces_base.fields): its check or, for keys whose check needs the
rest of the file (a device's name, a target), None and a type for the reference; its
default; one line of what it does. rig.mapping.file applies them and the few rules that
tie keys together (target or bipolar; gamma with curve = "gamma"; a One Euro setting
turns the filter on).
"""
from __future__ import annotations

import math

from devices import hid_outputs
from faces_base.fields import REQUIRED, Choice, FieldError, Flag, Key, Number, NumberPair, Text, Whole
from faces_core.animate.laws import LAW_NAMES
from rig.mapping import targets as tg
from rig.mapping.curves import NAMES as CURVE_NAMES
from rig.mapping.entries import (DEFAULT_RAMP_SECONDS, DEFAULT_REST_SECONDS, DEFAULT_TRIGGER_SECONDS)
from rig.mapping.filters import OneEuro

# ------------------------------------------------------------------ caps
#: a mapping file larger than this is refused before it is read (a slip of a generator)
MAX_FILE_BYTES = 4 * 1024 * 1024
#: [[control]] and [[button]] entries, tracker channels included
MAX_ENTRIES = 10_000
MAX_DEVICES = 64

# ------------------------------------------------------------------ choices
TAKEOVERS = ("pickup", "jump", "scale")
FILTERS = ("one-euro", "none")
ACTIONS = ("trigger", "hold", "toggle", "record", "marker", "punch")
COMMAND_ACTIONS = ("record", "marker", "punch")
PROXIMITY_MODES = ("rest", "hold")
ONE_EURO_KEYS = ("min_cutoff", "beta", "d_cutoff")
ONE_EURO_DEFAULT = OneEuro()

#: a control's values: devices.base.ControlEvent is [0, 1] or [-1, 1] ...
VALUE_LIMITS = (-1.0, 1.0)
#: ... except these, in the sender's own units (FaceOSC's pixels and radians, devices.osc)
OWN_UNITS = ("faceosc:",)

CUTOFF = Number(0.0, math.inf, lo_open=True, noun="a cutoff in Hz")
ONE_EURO = {
    "filter": Key(Choice(FILTERS), "none", 'smoothing: "one-euro" or "none"; "one-euro" when a One Euro '
                  "setting is given"),
    "min_cutoff": Key(CUTOFF, ONE_EURO_DEFAULT.min_cutoff, "One Euro: the cutoff at rest (lower: smoother, laggier)"),
    "beta": Key(Number(0.0, noun="a speed coefficient"), ONE_EURO_DEFAULT.beta,
                "One Euro: how fast the cutoff rises with speed (higher: less lag when moving)"),
    "d_cutoff": Key(CUTOFF, ONE_EURO_DEFAULT.d_cutoff, "One Euro: the cutoff of the speed estimate"),
}

TABLES: dict[str, dict[str, Key]] = {
    "mapping": {
        "name": Key(Text(noun="a text"), None, "what the HUD and the studio call the mapping",
                    kind="text", default_text="the file's name"),
        "description": Key(Text(2000, noun="a text"), "", "a line about the rig", kind="text"),
        "fps": Key(Number(0.0, math.inf, lo_open=True, noun="a frame rate"), None,
                   "frames per second for `faces perform` (its --fps wins)"),
        "rest_seconds": Key(Number(0.0, noun="a number of seconds"), DEFAULT_REST_SECONDS,
                            "a lost device's targets ease to rest over this time"),
    },
    "devices": {
        "NAME": Key(None, REQUIRED, "a device by URL; NAME is a word (letters, digits, _ and -)",
                    kind='a device URL like "midi://nanoKONTROL2?profile=generic"'),
    },
    "devices.NAME": {
        "url": Key(None, REQUIRED, "the device by URL, as `NAME = URL` gives it",
                   kind='a device URL like "midi://X-Touch?profile=mackie"'),
        "feedback": Key(Flag(), False, "send the face back to the surface: its motorised faders move and its "
                        "LEDs light with the targets they drive (MIDI surfaces, and HID devices whose output "
                        "reports are declared; docs/motor-faders.md)"),
        "output": Key(None, (), "a HID device's output report fields: where each control's position is "
                      "written (with feedback = true)", kind="[[devices.NAME.output]] tables"),
    },
    "devices.NAME.output": dict(hid_outputs.KEYS),
    "control": {
        "input": Key(None, REQUIRED, "the control: a device of [devices], then the control as its events name it",
                     kind='"DEVICE/CONTROL"'),
        "target": Key(None, REQUIRED, "what it drives (this or bipolar)", kind='a target "AU12" or a list'),
        "bipolar": Key(None, None, "a split: the first target below the centre, the second above",
                       kind='two targets ["AU51", "AU52"]'),
        "range": Key(NumberPair(*VALUE_LIMITS), (0.0, 1.0),
                     "the control's travel used ([-1, 1] for bipolar); outside [-1, 1] only for faceosc: controls"),
        "output": Key(NumberPair(), (0.0, 1.0), "what full travel gives; within every target's range "
                      "(AUs, expressions, pupil, tints [0, 1]; gaze.x, gaze.y [-1, 1])",
                      kind="[low, high] numbers with low < high"),
        "dead_zone": Key(Number(0.0, 0.99, noun="a fraction of travel"), 0.0,
                         "travel near rest that gives rest"),
        "invert": Key(Flag(), False, "reverse the control's travel"),
        "curve": Key(None, "linear", "the response: a named curve or a table [[x, y], ...], x from 0 to 1",
                     kind="one of " + ", ".join(CURVE_NAMES) + ", or [[x, y], ...]"),
        "gamma": Key(Number(0.0, math.inf, lo_open=True, noun="an exponent"), 2.2,
                     'with curve = "gamma": y = u ** gamma'),
        **ONE_EURO,
        "takeover": Key(Choice(TAKEOVERS), "pickup", "when a target was set elsewhere: wait to cross it, jump, "
                        "or converge"),
        "proximity": Key(Choice(PROXIMITY_MODES), "rest", "a tablet puck lifted: its targets ease to rest, or hold"),
        "touch": Key(None, None, "the device's touch control of this fader",
                     kind='a control name like "fader:1:touch"'),
    },
    "button": {
        "input": Key(None, REQUIRED, "the button", kind='"DEVICE/CONTROL"'),
        "action": Key(Choice(ACTIONS), REQUIRED, "trigger: rise and fall; hold: while held; toggle; record, "
                      "marker, punch: commands to the loop (input and action only)"),
        "target": Key(None, REQUIRED, "what it drives (not for record, marker, punch)",
                      kind='a target "AU45" or a list'),
        "duration": Key(Number(0.0, noun="a number of seconds"), DEFAULT_TRIGGER_SECONDS,
                        "trigger: the whole rise and fall (> 0); hold, toggle: the ramp "
                        f"(default {DEFAULT_RAMP_SECONDS:g})"),
        "law": Key(Choice(LAW_NAMES), "accelerate-decelerate", "the law of motion of the rise and fall"),
        "value": Key(Number(noun="a number"), 1.0, "the targets' value when on (within every target's range), "
                     "added to a control on the same target"),
    },
    "tracker": {
        "device": Key(None, REQUIRED, "a device of [devices] sending ARKit channels", kind="a device name"),
        "table": Key(Text(1000, noun="a path"), None, "an ARKit to FACS table of one's own (default "
                     "configs/arkit_to_facs.toml), relative to the mapping", kind="a path"),
        "source": Key(Text(100, noun="a name"), None, "the table's [sources.NAME]: how the sender names sides",
                      kind="a name"),
        "invert": Key(None, (), "channels that turn the wrong way", kind="a list of ARKit channels"),
        "skip": Key(None, (), "channels left unused", kind="a list of ARKit channels"),
        **ONE_EURO,
    },
    "calibration.DEVICE": {
        '"CONTROL"': Key(NumberPair(*VALUE_LIMITS, noun="[neutral, maximum] with neutral < maximum"), None,
                         "written by `faces perform MAPPING --calibrate SECONDS`: the control's range"),
    },
}

TOP_LEVEL = ("mapping", "devices", "control", "button", "tracker", "calibration")


def keys_of(table: str) -> tuple[str, ...]:
    return tuple(TABLES[table])


def output_limits(target: str) -> tuple[float, float]:
    """What an entry may ask of a target: its range, the gaze's open square taken as [-1, 1]."""
    lo, hi = tg.limits(target)
    if target in ("gaze.x", "gaze.y"):
        return (-1.0, 1.0)
    return lo, hi


def in_own_units(control: str) -> bool:
    return control.startswith(OWN_UNITS)


# ------------------------------------------------------------------ MIDI control names
CHANNEL = Whole(1, 16, "a channel")
SEVEN_BIT = Whole(0, 127, "a number")
#: the names devices.midi_messages gives its events: kind -> the fields after it
MIDI_CONTROLS: dict[str, tuple[Whole | str, ...]] = {
    "cc": (CHANNEL, Whole(0, 127, "a controller number")),
    "note": (CHANNEL, Whole(0, 127, "a note number")),
    "polytouch": (CHANNEL, Whole(0, 127, "a note number")),
    "pitchbend": (CHANNEL,),
    "program": (CHANNEL,),
    "aftertouch": (CHANNEL,),
    "nrpn": (CHANNEL, "0xMMLL"),
    "rpn": (CHANNEL, "0xMMLL"),
    "fader": (Whole(1, 9, "a Mackie fader"),),
}
MIDI_FORMS = "cc:CH:N, note:CH:N, pitchbend:CH, fader:N, fader:N:touch, nrpn:CH:0xMMLL, rpn:CH:0xMMLL, " \
             "program:CH, aftertouch:CH, polytouch:CH:N"


def check_midi_control(control: str) -> None:
    """FieldError unless `control` is a name a MIDI device's events have (channel 1-16, 7-bit numbers)."""
    kind, *parts = control.split(":")
    fields = MIDI_CONTROLS.get(kind)
    if kind == "fader" and len(parts) == 2 and parts[1] == "touch":
        parts = parts[:1]
    if fields is None or len(parts) != len(fields):
        raise FieldError(f"expected a MIDI control name ({MIDI_FORMS}), got {control!r}")
    for part, spec in zip(parts, fields):
        if spec == "0xMMLL":
            if not (len(part) == 6 and part.startswith("0x") and all(c in "0123456789ABCDEF" for c in part[2:])
                    and int(part[2:4], 16) <= 127 and int(part[4:], 16) <= 127):
                raise FieldError(f"expected a parameter 0xMMLL (MM, LL 00-7F, upper case) in {control!r}, "
                                 f"got {part!r}")
            continue
        number = int(part) if part.isdigit() else part
        try:
            spec.check(number)
        except FieldError as exc:
            raise FieldError(f"{control!r}: {exc}") from None


# ------------------------------------------------------------------ the reference page
TABLE_TITLES = {"mapping": "[mapping]", "devices": "[devices]", "devices.NAME": "[devices.NAME]",
                "devices.NAME.output": "[[devices.NAME.output]]",
                "control": "[[control]]", "button": "[[button]]",
                "tracker": "[[tracker]]", "calibration.DEVICE": "[calibration.DEVICE]"}


def reference(table: str) -> str:
    """The Markdown table of a table's keys, as docs/reference/mapping-files.md has it."""
    rows = ["| key | type and range | default | what it does |", "|---|---|---|---|"]
    for name, key in TABLES[table].items():
        kind = key.type.replace("|", "\\|")
        rows.append(f"| `{name}` | {kind} | {key.shown_default} | {key.doc} |")
    return "\n".join(rows) + "\n"
