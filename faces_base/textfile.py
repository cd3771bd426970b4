"""Reading and writing the rig's text files (scripts, heads, defaults) the same way.

A file is read as UTF-8 (a BOM from a Windows editor is dropped, so it is never taken for
part of a keyword); a missing, unreadable or binary file is a one-line error naming it.
A file is written through a temporary file in the same folder renamed into place, so a
reader never sees half a file and a failed write leaves the old one as it was. TOML keeps
no line numbers, so errors about a table or key find theirs with `toml_line`.
"""
from __future__ import annotations

import os
import re
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path

from faces_base.errors import FileFormatError, UserError


def read_text_file(path: Path, what: str, *, not_found: str | None = None) -> str:
    """The text of `path`; `what` names the kind of file in errors ("script", "head file")."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise UserError(not_found or f"{what} {path} not found") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(path, None, f"not a text file ({exc.reason})") from None
    except OSError as exc:
        raise UserError(f"cannot read {what} {path}: {exc.strerror}") from None


def toml_error_line(exc: tomllib.TOMLDecodeError) -> int | None:
    """The line number tomllib reports in its message ('... (at line 3, column 7)')."""
    line = getattr(exc, "lineno", None)
    if line is None:
        match = re.search(r"at line (\d+)", str(exc))
        line = int(match.group(1)) if match else None
    return line


def toml_line(text: str, *, table: str | None = None, key: str | None = None,
              value: str | None = None, nth: int = 0) -> int | None:
    """The 1-based line of a TOML table header or key, for error messages; None if absent.

    table="AU12" finds ``[AU12]``, ``[ "AU12" ]`` or ``[[AU12]]`` (nth picks the nth array
    table); key="name" finds ``name = ...`` (inside `table` when both are given), and
    value="risorius" narrows it to ``name = "risorius"``.
    """
    lines = text.splitlines()
    start = 0
    if table is not None:
        header = re.compile(rf'^\s*\[\[?\s*"?{re.escape(table)}"?\s*\]\]?\s*(#.*)?$')
        found = [i for i, line in enumerate(lines) if header.match(line)]
        if len(found) <= nth:
            return None
        if key is None:
            return found[nth] + 1
        start = found[nth] + 1
    if key is None:
        return None
    wanted = rf'\s*=\s*"{re.escape(value)}"' if value is not None else r"\s*="
    pattern = re.compile(rf'^\s*"?{re.escape(key)}"?{wanted}')
    next_table = re.compile(r"^\s*\[")
    for i in range(start, len(lines)):
        if table is not None and next_table.match(lines[i]):
            return None
        if pattern.match(lines[i]):
            return i + 1
    return None


def read_toml_file(path: Path, what: str, *, not_found: str | None = None) -> tuple[str, dict]:
    """The text of a TOML file and its tables (the text lets callers find lines for their
    own errors); unreadable files and bad TOML are one-line errors naming file and line."""
    text = read_text_file(path, what, not_found=not_found
                          or f"cannot read {what} {path}: No such file or directory")
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(path, toml_error_line(exc), f"not valid TOML: {exc}") from None


def _read_umask() -> int:
    """The process's umask. Linux reports it in /proc; elsewhere it can only be read by
    setting it, which this module does once, at import, before any thread of the rig's
    devices or simulators creates files."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


_UMASK = _read_umask()


def new_file_mode(path: Path) -> int:
    """The mode the file has, or an ordinary new file's (0666 less the umask): what a file
    written through a temporary one gets before the rename (mkstemp makes files private)."""
    if path.exists():
        return path.stat().st_mode & 0o777
    return 0o666 & ~_UMASK


def write_text_atomic(path: Path, text: str, what: str, *, create_folder: bool = False) -> None:
    """Write `text` to `path` via a temporary file and a rename; `create_folder` makes a
    missing folder first, otherwise a missing folder is an error naming the file."""
    write_bytes_atomic(path, text.encode("utf-8"), what, create_folder=create_folder)


def write_bytes_atomic(path: Path, data: bytes, what: str, *, create_folder: bool = False) -> None:
    """write_text_atomic for bytes: a reader sees the old file or the whole new one."""
    _write_through_temporary(path, lambda tmp: tmp.write_bytes(data), what, ".tmp", create_folder)


def write_file_atomic(path: Path, write: Callable[[Path], None], what: str, *,
                      create_folder: bool = False) -> None:
    """Call write(temporary path) on a file beside `path`, then rename it over `path`: for
    writers that take a file name (glTF, USD). The temporary name ends in path's suffix, so
    writers that choose a format by suffix pick the right one."""
    _write_through_temporary(path, write, what, f".tmp{path.suffix}", create_folder)


def _write_through_temporary(path: Path, write: Callable[[Path], None], what: str, suffix: str,
                             create_folder: bool) -> None:
    """The temporary file and the rename. The file gets `new_file_mode` (mkstemp's are
    private); a folder or temporary file that cannot be made is a UserError naming `path`,
    an OSError while writing is raised as it is, and either way no temporary file is left."""
    folder = path.parent if str(path.parent) else Path(".")
    try:
        if create_folder:
            folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=folder)
    except OSError as exc:
        raise UserError(f"cannot write {what} {path}: {exc.strerror}") from None
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, new_file_mode(path))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
