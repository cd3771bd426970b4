"""The head benchmark measures what it names, each figure beside its baseline."""
from __future__ import annotations

import argparse
import math

from faces_core.head.default import build_default_head, generate_default_head
from faces_core.head.subdivide import subdivide
from rig.benchmarks import head


def _times(figures: dict) -> dict[str, float]:
    """Every timing in the report (keys ending _ms), by dotted name."""
    found: dict[str, float] = {}
    for name, value in figures.items():
        if isinstance(value, dict):
            found.update({f"{name}.{k}": v for k, v in _times(value).items()})
        elif name.endswith("_ms"):
            found[name] = value
    return found


def test_head_benchmark_measures_the_default_head_its_subdivisions_and_files(tmp_path):
    figures = head.run(argparse.Namespace(min_time=0.0, calls=1, levels=2))
    default = build_default_head()
    assert figures["default"]["vertices"] == default.vertex_count
    assert figures["default"]["triangles"] == len(default.triangles)
    assert figures["default"]["skin_vertices"] == len(default.group("skin"))
    # Each level's count is that of the head subdivided that many times.
    assert figures["subdivide_1"]["vertices"] == subdivide(default, 1).vertex_count
    assert figures["subdivide_2"]["vertices"] == subdivide(default, 2).vertex_count
    assert "subdivide_3" not in figures
    # Every head file format is timed against numpy's plain text, and its size reported.
    files = figures["files"]
    for key in ("head", "pts", "obj"):
        assert {f"{key}_bytes", f"{key}_write_ms", f"{key}_read_ms",
                f"{key}_write_ratio_to_numpy", f"{key}_read_ratio_to_numpy"} <= files.keys()
    from faces_core.head.files import write_head

    write_head(default, tmp_path / "face.obj")
    assert files["obj_bytes"] == (tmp_path / "face.obj").stat().st_size
    times = _times(figures)
    assert {"default.build_ms", "default.cached_copy_ms", "subdivide_1.last_split_ms",
            "subdivide_1.unique_edges_ms", "files.numpy_text_read_ms"} <= times.keys()
    for name, value in times.items():
        assert isinstance(value, float) and math.isfinite(value) and value > 0, name


def test_the_default_head_generated_afresh_is_the_cached_one():
    fresh, cached = generate_default_head(), build_default_head()
    assert fresh is not cached
    assert (fresh.positions == cached.positions).all() and (fresh.triangles == cached.triangles).all()
