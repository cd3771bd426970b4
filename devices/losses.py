"""Nothing is lost in silence: what never became an event, counted per device and by kind.

`device.dropped` gives the counts (the live rig's HUD and `faces devices --monitor` show them):

    "unread events"    events thrown away because nobody read the queue (listeners saw them)
    "decoder errors"   chunks skipped because the decoder raised on them (logged with the cause;
                       the decoder starts afresh, the transport stays up)
    "read errors"      reads that failed in a way other than a lost transport (logged)
    "reopen errors"    attempts to reopen a lost transport that failed by a fault, not because
                       the transport is still gone (logged; retried)
    "malformed bytes", "malformed reports", "malformed frames" ...
                       input a decoder threw away: noise it resynchronised over, reports of
                       unknown ID or cut short, frames that do not decode

A decoder reports its own losses through an optional ``take_dropped() -> {kind: count}``
(what it threw away since it was last asked), collected after each chunk it is fed.
"""
from __future__ import annotations

import logging
import threading

log = logging.getLogger("devices.base")

UNREAD = "unread events"
DECODER_ERRORS = "decoder errors"
READ_ERRORS = "read errors"
REOPEN_ERRORS = "reopen errors"


def format_dropped(dropped: dict[str, int]) -> str:
    """A device's losses for people: "3 malformed bytes, 1 decoder errors" ("" when none)."""
    return ", ".join(f"{count} {kind}" for kind, count in sorted(dropped.items()) if count)


class Losses:
    """The loss counts of one device, by kind; counted from any thread."""

    def __init__(self, device: str):
        self.device = device
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}

    def counts(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)

    def count(self, kind: str, count: int = 1) -> None:
        if count:
            with self._lock:
                self._counts[kind] = self._counts.get(kind, 0) + count

    def failure(self, kind: str, what: str, exc: Exception) -> None:
        """Count a failure of `kind`; its first is logged with its traceback, the rest with the cause."""
        with self._lock:
            first = not self._counts.get(kind)
            self._counts[kind] = self._counts.get(kind, 0) + 1
        if first:
            log.error("%s: %s: %r", self.device, what, exc, exc_info=exc)
        else:
            log.warning("%s: %s: %r", self.device, what, exc)
