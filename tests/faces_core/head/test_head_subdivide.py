"""Subdivision: counts, what it keeps and what it carries."""
from __future__ import annotations

import numpy as np
import pytest

from faces_base.errors import UserError

from faces_core.head.default import build_default_head
from faces_core.head.head import Head, Muscle
from faces_core.head.subdivide import subdivide


@pytest.fixture(scope="module")
def head():
    h = build_default_head()
    h.muscles = [Muscle("zygomaticus_major_l", "linear", np.array([0.2, 0.02, 0.12]),
                        np.array([0.08, -0.11, 0.3]), {"omega": 40.0})]
    return h


@pytest.fixture(scope="module")
def once(head):
    return subdivide(head, 1)


def edge_count(tri: np.ndarray) -> int:
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    return len(np.unique(e, axis=0))


def test_counts(head, once):
    assert once.vertex_count == head.vertex_count + edge_count(head.triangles)
    assert len(once.triangles) == 4 * len(head.triangles)
    assert 10_000 <= once.vertex_count <= 20_000


def test_two_levels_reach_about_fifty_thousand(head):
    twice = subdivide(head, 2)
    assert 50_000 <= twice.vertex_count <= 70_000
    assert len(twice.triangles) == 16 * len(head.triangles)


def test_zero_levels_is_a_copy(head):
    same = subdivide(head, 0)
    assert same is not head and np.array_equal(same.positions, head.positions)


@pytest.mark.parametrize("bad", [-1, 1.5, "2", True])
def test_rejects_bad_levels(head, bad):
    with pytest.raises(UserError, match="whole number >= 0"):
        subdivide(head, bad)


def test_original_vertices_and_landmarks_stay(head, once):
    n = head.vertex_count
    assert np.array_equal(once.positions[:n], head.positions)
    assert once.landmarks == head.landmarks
    for name, point in head.anchors.items():
        assert np.array_equal(once.anchors[name], point)
    assert once.muscles[0].name == "zygomaticus_major_l"
    assert np.array_equal(once.muscles[0].origin, head.muscles[0].origin)
    assert np.array_equal(once.skull_positions, head.skull_positions)


def test_groups_weights_and_materials_carry(head, once):
    n = head.vertex_count
    for name, idx in head.groups.items():
        if name == "mirror":
            continue
        new = once.groups[name]
        assert np.array_equal(new[:len(idx)], idx), name
        assert np.all(new[len(idx):] >= n)
    # A new vertex joins a group exactly when both ends of its edge are in it.
    tri = head.triangles
    lips = np.zeros(n, dtype=bool)
    lips[head.group("lips")] = True
    e = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1), axis=0)
    expected = n + np.flatnonzero(lips[e[:, 0]] & lips[e[:, 1]])
    assert np.array_equal(np.sort(once.groups["lips"][len(head.group("lips")):]), expected)
    w = once.weights["lid_upper_l"]
    assert len(w) == once.vertex_count and w.min() >= 0 and w.max() <= 1
    assert np.allclose(w[n:], 0.5 * (head.weights["lid_upper_l"][e[:, 0]] + head.weights["lid_upper_l"][e[:, 1]]))
    assert len(once.vertex_material) == once.vertex_count


def test_mirror_stays_exact(once):
    m = once.group("mirror")
    p = once.positions
    assert np.array_equal(m[m], np.arange(once.vertex_count))
    assert np.array_equal(p[m, 0], -p[:, 0]) and np.array_equal(p[m, 1:], p[:, 1:])


def test_eyes_stay_on_their_spheres(once):
    for side in "lr":
        c = once.anchors[f"eye_center_{side}"]
        r = np.linalg.norm(once.positions[once.group(f"eyeball_{side}")] - c, axis=1)
        assert np.ptp(r) < 1e-5
        lid = np.linalg.norm(once.positions[once.group(f"lid_upper_{side}")] - c, axis=1)
        assert lid.min() > r.max()


def test_lip_line_stays_closed_and_split(head, once):
    up, low = head.landmarks["upper_lip_inner"], head.landmarks["lower_lip_inner"]
    tri = once.triangles
    assert not np.any((tri == up).any(axis=1) & (tri == low).any(axis=1))
    # New vertices on the two copies of the line coincide.
    p = once.positions
    line_up = np.flatnonzero(np.isclose(p[:, 1], p[up, 1], atol=1e-6) & (np.abs(p[:, 0]) < 0.02)
                             & (p[:, 2] > 0.25))
    assert len(line_up) >= 2
    assert len(np.unique(p[line_up].round(7), axis=0)) < len(line_up)


def test_smooths_without_moving_far(head, once):
    n = head.vertex_count
    tri = head.triangles
    e = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1), axis=0)
    mid = 0.5 * (head.positions[e[:, 0]] + head.positions[e[:, 1]])
    length = np.linalg.norm(head.positions[e[:, 0]] - head.positions[e[:, 1]], axis=1)
    offset = np.linalg.norm(once.positions[n:] - mid, axis=1)
    assert np.all(offset <= 0.25 * length + 1e-6)
    assert offset.max() > 0  # the skin did get smoother, not just denser


def test_plain_mesh_without_groups():
    h = Head(name="tri", positions=np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32),
             triangles=np.array([[0, 1, 2]], np.int32))
    s = subdivide(h, 1)
    assert s.vertex_count == 6 and len(s.triangles) == 4
    assert np.allclose(s.positions[3:].sum(axis=0), [1.0, 1.0, 0.0])
