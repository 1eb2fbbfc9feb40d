"""Process memory policy for command-line runs: keep freed memory, and reserve the predicted
peak up front.

Mesh kernels allocate and free arrays of hundreds of MB per step. On virtual machines that hand
freed pages back to the host, the first touch of a page can cost more than the arithmetic on
it: measured on this project's 2-core VM, 0.3-2.5 s per GB faulted in lazily, against 0.25-1.3 s
per GB populated by `madvise(MADV_POPULATE_WRITE)`, which a thread can do while the run
computes. So a command-line run (short-lived, its peak known from the face-count prediction)
keeps what it frees and populates its heap on a thread as it starts. Library callers are left
alone: both are process-wide settings.
"""

from __future__ import annotations

import ctypes
import mmap
import os
import threading

_M_TRIM_THRESHOLD, _M_MMAP_MAX, _M_ARENA_MAX = -1, -4, -8
_MADV_HUGEPAGE, _MADV_POPULATE_WRITE = 14, 23  # populate: Linux 5.14
_POPULATE_PIECE = 64 << 20

# Peak heap growth per output face of a run, measured at 5M faces with the reservation off
# (FACELSYS_NO_RESERVE=1 python benchmarks/bench_run.py): 306-307 B.
PEAK_BYTES_PER_FACE = 320
# Never reserve more than this share of the memory the system says is available.
MAX_SHARE_OF_AVAILABLE = 0.5

_kept = False  # keep_freed_memory() is in effect: a reservation outlives its free()


def _libc() -> ctypes.CDLL | None:
    try:
        return ctypes.CDLL("libc.so.6", use_errno=True)
    except OSError:
        return None


def keep_freed_memory() -> bool:
    """Ask glibc to keep freed memory in this process: no mmap for big blocks (they would be
    unmapped on free), no trimming of the heap, one arena (memory a worker thread frees is
    reused by the main thread). False off glibc."""
    global _kept
    libc = _libc()
    if libc is None:
        return False
    _kept = (
        bool(libc.mallopt(_M_MMAP_MAX, 0))
        and bool(libc.mallopt(_M_TRIM_THRESHOLD, -1))  # -1: never trim
        and bool(libc.mallopt(_M_ARENA_MAX, 1))
    )
    return _kept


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


def reserve_heap(n_bytes: int) -> int:
    """Grow the heap by about `n_bytes`, hand it straight back to malloc (kept, after
    `keep_freed_memory`) and populate it, so later arrays land on resident pages. Capped at
    half the available memory. Returns the bytes populated (0 where not possible)."""
    extent = _grow_heap(n_bytes)
    return 0 if extent is None else _populate(*extent)


def reserve_for_faces(faces: float) -> threading.Thread | None:
    """`reserve_heap` for a run predicted to end with `faces` faces, populating on a thread
    of its own while the caller computes. The heap is grown and freed first, so the caller's
    arrays come from the reserved range without growing the heap themselves (which would wait
    for the populating thread's address-space lock). Returns the thread (None when nothing
    is reserved, or FACELSYS_NO_RESERVE=1, for measuring without it)."""
    if os.environ.get("FACELSYS_NO_RESERVE") == "1":
        return None
    extent = _grow_heap(int(faces * PEAK_BYTES_PER_FACE))
    if extent is None:
        return None
    worker = threading.Thread(target=_populate, args=extent, daemon=True)
    worker.start()
    return worker


def _grow_heap(n_bytes: int) -> tuple[int, int] | None:
    """Allocate and free `n_bytes` (capped): the heap keeps the range; its (start, length)
    in whole pages, or None."""
    libc = _libc()
    available = available_bytes()
    if not _kept or libc is None or available is None:
        return None
    n_bytes = int(min(n_bytes, MAX_SHARE_OF_AVAILABLE * available))
    page = mmap.PAGESIZE
    if n_bytes < 64 * page:
        return None
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    block = libc.malloc(n_bytes)
    if not block:
        return None
    libc.free(block)  # kept: trimming is off, big blocks come from the heap
    start = -(-block // page) * page
    return start, (block + n_bytes - start) // page * page


def _populate(start: int, length: int) -> int:
    """Fault in [start, start + length) for writing without touching its contents (so it is
    safe on memory already in use), 2 MB pages where the kernel allows."""
    libc = _libc()
    if libc is None:
        return 0
    libc.madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    libc.madvise(start, length, _MADV_HUGEPAGE)
    # In pieces, so nothing that needs the address-space lock waits long behind it.
    for piece in range(start, start + length, _POPULATE_PIECE):
        size = min(_POPULATE_PIECE, start + length - piece)
        if libc.madvise(piece, size, _MADV_POPULATE_WRITE) != 0:
            return piece - start  # an older kernel: the rest faults in lazily
    return length
