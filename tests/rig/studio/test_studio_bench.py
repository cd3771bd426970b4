"""`faces bench studio` in headless chromium: a few moves, with a core kept busy, and where
each move's time went."""
from __future__ import annotations

import argparse
import concurrent.futures
import shutil

import pytest

from rig.benchmarks import studio

pytest.importorskip("playwright")
pytestmark = pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium")


def test_moves_under_load_report_their_breakdown_and_the_pages_own_counts():
    parser = argparse.ArgumentParser()
    studio.register(parser)
    args = parser.parse_args(["--moves", "4", "--drag-seconds", "0.3", "--load", "1"])
    # on a thread of its own: Playwright's sync API refuses a thread where another test's
    # session browser already runs its event loop
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        figures = pool.submit(studio.run, args).result()
    assert figures["moves"] == 4 and figures["load"] == 1
    latency = figures["latency_ms"]
    assert 0 < latency["p50"] <= latency["p95"] <= latency["max"]
    parts = figures["breakdown_p50_ms"]
    assert set(parts) == {"reply", "frame", "decode", "wait_to_draw", "draw_calls", "gpu"}
    assert all(isinstance(v, float) for v in parts.values())
    assert parts["decode"] >= 0 and parts["gpu"] >= 0
    assert 0 <= figures["gpu_share_of_p50"] <= 1
    # the moves' frames are the quick ones (half the canvas each way, one sample), and say so
    drawn = figures["moved_frame"]
    assert (drawn["width"], drawn["height"], drawn["pixels_p50"], drawn["refined"]) == (256, 256, 256 * 256, 0)
    assert drawn["draw_calls"] >= 3          # skin, eyes, strands
    assert "256x256 px" in figures["measured"] and "compositing onto the screen not included" in figures["measured"]
    page = figures["page_per_move"]
    assert {"RecalcStyleCount", "LayoutCount", "ScriptDuration"} <= set(page)
    assert page["ScriptDuration"] > 0


def test_busy_cores_spin_until_closed():
    with studio.BusyCores(2) as busy:
        assert [p.poll() for p in busy.processes] == [None, None]
    assert all(p.returncode is not None for p in busy.processes)


def test_negative_load_is_refused():
    from faces_base.errors import UserError

    parser = argparse.ArgumentParser()
    studio.register(parser)
    with pytest.raises(UserError, match="--load"):
        studio.run(parser.parse_args(["--load", "-1"]))
