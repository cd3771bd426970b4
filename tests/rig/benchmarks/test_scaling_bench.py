"""`faces bench scaling` reports three series with their slopes, and plots them."""
from __future__ import annotations

import argparse

import numpy as np
import pytest
from PIL import Image

from faces_base.errors import UserError
from rig.benchmarks import scaling


def test_the_slope_is_the_exponent_of_a_power_law():
    sizes = [4e3, 1.7e4, 5e4, 2e5]
    assert scaling.slope(sizes, [3.0 * s ** 1.5 for s in sizes]) == pytest.approx(1.5)
    assert scaling.slope(sizes, [7.0 for _ in sizes]) == pytest.approx(0.0, abs=1e-12)
    assert scaling.slope([1.0], [2.0]) is None


def test_a_synthetic_take_lasts_its_minutes_and_keeps_moving():
    take = scaling.synthetic_take(0.5)
    assert len(take.frames) == 30 * scaling.TAKE_FPS and take.fps == scaling.TAKE_FPS
    assert take.targets == list(scaling.TAKE_TRACKS)
    last_half = take.values[len(take.frames) // 2:]
    assert (np.ptp(last_half, axis=0) > 0.1).all()       # every track still moves late in the take


def test_scaling_benchmark_reports_each_series_and_writes_the_plot(tmp_path):
    parser = argparse.ArgumentParser()
    scaling.register(parser)
    plot = tmp_path / "scaling.png"
    figures = scaling.run(parser.parse_args(["--sizes", "6000", "--take-minutes", "0.05,0.1", "--min-time", "0.01",
                                             "--render-size", "64x64", "--plot", str(plot)]))
    vertices = figures["vertices"]["points"]
    assert [p["vertices"] for p in vertices][1] > vertices[0]["vertices"]
    assert all(p["engine_ms"] > 0 and p["render_ms"] > 0 and p["blendshape_normals_ms"] > 0 for p in vertices)
    assert [p["size"] for p in figures["resolution"]["points"]] == ["256x256", "512x512", "1920x1080", "3840x2160"]
    assert [p["frames"] for p in figures["take_minutes"]["points"]] == [180, 360]
    for series, key in (("vertices", "slope_engine"), ("resolution", "slope_render"), ("take_minutes", "slope_fit")):
        assert isinstance(figures[series][key], float)
    with Image.open(plot) as image:
        assert image.size == (3 * scaling.PANEL[0], scaling.PANEL[1])
        assert len(image.getcolors(1 << 16)) > 3          # axes, text and coloured lines drawn


def test_bad_take_minutes_are_a_clear_error():
    parser = argparse.ArgumentParser()
    scaling.register(parser)
    with pytest.raises(UserError, match="--take-minutes"):
        scaling.run(parser.parse_args(["--take-minutes", "one"]))
