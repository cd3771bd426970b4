"""The one queue a device's events go to, and the listeners each event is handed to.

Whatever thread has an event (the reader thread, or a push backend's own thread: mido's
callback, python-can's Notifier) delivers it here with `put`: it is queued for `events()`
and `poll()`, then handed to every listener on that same thread. The queue is bounded:
when nobody reads it the oldest event is thrown away and counted as unread (the
listeners have still seen it).
"""
from __future__ import annotations

import logging
import queue
import threading
import time as _time
from collections.abc import Callable, Iterator

from devices.events import ControlEvent, Listener
from devices.losses import UNREAD, Losses

log = logging.getLogger("devices.base")


class Delivery:
    """A device's event queue and listeners; `put` may be called from any thread."""

    def __init__(self, device: str, losses: Losses, size: int = 100_000):
        self.device = device
        self._losses = losses
        self._queue: queue.Queue[ControlEvent] = queue.Queue(maxsize=size)
        self._listeners: list[Listener] = []
        self._lock = threading.Lock()

    def add_listener(self, callback: Listener) -> None:
        with self._lock:
            self._listeners.append(callback)

    def remove_listener(self, callback: Listener) -> None:
        with self._lock:
            if callback in self._listeners:
                self._listeners.remove(callback)

    def put(self, event: ControlEvent) -> None:
        """Queue `event` (dropping the oldest when full), then hand it to the listeners."""
        try:
            self._queue.put_nowait(event)
        except queue.Full:
            try:
                self._queue.get_nowait()
                self._losses.count(UNREAD)
            except queue.Empty:
                pass
            self._queue.put_nowait(event)
        with self._lock:
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(event)
            except Exception:  # noqa: BLE001 - a faulty listener must not stop the device
                log.exception("%s: listener %r failed", self.device, listener)

    def events(self, timeout: float | None, closed: Callable[[], bool]) -> Iterator[ControlEvent]:
        """Yield events until `timeout` seconds pass with none (None: until `closed()`)."""
        while True:
            deadline = None if timeout is None else _time.monotonic() + timeout
            while True:
                wait = 0.1 if deadline is None else min(0.1, deadline - _time.monotonic())
                try:
                    event = self._queue.get(timeout=max(wait, 0.0))
                    break
                except queue.Empty:
                    if closed():
                        return
                    if deadline is not None and _time.monotonic() >= deadline:
                        return
            yield event

    def poll(self) -> list[ControlEvent]:
        """Every event waiting now, without blocking."""
        out: list[ControlEvent] = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out
