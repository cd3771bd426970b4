"""numba checks a cached kernel against its own file only; the kernels' caches are dropped
when any kernel source changes, so a kernel never runs an old copy of a helper it calls."""
from __future__ import annotations

import os

import pytest

from faces_core.engine.kernels.jit import STAMP, forget_stale_caches


def _caches(folder):
    return sorted(p.name for p in (folder / "__pycache__").iterdir() if p.suffix in (".nbi", ".nbc"))


def _cache_of(folder, name):
    for suffix in (".py311.nbi", ".py311.1.nbc"):
        (folder / "__pycache__" / f"{name}{suffix}").write_bytes(b"compiled")


def test_caches_are_kept_while_the_sources_stay_and_dropped_when_one_changes(tmp_path):
    (tmp_path / "series.py").write_text("def cosine(x):\n    return 1 - x * x / 2\n")
    (tmp_path / "pulls.py").write_text("from series import cosine\n")
    (tmp_path / "__pycache__").mkdir()
    _cache_of(tmp_path, "pulls.pull-10")
    assert forget_stale_caches(tmp_path)            # no digest yet: what is there is of unknown sources
    assert _caches(tmp_path) == []
    assert (tmp_path / "__pycache__" / STAMP).is_file()

    _cache_of(tmp_path, "pulls.pull-10")
    assert not forget_stale_caches(tmp_path)        # the same sources: kept
    assert _caches(tmp_path) == ["pulls.pull-10.py311.1.nbc", "pulls.pull-10.py311.nbi"]

    # the helper's file changes and the caller's does not: numba would keep the caller's cache
    (tmp_path / "series.py").write_text("def cosine(x):\n    return 1 - x * x / 2 + x ** 4 / 24\n")
    assert forget_stale_caches(tmp_path)
    assert _caches(tmp_path) == []
    (tmp_path / "__pycache__" / "series.cpython-311.pyc").write_bytes(b"python's")
    _cache_of(tmp_path, "pulls.pull-10")
    assert not forget_stale_caches(tmp_path)
    assert (tmp_path / "__pycache__" / "series.cpython-311.pyc").is_file()   # only numba's caches go


def test_a_folder_that_cannot_be_written_is_left_as_it_is(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes to any folder")
    (tmp_path / "series.py").write_text("x = 1\n")
    (tmp_path / "__pycache__").mkdir()
    _cache_of(tmp_path, "series.f-1")
    (tmp_path / "__pycache__").chmod(0o555)
    try:
        assert not forget_stale_caches(tmp_path)
        assert len(_caches(tmp_path)) == 2
    finally:
        (tmp_path / "__pycache__").chmod(0o755)


def test_the_engines_kernels_carry_the_digest_of_their_sources():
    from importlib.resources import files
    from pathlib import Path

    from faces_core.engine.kernels import jit

    if not jit.AVAILABLE or os.environ.get("NUMBA_CACHE_DIR"):
        pytest.skip("numba caches elsewhere, or is not installed")
    folder = Path(str(files("faces_core.engine.kernels")))
    assert (folder / "__pycache__" / STAMP).is_file()
    assert not forget_stale_caches(folder)          # imported already: the digest is current
