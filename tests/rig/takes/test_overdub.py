"""Overdub: write, touch, latch, trim, punch ranges; the other targets left as they were."""
from __future__ import annotations

import numpy as np
import pytest

from faces_base.errors import UserError
from faces_core.animate.sequence import FacialSequence
from rig.takes.overdub import merge_track, overdub_sequence, parse_punch, target_values, touched_frames

N = 100
BASE = np.linspace(0.0, 0.5, N)
NEW = np.full(N, 0.9)


def _moving(*ranges):
    m = np.zeros(N, dtype=bool)
    for a, b in ranges:
        m[a:b] = True
    return m


def test_write_replaces_and_punch_limits_it():
    assert np.array_equal(merge_track(BASE, NEW, _moving(), "write"), NEW)
    out = merge_track(BASE, NEW, _moving(), "write", punch=(20, 39))
    assert np.array_equal(out[20:40], NEW[20:40])
    assert np.array_equal(out[:20], BASE[:20]) and np.array_equal(out[40:], BASE[40:])


def test_touch_replaces_while_moving_and_glides_back():
    out = merge_track(BASE, NEW, _moving((30, 50)), "touch", glide_frames=10)
    assert np.array_equal(out[:30], BASE[:30])
    assert np.array_equal(out[30:50], NEW[30:50])
    glide = out[50:59]
    assert np.all(np.diff(glide) < 0) and np.all(glide < 0.9) and np.all(glide > BASE[50:59])
    assert np.array_equal(out[59:], BASE[59:])          # back on the script's curve


def test_latch_replaces_from_the_first_touch_on():
    out = merge_track(BASE, NEW, _moving((30, 35)), "latch")
    assert np.array_equal(out[:30], BASE[:30]) and np.array_equal(out[30:], NEW[30:])
    out = merge_track(BASE, NEW, _moving((30, 35)), "latch", punch=(0, 59))
    assert np.array_equal(out[30:60], NEW[30:60]) and np.array_equal(out[60:], BASE[60:])
    out = merge_track(BASE, NEW, _moving((70, 75)), "latch", punch=(0, 59))
    assert np.array_equal(out, BASE)                    # touched only outside the punch


def test_trim_adds_the_offset():
    offset = np.full(N, 0.1)
    out = merge_track(BASE, offset, _moving(), "trim", punch=(10, 19))
    assert np.allclose(out[10:20], BASE[10:20] + 0.1) and np.array_equal(out[:10], BASE[:10])


def test_bad_arguments():
    with pytest.raises(UserError, match="unknown overdub mode 'erase'"):
        merge_track(BASE, NEW, _moving(), "erase")
    with pytest.raises(UserError, match="expected A:B"):
        parse_punch("10-20")
    assert parse_punch("10:20") == (10, 20)
    with pytest.raises(UserError, match="0 <= A <= B"):
        parse_punch("20:10")


def test_touched_frames_holds_after_each_move():
    new = np.zeros(30)
    new[10:13] = [0.1, 0.2, 0.3]
    m = touched_frames(new, hold_frames=3)
    assert list(np.flatnonzero(m)) == list(range(10, 17))     # moves at 10-13 (back to 0), held 3 more


def _base() -> FacialSequence:
    seq = FacialSequence(fps=30)
    seq.add_au(12, 0, 40, 0.0, 0.6, law="accelerate-decelerate")
    seq.add_au(12, 41, 99, 0.6, 0.6)
    seq.add_au(6, 10, 80, 0.2, 0.7)
    seq.add_keys("tint", "blush", [(0, 0.0), (50, 0.4), (99, 0.1)])
    seq.add_gaze(0, 99, (-0.3, 0.0, 2.0), (0.3, 0.1, 2.0))
    return seq


@pytest.mark.parametrize("mode", ["write", "touch", "latch", "trim"])
@pytest.mark.parametrize("punch", [None, (20, 70)])
def test_overdub_sequence_merges_the_chosen_targets_only(mode, punch):
    base = _base()
    frames = np.arange(N)
    recorded = {"AU12": 0.1 + 0.3 * (np.sin(frames / 8) > 0) if mode == "trim" else 0.5 + 0.4 * np.sin(frames / 8),
                "gaze.x": np.full(N, 0.05) if mode == "trim" else 0.4 * np.cos(frames / 10)}
    moving = {"AU12": _moving((25, 60)), "gaze.x": _moving((25, 60))}
    out = overdub_sequence(base, recorded, ["AU12", "gaze.x"], mode, punch, tolerance=0.01, moving=moving)
    # AU6 and the blush are the very actions they were
    kept = [a for a in base.actions if a.name in ("AU6", "blush")]
    assert all(a in out.actions for a in kept)
    for name in ("AU12", "gaze.x"):
        base_track = np.array([target_values(base.state(f), name) for f in frames])
        expected = np.clip(merge_track(base_track, recorded[name], moving[name], mode, punch), -0.999, 1.0)
        got = np.array([target_values(out.state(f), name) for f in frames])
        assert np.max(np.abs(got - expected)) <= 0.01, name
    for f in frames:
        assert out.state(f).intensities.get("AU6", 0) == base.state(f).intensities.get("AU6", 0)
        assert out.state(f).tint == base.state(f).tint
    if punch is not None:      # outside the punch range the face is as the script had it
        for f in list(range(0, 20)) + list(range(71, N)):
            assert abs(out.state(f).intensities.get("AU12", 0) - base.state(f).intensities.get("AU12", 0)) <= 0.01


def test_overdub_needs_the_targets_recorded():
    with pytest.raises(UserError, match="no values for AU6"):
        overdub_sequence(_base(), {"AU12": np.zeros(N)}, ["AU12", "AU6"], "write")
    with pytest.raises(UserError, match="unknown target"):
        overdub_sequence(_base(), {"AU12": np.zeros(N)}, ["AU12X"], "write")


def test_overdub_one_eye_and_the_pupil():
    from rig.takes.fitting import _eye

    base = _base()
    base.add_pupil(0, 99, 0.3, 0.7)
    frames = np.arange(N)
    recorded = {"gaze_l.x": np.full(N, 0.1), "pupil": 0.5 + 0.3 * np.sin(frames / 9)}
    out = overdub_sequence(base, recorded, ["gaze_l.x", "pupil"], "write", (20, 70))
    for f in frames:
        before, after = base.state(f), out.state(f)
        shift = 0.1 if 20 <= f <= 70 else 0.0
        assert abs(_eye(after.gaze, "l")[0] - (_eye(before.gaze, "l")[0] + shift)) <= 0.01
        assert max(abs(a - b) for a, b in zip(_eye(after.gaze, "r"), _eye(before.gaze, "r"))) <= 0.01
        pupil = recorded["pupil"][f] if 20 <= f <= 70 else before.pupil
        assert abs(after.pupil - pupil) <= 0.01
        assert after.intensities == before.intensities and after.tint == before.tint
