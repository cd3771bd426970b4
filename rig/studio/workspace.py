"""The studio's folder: every file the page reads or writes is inside it.

A name from the page is a relative path with no `..`, not absolute, of one line, and must
resolve (symlinks followed) inside the workspace; files are written by temporary file +
rename. A file is read only if it is a regular file (checked on a descriptor opened
without blocking: a FIFO or a device would never answer) of at most `MAX_READ` bytes.
"""
from __future__ import annotations

import os
import stat
import unicodedata
from pathlib import Path, PurePosixPath

from faces_base.errors import UserError
from faces_base.textfile import write_text_atomic

MAX_NAME = 200
MAX_READ = 16 * 1024 * 1024       # bytes: the largest file the studio reads (a long take's script)
MAX_LISTED = 500


class Workspace:
    """A folder the studio may read and write in, and nowhere else."""

    def __init__(self, root: str | Path):
        root = Path(root)
        if not root.is_dir():
            raise UserError(f"workspace {root} is not a folder")
        self.root = root.resolve()

    def path(self, name: object) -> Path:
        """The file `name` (relative, inside the workspace) or a UserError saying why not."""
        if not isinstance(name, str) or not name.strip():
            raise UserError("a file name in the workspace is expected, like 'mine.head'")
        if len(name) > MAX_NAME or "\\" in name or any(unicodedata.category(c) in ("Cc", "Zl", "Zp") for c in name):
            raise UserError(f"file name {name[:40]!r} is not allowed (too long, or a control character "
                            "such as a newline, or a backslash)")
        pure = PurePosixPath(name)
        if pure.is_absolute() or name.startswith("~"):
            raise UserError(f"{name}: absolute paths are not allowed; name a file inside the workspace")
        if ".." in pure.parts:
            raise UserError(f"{name}: '..' is not allowed; name a file inside the workspace")
        try:
            target = (self.root / pure).resolve()
        except (OSError, RuntimeError) as exc:       # a symlink loop
            raise UserError(f"{name}: cannot be resolved ({exc})") from None
        if target != self.root and self.root not in target.parents:
            raise UserError(f"{name}: leads outside the workspace (a symbolic link?)")
        return target

    def file(self, name: object, what: str = "file", max_bytes: int = MAX_READ) -> Path:
        """An existing regular file of the workspace, at most `max_bytes` long, to read.
        Checked on a descriptor opened without blocking, so a FIFO is refused, never waited on."""
        path = self.path(name)
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
        except FileNotFoundError:
            raise UserError(f"{name}: no such {what} in the workspace") from None
        except OSError as exc:
            raise UserError(f"{name}: cannot open the {what}: {exc.strerror}") from None
        try:
            info = os.fstat(fd)
        finally:
            os.close(fd)
        if not stat.S_ISREG(info.st_mode):
            raise UserError(f"{name}: not a regular file (a folder, FIFO or device); the studio reads only files")
        if info.st_size > max_bytes:
            raise UserError(f"{name}: {info.st_size} bytes is more than the {max_bytes} a {what} may have")
        return path

    def read_text(self, name: str, what: str = "file", max_bytes: int = MAX_READ) -> str:
        """The text of a regular file of the workspace (see `file`)."""
        path = self.file(name, what, max_bytes)
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
            with os.fdopen(fd, "rb") as handle:
                if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                    raise UserError(f"{name}: not a regular file; the studio reads only files")
                data = handle.read(max_bytes + 1)
        except OSError as exc:
            raise UserError(f"{name}: cannot read: {exc.strerror}") from None
        if len(data) > max_bytes:
            raise UserError(f"{name}: more than the {max_bytes} bytes a {what} may have")
        try:
            return data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise UserError(f"{name}: not a text file ({exc.reason})") from None

    def target(self, name: object) -> Path:
        """A file of the workspace to write, its folders made (inside the workspace)."""
        path = self.path(name)
        if path.parent != self.root:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise UserError(f"{name}: cannot make its folder: {exc.strerror}") from None
            self.path(name)                # a folder made through a symlink is caught here
        return path

    def write_text(self, name: str, text: str, what: str = "file") -> Path:
        """Write atomically (temporary file + rename), creating folders inside the workspace."""
        path = self.target(name)
        write_text_atomic(path, text, what, create_folder=True)
        return path

    def listing(self, suffixes: tuple[str, ...]) -> list[str]:
        """Workspace files with these suffixes, relative names, sorted (symlinks out, hidden
        files and anything that cannot be looked at skipped)."""
        out = []
        for path in sorted(self.root.rglob("*")):
            rel = path.relative_to(self.root)
            if any(part.startswith(".") for part in rel.parts) or path.suffix not in suffixes:
                continue
            try:
                if not stat.S_ISREG(path.stat().st_mode):
                    continue
                self.path(rel.as_posix())
            except (OSError, UserError):
                continue
            out.append(rel.as_posix())
            if len(out) >= MAX_LISTED:
                break
        return out

    def take_folders(self, manifest: str) -> list[tuple[str, bool]]:
        """Top-level folders holding a take (`manifest` inside), newest first, with whether
        each has its take.scr; what cannot be looked at (a dangling symlink) is skipped."""
        found = []
        try:
            entries = list(os.scandir(self.root))
        except OSError:
            return []
        for entry in entries:
            try:
                if entry.is_symlink() or not entry.is_dir(follow_symlinks=False):
                    continue
                folder = Path(entry.path)
                if not (folder / manifest).is_file():
                    continue
                found.append((entry.stat(follow_symlinks=False).st_mtime, entry.name,
                              (folder / "take.scr").is_file()))
            except OSError:
                continue
        found.sort(key=lambda row: row[0], reverse=True)
        return [(name, script) for _, name, script in found]

    def existing(self, name: object, what: str = "file") -> Path:
        """A workspace name that, when it is there, is a regular file one may read (`file`)."""
        path = self.path(name)
        if os.path.lexists(path):
            return self.file(name, what)
        return path
