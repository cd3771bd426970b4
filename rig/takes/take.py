"""Takes: a recorded performance kept as a directory of plain text files.

    take.toml      the manifest: mapping (as used, its text), device URLs, head, fps,
                   start time (wall clock, ISO), t0 (time.monotonic() at the take's start)
    <device>.raw   each device's raw input log (devices.rawlog, lossless, timestamped)
    frames.tsv     frame<TAB>time<TAB><target>...   one row per frame; time in seconds
                   since t0; floats written with repr so they read back bit for bit
    consumed.tsv   frame<TAB><device>...            the cumulative count of events each
                   frame had consumed from each device (so a replay feeds the same ones)
    marks.tsv      time<TAB>frame<TAB>kind<TAB>detail   markers, device gaps, punch
                   in/out, record start/stop

A take being recorded is appended as it goes and flushed at least every 100 ms (on the
write that finds 50 ms have passed, and by a background flush when frames stall), so a
recorder killed with SIGKILL leaves a take readable up to 100 ms before the kill. Reading
drops a last line that the kill cut short (it has no newline); any other damage is a
one-line error naming the file and line.
"""
from __future__ import annotations

import datetime
import math
import re
import threading
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
import tomli_w

from faces_base.errors import FileFormatError, UserError
from faces_base.fields import is_number
from faces_base.textfile import read_toml_file, write_text_atomic

MANIFEST = "take.toml"
FRAMES = "frames.tsv"
CONSUMED = "consumed.tsv"
MARKS = "marks.tsv"
RAW_SUFFIX = ".raw"
FORMAT = 1
FLUSH_SECONDS = 0.05          # flush on a write this long after the last flush, and in the background
TAKE_PREFIX = "faces-take-"
MARK_KINDS = ("marker", "gap-start", "gap-end", "punch-in", "punch-out", "record-start", "record-stop",
              "record", "punch")   # the last two: a record or punch button pressed (detail: the control)
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def next_take_dir(parent: Path = Path(".")) -> Path:
    """parent/faces-take-N with N one more than the highest there, so an earlier take is never overwritten."""
    parent = Path(parent)
    highest = 0
    if parent.is_dir():
        for entry in parent.iterdir():
            m = re.fullmatch(re.escape(TAKE_PREFIX) + r"(\d+)", entry.name)
            if m:
                highest = max(highest, int(m.group(1)))
    return parent / f"{TAKE_PREFIX}{highest + 1}"


def _check_name(name: str, what: str) -> str:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise UserError(f"{what} {name!r} cannot be a take column or file name; use letters, digits, '_', '.', '-'")
    return name


@dataclass(frozen=True)
class Mark:
    """Something that happened during a take, at a time (seconds since t0) and frame."""

    time: float
    frame: int
    kind: str
    detail: str = ""


class TakeRecorder:
    """Writes a take as it is performed; create() it, write_frame() every frame, close() at the end."""

    def __init__(self, take_dir: Path, targets: list[str], devices: list[str], files: dict[str, IO[str]]):
        self.dir = take_dir
        self.targets = list(targets)
        self.devices = list(devices)
        self._files = files
        self._lock = threading.Lock()
        self._dirty = False
        self._last_flush = _time.monotonic()
        self._last_consumed = {d: 0 for d in self.devices}
        self._frames_written = 0
        self._closed = threading.Event()
        self._flusher = threading.Thread(target=self._flush_loop, name=f"take-flush {take_dir.name}", daemon=True)
        self._flusher.start()

    @classmethod
    def create(cls, take_dir: Path, manifest: dict, targets: list[str], devices: list[str]) -> TakeRecorder:
        """Make the take directory (new, or empty) and start its files.

        `manifest` is written to take.toml as given (TOML values: the mapping text, device
        URLs, head, fps, t0 ...), with the format, the start time, the targets and the raw
        log names added when missing."""
        take_dir = Path(take_dir)
        fps = manifest.get("fps")
        if not is_number(fps) or not fps > 0:
            raise UserError(f"a take's manifest needs its frame rate 'fps' (a positive number), got {fps!r}")
        for t in targets:
            _check_name(t, "target")
        for d in devices:
            _check_name(d, "device name")
        if len(set(targets)) != len(targets) or len(set(devices)) != len(devices):
            raise UserError("a take's targets and devices must each be named once")
        if take_dir.exists() and (not take_dir.is_dir() or any(take_dir.iterdir())):
            raise UserError(f"cannot record into {take_dir}: it exists and is not an empty folder "
                            f"(a new take needs a new folder, like {next_take_dir(take_dir.parent)})")
        try:
            take_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"cannot make take folder {take_dir}: {exc.strerror}") from None
        full = dict(manifest)
        full.setdefault("format", FORMAT)
        full.setdefault("start_time", datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds"))
        full.setdefault("t0", _time.monotonic())
        full["targets"] = list(targets)
        full["raw_logs"] = {d: d + RAW_SUFFIX for d in devices}
        try:
            text = tomli_w.dumps(full, multiline_strings=True)
        except TypeError as exc:
            raise UserError(f"a take manifest holds TOML values only: {exc}") from None
        write_text_atomic(take_dir / MANIFEST, "# FACES take manifest\n" + text, "take manifest")
        files = {}
        headers = {FRAMES: ["frame", "time", *targets], CONSUMED: ["frame", *devices],
                   MARKS: ["time", "frame", "kind", "detail"]}
        for name, header in headers.items():
            fh = open(take_dir / name, "w", encoding="utf-8", newline="\n")
            fh.write("\t".join(header) + "\n")
            fh.flush()
            files[name] = fh
        return cls(take_dir, targets, devices, files)

    def raw_log_path(self, device: str) -> Path:
        """Where the device's raw log goes: give it to open_device(url, raw_log=...)."""
        if device not in self.devices:
            raise UserError(f"device {device!r} is not one of this take's: {', '.join(self.devices) or 'none'}")
        return self.dir / (device + RAW_SUFFIX)

    def write_frame(self, frame: int, time: float, values: Mapping[str, float],
                    consumed: Mapping[str, int]) -> None:
        """Append one frame: every target's value, and the events consumed so far per device
        (a device left out keeps its last count)."""
        try:
            row = [str(int(frame)), repr(float(time))] + [repr(float(values[t])) for t in self.targets]
        except KeyError as exc:
            raise UserError(f"frame {frame} has no value for target {exc.args[0]!r}") from None
        counts = self._last_consumed
        for d in self.devices:
            counts[d] = int(consumed.get(d, counts[d]))
        line_c = "\t".join([str(int(frame))] + [str(counts[d]) for d in self.devices]) + "\n"
        with self._lock:
            self._check_open()
            self._files[FRAMES].write("\t".join(row) + "\n")
            self._files[CONSUMED].write(line_c)
            self._frames_written += 1
            self._wrote()

    def mark(self, kind: str, time: float, frame: int, detail: str = "") -> None:
        """Append a mark (kind one of MARK_KINDS; detail one line, e.g. the device of a gap)."""
        if kind not in MARK_KINDS:
            raise UserError(f"unknown take mark {kind!r}; expected one of: {', '.join(MARK_KINDS)}")
        detail = " ".join(str(detail).split())
        with self._lock:
            self._check_open()
            self._files[MARKS].write(f"{float(time)!r}\t{int(frame)}\t{kind}\t{detail}\n")
            self._wrote()

    @property
    def frames_written(self) -> int:
        return self._frames_written

    def _check_open(self) -> None:
        if self._closed.is_set():
            raise UserError(f"the take {self.dir} is closed")

    def _wrote(self) -> None:
        self._dirty = True
        if _time.monotonic() - self._last_flush >= FLUSH_SECONDS:
            self._flush()

    def _flush(self) -> None:
        for fh in self._files.values():
            fh.flush()
        self._dirty = False
        self._last_flush = _time.monotonic()

    def _flush_loop(self) -> None:
        while not self._closed.wait(FLUSH_SECONDS):
            with self._lock:
                if self._dirty and not self._closed.is_set():
                    self._flush()

    def flush(self) -> None:
        """Push everything written so far to the files now."""
        with self._lock:
            if not self._closed.is_set():
                self._flush()

    def close(self) -> None:
        """Flush and close the take's files (the raw logs belong to their devices)."""
        with self._lock:
            if self._closed.is_set():
                return
            self._flush()
            self._closed.set()
            for fh in self._files.values():
                fh.close()
        self._flusher.join(timeout=1.0)

    def __enter__(self) -> TakeRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------------------------------- reading
@dataclass
class Take:
    """A take read back. values[i, j] is target j at frame row i."""

    dir: Path
    manifest: dict
    targets: list[str]
    frames: np.ndarray
    times: np.ndarray
    values: np.ndarray
    consumed: dict[str, np.ndarray]
    marks: list[Mark] = field(default_factory=list)
    truncated: bool = False          # a last line was cut short (the recorder was killed)

    @property
    def fps(self) -> float:
        return float(self.manifest["fps"])

    @property
    def t0(self) -> float:
        return float(self.manifest["t0"])

    @property
    def devices(self) -> list[str]:
        return list(self.consumed)

    @property
    def device_urls(self) -> dict[str, str]:
        urls = self.manifest.get("devices", {})
        return dict(urls) if isinstance(urls, dict) else {}

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the last (0 for a take of one frame or none)."""
        return float(self.times[-1] - self.times[0]) if len(self.times) > 1 else 0.0

    def raw_log_path(self, device: str) -> Path:
        return self.dir / (device + RAW_SUFFIX)

    def track(self, target: str) -> np.ndarray:
        """The values of one target, one per frame."""
        try:
            return self.values[:, self.targets.index(target)]
        except ValueError:
            raise UserError(f"take {self.dir} has no target {target!r}; it has: {', '.join(self.targets)}") from None


def _tsv_rows(path: Path, header_start: list[str]) -> tuple[list[str], list[tuple[int, list[str]]], bool]:
    """(header, [(line number, fields)], truncated) of a take's TSV file; a last line without
    its newline was cut by a kill and is dropped."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"take file {path} not found "
                        f"(a take holds {MANIFEST}, {FRAMES}, {CONSUMED}, {MARKS})") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, None, f"not a text file ({exc.reason})") from None
    lines = text.split("\n")
    truncated = lines[-1] != ""
    lines = lines[:-1]                        # the cut-short last line, or the empty string after the final newline
    if not lines:
        raise FileFormatError(path, 1, f"no header line; expected {chr(9).join(header_start)}...")
    header = lines[0].split("\t")
    if header[:len(header_start)] != header_start:
        raise FileFormatError(path, 1, f"expected a header starting {' TAB '.join(header_start)}, "
                              f"found {lines[0][:60]!r}")
    return header, [(n, ln.split("\t")) for n, ln in enumerate(lines[1:], start=2)], truncated


def _float(path: Path, line: int, text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FileFormatError(path, line, f"{what}: expected a number, found {text!r}") from None
    if not math.isfinite(value):
        raise FileFormatError(path, line, f"{what}: expected a finite number, found {text!r}")
    return value


def _int(path: Path, line: int, text: str, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise FileFormatError(path, line, f"{what}: expected a whole number, found {text!r}") from None
    if value < 0:
        raise FileFormatError(path, line, f"{what}: expected a whole number >= 0, found {text!r}")
    return value


def _columns(path: Path, line: int, fields: list[str], n: int) -> None:
    if len(fields) != n:
        raise FileFormatError(path, line, f"expected {n} tab-separated columns, found {len(fields)}")


def _numbers(path: Path, rows: list[tuple[int, list[str]]], header: list[str], integer_columns: int) -> np.ndarray:
    """The rows of a TSV file as numbers (rows x columns), the first `integer_columns` whole
    numbers >= 0; a bad cell is an error naming its line and column."""
    for line, fields in rows:
        _columns(path, line, fields, len(header))
    if not rows:
        return np.zeros((0, len(header)))
    try:
        table = np.array([fields for _, fields in rows], dtype=np.float64)
        whole = table[:, :integer_columns]
        if np.isfinite(table).all() and (whole >= 0).all() and (whole == np.floor(whole)).all():
            return table
    except ValueError:
        pass
    for line, fields in rows:                   # find the cell that is wrong, to name it
        for j, text in enumerate(fields):
            if j < integer_columns:
                _int(path, line, text, header[j])
            else:
                _float(path, line, text, header[j])
    raise FileFormatError(path, None, "numbers that do not read back")   # not reached: a cell above is wrong


def read_take(take_dir: Path) -> Take:
    """Read a take directory (also one whose recorder was killed mid-take)."""
    take_dir = Path(take_dir)
    if not take_dir.is_dir():
        raise UserError(f"take {take_dir} not found (expected a folder with {MANIFEST} and {FRAMES})")
    mpath = take_dir / MANIFEST
    _, manifest = read_toml_file(mpath, "take manifest",
                                 not_found=f"{take_dir} is not a take: it has no {MANIFEST}")
    for key in ("fps", "t0"):
        value = manifest.get(key)
        if not is_number(value):
            raise FileFormatError(mpath, None, f"key {key!r}: expected a number, found {value!r}")
    if manifest["fps"] <= 0:
        raise FileFormatError(mpath, None, f"key 'fps': expected a positive number, found {manifest['fps']!r}")

    fpath = take_dir / FRAMES
    header, rows, truncated = _tsv_rows(fpath, ["frame", "time"])
    targets = header[2:]
    table = _numbers(fpath, rows, header, integer_columns=1)
    frames = table[:, 0].astype(np.int64)
    steps = np.flatnonzero(np.diff(frames) <= 0)
    if len(steps):
        i = int(steps[0]) + 1
        raise FileFormatError(fpath, rows[i][0], f"frame {frames[i]} does not follow frame {frames[i - 1]}")

    cpath = take_dir / CONSUMED
    cheader, crows, ctrunc = _tsv_rows(cpath, ["frame"])
    devices = cheader[1:]
    counts = _numbers(cpath, crows, cheader, integer_columns=len(cheader)).astype(np.int64)
    n = min(len(frames), len(counts))         # a kill may leave one file a row ahead of the other
    wrong = np.flatnonzero(counts[:n, 0] != frames[:n])
    if len(wrong):
        i = int(wrong[0])
        raise FileFormatError(cpath, crows[i][0], f"frame {counts[i, 0]} where {FRAMES} has frame {frames[i]}")

    mpath2 = take_dir / MARKS
    _, mrows, mtrunc = _tsv_rows(mpath2, ["time", "frame", "kind", "detail"])
    marks = []
    for line, fields in mrows:
        _columns(mpath2, line, fields, 4)
        kind = fields[2]
        if kind not in MARK_KINDS:
            raise FileFormatError(mpath2, line, f"unknown mark {kind!r}; expected one of: {', '.join(MARK_KINDS)}")
        marks.append(Mark(_float(mpath2, line, fields[0], "time"), _int(mpath2, line, fields[1], "frame"),
                          kind, fields[3]))

    return Take(dir=take_dir, manifest=manifest, targets=targets, frames=frames[:n], times=table[:n, 1].copy(),
                values=np.ascontiguousarray(table[:n, 2:]),
                consumed={d: counts[:n, j + 1] for j, d in enumerate(devices)},
                marks=marks, truncated=truncated or ctrunc or mtrunc or len(frames) != len(counts))
