"""The CLI's memory policy: freed memory kept, the predicted peak reserved up front.

Both are process-wide settings, so each test runs in a fresh interpreter."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc and Linux")


def _run(code: str, env: dict[str, str] | None = None) -> dict:
    import os

    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, **(env or {})},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


RESIDENT = """
    import json, os
    from facelsys import memory

    def resident() -> int:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
"""


def test_reservation_makes_pages_resident_and_keeps_them_after_free() -> None:
    result = _run(
        RESIDENT
        + """
    kept = memory.keep_freed_memory()
    before = resident()
    reserved = memory.reserve_heap(256 << 20)
    after = resident()
    import numpy as np
    block = np.ones(200 << 17)  # 200 MB: carved from the reserved, resident heap
    after_array = resident()
    print(json.dumps({"kept": kept, "reserved": reserved, "grew": after - before,
                      "array_grew": after_array - after}))
    """
    )
    assert result["kept"]
    assert result["reserved"] >= 250 << 20
    assert result["grew"] >= 250 << 20  # populated at once, and still resident after free()
    assert result["array_grew"] < 16 << 20  # the new array touched no fresh memory


def test_no_reservation_without_kept_memory_or_when_turned_off() -> None:
    result = _run(RESIDENT + "\n    print(json.dumps({'r': memory.reserve_heap(64 << 20)}))\n")
    assert result["r"] == 0  # freed memory would go back to the system: pointless
    result = _run(
        RESIDENT
        + "\n    memory.keep_freed_memory()"
        + "\n    print(json.dumps({'r': memory.reserve_for_faces(1e6) is None}))\n",
        env={"FACELSYS_NO_RESERVE": "1"},
    )
    assert result["r"] is True


def test_reservation_for_faces_runs_beside_the_caller() -> None:
    result = _run(
        RESIDENT
        + """
    memory.keep_freed_memory()
    before = resident()
    worker = memory.reserve_for_faces((128 << 20) / memory.PEAK_BYTES_PER_FACE)
    worker.join()
    print(json.dumps({"grew": resident() - before, "daemon": worker.daemon}))
    """
    )
    assert result["grew"] >= 120 << 20 and result["daemon"]


def test_reservation_is_capped_by_available_memory() -> None:
    result = _run(
        RESIDENT
        + """
    memory.keep_freed_memory()
    memory.available_bytes = lambda: 64 << 20
    print(json.dumps({"r": memory.reserve_heap(10 << 30)}))
    """
    )
    assert 0 < result["r"] <= 32 << 20


def test_run_reserves_for_the_predicted_largest_generation(tmp_path, monkeypatch) -> None:
    from facelsys import cli

    asked: list[float] = []
    monkeypatch.setattr(cli, "reserve_for_faces", asked.append)
    rules = tmp_path / "grow.flsys"
    rules.write_text(
        "seed cube\ngenerations 2\nlabel A\npaint A\n"
        "rule A -> extrude(height: 0.1) { top: A, sides: A }\n"
    )
    out = tmp_path / "grow.obj"
    assert cli.main(["run", str(rules), "-o", str(out), "-q"]) == 0
    assert asked == [6 * 5 * 5]
