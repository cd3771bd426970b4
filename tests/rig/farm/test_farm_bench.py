"""`faces bench farm` reports every figure it promises (small sizes here; not timed)."""
from __future__ import annotations

import argparse
import math

from rig.benchmarks import farm


def test_farm_benchmark_reports_every_figure(ray_cluster):
    parser = argparse.ArgumentParser()
    farm.register(parser)
    figures = farm.run(parser.parse_args(["--count", "5", "--sizes", "32", "--frames", "12", "--repeat", "1"]))
    entry = figures["dataset_32"]
    for workers in (1, 2):
        assert entry[f"workers_{workers}"]["samples_per_s"] > 0
    assert entry["plain"]["samples_per_s"] > 0
    assert math.isfinite(entry["ray_overhead"]) and entry["scaling_efficiency"] > 0
    render = figures["render"]
    assert render["farm_fps"] > 0 and render["faces_render_fps"] > 0 and render["farm_over_faces_render"] > 0
    assert figures["cpus"] >= 1
