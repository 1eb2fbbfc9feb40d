"""Timing inside Blender's own Python (stdlib only: Blender's venv has no facelsys)."""

from __future__ import annotations

import gc
import math
import resource
import statistics
import time

COUNT_NAMES = ("out_vertices", "out_faces", "out_corners")


def median_runs(fn, repeat: int, budget: float = math.inf) -> dict:
    """fn() -> (output counts, timed seconds, {part: seconds}); one warm-up call, then up to
    `repeat` timed calls, stopping early once they pass `budget` seconds. Each fn times itself,
    so set-up and clean-up stay outside."""
    t0 = time.perf_counter()
    fn()  # warm-up
    warmup = time.perf_counter() - t0
    runs: list[float] = []
    cpu: list[float] = []
    parts: dict[str, list[float]] = {}
    counts: tuple[int, ...] = ()
    while len(runs) < repeat and (not runs or sum(runs) < budget):
        gc.collect()
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        counts, seconds, split = fn()
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        runs.append(seconds)
        cpu.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        for key, value in split.items():
            parts.setdefault(key, []).append(value)
    return {
        "median_s": statistics.median(runs),
        "min_s": min(runs),
        "max_s": max(runs),
        "runs_s": [round(r, 5) for r in runs],
        "warmup_s": round(warmup, 5),
        "cpu_per_run_s": statistics.median(cpu),  # whole call, set-up and clean-up included
        "parts_median_s": {k: statistics.median(v) for k, v in parts.items()},
        **dict(zip(COUNT_NAMES, counts, strict=False)),
    }
