"""FACS Action Units: the table of what each action drives, and name resolution.

The table is data (faces_core/data/au_table.toml) so that a head's actions can be
retuned without touching code [thesis 9.5.4]. Users name actions as FACS codes
("AU12", "AU12L", "AU12R"), by their descriptive names ("Lip-Corner-Puller",
"Lip_Corner_Puller"), or as expressions; a name that resolves to nothing raises
`UnknownActionError` with the nearest valid names.
"""
from __future__ import annotations

import difflib
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from faces_base.textfile import read_text_file, read_toml_file, toml_line
from faces_base.fields import is_number
from faces_base.errors import FileFormatError, UserError
from faces_core.data import DATA_DIR

DEFAULT_TABLE = DATA_DIR / "au_table.toml"
SIDES = ("both", "l", "r")


class UnknownActionError(UserError, KeyError):
    """An action or expression name that the table and library do not know."""

    def __str__(self) -> str:  # KeyError would print the repr of the message
        return str(self.args[0]) if self.args else ""


def unknown_name_error(name: str, valid: Iterable[str], what: str = "action") -> UnknownActionError:
    """The error for an unknown name, listing the nearest valid names (difflib)."""
    valid = sorted(set(valid))
    near = difflib.get_close_matches(name, valid, n=5, cutoff=0.5)
    if not near:
        near = difflib.get_close_matches(name.upper(), [v.upper() for v in valid], n=5, cutoff=0.4)
        near = [v for v in valid if v.upper() in near]
    hint = f"; nearest: {', '.join(near)}" if near else f"; valid names include: {', '.join(valid[:12])} ..."
    return UnknownActionError(f"unknown {what} {name!r}{hint}")


@dataclass(frozen=True)
class SurfacePush:
    """Skin near `landmark`_l/_r moves along its rest normal by depth * smooth weight."""

    landmark: str
    radius: float
    depth: float


@dataclass(frozen=True)
class Narrowing:
    """Skin near `landmark` moves towards the midline (x = 0) by amount * weight * x."""

    landmark: str
    radius: float
    amount: float


@dataclass(frozen=True)
class Action:
    """One row of the action table: what an action drives at intensity 1.0."""

    code: str                      # "AU12"
    number: int                    # 12
    name: str                      # "Lip-Corner-Puller"
    basis: str
    bilateral: bool
    default_side: str = "both"
    muscles: dict[str, float] = field(default_factory=dict)
    jaw: float = 0.0
    jaw_thrust: float = 0.0        # chin forward, head units
    jaw_sideways: float = 0.0      # chin towards the acting side, head units
    lid_upper: float = 0.0
    lid_lower: float = 0.0
    pose_axis: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pose_angle: float = 0.0
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gaze_yaw: float = 0.0
    gaze_pitch: float = 0.0
    gaze_outward: float = 0.0
    pupil: float = 0.0
    push: SurfacePush | None = None
    narrow: Narrowing | None = None


@dataclass(frozen=True)
class ResolvedAction:
    """An action with the side it acts on ('both', 'l' or 'r')."""

    action: Action
    side: str

    @property
    def key(self) -> str:
        """Canonical name: 'AU12', 'AU12L' or 'AU12R'."""
        return self.action.code + ("" if self.side == "both" else self.side.upper())


def _normal(text: str) -> str:
    return re.sub(r"[\s_\-]+", "", text).lower()


_CODE = re.compile(r"^\s*au[\s_\-]*(\d+)\s*(?:[\s_\-:]*([lr]|left|right|both))?\s*$", re.IGNORECASE)
_NAMED_SIDE = re.compile(r"^(.*?)[\s_\-:]+(l|r|left|right|both)\s*$", re.IGNORECASE)


def _side_word(word: str | None) -> str | None:
    if word is None:
        return None
    word = word.lower()
    return {"l": "l", "left": "l", "r": "r", "right": "r", "both": "both"}[word]


class ActionTable:
    """The action table, loaded from TOML and validated; resolves user names."""

    def __init__(self, actions: Iterable[Action], source: str = "<table>"):
        self.actions: dict[str, Action] = {}
        for action in actions:
            self.actions[action.code] = action
        self.source = source
        self._by_name = {_normal(a.name): a for a in self.actions.values()}
        self._by_number = {a.number: a for a in self.actions.values()}

    # ----------------------------------------------------------------- loading
    @classmethod
    def default(cls) -> ActionTable:
        """The table shipped with the engine (default_table(): read once, immutable)."""
        return default_table()

    @classmethod
    def load(cls, path: str | Path) -> ActionTable:
        """Read and validate a table; errors name the file, the line and what was expected."""
        path = Path(path)
        text, data = read_toml_file(path, "action table")
        actions = [_parse_action(path, text, code, row) for code, row in data.items()]
        if not actions:
            raise FileFormatError(path, None, "no actions: expected tables like [AU12]")
        return cls(actions, str(path))

    # -------------------------------------------------------------- validation
    def check_muscles(self, muscle_names: Iterable[str]) -> None:
        """Every muscle an action names must exist on the head (as name, name_l or name_r)."""
        names = set(muscle_names)
        for action in self.actions.values():
            for muscle in action.muscles:
                if muscle in names or (f"{muscle}_l" in names and f"{muscle}_r" in names):
                    continue
                raise FileFormatError(
                    self.source, _line_of_path(self.source, action.code),
                    f"[{action.code}] names muscle {muscle!r}, which the head does not have; "
                    f"the head's muscles are: {', '.join(sorted(names)) or '(none)'}")

    # -------------------------------------------------------------- resolution
    def names(self) -> list[str]:
        """Every canonical name a user may give: codes, sided codes, descriptive names."""
        out: list[str] = []
        for action in self.actions.values():
            out.append(action.code)
            if action.bilateral:
                out += [action.code + "L", action.code + "R"]
            out.append(action.name)
        return out

    def get(self, code: str) -> Action:
        """The action with this FACS code ('AU12')."""
        try:
            return self.actions[code]
        except KeyError:
            raise unknown_name_error(code, self.names()) from None

    def resolve(self, name: str, side: str | None = None,
                also_valid: Iterable[str] = ()) -> ResolvedAction:
        """Resolve a user's name ('AU12L', 'Lip_Corner_Puller') and optional side.

        `side` ('both', 'l', 'r', 'left', 'right') overrides a side in the name.
        `also_valid` adds names (expressions) to the suggestions of the error.
        """
        if not isinstance(name, str):
            raise UserError(f"action name {name!r}: expected a string like 'AU12' or 'Lip_Corner_Puller'")
        action: Action | None = None
        name_side: str | None = None
        match = _CODE.match(name)
        if match:
            action = self._by_number.get(int(match.group(1)))
            name_side = _side_word(match.group(2))
        else:
            action = self._by_name.get(_normal(name))
            if action is None:
                sided = _NAMED_SIDE.match(name)
                if sided:
                    action = self._by_name.get(_normal(sided.group(1)))
                    name_side = _side_word(sided.group(2))
        if action is None and _normal(name) == "eyestrack":
            raise UnknownActionError(f"{name!r} (Eyes-Track, AU61-66 in the thesis) takes a target, not an "
                                     "intensity: give the gaze target (x, y, z) to the engine, and use "
                                     "AU61-AU66 to turn the eyes from it")
        if action is None:
            raise unknown_name_error(name, list(self.names()) + list(also_valid))
        if side is not None:
            try:
                name_side = _side_word(side)
            except KeyError:
                raise UserError(f"side {side!r} for {name!r}: expected both, left or right") from None
        if name_side is None:
            name_side = action.default_side
        if name_side != "both" and not action.bilateral:
            raise UserError(f"{action.code} ({action.name}) acts on both sides only; "
                            f"{name!r} asks for one side")
        return ResolvedAction(action, name_side)


@cache
def default_table() -> ActionTable:
    """faces_core/data/au_table.toml, read and checked on first use and kept."""
    return ActionTable.load(DEFAULT_TABLE)


# ------------------------------------------------------------------ parsing
_FIELDS = {"name", "basis", "bilateral", "default_side", "muscles", "jaw", "jaw_thrust", "jaw_sideways", "lids", "pose",
           "gaze", "pupil", "push", "narrow"}


def _line_of_path(path: str, code: str) -> int | None:
    """The line of the table header [code] in the table file, if it can still be read."""
    try:
        return toml_line(read_text_file(Path(path), "action table"), table=code)
    except UserError:
        return None


def _parse_action(path: Path, text: str, code: str, row: object) -> Action:
    line = toml_line(text, table=code)

    def fail(message: str) -> FileFormatError:
        return FileFormatError(path, line, f"[{code}] {message}")

    match = re.fullmatch(r"AU(\d+)", code)
    if not match:
        raise fail("expected a table named by a FACS code like [AU12]")
    if not isinstance(row, dict):
        raise fail("expected a table of fields")
    unknown = set(row) - _FIELDS
    if unknown:
        raise fail(f"unknown field(s) {', '.join(sorted(unknown))}; expected some of "
                   f"{', '.join(sorted(_FIELDS))}")

    def number(value: object, what: str) -> float:
        if not is_number(value):
            raise fail(f"{what} must be a number, got {value!r}")
        return float(value)

    def vector(value: object, what: str) -> tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != 3:
            raise fail(f"{what} must be a list of 3 numbers, got {value!r}")
        x, y, z = (number(v, what) for v in value)
        return (x, y, z)

    def subtable(key: str, allowed: set[str]) -> dict:
        value = row.get(key, {})
        if not isinstance(value, dict):
            raise fail(f"{key} must be an inline table like {key} = {{ ... }}")
        extra = set(value) - allowed
        if extra:
            raise fail(f"{key} has unknown key(s) {', '.join(sorted(extra))}; "
                       f"expected {', '.join(sorted(allowed))}")
        return value

    name = row.get("name")
    if not isinstance(name, str) or not name.strip():
        raise fail("needs a name (a string like \"Lip-Corner-Puller\")")
    basis = row.get("basis", "")
    if not isinstance(basis, str):
        raise fail("basis must be a string")
    bilateral = row.get("bilateral", False)
    if not isinstance(bilateral, bool):
        raise fail("bilateral must be true or false")
    default_side = row.get("default_side", "both")
    if default_side not in SIDES:
        raise fail(f"default_side must be one of {', '.join(SIDES)}, got {default_side!r}")
    if default_side != "both" and not bilateral:
        raise fail("default_side needs bilateral = true")

    muscles_raw = row.get("muscles", {})
    if not isinstance(muscles_raw, dict):
        raise fail("muscles must be an inline table like muscles = { zygomaticus_major = 1.0 }")
    muscles = {}
    for muscle, gain in muscles_raw.items():
        gain = number(gain, f"muscles.{muscle}")
        if gain < 0:
            raise fail(f"muscles.{muscle} gain must be >= 0, got {gain}")
        muscles[muscle] = gain

    lids = subtable("lids", {"upper", "lower"})
    pose = subtable("pose", {"axis", "angle", "translate"})
    gaze = subtable("gaze", {"yaw", "pitch", "outward"})
    axis = vector(pose["axis"], "pose.axis") if "axis" in pose else (0.0, 0.0, 0.0)
    angle = number(pose.get("angle", 0.0), "pose.angle")
    if angle and not any(axis):
        raise fail("pose.angle needs a non-zero pose.axis")
    if any(axis):
        norm = sum(a * a for a in axis) ** 0.5
        axis = (axis[0] / norm, axis[1] / norm, axis[2] / norm)

    def zone(key: str, kind: type, amount_key: str):
        value = subtable(key, {"landmark", "radius", amount_key})
        if not value:
            return None
        if not isinstance(value.get("landmark"), str):
            raise fail(f"{key}.landmark must be a landmark name (string)")
        radius = number(value.get("radius"), f"{key}.radius")
        if radius <= 0:
            raise fail(f"{key}.radius must be > 0")
        return kind(value["landmark"], radius, number(value.get(amount_key), f"{key}.{amount_key}"))

    return Action(
        code=code, number=int(match.group(1)), name=name.strip(), basis=basis.strip(),
        bilateral=bilateral, default_side=default_side, muscles=muscles,
        jaw=number(row.get("jaw", 0.0), "jaw"),
        jaw_thrust=number(row.get("jaw_thrust", 0.0), "jaw_thrust"),
        jaw_sideways=number(row.get("jaw_sideways", 0.0), "jaw_sideways"),
        lid_upper=number(lids.get("upper", 0.0), "lids.upper"),
        lid_lower=number(lids.get("lower", 0.0), "lids.lower"),
        pose_axis=axis, pose_angle=angle,
        translate=vector(pose["translate"], "pose.translate") if "translate" in pose else (0.0, 0.0, 0.0),
        gaze_yaw=number(gaze.get("yaw", 0.0), "gaze.yaw"),
        gaze_pitch=number(gaze.get("pitch", 0.0), "gaze.pitch"),
        gaze_outward=number(gaze.get("outward", 0.0), "gaze.outward"),
        pupil=number(row.get("pupil", 0.0), "pupil"),
        push=zone("push", SurfacePush, "depth"),
        narrow=zone("narrow", Narrowing, "amount"),
    )
