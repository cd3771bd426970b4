"""The mapping benchmark reads the mappings it names and reports the growth between them (not timed here)."""
from __future__ import annotations

import argparse
import tomllib

from rig.benchmarks import mapping
from rig.mapping.file import parse_mapping


def test_the_generated_mappings_hold_the_controls_they_say(tmp_path):
    text = mapping.mapping_text(300)
    m = parse_mapping(tmp_path / "b.toml", text, tomllib.loads(text))
    assert len(m.controls) == 300 and len({c.input for c in m.controls}) == 300


def test_mapping_figures_per_1000_controls_at_each_size_and_their_growth():
    figures = mapping.run(argparse.Namespace(min_time=0.0))
    sizes = [f"controls_{n}" for n in mapping.SIZES]
    assert list(figures) == [*sizes, "growth_8k_over_1k"]
    for size in sizes:
        assert figures[size]["parse_s_per_1000"] > 0 and figures[size]["baseline_toml_s_per_1000"] > 0
    assert figures["growth_8k_over_1k"] == (figures[sizes[1]]["parse_s_per_1000"]
                                            / figures[sizes[0]]["parse_s_per_1000"])
