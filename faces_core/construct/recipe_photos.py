"""The photographs a head was modelled against, as its conformation recipe records them.

A recipe may hold `[[photo]]` tables beside its `[[step]]` tables (a recipe without them
reads as before; `faces head conform` checks them and leaves the head alone)::

    [[photo]]
    name = "photos/front.jpg"       # the photograph, a file of the studio's workspace
    mode = "front"                  # front or side
    angle = 0.0                     # the view it was taken from: degrees about the vertical
    opacity = 0.5                   # how strongly it shows, 0 to 1
    place = "over"                  # over or behind the head
    points = [[212.0, 301.5], [388.0, 298.0]]   # the two points clicked on it, in its pixels
    on = [[-0.112, 0.1], [0.112, 0.1]]          # where they were put in the view, head units

`points` and `on` are left out of a photograph shown but not yet aligned. Each field is
declared once in `PHOTO_FIELDS`; a bad one is a FileFormatError naming file and line.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from faces_base.errors import FileFormatError
from faces_base.fields import Choice, FieldError, Number, Text, is_number, shown, unknown_key
from faces_base.textfile import toml_line

MODES = ("front", "side")
PLACES = ("over", "behind")
MAX_PHOTOS = 32


@dataclass(frozen=True)
class PointPair:
    """Two distinct [x, y] points, each coordinate within [lo, hi]."""

    lo: float
    hi: float
    noun: str = "two [x, y] points"

    def describe(self) -> str:
        return f"{self.noun} with coordinates in [{self.lo:g}, {self.hi:g}]"

    def check(self, value: Any) -> tuple[tuple[float, float], tuple[float, float]]:
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(p, list) and len(p) == 2 and all(is_number(c) for c in p) for p in value)
                or not all(self.lo <= c <= self.hi for p in value for c in p)):
            raise FieldError(f"expected {self.describe()}, got {shown(value)}")
        (a, b), (c, d) = value
        if (a, b) == (c, d):
            raise FieldError(f"expected two different points, got {shown(value)} twice the same")
        return (float(a), float(b)), (float(c), float(d))


class PhotoError(FieldError):
    """A [[photo]] table that does not fit; `key` is the field at fault (None: the table)."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


#: field -> (spec, required)
PHOTO_FIELDS: dict[str, tuple[Any, bool]] = {
    "name": (Text(200, "a photograph's workspace name"), True),
    "mode": (Choice(MODES), False),
    "angle": (Number(-180.0, 180.0, noun="an angle in degrees"), False),
    "opacity": (Number(0.0, 1.0, noun="an opacity"), False),
    "place": (Choice(PLACES), False),
    "points": (PointPair(0.0, 8000.0, "two [x, y] photograph pixels"), False),
    "on": (PointPair(-2.0, 2.0, "two [x, y] view positions in head units"), False),
}


def check_photo(table: Any, where: str = "photo") -> dict[str, Any]:
    """One [[photo]] table as the program uses it, or FieldError naming the field; `points`
    and `on` come together or not at all (PhotoError otherwise)."""
    if not isinstance(table, dict):
        raise PhotoError(f"{where}: expected a table of {', '.join(PHOTO_FIELDS)}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key not in PHOTO_FIELDS:
            raise PhotoError(f"{where}: {key!r} {unknown_key(key, list(PHOTO_FIELDS), '[[photo]]')}", key)
        try:
            out[key] = PHOTO_FIELDS[key][0].check(value)
        except FieldError as exc:
            raise PhotoError(f"{where}: {key}: {exc}", key) from None
    missing = [key for key, (_, required) in PHOTO_FIELDS.items() if required and key not in out]
    if missing:
        raise PhotoError(f"{where}: missing {', '.join(missing)}")
    if ("points" in out) != ("on" in out):
        raise PhotoError(f"{where}: points and on go together (the clicked points and where they were put)")
    return out


def photo_tables(path: str | Path, text: str, data: dict[str, Any]) -> list[dict[str, Any]]:
    """The checked [[photo]] tables of a recipe's TOML (`text` finds the lines for errors)."""
    tables = data.get("photo", [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise FileFormatError(path, toml_line(text, table="photo"), "expected [[photo]] tables")
    if len(tables) > MAX_PHOTOS:
        raise FileFormatError(path, None, f"{len(tables)} photographs; a recipe holds at most {MAX_PHOTOS}")
    out, names = [], set()
    for k, table in enumerate(tables):
        header = toml_line(text, table="photo", nth=k)
        try:
            photo = check_photo(table, f"photo {k + 1}")
        except PhotoError as exc:
            line = toml_line(text, table="photo", key=exc.key, nth=k) if exc.key else None
            raise FileFormatError(path, line or header, str(exc)) from None
        if photo["name"] in names:
            raise FileFormatError(path, header, f"photo {k + 1}: {photo['name']} is named twice")
        names.add(photo["name"])
        out.append(photo)
    return out


def photo_toml(photos: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Photographs as [[photo]] tables for tomli_w (points as lists)."""
    tables = []
    for photo in photos:
        table = {key: photo[key] for key in PHOTO_FIELDS if photo.get(key) is not None}
        for key in ("points", "on"):
            if key in table:
                table[key] = [[float(c) for c in p] for p in table[key]]
        tables.append(table)
    return tables
