"""A device's raw chunks on their way to events: raw-logged, then decoded, losses counted.

Every chunk is written to the raw log (devices.rawlog) with its arrival time and decoded
with that same time, so a raw log replays through the same decoder to identical events.
A decoder that raises on a chunk is logged with the cause and counted; the chunk is
skipped and the decoder starts afresh, while the transport, which did nothing wrong,
stays up.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from devices.events import ControlEvent
from devices.losses import DECODER_ERRORS, Losses
from devices.transport import ChunkDecoder


class RawInput:
    """The raw log (when asked for) and the decoding of one device's chunks."""

    def __init__(self, device: str, losses: Losses, log_path: str | Path | None = None):
        self.device = device
        self._losses = losses
        self._log_path = Path(log_path) if log_path else None
        self._log = None

    def open_log(self, framing: str) -> None:
        """Start the raw log, if one was asked for (before the transport opens)."""
        if self._log_path is not None and self._log is None:
            from devices.rawlog import RawLogWriter

            self._log = RawLogWriter(self._log_path, self.device, framing)

    def close_log(self) -> None:
        if self._log is not None:
            self._log.close()

    def log(self, data: bytes, time: float) -> None:
        if self._log is not None:
            self._log.write(bytes(data), time)

    def note(self, key: str, value: str) -> None:
        if self._log is not None:
            self._log.note(key, value)

    def mark_connection(self, connected: bool, time: float) -> None:
        if self._log is not None:
            self._log.mark_connection(connected, time)

    def decode(self, decoder: ChunkDecoder | None, data: Any, time: float, backend: str = "device"
               ) -> list[ControlEvent]:
        """Decode one chunk with `decoder`, counting what it throws away (see the module docstring)."""
        if decoder is None:
            raise TypeError(f"{backend} decodes raw chunks but has no decoder")
        try:
            events = decoder.feed(data, time)
        except Exception as exc:  # noqa: BLE001 - a decoder bug must not stop the device: logged and counted
            self._losses.failure(DECODER_ERRORS, "the decoder failed on a chunk, skipped it", exc)
            reset = getattr(decoder, "reset", None)
            if reset is not None:
                reset()
            events = []
        take = getattr(decoder, "take_dropped", None)
        if take is not None:
            for kind, count in take().items():
                self._losses.count(kind, count)
        return events
