"""What the benchmarks share: keeping freed memory in the process and measuring peak memory."""

from __future__ import annotations

import gc
import resource
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


def keep_memory() -> bool:
    """Keep freed memory mapped in the process (no munmap, no trim), so a benchmark times
    compute, not page faults on fresh memory. False off glibc. (The CLI also turns numpy's
    huge pages off, see facelsys/base/memory.py; these peer benchmarks leave them on, so their
    figures stay comparable with earlier runs.)"""
    from facelsys.base.memory import keep_freed_memory

    return keep_freed_memory()


@dataclass
class Sample:
    """One timed run: wall and CPU seconds, minor page faults."""

    wall: float
    user: float
    sys: float
    minflt: int


@dataclass
class Timing:
    """The timed runs of one method, its last result and per-part times."""

    samples: list[Sample] = field(default_factory=list)
    warmup: float = 0.0
    result: Any = None
    parts: dict[str, list[float]] = field(default_factory=dict)

    def median(self, attr: str = "wall") -> float:
        return float(statistics.median(getattr(s, attr) for s in self.samples))

    def summary(self) -> dict[str, Any]:
        return {
            "median_s": self.median(),
            "min_s": min(s.wall for s in self.samples),
            "max_s": max(s.wall for s in self.samples),
            "runs": len(self.samples),
            "warmup_s": round(self.warmup, 5),
            "user_s": self.median("user"),
            "sys_s": self.median("sys"),
            "minor_faults": int(self.median("minflt")),
            "runs_s": [round(s.wall, 5) for s in self.samples],
            "parts_median_s": {k: float(statistics.median(v)) for k, v in self.parts.items()},
        }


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


def timed(fn: Callable[[], Any]) -> tuple[Any, Sample]:
    """`fn()` once after a collection: its result and its wall, CPU and fault figures."""
    gc.collect()
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    result = fn()
    t1 = time.perf_counter()
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    return result, Sample(
        t1 - t0, r1.ru_utime - r0.ru_utime, r1.ru_stime - r0.ru_stime, r1.ru_minflt - r0.ru_minflt
    )
