"""What the benchmarks share: keeping freed memory in the process and measuring peak memory."""

from __future__ import annotations

import gc
from collections.abc import Callable
from typing import Any

from facelsys.cli import keep_freed_memory


def keep_memory() -> bool:
    """Keep freed memory mapped in the process, as the CLI does (no munmap, no trim), so a
    benchmark times compute, not page faults on fresh memory. False off glibc."""
    return keep_freed_memory()


def peak_new_memory(setup: Callable[[], Any], fn: Callable[[Any], Any]) -> int:
    """Peak bytes allocated (numpy arrays included) by one untimed fn(setup()) run, above
    what setup() made: fresh memory is what costs page faults here."""
    import tracemalloc

    arg = setup()
    gc.collect()
    tracemalloc.start()
    try:
        result = fn(arg)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    del arg, result
    return int(peak)
