"""Process memory policy for command-line runs (keep freed memory in the process, in 4 KB pages)
and what the system has to spare.

Mesh kernels allocate and free arrays of hundreds of MB per step, so a run reuses what it frees
instead of handing it back and faulting it in again (glibc would unmap big blocks and trim the
heap). And it asks numpy not to back its arrays with transparent huge pages. On this project's
2-core VM the kernel reports free memory to the host in 8 MB blocks
(`page_reporting.page_reporting_order=11` on its command line) and the host takes it back; a
2 MB page needs a free block that large, so it is one of those, and its first touch costs the
host a fault per page. 4 KB pages come first from the smaller free blocks, never reported.
Measured with `python benchmarks/bench_run.py` after 20 s idle: 5.8-6.5 s with huge pages (sys
3.4-4.0 s), 3.4-3.6 s without (sys 0.6-1.4 s). Library callers are left alone: both settings
are process-wide.
"""

from __future__ import annotations

import ctypes

_M_TRIM_THRESHOLD, _M_MMAP_MAX, _M_ARENA_MAX = -1, -4, -8


def run_memory_policy() -> None:
    """Both settings of this module, for a command-line run or a benchmark of one."""
    keep_freed_memory()
    avoid_huge_pages()


def keep_freed_memory() -> bool:
    """Ask glibc to keep freed memory in this process: no mmap for big blocks (they would be
    unmapped on free), no trimming of the heap, one arena (memory a worker thread frees is
    reused by the main thread). False off glibc."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
    except OSError:
        return False
    return (
        bool(libc.mallopt(_M_MMAP_MAX, 0))
        and bool(libc.mallopt(_M_TRIM_THRESHOLD, -1))  # -1: never trim
        and bool(libc.mallopt(_M_ARENA_MAX, 1))
    )


def avoid_huge_pages() -> None:
    """Stop numpy from asking for transparent huge pages (`madvise(MADV_HUGEPAGE)`) on its
    big arrays, as `NUMPY_MADVISE_HUGEPAGE=0` would at import."""
    from numpy._core.multiarray import _set_madvise_hugepage

    _set_madvise_hugepage(False)


def available_bytes() -> int | None:
    """MemAvailable from /proc/meminfo, or None where there is none."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None
