"""The dataset sampler: sample k depends on (seed, k) alone, and the AUs it draws follow
the expression library rather than a uniform spread."""
from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from faces_base.errors import UserError
from rig.farm.sampler import Sampler, facial_aus, parse_aus, parse_pose


def base(key):
    return key.rstrip("LR") if key[-1] in "LR" and key[:-1].startswith("AU") else key


def test_a_sample_depends_only_on_seed_and_index():
    sampler = Sampler(7, "random", gaze=True, lights=True)
    assert [sampler.sample(k) for k in (5, 2, 9)] == [Sampler(7, "random", gaze=True, lights=True).sample(k)
                                                     for k in (5, 2, 9)]
    assert sampler.sample(5) != Sampler(8, "random").sample(5)


def test_random_aus_co_occur_as_in_the_library():
    sampler = Sampler(1, "random")
    samples = [{base(k) for k in sampler.sample(k).actions} for k in range(3000)]
    with_6 = [s for s in samples if "AU6" in s]
    without_6 = [s for s in samples if "AU6" not in s]
    # AU12 comes with AU6 in happiness: far likelier beside AU6 than without it.
    assert np.mean(["AU12" in s for s in with_6]) > 2 * np.mean(["AU12" in s for s in without_6])
    counts = np.array([sum(au in s for s in samples) for au in facial_aus()])
    assert counts.max() > 3 * np.median(counts)          # not uniform over the AUs


def test_intensities_are_not_uniform_and_some_faces_are_lopsided():
    sampler = Sampler(2, "random")
    values, lopsided = [], 0
    for k in range(2000):
        actions = sampler.sample(k).actions
        values += list(actions.values())
        lopsided += any(key.endswith("L") for key in actions) and any(key.endswith("R") for key in actions)
    hist, _ = np.histogram(values, bins=5, range=(0, 1))
    assert hist.max() > 2 * hist.min()
    assert 0.15 < lopsided / 2000 < 0.35


def test_combinations_walk_every_pair_and_expressions_name_themselves():
    aus = parse_aus("1,2,12")
    sampler = Sampler(3, "combinations", aus=tuple(aus))
    pairs = {tuple(sorted({base(k) for k in sampler.sample(k).actions})) for k in range(3)}
    assert pairs == {tuple(sorted(p)) for p in combinations(aus, 2)}
    named = Sampler(3, "expressions").sample(0)
    assert named.expression and 0.15 <= named.expression_strength <= 1.0


def test_bad_options_are_one_line_errors():
    with pytest.raises(UserError, match="unknown action unit '99'"):
        parse_aus("1,99")
    with pytest.raises(UserError, match="--pose"):
        parse_pose("yaw=10")
    with pytest.raises(UserError, match="--sampler"):
        Sampler(1, "uniform")
    assert parse_pose("yaw=-5:5")["yaw"] == (-5.0, 5.0)
    assert parse_aus("01,AU12,12") == ["AU1", "AU12"]
