"""A dense head's frame on threads: how many threads a step runs on, and the mesh cut into
parts across x for the steps that sum over facets or edges shared by vertices (each part's
vertices summed by one thread over the items touching them, in their order: the same sums,
bit for bit, as one thread's)."""
from __future__ import annotations

import numpy as np

from faces_core.engine.kernels.jit import get_num_threads


def threads_to_use(threads: int, allowed: bool) -> int:
    """`threads` as far as numba has them (at least one), or one where the step may not split."""
    return max(1, min(int(threads), get_num_threads())) if allowed else 1


def parts_across(x: np.ndarray, parts: int) -> np.ndarray:
    """(N,) int64: each item's part, `parts` parts of near-equal count in order of x (ties
    in the items' order)."""
    n = len(x)
    part = np.empty(n, dtype=np.int64)
    part[np.argsort(x, kind="stable")] = np.arange(n) * parts // max(n, 1)
    return part


def touching(corner_part: np.ndarray, parts: int) -> tuple[np.ndarray, np.ndarray]:
    """(first, items): the rows of `corner_part` ((M, k), the part of each row's corners:
    a facet's, an edge's, or (M, 1) a vertex's own) with a corner in part p are
    items[first[p]:first[p + 1]], ascending; a row across two parts is listed in both."""
    lists = [np.flatnonzero((corner_part == p).any(axis=1)) for p in range(parts)]
    first = np.concatenate([[0], np.cumsum([len(rows) for rows in lists])]).astype(np.int64)
    return first, np.concatenate(lists).astype(np.int32)
