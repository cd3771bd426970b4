"""numba's njit, prange and get_num_threads, or stand-ins where numba is not installed.

The engine's compiled loops (faces_core.engine.kernels) are decorated with these; without
numba they stay plain Python functions, which the engine does not call (it checks
faces_core.engine.compiled.AVAILABLE and uses its numpy kernels).
"""
from __future__ import annotations

# Vertices from which the frame's steps after the muscles (compression and bulges, eyes,
# the float32 store, normals) run split over threads when an Engine is given threads > 1:
# on a smaller head waking a second thread costs more than the work it takes over.
THREADED_VERTICES = 17_000

try:
    from numba import get_num_threads, njit, prange
    AVAILABLE = True
except ImportError:  # the engine then uses the numpy kernels of faces_core.engine.muscles
    AVAILABLE = False

    def njit(*_args, **_kwargs):
        def wrap(function):
            return function
        return wrap

    prange = range

    def get_num_threads() -> int:
        return 1
