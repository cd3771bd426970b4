"""Eyeballs by revolution and lids on their spheres."""
from __future__ import annotations

import numpy as np
import pytest

from faces_base.errors import UserError

from faces_core.head.default import build_default_head
from faces_core.head.eyeball import make_eyeball
from faces_core.head.eyelids import make_lids, rotate_lid

C = np.array([0.1, 0.05, 0.2])


def ball(**kw):
    args = dict(rings=5, segments=16, pupil_radius=0.01, iris_radius=0.02)
    args.update(kw)
    return make_eyeball(C, 0.05, **args)


def test_eyeball_is_a_surface_of_revolution_on_its_sphere():
    p, t, parts = ball()
    rel = p.astype(np.float64) - C
    assert np.allclose(np.linalg.norm(rel, axis=1), 0.05, atol=1e-6)
    # The pupil centre looks down +z and every ring is a circle about the z axis.
    assert np.allclose(rel[parts["pupil"][0]], [0, 0, 0.05], atol=1e-7)
    ring = rel[parts["pupil_ring"]]
    assert np.allclose(np.hypot(ring[:, 0], ring[:, 1]), 0.01, atol=1e-6)
    assert np.allclose(ring[:, 2], ring[0, 2], atol=1e-7)
    assert t.min() >= 0 and t.max() < len(p)
    # Outward winding.
    n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    centre = p[t].mean(axis=1) - C
    assert np.all(np.einsum("ij,ij->i", n, centre) > 0)


def test_pupil_radius_sets_the_pupil_ring():
    small = ball(pupil_radius=0.006)
    large = ball(pupil_radius=0.014)
    r_small = np.hypot(*(small[0][small[2]["pupil_ring"]] - C)[:, :2].T)
    r_large = np.hypot(*(large[0][large[2]["pupil_ring"]] - C)[:, :2].T)
    assert np.allclose(r_small, 0.006, atol=1e-6) and np.allclose(r_large, 0.014, atol=1e-6)
    assert len(small[0]) == len(large[0])


def test_ring_and_segment_counts_set_the_vertex_count():
    base = len(ball()[0])
    assert len(ball(rings=8)[0]) == base + 3 * 16
    assert len(ball(segments=24)[0]) == 1 + (len(ball()[0]) - 1) // 16 * 24


def test_parts_cover_the_eyeball_once():
    p, _, parts = ball()
    allp = np.concatenate([parts["pupil"], parts["iris"], parts["sclera"]])
    assert np.array_equal(np.sort(allp), np.arange(len(p)))


@pytest.mark.parametrize("bad", [dict(pupil_radius=0.03), dict(iris_radius=0.06), dict(rings=1),
                                 dict(segments=4)])
def test_eyeball_rejects_bad_parameters(bad):
    with pytest.raises(UserError, match="expected"):
        ball(**bad)


@pytest.fixture(scope="module")
def lids():
    return make_lids(C, 0.05)


def test_lids_lie_outside_the_eyeball(lids):
    d = np.linalg.norm(lids.positions.astype(np.float64) - C, axis=1)
    assert d.min() > 0.05
    assert np.allclose(d[lids.upper][np.abs(d[lids.upper] - lids.upper_radius) < 1e-4],
                       lids.upper_radius, atol=1e-5)
    assert lids.upper_radius > lids.lower_radius > 0.05


def test_upper_lid_covers_more_and_closes_further(lids):
    assert lids.upper_close > 3 * lids.lower_close > 0
    up = lids.positions[lids.upper] - C
    low = lids.positions[lids.lower] - C
    assert up[:, 1].max() > -low[:, 1].min() * 0.9
    assert len(lids.upper) > len(lids.lower)


def test_weights_run_from_the_margin_to_the_skin(lids):
    wu, wl = lids.upper_weight, lids.lower_weight
    assert wu.min() >= 0 and wu.max() <= 1 and wl.min() >= 0 and wl.max() <= 1
    assert wu[lids.landmarks["upper_mid"]] == pytest.approx(1.0)
    assert wl[lids.landmarks["lower_mid"]] == pytest.approx(1.0)
    assert np.all(wu[lids.lower] == 0) and np.all(wl[lids.upper] == 0)
    top = lids.upper[np.argmax(lids.positions[lids.upper, 1])]
    assert wu[top] == pytest.approx(0.0)
    assert wu[lids.landmarks["inner"]] == pytest.approx(0.0, abs=1e-6)  # the corners stay


def test_full_closing_meets_the_lower_margin_and_stays_on_the_sphere(lids):
    closed = rotate_lid(lids.positions, C, lids.upper_close, lids.upper_weight)
    d0 = np.linalg.norm(lids.positions.astype(np.float64) - C, axis=1)
    d1 = np.linalg.norm(closed.astype(np.float64) - C, axis=1)
    assert np.allclose(d0, d1, atol=1e-6)
    # The whole upper margin lands on the lower margin (same direction from the centre).
    ncol = 11 + 2 * 3
    up_margin = lids.upper[ncol:2 * ncol]
    low_margin = lids.lower[ncol:2 * ncol]
    a = (closed[up_margin] - C) / np.linalg.norm(closed[up_margin] - C, axis=1)[:, None]
    b = (lids.positions[low_margin] - C) / np.linalg.norm(lids.positions[low_margin] - C, axis=1)[:, None]
    assert np.allclose(a, b, atol=1e-5)
    assert a[ncol // 2, 1] < 0  # the middle of the lid has come down below the eye's axis


def test_default_head_eyes():
    head = build_default_head()
    for side in "lr":
        c = head.anchors[f"eye_center_{side}"]
        ball_r = np.linalg.norm(head.positions[head.group(f"eyeball_{side}")] - c, axis=1)
        assert np.ptp(ball_r) < 1e-6
        for lid in ("lid_upper", "lid_lower"):
            idx = head.group(f"{lid}_{side}")
            assert np.linalg.norm(head.positions[idx] - c, axis=1).min() > ball_r.max()
            w = head.weights[f"{lid}_{side}"]
            assert np.all(w[np.setdiff1d(np.arange(head.vertex_count), idx)] == 0)
        up, low, _ = head.anchors[f"lid_close_{side}"]
        closed = rotate_lid(head.positions, c, up, head.weights[f"lid_upper_{side}"])
        top = closed[head.landmarks[f"upper_lid_mid_{side}"]] - c
        bottom = head.positions[head.landmarks[f"lower_lid_mid_{side}"]] - c
        assert np.allclose(top / np.linalg.norm(top), bottom / np.linalg.norm(bottom), atol=1e-5)
        pupil = head.positions[head.landmarks[f"pupil_{side}"]]
        assert np.allclose(pupil - c, [0, 0, ball_r[0]], atol=1e-6)
