"""What one WebSocket is still to be sent, sent by its own task so no reader ever waits on it.

The server never awaits a send: it puts messages into a page's `Outbox` and goes on. The
outbox's task sends them in order. Messages that only say "this is how things are now"
(the face, the state, the slider values, the rig's figures) are *latest* values: a page
that reads slowly is sent only the newest of each, at the place in the order where the
first unsent one was put. Everything else (replies, the mesh, a device's control events)
is queued; a queue that fills (a page that never reads but keeps asking), or a send that
waits longer than `stall_seconds` (a page that stopped reading), closes that connection.
"""
from __future__ import annotations

import asyncio
import logging
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from aiohttp import web

log = logging.getLogger(__name__)

MAX_QUEUED = 256          # replies and other messages waiting for one page
STALL_SECONDS = 10.0      # one send waiting this long: the page has stopped reading


class _Latest:
    """The place in the order where the newest value of one kind is sent."""

    __slots__ = ("kind",)

    def __init__(self, kind: str):
        self.kind = kind


class Outbox:
    """One WebSocket's messages to send; see the module docstring."""

    def __init__(self, ws: web.WebSocketResponse, transport: Any, name: str,
                 render: Callable[[str, Any], str | bytes | None] | None = None,
                 max_queued: int = MAX_QUEUED, stall_seconds: float = STALL_SECONDS):
        self.ws = ws
        self.name = name
        self._transport = transport
        self._render = render or (lambda kind, value: value)
        self.max_queued = max_queued
        self.stall_seconds = stall_seconds
        self._items: deque[Any] = deque()
        self._latest: dict[str, tuple[_Latest, Any]] = {}
        self.queued = 0
        self.dropped = 0          # latest values replaced before they were sent
        self.sending_since: float | None = None     # monotonic time the send under way began
        self.closed = False
        self.why_closed: str | None = None
        self._wake = asyncio.Event()
        self._task: asyncio.Task | None = None

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run())

    def put(self, data: str | bytes) -> None:
        """Queue a message that must arrive (a reply, the mesh, a control event)."""
        if self.closed:
            return
        if self.queued >= self.max_queued:
            self.close(f"more than {self.max_queued} messages waiting (the page is not reading)")
            return
        self._items.append(data)
        self.queued += 1
        self._wake.set()

    def latest(self, kind: str, value: Any) -> None:
        """The newest `kind` (frame, state, values, rig): replaces one not yet sent."""
        if self.closed:
            return
        held = self._latest.get(kind)
        if held is not None:
            self.dropped += 1
            self._latest[kind] = (held[0], value)
            return
        place = _Latest(kind)
        self._latest[kind] = (place, value)
        self._items.append(place)
        self._wake.set()

    def forget(self, kind: str) -> None:
        """Drop an unsent `kind` (a newer state holds the values it would have sent)."""
        self._latest.pop(kind, None)

    def close(self, why: str) -> None:
        """Close the connection now: its reader ends, the server forgets the page."""
        if self.closed:
            return
        self.closed, self.why_closed = True, why
        log.info("studio: closing %s: %s", self.name, why)
        self._items.clear()
        self._latest.clear()
        self._wake.set()
        if self._transport is not None:
            self._transport.abort()

    async def stop(self) -> None:
        """End the sending task (the connection has gone)."""
        self.closed = True
        self._wake.set()
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - it is going away
                pass

    def _next(self) -> str | bytes | None:
        item = self._items.popleft()
        if not isinstance(item, _Latest):
            self.queued -= 1
            return item
        held = self._latest.get(item.kind)
        if held is None or held[0] is not item:
            return None                      # forgotten, or replaced by a later place
        del self._latest[item.kind]
        return self._render(item.kind, held[1])

    async def _run(self) -> None:
        ws = self.ws
        while not self.closed:
            if not self._items:
                self._wake.clear()
                await self._wake.wait()
                continue
            data = self._next()
            if data is None:
                continue
            self.sending_since = time.monotonic()
            try:
                send = ws.send_bytes(data) if isinstance(data, bytes) else ws.send_str(data)
                await asyncio.wait_for(send, self.stall_seconds)
                self.sending_since = None
            except TimeoutError:
                self.close(f"a message waited {self.stall_seconds:g} s to be sent (the page is not reading)")
            except (ConnectionError, RuntimeError):
                self.closed = True         # the peer went away; the reader sees it too
