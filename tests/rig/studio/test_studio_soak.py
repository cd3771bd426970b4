"""The studio soak (`faces bench studio --pages N`), in a short version: its figures are there
and every move of every page is answered, a stalled page beside them (not timed here)."""
from __future__ import annotations

import argparse

from rig.benchmarks import studio


def test_a_short_soak_answers_every_move_and_reports_its_figures():
    parser = argparse.ArgumentParser()
    studio.register(parser)
    figures = studio.run(parser.parse_args(["--pages", "3", "--seconds", "1.0", "--rate", "5", "--stalled", "1"]))
    assert figures["pages"] == 3 and figures["stalled_pages"] == 1
    assert figures["moves"] >= 3 * 5 and figures["answered"] == figures["moves"]
    assert figures["errors"] == 0
    assert len(figures["per_page"]) == 3 and all(p["answered"] == p["moves"] > 0 for p in figures["per_page"])
    latency = figures["latency_ms"]
    assert 0 < latency["p50"] <= latency["p95"] <= latency["p99"] <= latency["max"]
    rss = figures["rss_mb"]
    assert 0 < rss["start"] <= rss["max"] and rss["end"] <= rss["max"]
