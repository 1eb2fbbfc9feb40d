"""The CLI's memory policy: freed memory kept in the process, numpy arrays in 4 KB pages.

Both are process-wide settings, so each test runs in a fresh interpreter."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc and Linux")


def _run(code: str) -> dict:
    import os

    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "NUMPY_MADVISE_HUGEPAGE": "1"},  # numpy's default, whatever is set
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


RESIDENT = """
    import json, os
    import numpy as np
    from facelsys.base import memory

    def resident() -> int:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    def churn() -> int:
        '''Resident growth over allocating, touching and freeing 256 MB, then 200 MB.'''
        before = resident()
        block = np.ones(256 << 17)
        del block
        again = np.ones(200 << 17)
        grew = resident() - before
        del again
        return grew
"""


def test_kept_memory_is_reused_not_faulted_in_again() -> None:
    result = _run(RESIDENT + "\n    print(json.dumps({'default': churn()}))\n")
    kept = _run(
        RESIDENT
        + "\n    kept = memory.keep_freed_memory()"
        + "\n    first = churn()"
        + "\n    print(json.dumps({'kept': kept, 'first': first, 'second': churn()}))\n"
    )
    assert result["default"] < 240 << 20  # glibc unmapped the 256 MB block on free
    assert kept["kept"]
    assert kept["first"] >= 250 << 20  # the freed block stays resident ...
    assert kept["second"] < 16 << 20  # ... and the next arrays reuse it


def test_policy_turns_numpy_huge_pages_off() -> None:
    result = _run(
        """
    import json
    from numpy._core.multiarray import _get_madvise_hugepage
    from facelsys.base import memory
    before = _get_madvise_hugepage()
    memory.run_memory_policy()
    print(json.dumps({"before": before, "after": _get_madvise_hugepage()}))
    """
    )
    assert result["before"] is True and result["after"] is False
