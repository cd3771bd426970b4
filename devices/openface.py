"""OpenFace 2.x FeatureExtraction CSV as a device: a recorded take, or one still being written.

``openface://take.csv[?follow=1][&realtime=1][&confidence=0.7]`` reads the CSV
OpenFace's FeatureExtraction writes (``RecorderCSV.cpp``): a header row of column names
(older versions write them with a leading space, `` AU01_r``, so names are stripped),
then one row per frame. Controls, each event when its value changes:

    openface:AU12_r        intensity, OpenFace's 0..5 scaled to 0..1, for AU01 02 04 05 06
                           07 09 10 12 14 15 17 20 23 25 26 45
    openface:AU28_c        presence 0 or 1, for the same AUs and AU28
    openface:gaze_angle_x  gaze_angle_x/_y and pose_Rx/_Ry/_Rz, radians (clipped to +-1)

A frame OpenFace marks ``success 0`` or whose ``confidence`` is below the threshold
(0.7, as FACSvatar drops them) is held: it gives no events, so the face keeps the last
good frame, and it is counted as "low confidence frames". A row that is cut short, has
the wrong number of fields or a field that is not a number is counted ("malformed
rows") and skipped. With ``follow=1`` the device keeps reading as OpenFace appends
(a row still being written is completed before it is read); otherwise it stops at the end
of the file and sets `finished`. ``realtime=1`` plays the rows at their ``timestamp``
pace instead of as fast as they are read.
"""
from __future__ import annotations

import math
import re
import threading
import time as _time
from pathlib import Path

from devices.base import ControlEvent, Device, TransportLost, close_quietly
from devices.errors import DeviceFileNotFound
from devices.url import DeviceURL
from faces_base.errors import UserError

INTENSITY_AUS = ("AU01", "AU02", "AU04", "AU05", "AU06", "AU07", "AU09", "AU10", "AU12", "AU14", "AU15",
                 "AU17", "AU20", "AU23", "AU25", "AU26", "AU45")
PRESENCE_AUS = tuple(sorted((*INTENSITY_AUS, "AU28")))
ANGLES = ("gaze_angle_x", "gaze_angle_y", "pose_Rx", "pose_Ry", "pose_Rz")
REQUIRED = ("timestamp", "confidence", "success")
#: OpenFace's AU intensity scale
INTENSITY_MAX = 5.0
DEFAULT_CONFIDENCE = 0.7
#: a row longer than this is not OpenFace output (a full row is about 6 kB)
MAX_LINE = 1 << 20

MALFORMED_ROWS = "malformed rows"
LOW_CONFIDENCE = "low confidence frames"
OVERSIZED_ROWS = "oversized rows"
PREFIX = "openface:"

_AU_COLUMN = re.compile(r"^AU\d\d_[rc]$")


def parse_header(line: str) -> list[str]:
    """Column names of a header row, stripped of the spaces older versions put before them."""
    return [name.strip() for name in line.rstrip("\r\n").split(",")]


class OpenFaceDecoder:
    """CSV bytes to events; the first line is the header. See the module docstring."""

    def __init__(self, device: str = "openface", confidence: float = DEFAULT_CONFIDENCE, source: str = "csv"):
        self.device = device
        self.threshold = confidence
        self.source = source
        self.columns: list[str] | None = None
        self.last_timestamp: float | None = None
        self._wanted: list[tuple[int, str, str]] = []      # (column index, control, kind r/c/angle)
        self._index: dict[str, int] = {}
        self._buffer = b""
        self._values: dict[str, float] = {}
        self._dropped: dict[str, int] = {}

    def reset(self) -> None:
        """A new file: forget the header, the partial line and the held values."""
        self.columns = None
        self._buffer = b""
        self._values.clear()

    def take_dropped(self) -> dict[str, int]:
        dropped, self._dropped = self._dropped, {}
        return dropped

    def _drop(self, kind: str) -> None:
        self._dropped[kind] = self._dropped.get(kind, 0) + 1

    def _set_header(self, line: str) -> None:
        columns = parse_header(line)
        missing = [name for name in REQUIRED if name not in columns]
        if missing:
            raise UserError(f"{self.source}: line 1: not an OpenFace CSV header: no column "
                            + ", ".join(missing))
        self.columns = columns
        self._index = {name: i for i, name in enumerate(columns)}
        self._wanted = []
        for i, name in enumerate(columns):
            if _AU_COLUMN.match(name):
                self._wanted.append((i, PREFIX + name, name[-1]))
            elif name in ANGLES:
                self._wanted.append((i, PREFIX + name, "angle"))

    def timestamp_of(self, line: bytes) -> float | None:
        """The `timestamp` of a data row (None for the header or a bad row), for pacing."""
        if self.columns is None:
            return None
        fields = line.decode("utf-8", "replace").split(",")
        try:
            return float(fields[self._index["timestamp"]])
        except (IndexError, ValueError):
            return None

    def feed(self, data: bytes, time: float | None = None) -> list[ControlEvent]:
        t = 0.0 if time is None else time
        self._buffer += bytes(data)
        events: list[ControlEvent] = []
        while b"\n" in self._buffer:
            line, self._buffer = self._buffer.split(b"\n", 1)
            events.extend(self._row(line, t))
        if len(self._buffer) > MAX_LINE:
            self._drop(OVERSIZED_ROWS)
            self._buffer = b""
        return events

    def _row(self, raw: bytes, t: float) -> list[ControlEvent]:
        if len(raw) > MAX_LINE:
            self._drop(OVERSIZED_ROWS)
            return []
        try:
            line = raw.decode("utf-8").rstrip("\r")
        except UnicodeDecodeError:
            self._drop(MALFORMED_ROWS)
            return []
        if not line.strip():
            return []
        if self.columns is None:
            self._set_header(line)
            return []
        fields = line.split(",")
        if len(fields) != len(self.columns):
            self._drop(MALFORMED_ROWS)
            return []
        try:
            confidence = float(fields[self._index["confidence"]])
            success = float(fields[self._index["success"]])
            timestamp = float(fields[self._index["timestamp"]])
            values = [(control, kind, float(fields[i])) for i, control, kind in self._wanted]
        except ValueError:
            self._drop(MALFORMED_ROWS)
            return []
        if not all(math.isfinite(v) for _, _, v in values) or not math.isfinite(confidence):
            self._drop(MALFORMED_ROWS)
            return []
        self.last_timestamp = timestamp
        if success < 0.5 or confidence < self.threshold:
            self._drop(LOW_CONFIDENCE)
            return []
        events = []
        for control, kind, v in values:
            if kind == "r":
                value = min(max(v / INTENSITY_MAX, 0.0), 1.0)
            elif kind == "c":
                value = 1.0 if v >= 0.5 else 0.0
            else:
                value = min(max(v, -1.0), 1.0)
            if self._values.get(control) == value:
                continue
            self._values[control] = value
            events.append(ControlEvent(self.device, control, round(v * 1000), value, t))
        return events


class OpenFaceDevice(Device):
    """Reads an OpenFace CSV line by line on the device thread; see the module docstring."""

    def __init__(self, url: str, path: Path, *, follow: bool, realtime: bool, confidence: float,
                 raw_log: str | None = None, after_open=None):
        super().__init__(url, raw_log=raw_log)
        self.path = path
        self.follow = follow
        self.realtime = realtime
        self.decoder = OpenFaceDecoder(self.name, confidence, str(path))
        #: set once a file not followed has been read to its end
        self.finished = threading.Event()
        self._file = None
        self._line = b""
        self._clock: tuple[float, float] | None = None      # (monotonic, timestamp) of the first row
        self._after_open = after_open

    def describe(self) -> str:
        columns = self.decoder.columns
        return f"OpenFace CSV {self.path}" + (f", {len(columns)} columns" if columns else "")

    def _open(self) -> None:
        if self._file is not None:
            return
        try:
            self._file = open(self.path, "rb")
            first = self._file.readline(MAX_LINE + 1)
            self._file.seek(0)
        except FileNotFoundError:
            raise DeviceFileNotFound(f"{self.name}: OpenFace CSV", self.path) from None
        except OSError as exc:
            raise UserError(f"{self.name}: cannot read {self.path}: {exc.strerror or exc}") from None
        if first.endswith(b"\n"):          # a header already there: check it now, where the user sees it
            columns = parse_header(first.decode("utf-8", "replace"))
            missing = [name for name in REQUIRED if name not in columns]
            if missing:
                self._file.close()
                self._file = None
                raise UserError(f"{self.path}: line 1: not an OpenFace CSV header: no column {', '.join(missing)}")
        if self._after_open is not None:
            self._after_open()

    def _read(self, timeout: float) -> list[ControlEvent]:
        if self._file is None:
            raise TransportLost("file closed")
        if not self._line.endswith(b"\n"):
            chunk = self._file.readline(MAX_LINE + 1)
            if not chunk:
                if not self.follow:
                    self.finished.set()
                self._stop.wait(timeout)
                return []
            self._line += chunk
            if not self._line.endswith(b"\n") and len(self._line) <= MAX_LINE:
                return []                        # a row still being written: wait for its end
        if self.realtime and not self._due(timeout):
            return []
        line, self._line = self._line, b""
        return self._decode_raw(line, _time.monotonic())

    def _due(self, timeout: float) -> bool:
        """Wait (at most `timeout`) for the pending row's moment; True once it has come."""
        stamp = self.decoder.timestamp_of(self._line)
        if stamp is None:
            return True
        now = _time.monotonic()
        if self._clock is None:
            self._clock = (now, stamp)
        wait = self._clock[0] + (stamp - self._clock[1]) - now
        if wait <= 0:
            return True
        self._stop.wait(min(wait, timeout))
        return wait <= timeout

    def _close(self) -> None:
        close_quietly(self._file)
        self._file = None


OPTIONS = ("follow", "realtime", "confidence", "log")


def _confidence(url: DeviceURL) -> float:
    return url.get_float("confidence", DEFAULT_CONFIDENCE, minimum=0.0, maximum=1.0) or 0.0


def decoder_for(url: DeviceURL, notes: dict[str, str]) -> OpenFaceDecoder:
    """The decoder replaying a raw log of `url`."""
    return OpenFaceDecoder(url.text, _confidence(url), url.target)


def open_url(url: DeviceURL) -> OpenFaceDevice:
    """``openface://PATH.csv[?follow=1][&realtime=1][&confidence=0.7][&log=FILE]``."""
    url.check_options(OPTIONS)
    if not url.target:
        raise UserError(f"device URL {url.text!r}: expected openface://PATH.csv")
    return OpenFaceDevice(url.text, Path(url.target), follow=bool(url.get_bool("follow", False)),
                          realtime=bool(url.get_bool("realtime", False)), confidence=_confidence(url),
                          raw_log=url.raw_log)
