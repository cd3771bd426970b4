"""Resolving intensities: the per-frame fast path (a matrix per set of names) gives
exactly what the name-by-name checking path gives, and bad input the same errors."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import Engine, load_head
from faces_core.engine.actions import UnknownActionError
from faces_core.engine.engine import DRIVE_MATRICES_KEPT
from faces_base.errors import UserError


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def test_the_fast_path_equals_the_checking_path(engine):
    rng = np.random.default_rng(11)
    pool = engine.action_names() + [f"{c}{s}" for c in engine.codes for s in "LR"
                                    if engine.table.actions[c].bilateral]
    for _ in range(40):
        names = rng.choice(pool, size=int(rng.integers(1, 25)), replace=False)
        values = {str(n): float(v) for n, v in zip(names, rng.uniform(-0.3, 1.3, len(names)))}
        fast = engine.intensities(values)
        assert np.array_equal(fast, np.clip(fast, 0.0, 1.0))
        assert np.abs(fast - engine._intensities_checked(values)).max() < 1e-12


def test_a_repeated_set_of_names_reuses_its_matrix_with_new_values(engine):
    first = engine.intensities({"AU12": 0.2, "happiness": 0.1})
    again = engine.intensities({"AU12": 0.9, "happiness": 0.4})
    assert again[0, engine.codes.index("AU12")] > first[0, engine.codes.index("AU12")]
    assert np.abs(again - engine._intensities_checked({"AU12": 0.9, "happiness": 0.4})).max() < 1e-12


def test_values_the_fast_path_does_not_take_still_resolve_or_fail_clearly(engine):
    assert np.array_equal(engine.intensities({"AU12": "0.5"}), engine.intensities({"AU12": 0.5}))
    with pytest.raises(UserError, match="must be a number"):
        engine.intensities({"AU12": None})
    with pytest.raises(UserError, match="must be finite"):
        engine.intensities({"AU12": float("nan")})
    with pytest.raises(UserError, match="must be strings"):
        engine.intensities({12: 0.5})


def test_errors_come_in_the_order_of_the_names(engine):
    with pytest.raises(UserError, match="must be a number"):
        engine.intensities({"AU12": "lots", "AU999": 0.5})
    with pytest.raises(UnknownActionError, match="nearest: AU9"):
        engine.intensities({"AU999": 0.5, "AU12": "lots"})
    with pytest.raises(UnknownActionError, match="happiness"):
        engine.intensities({"AU1": 0.3, "hapiness": 0.5})


def test_only_a_bounded_number_of_name_sets_is_kept():
    engine = Engine(load_head())
    for code in engine.codes[: DRIVE_MATRICES_KEPT + 10]:
        engine.intensities({code: 0.5})
    assert len(engine._drive_matrices) == DRIVE_MATRICES_KEPT
