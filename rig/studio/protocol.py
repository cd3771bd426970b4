"""The studio's control messages: what the page may send, checked before anything acts.

A message is one JSON object {"action": NAME, field: value, ...}. Every message is
checked here, in pure functions fed text: size, JSON, a known action, known fields of the
right type and range, each field declared once (faces_base.fields, the style of every file
format of the rig). Anything else is a `ProtocolError`, which the server sends back as
an error reply (the page shows it) and goes on running.
"""
from __future__ import annotations

import json
import unicodedata
from dataclasses import dataclass
from typing import Any

from faces_base.fields import Choice, FieldError, Flag, Number, Text, Whole, is_number
from faces_core.construct.recipe_photos import MODES as PHOTO_MODES, PLACES as PHOTO_PLACES, PointPair

MAX_MESSAGE = 256 * 1024          # bytes: a script edit is the largest message, far below this
MAX_DEPTH = 16                    # nesting of objects and lists: a script edit's keys are 4 deep
MAX_SCRIPT_KEYS = 1000            # keys of one action in a script edit (the state carries them all)
SIDES = ("both", "l", "r")
TINTS = ("blush", "pallor")
MODES = ("shaded", "flat", "wire")
TARGETS = ("expression", "construct", "script")
SCRIPT_OPS = ("add", "delete", "update")


class ProtocolError(ValueError):
    """A message the studio will not act on; the text says why, in one line."""


@dataclass(frozen=True)
class Obj:
    """A JSON object checked by whoever acts on it (a Construct step, a script action)."""
    max_keys: int = 40

    def check(self, value: Any) -> dict:
        if not isinstance(value, dict) or len(value) > self.max_keys:
            raise FieldError(f"expected an object of at most {self.max_keys} fields")
        return value


Spec = Number | Whole | Choice | Text | Flag | Obj | PointPair
UNIT = Number(0.0, 1.0)

RIG_FROM: dict[str, tuple[Spec, bool]] = {"start_from": (Text(), False), "port": (Whole(1, 65535), False),
                                          "token": (Text(200), False)}
# action -> {field: (spec, required)}
MESSAGES: dict[str, dict[str, tuple[Spec, bool]]] = {
    "set": {"name": (Text(40), True), "value": (UNIT, True),
            "side": (Choice(SIDES), False), "drag": (Flag(), False)},
    "gaze": {"x": (Number(-0.95, 0.95), False), "y": (Number(-0.95, 0.95), False),
             "z": (Number(0.2, 5.0), False), "off": (Flag(), False)},
    "pupil": {"value": (Number(0.0, 1.0, nullable=True), True)},
    "tint": {"name": (Choice(TINTS), True), "value": (UNIT, True)},
    "mode": {"mode": (Choice(MODES), True)},
    "reset": {},
    "undo": {"target": (Choice(TARGETS), True)},
    "redo": {"target": (Choice(TARGETS), True)},
    "expression_load": {"name": (Text(60), True)},
    "commit": {"name": (Text(60), True), "description": (Text(200), False),
               "replace": (Flag(), False)},
    "library_save": {"path": (Text(), False)},
    "construct": {"step": (Obj(), True), "drag": (Flag(), False)},
    "construct_keep": {},
    "construct_ignore": {},
    "head_save": {"path": (Text(), True)},
    "recipe_save": {"path": (Text(), True)},
    "recipe_open": {"path": (Text(), True)},
    # a photograph of the workspace over or behind the viewport (rig/studio/backdrop.py)
    "photo_show": {"name": (Text(), True), "mode": (Choice(PHOTO_MODES), False),
                   "angle": (Number(-180.0, 180.0), False), "opacity": (UNIT, False),
                   "place": (Choice(PHOTO_PLACES), False)},
    "photo_hide": {"hidden": (Flag(), True)},
    "photo_align": {"name": (Text(), True), "points": (PointPair(0.0, 8000.0, "two [x, y] photograph pixels"), True)},
    "script_open": {"path": (Text(), True), "add": (Flag(), False)},
    "script_new": {},
    "script_frame": {"frame": (Number(0.0, 1_000_000.0), True)},
    "script_edit": {"op": (Choice(SCRIPT_OPS), True), "index": (Whole(0, 100_000), False),
                    "item": (Obj(), False)},
    "script_save": {"path": (Text(), False)},
    # a rig runs a workspace `mapping`, or one put there from `start_from` (rig/studio/rig_starts.py;
    # the page's own sliders need the page's `port` and `token`); `record` names the take itself
    "rig_start": {"mapping": (Text(), False), "take": (Text(), False), "record": (Flag(), False),
                  **RIG_FROM},
    "rig_stop": {},
    # the feedback devices of a workspace `mapping` follow the script the studio shows (`off`: no longer)
    "surfaces": {"mapping": (Text(), False), "off": (Flag(), False)},
    "rig_overdub": {"mapping": (Text(), False), "targets": (Text(400), True), **RIG_FROM,
                    "mode": (Choice(("write", "touch", "latch", "trim")), False),
                    "first": (Whole(0, 10_000_000), False), "last": (Whole(0, 10_000_000), False),
                    "out": (Text(), True)},
}
# the Digitise tab (rig/studio/digitise.py): one action, its `op` says what
DIGITISE_OPS = ("select", "photo", "file", "open", "clear", "press", "move", "tablet", "tablet_close", "merge")
MESSAGES["digitise"] = {
    "op": (Choice(DIGITISE_OPS), True), "view": (Choice(("front", "side")), False),
    "button": (Choice(("record", "undo", "hidden", "finish")), False),
    "x": (Number(-1e6, 1e6), False), "y": (Number(-1e6, 1e6), False),
    "number": (Whole(1, 100_000), False), "corner": (Whole(1, 2), False),
    "photo": (Text(), False), "path": (Text(), False), "url": (Text(400), False),
    "facets": (Text(), False), "tolerance": (Number(0.0, 1.0), False)}
MESSAGES["digitise_fit"] = {"to": (Text(), False), "path": (Text(), False)}
COMMON = {"seq": (Whole(0, 2**53), False)}


def _check(action: str, name: str, spec: Spec, value: Any) -> Any:
    try:
        checked = spec.check(value)
    except FieldError as exc:
        raise ProtocolError(f"{action}: field {name!r}: {exc}"[:400]) from None
    if isinstance(checked, str) and not one_line(checked):
        raise ProtocolError(f"{action}: field {name!r} holds a control character (a newline?); "
                            "one line of text is expected")
    return checked


def parse_message(data: str | bytes) -> dict[str, Any]:
    """The checked message as a dict with "action" and its fields; ProtocolError if not valid."""
    if len(data) > MAX_MESSAGE:
        raise ProtocolError(f"message of {len(data)} bytes is larger than the {MAX_MESSAGE} allowed")
    try:
        message = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ProtocolError(f"malformed JSON: {exc}"[:200]) from None
    except RecursionError:       # the decoder recurses: a thousand levels exhaust it
        raise ProtocolError(f"message nested deeper than {MAX_DEPTH} levels") from None
    if _depth(message) > MAX_DEPTH:
        raise ProtocolError(f"message nested deeper than {MAX_DEPTH} levels")
    if not isinstance(message, dict):
        raise ProtocolError("a message is a JSON object like {\"action\": \"set\", ...}")
    action = message.get("action")
    if not isinstance(action, str) or action not in MESSAGES:
        shown = action[:40] if isinstance(action, str) else action
        raise ProtocolError(f"unknown action {shown!r}; expected one of: {', '.join(sorted(MESSAGES))}"[:400])
    fields = MESSAGES[action]
    out: dict[str, Any] = {"action": action}
    for name, value in message.items():
        if name == "action":
            continue
        spec = fields.get(name) or COMMON.get(name)
        if spec is None:
            known = sorted(set(fields) | set(COMMON))
            raise ProtocolError(f"{action}: unknown field {name[:40]!r}; expected: {', '.join(known)}")
        out[name] = _check(action, name, spec[0], value)
    missing = [name for name, (_, required) in fields.items() if required and name not in out]
    if missing:
        raise ProtocolError(f"{action}: missing field {', '.join(missing)}")
    keys = out["item"].get("keys") if isinstance(out.get("item"), dict) else None
    if isinstance(keys, list) and len(keys) > MAX_SCRIPT_KEYS:
        raise ProtocolError(f"{action}: {len(keys)} keys is more than the {MAX_SCRIPT_KEYS} an action may have")
    return out


def one_line(text: str) -> bool:
    """True when `text` has no control character or line separator (a name, a label)."""
    return not any(unicodedata.category(c) in ("Cc", "Zl", "Zp") for c in text)


def _depth(value: Any) -> int:
    """How deep lists and objects nest in a decoded message (without recursing: a hostile
    message may nest a thousand levels)."""
    deepest, todo = 0, [(value, 1)]
    while todo:
        item, depth = todo.pop()
        if isinstance(item, (dict, list)):
            deepest = max(deepest, depth)
            if depth <= MAX_DEPTH:
                todo += [(child, depth + 1) for child in (item.values() if isinstance(item, dict) else item)]
    return deepest


def finite_numbers(value: Any, where: str, limit: float = 100.0) -> None:
    """Raise ProtocolError unless every number inside `value` is finite and |x| <= limit."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)):
        if not is_number(value) or abs(value) > limit:
            raise ProtocolError(f"{where}: {value!r} is not a number in [-{limit:g}, {limit:g}]")
        return
    if isinstance(value, (list, tuple)):
        if len(value) > 10_000:
            raise ProtocolError(f"{where}: list too long")
        for item in value:
            finite_numbers(item, where, limit)
        return
    if isinstance(value, dict):
        for key, item in value.items():
            finite_numbers(item, f"{where}.{key}", limit)
        return
    raise ProtocolError(f"{where}: unexpected value {value!r}"[:200])
