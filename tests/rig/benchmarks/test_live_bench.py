"""The live rig's benchmarks run and report the figures they promise (not timed here)."""
from __future__ import annotations

import argparse

import pytest

from rig.benchmarks import latency, session


def args_for(module, argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    module.register(parser)
    return parser.parse_args(argv)


def test_latency_figures_per_device_kind():
    figures = latency.run(args_for(latency, ["--seconds", "0.6", "--devices", "midi,can,livelink,osc",
                                             "--size", "64x64"]))
    assert set(figures["devices"]) == {"midi", "can", "livelink", "osc"}
    for kind, device in figures["devices"].items():
        assert {"p50_ms", "p95_ms", "p99_ms", "wire_ms"} <= set(device)
        assert device["events"] > 0, kind
        assert 0 < device["p50_ms"] <= device["p95_ms"] <= device["p99_ms"]
        assert device["wire_ms"] == pytest.approx(latency.DEVICES[kind][2])
    assert figures["fps"] == 60.0
    assert figures["frames"] == sum(d["frames"] for d in figures["devices"].values()) > 0
    assert figures["missed_frames"] >= 0


def test_latency_rejects_an_unknown_device_kind():
    from faces_base.errors import UserError

    with pytest.raises(UserError, match="unknown kind 'serial'"):
        latency.run(args_for(latency, ["--devices", "serial"]))


def test_session_counts_every_event_and_fits_the_take():
    figures = session.run(args_for(session, ["--minutes", "0.02", "--size", "32x32"]))
    assert figures["frames"] >= 72
    assert figures["events_equal"], (figures["events_sent"], figures["events_received"])
    assert figures["events_sent"] == figures["events_received"]
    assert all(n > 0 for n in figures["events_received"].values())
    assert set(figures["events_received"]) == {"puck", "faders", "box", "spacenav"}
    assert figures["rss_growth_mb"] is not None and figures["frames_per_s"] > 0
    assert figures["script_keys"] > 0 and figures["key_ratio"] > 0
