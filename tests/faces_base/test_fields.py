"""The declarative field checks every file format and message protocol of the rig shares."""
from __future__ import annotations

import math

import pytest

from faces_base.fields import (Choice, FieldError, Flag, Number, NumberPair, Text, Whole, is_number, nearest,
                               unknown_key)


@pytest.mark.parametrize("value, expected", [
    (1, True), (0.5, True), (-3, True), (True, False), (False, False), ("1", False), (None, False),
    (math.nan, False), (math.inf, False), ([1], False),
])
def test_is_number_is_a_finite_int_or_float_never_a_bool(value, expected):
    assert is_number(value) is expected


@pytest.mark.parametrize("spec, value, message", [
    (Number(0.0, 1.0), 1.5, "expected a number in [0, 1], got 1.5"),
    (Number(0.0, 1.0), True, "expected a number in [0, 1], got True"),
    (Number(0.0, math.inf, lo_open=True, noun="a cutoff in Hz"), 0, "expected a cutoff in Hz > 0, got 0"),
    (Number(0.0, 180.0, lo_open=True, hi_open=True, noun="an angle"), 180.0,
     "expected an angle in (0, 180), got 180.0"),
    (Whole(1, 16, "a channel"), 17, "expected a channel in [1, 16], got 17"),
    (Whole(1, 16, "a channel"), 2.0, "expected a channel in [1, 16], got 2.0"),
    (Choice(("pickup", "jump", "scale")), "jumps", "expected one of: pickup, jump, scale; got 'jumps' "
                                                   "(did you mean 'jump'?)"),
    (Choice(("a", "b")), 3, "expected one of: a, b; got 3"),
    (Text(5), "toolong", "expected text of at most 5 characters, got 7"),
    (Text(), 3, "expected text, got int 3"),
    (Flag(), 1, "expected true or false, got 1"),
    (NumberPair(-1.0, 1.0), [0.0, 1.5], "expected [low, high] numbers with low < high within [-1, 1], got [0.0, 1.5]"),
    (NumberPair(), [1.0, 0.0], "expected [low, high] numbers with low < high, got [1.0, 0.0]"),
])
def test_a_value_outside_its_field_says_what_was_expected_and_what_came(spec, value, message):
    with pytest.raises(FieldError) as err:
        spec.check(value)
    assert str(err.value) == message


def test_good_values_come_back_as_the_program_uses_them():
    assert Number(0.0, 1.0).check(1) == 1.0 and isinstance(Number(0.0, 1.0).check(1), float)
    assert Number(0.0, 1.0, nullable=True).check(None) is None
    assert NumberPair().check([0, 2]) == (0.0, 2.0)
    assert Whole(0, 9).check(9) == 9 and Flag().check(False) is False and Choice(("x",)).check("x") == "x"


def test_a_misspelling_suggests_the_nearest_word():
    assert nearest("ease_out", ("ease-in", "ease-out")) == "ease-out"
    assert nearest("zzz", ("ease-in", "ease-out")) is None
    assert unknown_key("dead_zon", ("input", "dead_zone"), "[[control]]") == \
        "unknown (did you mean 'dead_zone'?); [[control]] takes input, dead_zone"
