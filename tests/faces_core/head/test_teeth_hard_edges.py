"""Teeth split at their hard edges: each face is shaded with its own normal, so a low-poly
row's incisors' front (what parted lips show) faces forward, not down into the cutting
edge's underside."""
from __future__ import annotations

import numpy as np

from faces_core import load_head
from faces_core.geometry import vertex_normals
from faces_core.head.mouth_fit import split_hard_edges


def _fold(angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Two unit squares sharing the edge x = 0, the second folded down by `angle_deg`."""
    a = np.radians(angle_deg)
    pts = np.array([[-1, 0, 0], [0, 0, 0], [0, 1, 0], [-1, 1, 0],
                    [np.cos(a), 0, -np.sin(a)], [np.cos(a), 1, -np.sin(a)]], dtype=np.float64)
    tris = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]], dtype=np.int32)
    return pts, tris


def test_a_sharp_fold_is_split_and_each_side_keeps_its_own_normal():
    pts, tris = split_hard_edges(_fold(120.0), 50.0)
    assert len(pts) == 8                                     # the shared edge's two points copied
    assert np.array_equal(pts[:6], _fold(120.0)[0])          # the row's own points first, in order
    n = vertex_normals(pts.astype(np.float32), tris)
    assert np.allclose(n[[0, 1, 2, 3]], [0, 0, 1], atol=1e-6)  # the flat side faces +z at its edge too


def test_a_gentle_fold_is_kept_whole():
    pts, tris = split_hard_edges(_fold(30.0), 50.0)
    assert len(pts) == 6 and np.array_equal(tris, _fold(30.0)[1])


def test_the_realistic_incisors_front_faces_forward_down_to_the_cutting_edge():
    head = load_head("realistic")
    p, n = head.positions.astype(np.float64), vertex_normals(head.positions, head.triangles)
    upper = np.asarray(head.groups["teeth_upper"])
    edge = upper[(np.abs(p[upper, 0]) < 0.01) & (p[upper, 1] < p[upper, 1].min() + 0.004)]
    assert len(edge) >= 2                                    # the cutting edge, front and back
    assert n[edge, 2].max() > 0.9                            # its front copy faces the viewer
