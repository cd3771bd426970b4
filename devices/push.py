"""Devices whose transport calls back with each chunk: mido's port callback, python-can's Notifier.

Such a transport has its own thread already, so a `PushDevice` does not hand chunks over
to a second queue for the reader thread: the transport's thread calls `_arrived(chunk,
time)`, which writes the raw log, decodes and delivers the events straight into the
device's one queue (devices.delivery) and to its listeners, all under one lock. The
reader thread only watches the transport (`_watch`: is the port still there, has the box
fallen silent) and reopens it when it goes.

Chunks that arrive while the transport is being opened wait until the device has marked
its connection, so events and raw log keep their order: connection first, then data.
"""
from __future__ import annotations

import threading
from typing import Any

from devices.base import Device
from devices.events import ControlEvent


class PushDevice(Device):
    """A device fed by its transport's own thread; see the module docstring.

    A backend implements `_open` (which starts the transport calling `_arrived`) and
    `_close`, and may override `_take` (what one chunk becomes) and `_watch` (checks made
    on the reader thread, under the same lock as the chunks)."""

    def __init__(self, url: str, **kwargs: Any):
        super().__init__(url, **kwargs)
        #: held while a chunk is logged, decoded and delivered, or a status is marked
        self._arrival = threading.Lock()
        self._pending: list[tuple[Any, float]] = []

    def _arrived(self, chunk: Any, time: float) -> None:
        """The transport's thread hands over one chunk with its arrival time."""
        with self._arrival:
            if not self._connected:   # not open yet: after its connection is marked
                self._pending.append((chunk, time))
                return
            self._take(chunk, time)

    def _take(self, chunk: Any, time: float) -> None:
        """One chunk, under the lock: raw-logged, decoded, delivered."""
        for event in self._decode_raw(chunk, time):
            self._emit(event)

    def _set_connected(self, connected: bool) -> None:
        with self._arrival:
            super()._set_connected(connected)
            if connected:
                pending, self._pending = self._pending, []
                for chunk, time in pending:
                    self._take(chunk, time)

    def _read(self, timeout: float) -> list[ControlEvent]:
        """The reader thread's turn: wait, then `_watch` (events arrive through `_arrived`)."""
        self._stop.wait(timeout)
        with self._arrival:
            self._watch()
        return []

    def _watch(self) -> None:
        """Check the transport (under the lock); emit a status or raise TransportLost. Nothing by default."""
