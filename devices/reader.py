"""The reader thread of a device: it reads the transport, and reopens it when it goes.

The policy: each turn, `_read(read_timeout)`; its events are delivered. When the
transport disappears (`_read` raises OSError: a cable pulled, a port gone) the transport
is closed, the device marked disconnected (a ``connection`` 0.0 event), and `_open()`
retried every `reconnect_interval` seconds until it succeeds (``connection`` 1.0) or the
device is closed. A read or reopen that fails by a fault of the backend (any other
exception) is counted and logged (devices.losses), and tried again.
"""
from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from devices.events import ControlEvent
from devices.losses import READ_ERRORS, REOPEN_ERRORS, Losses
from devices.transport import Transport
from faces_base.errors import UserError

log = logging.getLogger("devices.base")


class Reader:
    """Runs `transport` on its own thread until `stop` is set."""

    def __init__(self, transport: Transport, name: str, stop: threading.Event, losses: Losses, *,
                 connected: Callable[[], bool], set_connected: Callable[[bool], None],
                 deliver: Callable[[ControlEvent], None]):
        self.transport = transport
        self.name = name
        self.stop = stop
        self._losses = losses
        self._connected = connected
        self._set_connected = set_connected
        self._deliver = deliver
        self.thread = threading.Thread(target=self._run, name=f"device {name}", daemon=True)

    def start(self) -> None:
        self.thread.start()

    def join(self) -> None:
        """Wait for the thread to end (`stop` set), unless called from the thread itself."""
        if self.thread is not threading.current_thread():
            self.thread.join()

    def _run(self) -> None:
        transport, stop = self.transport, self.stop
        while not stop.is_set():
            if not self._connected():
                try:
                    transport._open()
                except (OSError, UserError) as exc:  # still gone (or not answering): keep trying until closed
                    log.debug("%s: reopen failed: %s", self.name, exc)
                    transport._safe_close()
                    stop.wait(transport.reconnect_interval)
                    continue
                except Exception as exc:  # noqa: BLE001 - a fault in the backend's open: counted, retried
                    self._losses.failure(REOPEN_ERRORS, "reopen failed", exc)
                    transport._safe_close()
                    stop.wait(transport.reconnect_interval)
                    continue
                if stop.is_set():
                    transport._safe_close()
                    break
                self._set_connected(True)
            try:
                events = transport._read(transport.read_timeout)
            except OSError as exc:  # the transport has gone (TransportLost, a pulled cable): reconnect
                if stop.is_set():
                    break
                log.info("%s: transport lost: %s", self.name, exc)
                transport._safe_close()
                self._set_connected(False)
                stop.wait(transport.reconnect_interval)
                continue
            except Exception as exc:  # noqa: BLE001 - a fault in the backend, not a lost transport
                if stop.is_set():
                    break
                self._losses.failure(READ_ERRORS, "read failed", exc)
                stop.wait(transport.reconnect_interval)
                continue
            for event in events:
                self._deliver(event)
