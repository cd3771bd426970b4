"""Simulators' real-time pacing: each burst at its moment, never early, and stopping at once."""
from __future__ import annotations

import threading
import time

from sim.pacing import paced


def test_bursts_come_in_order_and_never_before_their_moment():
    stop = threading.Event()
    start = time.monotonic()
    seen = []
    watched = []
    for t, burst in paced([(0.0, "a"), (0.05, "b"), (0.12, "c")], stop, start=start, tick=0.01,
                          waiting=watched.append):
        seen.append((burst, time.monotonic() - start >= t))
    assert seen == [("a", True), ("b", True), ("c", True)]
    assert watched and watched == sorted(watched)  # the waiting hook saw the clock move on


def test_a_stop_ends_the_timeline_at_once():
    stop = threading.Event()
    timeline = [(0.0, 1), (60.0, 2)]
    threading.Timer(0.1, stop.set).start()
    began = time.monotonic()
    assert [burst for _, burst in paced(timeline, stop)] == [1]
    assert time.monotonic() - began < 30  # far from the minute the second burst would have waited
