"""Writing output files whole or not at all (a temporary file in the same folder, then a
rename), and their checksums."""
from __future__ import annotations

import hashlib
from pathlib import Path

from faces_base.textfile import write_bytes_atomic


def write_atomic(path: Path, data: bytes) -> Path:
    """Write `data` to `path` through a temporary file beside it, making its folder: the
    file gets the mode of any new file the user makes (or keeps the one it had)."""
    write_bytes_atomic(path, data, "farm output", create_folder=True)
    return path


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str | None:
    """The file's checksum, or None when it cannot be read."""
    try:
        return sha256_bytes(path.read_bytes())
    except OSError:
        return None
