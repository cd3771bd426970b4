"""The one interface every controller speaks: control events from a device opened by URL.

A `Device` is a transport (devices.transport: what a backend implements) run by a reader
thread (devices.reader: reading, and reopening a lost transport), whose events go to one
queue and to listeners (devices.delivery). Read them with `events()` or `poll()`, or
`add_listener`. When the transport disappears (cable pulled, port gone) the device emits
a status event ``control="connection", value=0.0``, retries `_open()` every
`reconnect_interval` seconds and emits ``value=1.0`` when the transport is back.

Writing a backend: subclass `Device` (or `devices.push.PushDevice` when the transport
calls you back with each chunk), set your own attributes, call
``super().__init__(url, raw_log=..., name=...)`` and implement `_open`, `_read` and
`_close` (devices.transport says what each must do). In `_read`, call
`self._decode_raw(chunk, t)` with each raw chunk and its arrival time: it writes the raw
log and decodes with `decoder` (devices.raw_input), so a raw log replays to identical
events. `_note_raw` notes in the raw log what decoding it later needs.

`open()` (called by `devices.open_device`, or by entering the context manager)
performs the first open and starts the thread; `close()` stops and joins it.

Nothing is lost in silence: `device.dropped` counts, by kind, what never became an event
(devices.losses lists the kinds).
"""
from __future__ import annotations

import logging
import threading
import time as _time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from devices.delivery import Delivery
from devices.errors import DeviceOpenError
from devices.events import CONNECTION, PROXIMITY, ControlEvent, Listener
from devices.losses import DECODER_ERRORS, READ_ERRORS, REOPEN_ERRORS, UNREAD, Losses, format_dropped
from devices.raw_input import RawInput
from devices.reader import Reader
from devices.transport import ChunkDecoder, Closeable, Transport, TransportLost, close_quietly
from faces_base.errors import UserError

log = logging.getLogger(__name__)

__all__ = ["CONNECTION", "DECODER_ERRORS", "PROXIMITY", "READ_ERRORS", "REOPEN_ERRORS", "UNREAD", "ChunkDecoder",
           "Closeable", "ControlEvent", "Device", "Listener", "TransportLost", "close_quietly", "format_dropped"]


class Device(Transport):
    """A controller opened by URL, read on its own thread; see the module docstring."""

    def __init__(self, url: str, *, raw_log: str | Path | None = None, name: str | None = None,
                 queue_size: int = 100_000):
        self.url = url
        #: what events carry in `device`: the URL the user opened
        self.name = name or url
        self._losses = Losses(self.name)
        self._delivery = Delivery(self.name, self._losses, queue_size)
        self._raw = RawInput(self.name, self._losses, raw_log)
        self._stop = threading.Event()
        self._reader: Reader | None = None
        self._connected = False
        self._closed = False
        self._attached: list[Closeable] = []

    # -- life cycle ---------------------------------------------------------------------
    def open(self) -> Device:
        """Open the transport (errors reach the caller) and start the reader thread."""
        if self._reader is not None:
            return self
        if self._closed:
            raise UserError(f"{self.name}: device already closed")
        try:
            self._raw.open_log(self.framing)
            self._open()
        except BaseException as exc:
            # a device that failed to open is finished: the simulator or log behind it is let go
            self._closed = True
            self._release()
            if isinstance(exc, OSError):
                raise DeviceOpenError(self.name, f"cannot open: {exc.strerror or exc}") from None
            raise
        self._set_connected(True)
        self._reader = Reader(self, self.name, self._stop, self._losses, connected=lambda: self._connected,
                              set_connected=self._set_connected, deliver=self._emit)
        self._reader.start()
        return self

    def close(self) -> None:
        """Stop the reader thread, wait for it, and release the transport. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._reader is not None:
            self._reader.join()
        if self._connected:
            self._safe_close()
            self._connected = False
        self._release()

    def _release(self) -> None:
        for resource in reversed(self._attached):
            try:
                resource.close()
            except Exception:  # noqa: BLE001 - closing must go on for the rest
                log.exception("%s: error closing %r", self.name, resource)
        self._attached.clear()
        self._raw.close_log()

    def attach(self, resource: Closeable) -> None:
        """Close `resource` (e.g. the simulator behind a ``sim+`` device) when this device closes."""
        self._attached.append(resource)

    def __enter__(self) -> Device:
        return self.open()

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def _thread(self) -> threading.Thread | None:
        """The reader thread, once open."""
        return self._reader.thread if self._reader is not None else None

    @property
    def connected(self) -> bool:
        """True while the transport is up."""
        return self._connected

    @property
    def closed(self) -> bool:
        return self._closed

    def describe(self) -> str:
        """What the device told us about itself (model, firmware, range), for people; may be empty."""
        return ""

    @property
    def dropped(self) -> dict[str, int]:
        """What never became an event, by kind (devices.losses), counted since open."""
        return self._losses.counts()

    def count_dropped(self, kind: str, count: int = 1) -> None:
        """Backends count what they throw away (any thread)."""
        self._losses.count(kind, count)

    # -- consumers ------------------------------------------------------------------
    def add_listener(self, callback: Listener) -> None:
        """Call `callback(event)` for every event as it arrives, on the thread that delivers it
        (the reader thread; a push backend's own thread): it must be quick."""
        self._delivery.add_listener(callback)

    def remove_listener(self, callback: Listener) -> None:
        self._delivery.remove_listener(callback)

    def events(self, timeout: float | None = 1.0) -> Iterator[ControlEvent]:
        """Yield events until `timeout` seconds pass with none (None: until closed)."""
        if self._reader is None and not self._closed:
            self.open()
        return self._delivery.events(timeout, lambda: self._closed)

    def poll(self) -> list[ControlEvent]:
        """Every event waiting now, without blocking (for a frame loop)."""
        return self._delivery.poll()

    # -- what backends call -------------------------------------------------------------
    def _emit(self, event: ControlEvent) -> None:
        """Deliver one event to the queue and the listeners."""
        self._delivery.put(event)

    def _set_connected(self, connected: bool) -> None:
        self._connected = connected
        now = _time.monotonic()
        self._raw.mark_connection(connected, now)
        self._emit(ControlEvent.connection(self.name, connected, now))

    def _log_raw(self, data: bytes, time: float) -> None:
        """Backends call this with every raw chunk and its arrival time."""
        self._raw.log(data, time)

    def _mark_raw_connection(self, connected: bool, time: float) -> None:
        """Mark in the raw log the device falling silent or speaking again (not the transport)."""
        self._raw.mark_connection(connected, time)

    def _decode_raw(self, data: bytes, time: float) -> list[ControlEvent]:
        """Log a raw chunk and decode it with `decoder`, both with its arrival time, so that
        the raw log replays through the same decoder to identical events."""
        self._raw.log(data, time)
        return self._feed_decoder(data, time)

    def _feed_decoder(self, data: Any, time: float) -> list[ControlEvent]:
        """Decode one chunk with `decoder`, counting what it throws away (devices.raw_input)."""
        return self._raw.decode(self.decoder, data, time, type(self).__name__)

    def _log_failure(self, kind: str, what: str, exc: Exception) -> None:
        """Count a failure of `kind`; its first is logged with its traceback, the rest with the cause."""
        self._losses.failure(kind, what, exc)

    def _note_raw(self, key: str, value: str) -> None:
        """Backends note in the raw log what decoding it later needs (learnt in the handshake)."""
        self._raw.note(key, value)
