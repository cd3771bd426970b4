"""The live rig's benchmarks run and report the figures they promise (not timed here)."""
from __future__ import annotations

import argparse

import pytest

from rig.benchmarks import latency, session


def args_for(module, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    module.register(parser)
    return parser.parse_args(argv)


def test_latency_figures_per_device_kind_and_frame_clock():
    figures = latency.run(args_for(latency, ["--seconds", "0.6", "--devices", "midi,can,livelink,osc",
                                             "--size", "64x64"]))
    assert set(figures["devices"]) == {"midi", "can", "livelink", "osc"}
    for kind, device in figures["devices"].items():
        assert device["wire_ms"] == pytest.approx(latency.DEVICES[kind][2])
        for mode in ("fixed", "low"):
            run = device[mode]
            assert {"p50_ms", "p95_ms", "p99_ms", "p50_beyond_wire_ms", "p99_beyond_wire_ms",
                    "engine_render_p50_ms", "engine_render_p99_ms", "waiting_p50_ms", "waiting_p99_ms"} <= set(run)
            assert run["events"] > 0, (kind, mode)
            assert 0 < run["p50_ms"] <= run["p95_ms"] <= run["p99_ms"]
            assert run["p99_beyond_wire_ms"] == pytest.approx(run["p99_ms"] - device["wire_ms"])
            assert 0 < run["engine_render_p50_ms"] <= run["engine_render_p99_ms"]
            assert 0 <= run["waiting_p50_ms"] <= run["waiting_p99_ms"] <= run["p99_ms"]
            for part in ("waiting_busy_p99_ms", "waiting_start_p99_ms"):     # the waiting's two parts
                assert 0 <= run[part] <= run["p99_ms"], (kind, mode, part)
        assert device["low"]["missed_frames"] == 0          # a low-latency loop has no ticks to miss
    assert figures["fps"] == 60.0
    for mode, summary in figures["modes"].items():
        assert summary["frames"] == sum(d[mode]["frames"] for d in figures["devices"].values()) > 0
        assert summary["target_p99_beyond_wire_ms"] > 0 and isinstance(summary["met"], bool)
        # which devices missed the target
        assert summary["met"] == (summary["missed_by"] == [])
        assert summary["missed_by"] == sorted(k for k, d in figures["devices"].items()
                                              if d[mode]["p99_beyond_wire_ms"] > summary["target_p99_beyond_wire_ms"])
        for device in figures["devices"].values():
            assert device[mode]["reports_per_second"] == pytest.approx(device[mode]["events"] / 0.6)
    assert figures["modes"]["fixed"]["target_p99_beyond_wire_ms"] == pytest.approx(1000.0 / 60.0)
    assert figures["missed_frames"] >= 0


def test_latency_runs_one_frame_clock_when_asked():
    figures = latency.run(args_for(latency, ["--seconds", "0.5", "--devices", "can", "--size", "32x32",
                                             "--modes", "low"]))
    assert set(figures["modes"]) == {"low"} and set(figures["devices"]["can"]) == {"wire_ms", "low"}


def test_latency_rejects_an_unknown_device_kind():
    from faces_base.errors import UserError

    with pytest.raises(UserError, match="unknown kind 'serial'"):
        latency.run(args_for(latency, ["--devices", "serial"]))
    with pytest.raises(UserError, match="unknown frame clock 'soon'"):
        latency.run(args_for(latency, ["--modes", "soon"]))


def test_session_counts_every_event_and_fits_the_take():
    figures = session.run(args_for(session, ["--minutes", "0.02", "--size", "32x32"]))
    assert figures["frames"] >= 72
    assert figures["events_equal"], (figures["events_sent"], figures["events_received"])
    assert figures["events_sent"] == figures["events_received"]
    assert all(n > 0 for n in figures["events_received"].values())
    assert set(figures["events_received"]) == {"puck", "faders", "box", "spacenav"}
    assert figures["rss_growth_mb"] is not None and figures["frames_per_s"] > 0
    assert figures["script_keys"] > 0 and figures["key_ratio"] > 0
