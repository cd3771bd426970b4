"""`faces bench render` measures what it says, on a small image so the test stays quick."""
from __future__ import annotations

import argparse
import math

import pytest

from faces_core import load_head
from rig.benchmarks import render


def test_render_benchmark_reports_every_figure():
    parser = argparse.ArgumentParser()
    render.register(parser)
    args = parser.parse_args(["--size", "64x64", "--frames", "6", "--min-time", "0.05", "--samples", "4"])
    figures = render.run(args)
    head = load_head()
    assert figures["size"] == "64x64" and figures["samples"] == 4
    assert (figures["vertices"], figures["triangles"]) == (head.vertex_count, len(head.triangles))
    assert set(figures["fps"]) == {"shaded", "flat", "wire", "shaded_no_msaa"}
    rates = [*figures["fps"].values(), figures["baseline"]["clear_resolve_readback_fps"]]
    assert all(isinstance(v, float) and math.isfinite(v) and v > 0 for v in rates)
    assert "ratio_shaded_to_baseline_time" in figures
    live = figures["live"]     # the natural look's live frame against the faces look's, same run
    assert live["frames"] >= 10 and live["natural_ms"] > 0 and live["faces_ms"] > 0
    assert live["natural_to_faces_time"] == pytest.approx(live["natural_ms"] / live["faces_ms"])
    script = figures["script"]
    # Every frame of the 6-frame script is rendered, step by step and pipelined.
    assert script["frames"] == 6
    assert script["pipelined_frames"] == 6 and script["pipelined_frames_per_s"] > 0
    for part in ("engine", "render", "png_write"):
        assert script[f"{part}_s"] > 0 and 0 < script[f"{part}_share"] < 1, part


def test_stretched_script_spans_the_frames_asked_for():
    text = render.stretched_script(250)
    frames = [int(line.split()[1]) for line in text.splitlines() if line.startswith(("START_FRAME", "END_FRAME"))]
    assert max(frames) == 249 and min(frames) > 0
