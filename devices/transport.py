"""What a backend is: a transport the device opens, reads and closes.

A backend implements three methods (the reader thread, devices.reader, calls them):

- `_open()`: open the transport and run any handshake; raise on failure. The first
  open's error reaches the user, so make it a `UserError` that says what to check
  (devices.errors: a `DeviceOpenError` when the device itself would not open);
- `_read(timeout)`: wait at most `timeout` seconds, return the decoded events (maybe
  none); raise `OSError` (or `TransportLost`) when the transport has gone. A push
  backend (devices.push) has its transport call it back instead, and only watches here;
- `_close()`: release the transport; must not raise (`close_quietly` helps).

`reconnect_interval` and `read_timeout` are the reader's policy for this transport.
"""
from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from typing import Protocol

from devices.events import ControlEvent

log = logging.getLogger("devices.base")


class TransportLost(OSError):
    """Raised by a backend's `_read` when its transport has gone away."""


class Closeable(Protocol):
    def close(self) -> None: ...


class ChunkDecoder(Protocol):
    """A decoder raw chunks go through, live and when a raw log is replayed."""

    def feed(self, data: bytes, time: float | None = None) -> list[ControlEvent]: ...


def close_quietly(resource: Closeable | None) -> None:
    """Close a transport that may already be gone (a pulled cable): closing never raises."""
    if resource is None:
        return
    try:
        resource.close()
    except Exception:  # noqa: BLE001 - a vanished port fails to close in its own ways
        log.debug("error closing %r", resource, exc_info=True)


class Transport(ABC):
    """The three operations of a backend, and the reader's policy for them."""

    #: seconds between attempts to reopen a lost transport
    reconnect_interval: float = 0.2
    #: how long one `_read` may block, which bounds how quickly `close()` returns
    read_timeout: float = 0.05
    #: "stream" for byte streams, "packet" for devices whose chunks are whole reports
    framing: str = "stream"
    #: what turns this device's raw chunks into events (bytes for streams, one report for packets)
    decoder: ChunkDecoder | None = None

    @abstractmethod
    def _open(self) -> None:
        """Open the transport and run the handshake; raise when that fails."""

    @abstractmethod
    def _read(self, timeout: float) -> list[ControlEvent]:
        """Wait up to `timeout` s; return decoded events; raise OSError when the transport is gone."""

    @abstractmethod
    def _close(self) -> None:
        """Release the transport; never raise."""

    def _safe_close(self) -> None:
        """`_close`, with a backend's fault in it logged rather than raised."""
        try:
            self._close()
        except Exception:  # noqa: BLE001
            log.exception("%s: error while closing the transport", getattr(self, "name", type(self).__name__))
