"""The one way facelsys compiles a kernel with numba (imported only by the *_kernels modules,
which are themselves imported lazily: numba costs about 0.3 s to import)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit


def jit(parallel: bool = False) -> Callable[[Callable[..., Any]], Any]:
    """njit, GIL released, with an on-disk cache where numba can write one (beside the
    package, numba's user cache or NUMBA_CACHE_DIR) and in memory where it cannot (a
    read-only install without a writable home: compiled on each first call)."""

    def wrap(function: Callable[..., Any]) -> Any:
        try:
            return njit(cache=True, parallel=parallel, nogil=True)(function)
        except RuntimeError:  # numba: "cannot cache function ...: no locator available"
            return njit(cache=False, parallel=parallel, nogil=True)(function)

    return wrap
