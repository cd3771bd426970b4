import math

import pytest

from faces_core.animate import laws
from faces_base.errors import UserError


@pytest.mark.parametrize("name, half", [
    ("linear", 0.5),
    ("accelerate", 1 - math.cos(math.pi / 4)),
    ("decelerate", math.sin(math.pi / 4)),
    ("accelerate-decelerate", 0.5),
])
def test_law_values_at_0_half_1(name, half):
    fn = laws.law(name)
    assert fn(0.0) == pytest.approx(0.0, abs=1e-12)
    assert fn(0.5) == pytest.approx(half)
    assert fn(1.0) == pytest.approx(1.0)
    assert laws.interpolate(2.0, 4.0, 0.5, name) == pytest.approx(2.0 + 2.0 * half)


# SPEC 6, written out again here so a law changed in the code disagrees with its formula.
SPEC6 = {
    "linear": lambda u: u,
    "accelerate": lambda u: 1 - math.cos(u * math.pi / 2),
    "decelerate": lambda u: math.sin(u * math.pi / 2),
    "accelerate-decelerate": lambda u: (1 - math.cos(math.pi * u)) / 2,
}


def test_every_law_is_its_spec_formula_on_a_dense_grid():
    assert set(SPEC6) == set(laws.LAW_NAMES)
    grid = [i / 1000 for i in range(1001)]
    for name, formula in SPEC6.items():
        fn = laws.law(name)
        for u in grid:
            expected = formula(u)
            assert fn(u) == pytest.approx(expected, abs=1e-12), (name, u)
            assert laws.fraction(u, name) == pytest.approx(expected, abs=1e-12), (name, u)
            assert laws.interpolate(-1.0, 3.0, u, name) == pytest.approx(-1.0 + 4.0 * expected, abs=1e-12), (name, u)


@pytest.mark.parametrize("name", laws.LAW_NAMES)
def test_laws_rise_monotonically(name):
    values = [laws.fraction(i / 200, name) for i in range(201)]
    assert all(b > a for a, b in zip(values, values[1:]))
    assert values[0] == 0.0 and values[-1] == 1.0


def test_shapes_differ_as_named():
    assert laws.fraction(0.25, "accelerate") < 0.25 < laws.fraction(0.25, "decelerate")
    assert laws.fraction(0.25, "accelerate-decelerate") < 0.25
    assert laws.fraction(0.75, "accelerate-decelerate") > 0.75


def test_endpoints_exact_and_clamped():
    assert laws.interpolate(0.3, 0.9, 1.0, "accelerate") == 0.9
    assert laws.interpolate(0.3, 0.9, 0.0, "decelerate") == 0.3
    assert laws.interpolate(0.3, 0.9, 1.7, "linear") == 0.9
    assert laws.interpolate(0.3, 0.9, -2.0, "linear") == 0.3


def test_names_are_forgiving_about_case_and_underscores():
    assert laws.canonical_law("Accelerate_Decelerate") == "accelerate-decelerate"


def test_unknown_law_lists_valid_names():
    with pytest.raises(UserError) as info:
        laws.law("fast")
    message = str(info.value)
    assert "'fast'" in message
    for name in laws.LAW_NAMES:
        assert name in message
    assert isinstance(info.value, KeyError)


def test_progress():
    assert laws.progress(15, 10, 20) == 0.5
    assert laws.progress(5, 10, 20) == 0.0
    assert laws.progress(25, 10, 20) == 1.0
    assert laws.progress(10, 10, 10) == 1.0
    assert laws.progress(9, 10, 10) == 0.0
