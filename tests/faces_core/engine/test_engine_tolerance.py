"""The engine's frames against the per-vertex reference muscles, within a pinned tolerance,
and frames of held intensities equal to frames computed afresh, bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import load_head
from faces_core.engine import compiled
from faces_core.head.subdivide import subdivide_to
from faces_core.engine.engine import EYE_GROUPS, Engine, _side_fade
from rig.benchmarks.muscle_reference import REFERENCE

# Largest difference (head units; the head is about 0.4 wide) accepted between the engine's
# muscles and the per-vertex reference on the default head (docs/engine-speed.md): the
# compiled pulls evaluate the same formulas with series and fitted polynomials within 1e-13
# of arccos and cosine (test_engine_fast_path.py), and the zones culled at rest miss nothing
# the reference moves. Measured: 2.8e-16.
REFERENCE_TOLERANCE = 1e-12
ONE_SIDE = {"AU12L": 0.9, "AU6L": 0.7, "AU4L": 0.6, "AU1L": 0.5, "AU20L": 0.6, "AU10L": 0.4,
            "AU15L": 0.5, "AU2L": 0.4, "AU13L": 0.5, "AU14L": 0.4}
MIDLINE = {"AU23": 0.7, "AU12L": 0.5}   # the lip's sphincter (a midline muscle), after one side
STRONG = {code: 1.0 for code in ONE_SIDE}   # one side's muscles at full pull: the widest cones reached


@pytest.fixture(scope="module")
def engine() -> Engine:
    return Engine(load_head())


def reference_muscles(engine: Engine, tension: np.ndarray) -> np.ndarray:
    """Every muscle in the head's order with the per-vertex reference, on its whole domain,
    with the engine's per-vertex factor: soft domain, share of its side, none on the eyes."""
    head = engine.head
    on_eyes = np.zeros(head.vertex_count, dtype=bool)
    for group in EYE_GROUPS:
        if group in head.groups:
            on_eyes[head.groups[group]] = True
    rest = head.positions.astype(np.float64)
    out = rest.copy()
    for muscle, t in zip(head.muscles, tension.tolist()):
        if t <= 0.0:
            continue
        side = muscle.side or (muscle.name[-1] if muscle.name[-2:] in ("_l", "_r") else "")
        weights = head.weights.get(muscle.group)
        gain = np.ones(head.vertex_count) if weights is None else np.asarray(weights, dtype=np.float64).copy()
        if side in ("l", "r"):
            gain *= _side_fade(rest[:, 0], side)
        gain[on_eyes] = 0.0
        domain = np.unique(np.asarray(head.group(muscle.group), dtype=np.int64))
        out = REFERENCE[muscle.kind](out, muscle, t, head.elasticity, domain, gain)
    return out


@pytest.mark.parametrize("values", [ONE_SIDE, MIDLINE, STRONG], ids=["one side", "midline", "strong"])
def test_engine_muscles_match_the_per_vertex_reference_within_the_tolerance(engine, values):
    # One side and the midline only: no left/right pair pulls together, so the engine's
    # pairs (both from the same positions) and the reference (one after another) agree.
    tension = engine.tensions(engine.intensities(values))
    assert (tension > 0).sum() >= 2
    pos = engine._rest.copy()
    engine._contract_muscles(pos, tension)
    expected = reference_muscles(engine, tension)
    moved = np.abs(expected - engine._rest).max()
    assert moved > 0.005                     # the face really moved
    assert np.abs(pos - expected).max() <= REFERENCE_TOLERANCE


def test_a_held_frame_is_the_frame_computed_afresh(engine):
    values = {"happiness": 0.7, "AU4": 0.5, "AU26": 0.3, "AU20L": 0.6}
    first = engine.evaluate(values, gaze=(0.1, 0.0, 1.5), pupil=0.4)
    held = engine.evaluate(dict(values), gaze=(0.1, 0.0, 1.5), pupil=0.4)
    fresh = Engine(engine.head).evaluate(values, gaze=(0.1, 0.0, 1.5), pupil=0.4)
    for frame in (first, held):
        assert np.array_equal(frame.positions, fresh.positions)
        assert np.array_equal(frame.normals, fresh.normals)
        assert np.array_equal(frame.compression, fresh.compression)
    held.compression[:] = 1.0                # frames are the caller's to change
    assert np.array_equal(engine.evaluate(values, gaze=(0.1, 0.0, 1.5), pupil=0.4).compression,
                          fresh.compression)


def test_held_intensities_still_follow_a_new_gaze_and_a_changed_intensity(engine):
    values = {"happiness": 0.7, "AU4": 0.5}
    engine.evaluate(values, gaze=(0.0, 0.0, 2.0))
    looked = engine.evaluate(values, gaze=(0.4, 0.1, 1.2))
    assert np.array_equal(looked.positions, Engine(engine.head).evaluate(values, gaze=(0.4, 0.1, 1.2)).positions)
    changed = {"happiness": 0.7, "AU4": 0.9}
    frame = engine.evaluate(changed, gaze=(0.4, 0.1, 1.2))
    assert np.array_equal(frame.positions, Engine(engine.head).evaluate(changed, gaze=(0.4, 0.1, 1.2)).positions)
    assert not np.array_equal(frame.positions, looked.positions)


@pytest.mark.skipif(not compiled.AVAILABLE or compiled.get_num_threads() < 2, reason="needs numba and two threads")
def test_threaded_muscles_give_the_same_frame_bit_for_bit():
    head = subdivide_to(load_head(), 17_000)
    one, two = Engine(head), Engine(head, threads=2)
    stages = [s for s in two._segments if isinstance(s, compiled.CompiledStage)]
    assert stages and all(s.threads == 2 for s in stages)
    values = {"happiness": 0.8, "AU4": 0.6, "AU26": 0.4, "AU20L": 0.7, "AU23": 0.3}
    a, b = one.evaluate(values, gaze=(0.1, 0.0, 1.5)), two.evaluate(values, gaze=(0.1, 0.0, 1.5))
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.compression, b.compression)
    assert np.abs(a.positions - head.positions).max() > 0.005
