"""One case of a sweep, run where the engine puts it (a pool process, a Dask worker): the
driver's sequence of `facelsys run` (compile with the case's params, the face budget against
the prediction before anything is built, the generations, validation, the printability
report), then the mesh file's bytes and a thumbnail, all sent back to the client, which
writes them. Nothing here writes into the sweep's folder.

Every failure of the case is its row (`status`, `error_kind`, `error`): a compile error, a
budget refusal, a run error, an invalid mesh, a --strict refusal, a MemoryError. Only a
crash of the process itself is the engine's to record.
"""

from __future__ import annotations

import importlib
import os
import socket
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from facelsys.base.errors import BudgetError, FacelsysError
from facelsys.sweep.bundle import Bundle, materialized
from facelsys.sweep.cases import Case
from facelsys.sweep.table import COLUMNS

# A thumbnail's size in pixels: a contact sheet's cell.
THUMBNAIL = (320, 240)
# The prefix of the table's per-check columns, findings_<check>.
FINDINGS = "findings_"

OK, INVALID, NOT_PRINTABLE, OVER_BUDGET, ERROR, CRASHED, TIMED_OUT = (
    "ok",
    "invalid",
    "not printable",
    "over budget",
    "error",
    "crashed",
    "timed out",
)


@dataclass(frozen=True)
class Settings:
    """What every case of a sweep shares (the flags of `facelsys run` it takes)."""

    format: str = "ply"
    stats_only: bool = False
    max_faces: int | None = None
    printability: str = "auto"  # "auto" (as `run`: up to AUTO_TRIANGLES), "always", "never"
    strict: bool = False
    min_feature: float | None = None
    units: str = "mm"
    picture_faces: int = 0  # thumbnails of results up to this many faces (0: none)


@dataclass(frozen=True)
class Task:
    """A case and what it needs, sent to a worker as one pickle."""

    bundle: Bundle
    case: Case
    settings: Settings


@dataclass
class Outcome:
    """A case's row of the table and the files to write (relative path -> bytes)."""

    row: dict[str, Any]
    files: dict[str, bytes] = field(default_factory=dict)


def mesh_path(case: Case, settings: Settings) -> str:
    return f"meshes/{case.id}.{settings.format}"


def picture_path(case: Case) -> str:
    return f"pictures/{case.id}.png"


def run_case(task: Task) -> Outcome:
    """The case's row and files; every error of the case is recorded in the row."""
    case, settings = task.case, task.settings
    warm_up()  # at once in a pool worker (its server warmed it); a Dask worker's first case
    memory = _PeakMemory()
    started = time.perf_counter()
    row: dict[str, Any] = {"status": OK, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    files: dict[str, bytes] = {}
    local = materialized(task.bundle)
    try:
        mesh = _result(local, case, settings, row)
        if mesh is not None and row["status"] == OK:
            files = _written(mesh, case, settings, row)
    except MemoryError:
        _failed(row, ERROR, "MemoryError", "the case ran out of memory")
    except BudgetError as error:
        _failed(row, OVER_BUDGET, "BudgetError", str(error))
    except (FacelsysError, ValueError, OSError) as error:
        _failed(row, ERROR, type(error).__name__, str(error))
    row["seconds"] = time.perf_counter() - started
    row["peak_memory_bytes"] = memory.peak()
    if row.get("error"):
        row["error"] = task.bundle.restore(row["error"], local)
    if files and settings.picture_faces and row["faces"] <= settings.picture_faces:
        try:
            files[picture_path(case)] = _thumbnail(mesh)
            row["picture"] = picture_path(case)
        except (ImportError, OSError, RuntimeError, ValueError):  # no picture; the case stands
            pass
    return Outcome(row, files)


_warm: list[bool] = []


def warm_up() -> None:
    """Import what every case uses and run the printability report once on a mesh with
    contacts, two overlapping cubes (numba loads every kernel a report uses: the contact
    search and its regions too), once per process, so no case's time or memory counts the
    process's one-time start. The pool's server runs it before it forks any worker
    (facelsys.sweep.preload), so each worker starts warm."""
    if _warm:
        return
    import numpy as np  # lazy: only a worker warms

    from facelsys.core.mesh import PolyMesh  # lazy: idem
    from facelsys.core.printability import printability  # lazy: idem
    from facelsys.core.seeds import make_seed  # lazy: idem

    for module in ("facelsys.driver.run", "facelsys.io"):
        importlib.import_module(module)
    cube = make_seed("cube")
    both = PolyMesh.from_faces(
        np.concatenate([cube.vertices, cube.vertices + 0.5]),
        [*cube.faces(), *([v + cube.n_vertices for v in f] for f in cube.faces())],
    )
    printability(both)
    _warm.append(True)


def use_threads(count: int) -> None:
    """numba's kernels on `count` threads in this process."""
    import numba  # lazy: loaded by warm_up already

    numba.set_num_threads(max(1, min(count, numba.config.NUMBA_NUM_THREADS)))


def _failed(row: dict[str, Any], status: str, kind: str, message: str) -> None:
    row.update(status=status, error_kind=kind, error=message)


def _result(local: Path, case: Case, settings: Settings, row: dict[str, Any]):
    """The case's validated mesh (None when invalid, its row saying why), the row filled
    with its numbers and printability."""
    from facelsys.driver import (  # lazy: a worker imports the driver on its first case
        InvalidResult,
        compile_program,
        prepare,
        validated,
    )

    compiled = compile_program(local, dict(case.params))
    plan = prepare(
        local,
        seed=case.seed,
        generations=case.generations,
        max_faces=settings.max_faces,
        knob="--max-faces",
        compiled=compiled,
    )
    mesh = plan.built()
    try:
        report = validated(mesh, plan.program, plan.generations)
    except InvalidResult as error:
        _numbers(row, mesh, error.diagnosis.report)
        first = str(error).splitlines()[0]
        _failed(row, INVALID, "InvalidResult", first)
        return None
    _numbers(row, mesh, report)
    sources = [r.source for r in plan.program.rules]
    _printability(row, mesh, settings, sources)
    return mesh


def _numbers(row: dict[str, Any], mesh, report) -> None:
    lo, hi = mesh.bounds
    size = (hi - lo).tolist() if mesh.n_vertices else [None, None, None]
    row.update(
        vertices=report.n_vertices,
        edges=report.n_edges,
        faces=report.n_faces,
        euler=report.euler_characteristic,
        genus=report.genus,
        volume=report.volume,
        bbox_x=size[0],
        bbox_y=size[1],
        bbox_z=size[2],
        valid=report.ok,
    )


def _printability(row: dict[str, Any], mesh, settings: Settings, sources) -> None:
    """The report as `facelsys run` makes it: skipped above AUTO_TRIANGLES unless asked, and
    where it would not fit in the memory free when the case gets there (the cases running
    beside it hold theirs)."""
    import numpy as np  # lazy: a worker imports numpy on its first case

    from facelsys.base.memory import available_bytes  # lazy: idem
    from facelsys.core.printability import printability  # lazy: idem
    from facelsys.printable import AUTO_PAIRS, AUTO_TRIANGLES, report_bytes  # lazy: idem

    triangles = int(np.maximum(mesh.face_degree - 2, 0).sum())
    wanted = settings.printability == "always" or settings.strict
    if settings.printability == "never" or (triangles > AUTO_TRIANGLES and not wanted):
        row["printable"] = "not checked"
        return
    # as run: --strict asks for a verdict (the first pair), unasked the search stops at
    # AUTO_PAIRS touching pairs (a case where walls meet flat costs seconds, not minutes)
    most = None if wanted else AUTO_PAIRS
    needed = report_bytes(triangles, every_pair=most is None and not settings.strict)
    available = available_bytes()
    if available is not None and needed > 0.8 * available:
        row["printable"] = "not checked"
        if settings.strict:
            _failed(
                row,
                NOT_PRINTABLE,
                "NotPrintable",
                f"printability report skipped: {triangles:,} triangles need about "
                f"{needed / 2**30:.1f} GiB, more than is free",
            )
        return
    report = printability(
        mesh, settings.min_feature, settings.units, sources, settings.strict, most
    )
    # every check of the table's findings_<check> columns, 0 unless found (not empty)
    counts = {name.removeprefix(FINDINGS): 0 for name in COLUMNS if name.startswith(FINDINGS)}
    for finding in report.findings:
        counts[finding.check] = counts.get(finding.check, 0) + 1
    notes = sum(f.advisory for f in report.findings)
    row.update(
        printable="yes" if report.flawless else "notes only" if report.ok else "no",
        findings=len(report.findings),
        defects=len(report.findings) - notes,
        notes=notes,
        **{f"findings_{check}": count for check, count in counts.items()},
    )
    if settings.strict and not report.flawless:
        _failed(row, NOT_PRINTABLE, "NotPrintable", report.findings[0].message)


def _written(mesh, case: Case, settings: Settings, row: dict[str, Any]) -> dict[str, bytes]:
    """The mesh file(s) `facelsys run -o <id>.<format>` writes, as bytes by their paths in
    the sweep's folder (an OBJ's MTL beside it)."""
    if settings.stats_only:
        return {}
    from facelsys.io import save_mesh  # lazy: a worker imports the writers on its first case

    name = mesh_path(case, settings)
    with tempfile.TemporaryDirectory(prefix="facelsys-case-") as folder:
        save_mesh(mesh, Path(folder) / Path(name).name, units=settings.units)
        files = {
            f"meshes/{entry.name}": entry.read_bytes() for entry in sorted(Path(folder).iterdir())
        }
    row["mesh"] = name
    return files


def _thumbnail(mesh) -> bytes:
    from facelsys.render import render  # lazy: pyvista, only for sweeps with pictures

    with tempfile.TemporaryDirectory(prefix="facelsys-thumb-") as folder:
        target = Path(folder) / "thumb.png"
        render(mesh, target, size=THUMBNAIL)
        return target.read_bytes()


class _PeakMemory:
    """The growth of this process's resident set during a case: the kernel's high-water mark
    (VmHWM), reset when the case starts (Linux `clear_refs` 5), less the resident set then.
    It counts what the case touched (numpy arrays, Python objects, allocator slack), not what
    it freed and the allocator kept from earlier cases. None where the kernel offers neither
    (not Linux). With several cases at once in one process (Dask threads) it is their sum."""

    def __init__(self) -> None:
        self.start = None
        try:
            with open("/proc/self/clear_refs", "w") as handle:
                handle.write("5")
            self.start = _status("VmRSS")
        except OSError:
            pass

    def peak(self) -> int | None:
        if self.start is None:
            return None
        high = _status("VmHWM")
        return None if high is None else max(high - self.start, 0)


def _status(field_name: str) -> int | None:
    """A /proc/self/status figure in bytes."""
    try:
        with open("/proc/self/status") as handle:
            for line in handle:
                if line.startswith(field_name + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None
