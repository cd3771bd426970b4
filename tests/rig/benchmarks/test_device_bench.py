"""The devices benchmark: every decoder and delay path runs and reports its figures beside a baseline."""
from __future__ import annotations

import argparse

from rig.benchmarks import devices


def _args(**over):
    parser = argparse.ArgumentParser()
    devices.register(parser)
    args = parser.parse_args([])
    for key, value in over.items():
        setattr(args, key, value)
    return args


STREAM_KEYS = {"events_per_s", "packets_per_s", "events", "cost_vs_baseline", "bytes", "baseline_bytes_per_s"}
PACKET_KEYS = {"events_per_s", "packets_per_s", "events", "cost_vs_baseline", "baseline_packets_per_s"}


def test_throughput_figures_for_every_decoder():
    packets = 120
    figures = devices.run(_args(packets=packets, min_time=0.01, no_delay=True))
    throughput = figures["throughput"]
    assert set(throughput) == {"summa_mm", "wacom_iv", "midi", "hid", "can", "livelink", "osc_vmc", "openface"}
    # face trackers: every channel once, then the two moving ones in every packet or row
    assert throughput["livelink"]["events"] == 61 + 2 * (packets - 1)
    assert throughput["osc_vmc"]["events"] == 52 + 2 * (packets - 1)
    assert throughput["openface"]["events"] == 40 + 2 * (packets - 1)   # 5 angles, 17 intensities, 18 presences
    assert set(throughput["summa_mm"]) == set(throughput["wacom_iv"]) == STREAM_KEYS
    assert set(throughput["midi"]) == STREAM_KEYS | {"profile"}
    assert set(throughput["hid"]) == PACKET_KEYS | {"profile"} and set(throughput["can"]) == PACKET_KEYS | {"dbc"}
    # the tablets: proximity once, x and y in every packet, button 1 down at packet 50 and up at 100
    assert throughput["summa_mm"]["events"] == throughput["wacom_iv"]["events"] == 1 + 2 * packets + 2
    assert throughput["summa_mm"]["bytes"] == 5 * packets and throughput["wacom_iv"]["bytes"] == 7 * packets
    assert throughput["hid"]["events"] == 3 * packets  # three moving axes in every report
    assert throughput["midi"]["events"] >= packets and throughput["can"]["events"] >= packets
    for name, fig in throughput.items():
        assert fig["events_per_s"] > fig["packets_per_s"] > 0, name  # more than one event a packet, above
        assert fig["cost_vs_baseline"] > 1, name  # decoding costs more than merely touching the input
    assert "delay" not in figures and "cost_vs_baseline" in figures["note"]


def test_delay_figures_match_reports_to_events():
    figures = devices.run(_args(packets=50, min_time=0.005, seconds=0.4))
    for name in ("pty_tablet", "midi_usb", "midi_din", "virtual_can"):
        fig = figures["delay"][name]
        assert fig["reports_matched"] >= 10, name
        assert 0 <= fig["p50_ms"] <= fig["p99_ms"] <= fig["max_ms"], name
    # 5 bytes of 14-bit CC with running status take 1.6 ms at 31250 baud: the wire is in the delay
    assert figures["delay"]["midi_din"]["p50_ms"] >= 1.5
