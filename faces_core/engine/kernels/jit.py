"""numba's njit, prange and get_num_threads, or stand-ins where numba is not installed.

The engine's compiled loops (faces_core.engine.kernels) are decorated with these; without
numba they stay plain Python functions, which the engine does not call (it checks
faces_core.engine.compiled.AVAILABLE and uses its numpy kernels).
"""
from __future__ import annotations

import hashlib
import os
from importlib.resources import files
from pathlib import Path

# Vertices from which the frame's steps after the muscles (compression and bulges, eyes,
# the float32 store, normals) run split over threads when an Engine is given threads > 1:
# on a smaller head waking a second thread costs more than the work it takes over.
THREADED_VERTICES = 17_000

#: the digest of the kernels' sources that their caches in __pycache__ were compiled from
STAMP = "kernels.digest"


def forget_stale_caches(folder: Path) -> bool:
    """Drop numba's caches in `folder`/__pycache__ when any source in `folder` changed.

    numba checks a cached kernel against its own file only: after an edit of a helper that
    a kernel in another file calls (series.py's cosine, say), the caller's cache still
    holds the old helper compiled in, runs it, or crashes on a changed signature. So the
    caches are kept with a digest of all the sources beside them. Returns whether they
    were dropped; a folder that cannot be written (numba then caches elsewhere) is left."""
    sources = sorted(folder.glob("*.py"))
    digest = hashlib.sha256(b"".join(p.name.encode() + b"\0" + p.read_bytes() for p in sources)).hexdigest()
    cache = folder / "__pycache__"
    stamp = cache / STAMP
    try:
        if stamp.read_text(encoding="ascii") == digest:
            return False
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for old in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            old.unlink(missing_ok=True)
        fresh = cache / f"{STAMP}.{os.getpid()}.tmp"
        fresh.write_text(digest, encoding="ascii")
        os.replace(fresh, stamp)
    except OSError:
        return False
    return True


try:
    from numba import get_num_threads, njit, prange
    AVAILABLE = True
    if not os.environ.get("NUMBA_CACHE_DIR"):   # numba's own folder then: not ours to clear
        forget_stale_caches(Path(str(files(__package__))))
except ImportError:  # the engine then uses the numpy kernels of faces_core.engine.muscles
    AVAILABLE = False

    def njit(*_args, **_kwargs):
        def wrap(function):
            return function
        return wrap

    prange = range

    def get_num_threads() -> int:
        return 1
