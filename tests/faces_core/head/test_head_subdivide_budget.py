"""Refining to a vertex budget (subdivide_to): counts, what it keeps and what it carries."""
from __future__ import annotations

import numpy as np
import pytest

from faces_base.errors import UserError

from faces_core import Engine, load_head
from faces_core.geometry import vertex_normals
from faces_core.head.subdivide import subdivide_to


@pytest.fixture(scope="module")
def head():
    return load_head()


@pytest.fixture(scope="module", params=[10_000, 50_000])
def refined(request, head):
    return request.param, subdivide_to(head, request.param)


def test_reaches_the_budget_within_five_per_cent(refined):
    budget, dense = refined
    assert abs(dense.vertex_count - budget) <= 0.05 * budget


def test_original_vertices_landmarks_anchors_and_muscles_stay(head, refined):
    _, dense = refined
    n = head.vertex_count
    assert np.array_equal(dense.positions[:n], head.positions)
    assert dense.landmarks == head.landmarks
    assert all(np.array_equal(dense.anchors[k], v) for k, v in head.anchors.items())
    assert [m.name for m in dense.muscles] == [m.name for m in head.muscles]


def test_only_skin_edges_are_split(head, refined):
    _, dense = refined
    for name in ("eyeball_l", "lid_upper_r"):
        assert len(dense.groups[name]) == len(head.groups[name])
    added = np.arange(head.vertex_count, dense.vertex_count)
    assert np.isin(added, dense.groups["skin"]).all()


def test_the_mirror_map_stays_a_valid_exact_mirror(refined):
    _, dense = refined
    m = dense.groups["mirror"].astype(np.int64)
    assert len(m) == dense.vertex_count
    assert np.array_equal(m[m], np.arange(dense.vertex_count))
    assert np.abs(dense.positions[m] * np.array([-1.0, 1.0, 1.0]) - dense.positions).max() < 1e-6


def test_the_surface_stays_closed_and_keeps_its_winding(head, refined):
    _, dense = refined
    tri = dense.triangles
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    assert uses.max() <= 2
    p = dense.positions.astype(np.float64)
    area = np.linalg.norm(np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]), axis=1)
    assert area.min() > 0.0
    skin = head.groups["skin"]
    before = vertex_normals(head.positions, head.triangles)[skin]
    after = vertex_normals(dense.positions, dense.triangles)[skin]
    assert np.einsum("ij,ij->i", before, after).min() > 0.5


def test_groups_weights_and_materials_carry(head, refined):
    _, dense = refined
    n = head.vertex_count
    for name, w in head.weights.items():
        assert len(dense.weights[name]) == dense.vertex_count
        assert np.array_equal(dense.weights[name][:n], w)
    assert np.array_equal(dense.vertex_material[:n], head.vertex_material)
    for name, idx in head.groups.items():
        assert set(np.asarray(idx).tolist()) <= set(dense.groups[name].tolist())


@pytest.mark.parametrize("code, landmark, axis, sign", [
    ("AU12", "mouth_corner_l", 1, 1.0), ("AU1", "inner_brow_l", 1, 1.0), ("AU26", "chin", 1, -1.0),
    ("AU15", "mouth_corner_r", 1, -1.0)])
def test_muscles_still_move_the_right_landmarks(head, refined, code, landmark, axis, sign):
    _, dense = refined
    i = head.landmarks[landmark]
    coarse = Engine(head).evaluate({code: 1.0}).positions[i] - head.positions[i]
    fine = Engine(dense).evaluate({code: 1.0}).positions[i] - dense.positions[i]
    assert sign * fine[axis] > 0.005
    assert np.abs(fine - coarse).max() < 0.25 * np.abs(coarse).max()


@pytest.mark.parametrize("bad", [100, 2.5, "10000", True])
def test_rejects_bad_budgets(head, bad):
    with pytest.raises(UserError, match="vertex budget"):
        subdivide_to(head, bad)
