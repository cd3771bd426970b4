"""`faces bench engine` measures what it says (figures are reported, never asserted)."""
from __future__ import annotations

import argparse
import math

from faces_core import load_head
from faces_core.engine import compiled
from rig.benchmarks import engine as bench


def test_engine_benchmark_reports_every_size_and_the_reference():
    parser = argparse.ArgumentParser()
    bench.register(parser)
    args = parser.parse_args(["--sizes", "4000", "--min-time", "0.01"])
    figures = bench.run(args)
    default = figures["default"]
    assert list(figures) == ["default", "about_4000"]
    assert default["vertices"] == load_head().vertex_count
    # Every figure is a time, each beside its baseline; the in-between frame builds an engine
    # as well as evaluating one, so it costs more than a frame of a ready engine.
    assert 0.0 < default["compression_ms"] < default["muscle_ms"]
    for key in ("muscle_ms", "blendshape_ms", "blendshape_normals_ms", "inbetween_frame_ms", "reference_ms"):
        assert isinstance(default[key], float) and math.isfinite(default[key]) and default[key] > 0, key
    assert {"ratio_muscle_to_blendshape", "ratio_muscle_to_blendshape_normals",
            "ratio_reference_to_muscle"} <= default.keys()
    assert default["blendshape_normals_ms"] > default["blendshape_ms"]   # normals on top of the sum
    assert default["inbetween_frame_ms"] > default["muscle_ms"]
    # The report says which path moved the muscles.
    assert default["muscle_path"] == ("compiled" if compiled.AVAILABLE else "numpy kernels (numba is not installed)")
    sized = figures["about_4000"]
    assert sized["vertices"] == default["vertices"]   # a budget below the default head is the default head
    assert "skipped" in sized["reference_ms"]


def test_reference_can_be_skipped():
    parser = argparse.ArgumentParser()
    bench.register(parser)
    figures = bench.run(parser.parse_args(["--sizes", "", "--min-time", "0.01", "--no-reference"]))
    assert figures["default"]["reference_ms"].startswith("skipped")
    assert list(figures) == ["default"]


def test_sizes_are_reached_by_refining_to_the_budget():
    parser = argparse.ArgumentParser()
    bench.register(parser)
    figures = bench.run(parser.parse_args(["--sizes", "6000", "--min-time", "0.01", "--no-reference"]))
    assert abs(figures["about_6000"]["vertices"] - 6000) <= 300
    assert figures["about_6000"]["blendshape_normals_ms"] > 0


def test_bad_sizes_are_refused():
    import pytest
    from faces_base.errors import UserError

    parser = argparse.ArgumentParser()
    bench.register(parser)
    for bad in ("ten", "0"):
        with pytest.raises(UserError, match="--sizes"):
            bench.run(parser.parse_args(["--sizes", bad, "--min-time", "0.01", "--no-reference"]))


def test_a_dense_head_reports_its_frame_on_threads():
    """At THREADED_VERTICES and more, with two threads, threaded_ms comes with its ratio, its
    alternated pairs and its parts (store_and_normals among them)."""
    import pytest
    from faces_core.engine.kernels.jit import THREADED_VERTICES
    from faces_core.head.subdivide import subdivide_to

    if not compiled.AVAILABLE or compiled.get_num_threads() < 2:
        pytest.skip("needs numba and two threads")
    head = subdivide_to(load_head(), THREADED_VERTICES)
    figures, _ = bench._figures(head, 0.01)
    assert figures["threads"] >= 2 and figures["threaded_ms"] > 0
    assert figures["ratio_threaded_to_blendshape_normals"] == figures["threaded_ms"] / figures["blendshape_normals_ms"]
    assert figures["alternated_threaded"]["pairs"] >= 20 and figures["alternated_threaded"]["muscle_ms"] > 0
    assert figures["threaded_parts"]["store_and_normals_ms"] > 0 and figures["parts"]["store_and_normals_ms"] > 0


def test_the_gpu_floor_is_timed_beside_the_muscle_stage():
    """--gl: an OpenGL pass over the head's vertices that gives their positions back (the
    pass checks it did), timed as a compute shader and as transform feedback, and the
    cheaper one over the compiled muscle stage."""
    parser = argparse.ArgumentParser()
    bench.register(parser)
    figures = bench.run(parser.parse_args(["--sizes", "", "--min-time", "0.01", "--no-reference", "--gl"]))
    default = figures["default"]
    floor = default["gl_floor"]
    assert floor["renderer"]
    passes = [floor["transform_feedback_ms"]]
    if isinstance(floor["compute_ms"], str):
        assert floor["compute_ms"].startswith("skipped (OpenGL")
    else:
        passes.append(floor["compute_ms"])
    assert all(ms > 0 for ms in passes)
    assert default["ratio_gl_floor_to_muscles"] == min(passes) / default["parts"]["muscles_all_ms"]


def test_a_pass_that_gave_nothing_back_is_an_error_not_a_figure():
    import numpy as np
    import pytest
    from faces_base.errors import UserError
    from rig.benchmarks.gl_floor import _check

    points = np.ones((5, 3), dtype=np.float32)
    _check(points.copy(), points, "compute")
    with pytest.raises(UserError, match=r"OpenGL \(compute\): the pass did not give the positions back"):
        _check(np.zeros_like(points), points, "compute")


def test_the_gpu_floor_is_timed_only_when_asked():
    parser = argparse.ArgumentParser()
    bench.register(parser)
    figures = bench.run(parser.parse_args(["--sizes", "", "--min-time", "0.01", "--no-reference"]))
    assert "gl_floor" not in figures["default"] and "ratio_gl_floor_to_muscles" not in figures["default"]
