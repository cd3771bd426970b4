"""Declarative field checks: what a value in a file or a message may be, said once.

A file format or a message protocol lists its fields as specs (`Number`, `Whole`,
`Choice`, `Text`, `Flag`, `NumberPair`, `WholePair`); `spec.check(value)` returns the value as the
program uses it or raises `FieldError` with a phrase saying what was expected and what
came ("expected a number in [0, 1], got 1.5"). The caller puts the phrase where its
own errors go (a file's line, a message's action), so every format reads alike.
`spec.describe()` is the same expectation for reference pages.

A table of such fields (a mapping file's [[control]], a HID output field) declares each
of its keys as a `Key`: its field, its default (`REQUIRED` when it must be given) and one
line of what it does, from which the reference pages' key tables are made.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any


class FieldError(ValueError):
    """A value that does not fit its field; the text is one phrase, "expected ..., got ..."."""


def is_number(value: object) -> bool:
    """A real number as TOML or JSON give it: an int or a finite float, never a bool."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return math.isfinite(value)


def is_whole(value: object) -> bool:
    """A whole number (an int, never a bool)."""
    return isinstance(value, int) and not isinstance(value, bool)


def shown(value: object, limit: int = 60) -> str:
    """A value as an error message quotes it, cut short."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def nearest(word: object, choices: tuple[str, ...] | list[str]) -> str | None:
    """The choice a misspelt `word` most likely meant (difflib), or None."""
    if not isinstance(word, str):
        return None
    found = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    if not found:
        found = difflib.get_close_matches(word.lower().replace("_", "-"), list(choices), n=1, cutoff=0.6)
    return found[0] if found else None


def one_of(word: object, choices: tuple[str, ...] | list[str]) -> str:
    """"expected one of: a, b, c; got 'x'", with the nearest choice suggested."""
    hint = nearest(word, choices)
    suggestion = f" (did you mean {hint!r}?)" if hint else ""
    return f"expected one of: {', '.join(choices)}; got {shown(word)}{suggestion}"


def interval(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """[0, 1], (0, 180), > 0, >= 0 ..."""
    if hi == math.inf:
        return f"> {lo:g}" if lo_open else f">= {lo:g}"
    if lo == -math.inf:
        return f"< {hi:g}" if hi_open else f"<= {hi:g}"
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


@dataclass(frozen=True)
class Number:
    """A real number within bounds; `noun` names what it is ("a cutoff in Hz")."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    noun: str = "a number"
    nullable: bool = False

    def within(self, value: float) -> bool:
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    def describe(self) -> str:
        if (self.lo, self.hi) == (-math.inf, math.inf):
            return self.noun
        bounds = interval(self.lo, self.hi, self.lo_open, self.hi_open)
        finite = math.isfinite(self.lo) and math.isfinite(self.hi)
        return f"{self.noun} {'in ' if finite else ''}{bounds}"

    def check(self, value: Any) -> float | None:
        if value is None and self.nullable:
            return None
        if not is_number(value) or not self.within(value):
            raise FieldError(f"expected {self.describe()}, got {shown(value)}")
        return float(value)


@dataclass(frozen=True)
class Whole:
    """A whole number within [lo, hi]."""

    lo: int
    hi: int
    noun: str = "a whole number"

    def describe(self) -> str:
        return f"{self.noun} in [{self.lo}, {self.hi}]"

    def check(self, value: Any) -> int:
        if not is_whole(value) or not self.lo <= value <= self.hi:
            raise FieldError(f"expected {self.describe()}, got {shown(value)}")
        return value


@dataclass(frozen=True)
class Choice:
    """One word of a fixed list, spelt exactly; a near miss is suggested."""

    choices: tuple[str, ...]

    def describe(self) -> str:
        return "one of " + ", ".join(self.choices)

    def check(self, value: Any) -> str:
        if not isinstance(value, str) or value not in self.choices:
            raise FieldError(one_of(value, self.choices))
        return value


@dataclass(frozen=True)
class Text:
    """Text of at most `max_len` characters (`noun` names what it is)."""

    max_len: int = 200
    noun: str = "text"

    def describe(self) -> str:
        return self.noun

    def check(self, value: Any) -> str:
        if not isinstance(value, str):
            raise FieldError(f"expected {self.noun}, got {type(value).__name__} {shown(value)}")
        if len(value) > self.max_len:
            raise FieldError(f"expected {self.noun} of at most {self.max_len} characters, got {len(value)}")
        return value


@dataclass(frozen=True)
class Flag:
    """true or false."""

    def describe(self) -> str:
        return "true or false"

    def check(self, value: Any) -> bool:
        if not isinstance(value, bool):
            raise FieldError(f"expected true or false, got {shown(value)}")
        return value


@dataclass(frozen=True)
class NumberPair:
    """[low, high]: two numbers with low < high, both within [lo, hi]."""

    lo: float = -math.inf
    hi: float = math.inf
    noun: str = "[low, high] numbers with low < high"

    def describe(self) -> str:
        bounds = "" if (self.lo, self.hi) == (-math.inf, math.inf) else f" within {interval(self.lo, self.hi)}"
        return self.noun + bounds

    def check(self, value: Any) -> tuple[float, float]:
        if (not isinstance(value, list) or len(value) != 2 or not all(is_number(v) for v in value)
                or not value[0] < value[1] or not self.lo <= value[0] or not value[1] <= self.hi):
            raise FieldError(f"expected {self.describe()}, got {shown(value)}")
        return float(value[0]), float(value[1])


@dataclass(frozen=True)
class WholePair:
    """[low, high]: two whole numbers with low < high, both within [lo, hi]."""

    lo: int
    hi: int
    noun: str = "[low, high] whole numbers with low < high"

    def describe(self) -> str:
        return f"{self.noun} within [{self.lo}, {self.hi}]"

    def check(self, value: Any) -> tuple[int, int]:
        if (not isinstance(value, list) or len(value) != 2 or not all(is_whole(v) for v in value)
                or not value[0] < value[1] or not self.lo <= value[0] or not value[1] <= self.hi):
            raise FieldError(f"expected {self.describe()}, got {shown(value)}")
        return value[0], value[1]


Field = Number | Whole | Choice | Text | Flag | NumberPair | WholePair


def unknown_key(key: str, known: tuple[str, ...] | list[str], where: str) -> str:
    """"unknown; [[control]] takes input, target, ..." with the nearest key suggested."""
    hint = nearest(key, known)
    suggestion = f" (did you mean {hint!r}?)" if hint else ""
    return f"unknown{suggestion}; {where} takes {', '.join(known)}"


#: the default of a key that must be given
REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One key of a table: its check (None: checked with the rest of the file), default, meaning."""

    field: Field | None
    default: object
    doc: str
    #: the type as the reference page says it, when the field does not say it
    kind: str = ""
    #: the default as the reference page says it, when it is not a value ("the file's name")
    default_text: str = ""

    def check(self, value: object) -> object:
        return value if self.field is None else self.field.check(value)

    @property
    def type(self) -> str:
        return self.kind or self.field.describe()

    @property
    def shown_default(self) -> str:
        """The default as a reference page's table says it ("required", "none", "[0, 1]")."""
        if self.default_text:
            return self.default_text
        value = self.default
        if value is REQUIRED:
            return "required"
        if value is None:
            return "none"
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, str):
            return f'"{value}"'
        if isinstance(value, tuple):
            return "[" + ", ".join(f"{v:g}" for v in value) + "]"
        return f"{value:g}" if isinstance(value, float) else str(value)
