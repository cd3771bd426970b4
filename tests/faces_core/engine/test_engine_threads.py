"""A dense head's frame on threads (Engine(head, threads=2)): the muscles, compression and
bulges, eyes, float32 store with the pose and normals split over threads give the frames
of one thread, bit for bit; a small head keeps one thread."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core import load_head
from faces_core.engine import compiled
from faces_core.engine.compression import SurfaceCompression
from faces_core.engine.engine import Engine
from faces_core.engine.eyes import EyePair, _apart
from faces_core.engine.kernels.compression import crease_threaded_into
from faces_core.engine.kernels.jit import THREADED_VERTICES
from faces_core.engine.kernels.surface import vertex_normals_into, vertex_normals_threaded_into
from faces_core.engine.normals import SurfaceNormals
from faces_core.head.subdivide import subdivide_to

needs_numba = pytest.mark.skipif(not compiled.AVAILABLE, reason="needs numba")
needs_two_threads = pytest.mark.skipif(not compiled.AVAILABLE or compiled.get_num_threads() < 2,
                                       reason="needs numba and two threads")

# Frames that change from one to the next (and one repeated, which the engine keeps):
# every action, smiles with the jaw and head turning, brows and blinks, one gaze per eye.
FRAMES = [
    ({"happiness": 0.8, "AU4": 0.6, "AU26": 0.4, "AU20L": 0.7, "AU23": 0.3, "AU51": 0.5}, (0.1, 0.0, 1.5), 0.4),
    ({"happiness": 0.7, "AU4": 0.6, "AU26": 0.5, "AU20L": 0.7, "AU23": 0.3, "AU53": 0.4}, (0.2, 0.1, 1.2), 0.6),
    ({"AU1": 0.9, "AU2": 0.9, "AU12": 0.5, "AU45": 0.7, "AU9": 0.6}, {"l": (0.3, 0.0, 1.0), "r": (-0.1, 0.2, 2.0)},
     0.2),
    ({"AU1": 0.9, "AU2": 0.9, "AU12": 0.5, "AU45": 0.7, "AU9": 0.6}, (0.0, 0.0, 2.0), None),
    ({"AU1": 0.9, "AU2": 0.9, "AU12": 0.5, "AU45": 0.7, "AU9": 0.6}, (0.0, 0.0, 2.0), None),
    (None, (0.1, 0.05, 1.5), 0.6),      # every action of the table
]


@pytest.fixture(scope="module")
def dense_head():
    return subdivide_to(load_head(), THREADED_VERTICES)


@needs_two_threads
def test_a_dense_heads_frames_on_two_threads_are_those_of_one(dense_head):
    one, two = Engine(dense_head), Engine(dense_head, threads=2)
    assert two._normals.threads == 2 and two._compression.threads == 2 and two._eye_pair.threads == 2
    assert all(s.threads == 2 for s in two._segments if isinstance(s, compiled.CompiledStage))
    assert one._normals.threads == one._compression.threads == one._eye_pair.threads == 1
    every = {code: 0.6 for code in one.codes if code != "AU0"}
    for values, gaze, pupil in FRAMES:
        values = every if values is None else values
        a = one.evaluate(values, gaze=gaze, pupil=pupil)
        b = two.evaluate(values, gaze=gaze, pupil=pupil)
        assert np.array_equal(a.positions, b.positions)
        assert np.array_equal(a.normals, b.normals)
        assert np.array_equal(a.compression, b.compression)
        assert np.abs(a.positions - dense_head.positions).max() > 0.005      # the face moved
        assert np.abs(a.compression).max() > 0.0                            # and was squeezed


@needs_numba
@pytest.mark.parametrize("parts", [2, 3])
def test_the_muscle_stage_in_parts_is_the_one_thread_stage_bit_for_bit(dense_head, parts):
    """The stage in one parallel region, each part moving the vertices it owns: every
    vertex's candidates, in every muscle and in both its ranges (its own, those it shares
    with another muscle of its step), lie in one part's rows, each part's lane columns are
    its own, and the muscles move the face as on one thread, bit for bit; with three parts
    on two threads too."""
    engine = Engine(dense_head)
    stage = engine._segments[0]
    assert isinstance(stage, compiled.CompiledStage) and stage.threads == 1
    values = {code: 0.6 for code in engine.codes if code != "AU0"}
    tension, elasticity = engine.tensions(engine.intensities(values)), engine.head.elasticity
    expected = engine._rest.copy()
    stage.apply(expected, tension, elasticity)
    one_thread_idx = stage.idx.copy()
    stage._lay_out(parts)
    assert stage.threads == parts and stage.bounds.shape == (len(stage.kinds), 2, parts + 1)
    owner = np.full(dense_head.vertex_count, -1)
    for m in range(len(stage.kinds)):
        for r in range(2):
            for t in range(parts):
                rows = stage.idx[stage.bounds[m, r, t]:stage.bounds[m, r, t + 1]]
                assert np.all((owner[rows] == -1) | (owner[rows] == t))
                owner[rows] = t
        first, last = stage.starts[m], stage.starts[m + 1]
        assert np.array_equal(np.sort(stage.idx[first:last]), np.sort(one_thread_idx[first:last]))
    shared = np.diff(stage.bounds[:, 1], axis=1)        # vertices two muscles of a step pull, in every part
    assert np.all(shared.sum(axis=0) > 0)
    assert np.all(np.diff(stage.bounds, axis=2) <= np.diff(stage.lane_first))
    assert not np.array_equal(stage.idx, one_thread_idx)
    got = engine._rest.copy()
    stage.apply(got, tension, elasticity)
    assert np.abs(got - engine._rest).max() > 0.005
    assert np.array_equal(got, expected)
    for _ in range(2):        # from the rest shape, in one compiled call, then with the steps kept
        got = engine._rest.copy()
        stage.apply(got, tension, elasticity, from_rest=True)
        assert np.array_equal(got, expected)


@needs_numba
def test_a_small_head_keeps_one_thread():
    engine = Engine(load_head(), threads=2)
    assert engine.head.vertex_count < THREADED_VERTICES
    assert engine._normals.threads == engine._compression.threads == engine._eye_pair.threads == 1


@needs_numba
@pytest.mark.parametrize("parts", [1, 2, 3])
@pytest.mark.parametrize("cut_by_position", [True, False])
def test_normals_in_parts_are_the_one_thread_normals_bit_for_bit(parts, cut_by_position):
    """Each part's vertices summed over the facets that touch them, a facet twice where it
    has a vertex at two corners, a vertex on no facet (+z), sums that cancel: the same
    float32 bits as the facet-by-facet loop."""
    rng = np.random.default_rng(3)
    count = 400
    tri = rng.integers(0, count - 1, size=(1500, 3))            # the last vertex is on no facet
    tri[::50, 1] = tri[::50, 0]                                  # degenerate facets
    pos = rng.standard_normal((count, 3)).astype(np.float32)
    surface = SurfaceNormals(tri, count, positions=pos if cut_by_position else None)
    surface._cut_in_parts(parts)
    assert sorted(surface._part_rows) == list(range(count))      # every vertex in one part
    expected = np.empty((count, 3), dtype=np.float32)
    vertex_normals_into(pos, surface._triangles, expected)
    got = np.full((count, 3), np.nan, dtype=np.float32)
    vertex_normals_threaded_into(pos, surface._triangles, surface._part_of, surface._facet_first,
                                 surface._part_facets, surface._row_first, surface._part_rows, got)
    assert np.array_equal(got, expected)
    assert np.array_equal(got[-1], [0.0, 0.0, 1.0])


def test_a_dense_heads_parts_share_few_facets(dense_head):
    surface = SurfaceNormals(dense_head.triangles, dense_head.vertex_count, positions=dense_head.positions)
    surface._cut_in_parts(2)
    shared = len(surface._part_facets) - len(surface._triangles)
    assert 0 < shared < 0.05 * len(surface._triangles)        # measured 2 % at 17k vertices


@needs_numba
@pytest.mark.parametrize("parts", [2, 3])
def test_compression_in_parts_is_the_one_thread_pass_bit_for_bit(dense_head, parts):
    """The skin cut into parts (its vertices renumbered part by part, each part summed over
    the edges that touch it): the same compression and bulges as the one-thread pass, and
    the one-thread pass the same on the renumbered arrays."""
    compression = SurfaceCompression(dense_head)
    squeezed = np.asarray(dense_head.positions, dtype=np.float64) * np.array([0.97, 0.95, 1.0])
    squeezed[::5] = dense_head.positions[::5]        # some vertices left at rest
    expected_positions = squeezed.copy()
    expected = compression.apply(expected_positions)
    assert np.abs(expected).max() > 0.1 and np.abs(expected_positions - squeezed).max() > 0.0
    compression._cut_in_parts(parts)
    shared = compression._edge_first[-1] - len(compression._local_edges)
    assert 0 < shared < 0.05 * len(compression._local_edges)     # few edges between the parts
    renumbered_positions = squeezed.copy()
    assert np.array_equal(compression._crease(renumbered_positions, compression._local_bulge), expected)
    assert np.array_equal(renumbered_positions, expected_positions)
    c = compression
    got_positions = squeezed.copy()
    got = np.zeros_like(expected)
    crease_threaded_into(got_positions, c._vertices32, c._local_rest, c._local_edges, c._inverse_length, c._onset,
                         c._edge_direction, c._local_inverse_degree, c.dead_zone, c.scale, c._local_bulge,
                         c._local_normals, c._local, c._moved, c._sum, c._part_first, c._edge_first,
                         c._part_edges, got)
    assert np.array_equal(got, expected)
    assert np.array_equal(got_positions, expected_positions)


@needs_numba
def test_eyes_that_share_a_vertex_run_one_after_the_other(dense_head):
    engine = Engine(dense_head)
    left, right = engine.eyes
    assert _apart((left, right))
    shared = right.seam_skin.copy()
    right.seam_skin = np.concatenate([shared, left.ball[:1]])
    try:
        assert not _apart((left, right))
        assert EyePair((left, right), threads=2).threads == 1
    finally:
        right.seam_skin = shared
