"""The validator: is this mesh a closed, oriented, connected 2-manifold that bounds a solid?

Common checkers each miss some defect (a pinched vertex passes trimesh, an inside-out or
two-part mesh passes manifold3d), so facelsys checks everything itself, in whole-array passes:

- `finite`: every used coordinate is finite;
- `face_degree`: every face has at least 3 corners;
- `repeated_vertex`: no face visits a vertex twice;
- `unused_vertex`: every vertex is used by some face;
- `closed`: no edge belongs to only one face;
- `edge_manifold`: no edge belongs to more than two faces (duplicated faces are named);
- `oriented`: the two faces of every edge run through it in opposite directions;
- `vertex_manifold`: the faces around each vertex form one fan (no "bowtie" vertex);
- `connected`: one connected surface;
- `euler`: V - E + F = 2 - 2g with an integral genus g >= 0;
- `short_edge`: no edge shorter than `edge_tolerance` times the bounding-box diagonal;
- `zero_area`: no face whose area is below `area_tolerance` times its perimeter squared;
- `volume`: the signed volume is positive (normals point outward).

A check that depends on an earlier failed one is reported as not run, never as passed. The
checks themselves, one small function each, are the table `validate_checks.CHECKS`, in the
order above; `validate` runs them and gathers the report.
"""

from __future__ import annotations

import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from facelsys.base.errors import FacelsysError
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate_checks import CHECKS, EXAMPLES_SHOWN, Failure, Findings

__all__ = [
    "EXAMPLES_SHOWN",
    "TOPOLOGY_CHECKS",
    "Check",
    "MeshValidityError",
    "ValidationReport",
    "failures_text",
    "require_valid",
    "validate",
    "warm_up",
]

# `finite` and the checks of connectivity alone: an operator or scheme keeps all of these by
# construction, whatever its parameters (the geometric ones can fail for degenerate settings).
TOPOLOGY_CHECKS = tuple(spec.name for spec in CHECKS if not spec.geometric)


class MeshValidityError(FacelsysError):
    """A mesh is not a closed, oriented, connected 2-manifold; carries the full report."""

    def __init__(self, message: str, report: ValidationReport) -> None:
        super().__init__(message)
        self.report = report


@dataclass(frozen=True)
class Check:
    """One check's verdict. `ok` is None when the check could not run; the index arrays
    say where it failed."""

    name: str
    ok: bool | None
    message: str = ""
    faces: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    vertices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "ok": self.ok, "message": self.message}
        if self.ok is False:
            out["faces"] = self.faces[:100].tolist()
            out["edges"] = self.edges[:100].tolist()
            out["vertices"] = self.vertices[:100].tolist()
            out["counts"] = {
                "faces": len(self.faces),
                "edges": len(self.edges),
                "vertices": len(self.vertices),
            }
        return out


@dataclass(frozen=True)
class ValidationReport:
    """All checks of one mesh, and the numbers that describe it."""

    checks: tuple[Check, ...]
    n_vertices: int
    n_edges: int
    n_faces: int
    euler_characteristic: int
    components: int | None
    genus: int | None
    volume: float | None

    @property
    def ok(self) -> bool:
        return all(check.ok for check in self.checks)

    @property
    def failures(self) -> tuple[Check, ...]:
        return tuple(check for check in self.checks if check.ok is False)

    def check(self, name: str) -> Check:
        for check in self.checks:
            if check.name == name:
                return check
        raise KeyError(name)

    def summary(self) -> str:
        """One line: valid or the names of the failed checks."""
        if self.ok:
            return (
                f"valid closed 2-manifold: V={self.n_vertices} E={self.n_edges} "
                f"F={self.n_faces} genus={self.genus} volume={self.volume:.6g}"
            )
        return "invalid: " + ", ".join(f"{c.name} ({c.message})" for c in self.failures)

    def __str__(self) -> str:
        lines = [self.summary()]
        for check in self.checks:
            mark = {True: "ok  ", False: "FAIL", None: "skip"}[check.ok]
            lines.append(f"  {mark} {check.name:<16} {check.message}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "vertices": self.n_vertices,
            "edges": self.n_edges,
            "faces": self.n_faces,
            "euler_characteristic": self.euler_characteristic,
            "components": self.components,
            "genus": self.genus,
            "volume": self.volume,
            "checks": [check.to_dict() for check in self.checks],
        }


def validate(
    mesh: PolyMesh, *, edge_tolerance: float = 1e-9, area_tolerance: float = 1e-12
) -> ValidationReport:
    """Run every check on `mesh` and return the report (never raises on a bad mesh)."""
    # Two workers beside the main thread's edge pairing and fan walk (numpy releases the
    # GIL): the repeated-vertex check, the geometry, the components. None outlives the call.
    workers = ThreadPoolExecutor(max_workers=2)
    try:
        return _validate(mesh, workers, edge_tolerance, area_tolerance)
    finally:
        workers.shutdown(wait=True, cancel_futures=True)


def _validate(
    mesh: PolyMesh, workers: ThreadPoolExecutor, edge_tolerance: float, area_tolerance: float
) -> ValidationReport:
    """The checks of `CHECKS` in order, each run when what it needs holds."""
    if mesh.n_faces == 0:
        empty = Check("faces", False, "the mesh has no faces")
        return ValidationReport((empty,), mesh.n_vertices, 0, 0, mesh.n_vertices, 0, None, None)
    found = Findings(mesh, workers, edge_tolerance, area_tolerance)
    checks: list[Check] = []
    for spec in CHECKS:
        unmet = next((need.reason for need in spec.needs if not need.holds(found)), None)
        if unmet is not None:
            checks.append(Check(spec.name, None, f"not run: {unmet}"))
            continue
        verdict = spec.check(found)
        if isinstance(verdict, Failure):
            where = (verdict.faces, verdict.edges, verdict.vertices)
            checks.append(Check(spec.name, False, verdict.message, *where))
        else:
            checks.append(Check(spec.name, True, verdict))
    return ValidationReport(
        tuple(checks),
        found.n_used,
        mesh.topology.n_edges,
        mesh.n_faces,
        found.euler,
        found.n_components,
        found.genus,
        found.volume,
    )


# Runs predicted to make this many faces or more load the compiled passes while they run.
WARM_FACES = 1_000_000
WARM_SWITCH_INTERVAL = 0.0005  # seconds: how long the loading thread may keep the GIL
_warming: list[threading.Thread] = []  # the one loading thread of this process, once started


def warm_up(faces: float) -> threading.Thread | None:
    """Start loading the validator's compiled passes (numba's import and start: 0.4-0.5 s of
    a core in a new process) on a background thread when a mesh of about `faces` faces is to
    be validated, WARM_FACES or more, where they save about as much: a run calls this once it
    has predicted its result, so the loading overlaps the generations instead of delaying the
    validator. Only while the machine has a core to spare (the 1-minute load average below
    the cores): on a saturated machine the loading would only slow the generations (by more
    than the validator gains, measured at load 6 on 2 cores). The thread, or None when the
    mesh is smaller, the cores are busy or loading has already started."""
    if faces < WARM_FACES or _warming or not _spare_core():
        return None
    thread = threading.Thread(target=_load_kernels, name="validator-warm-up", daemon=True)
    _warming.append(thread)
    thread.start()
    return thread


def _spare_core() -> bool:
    """Whether the 1-minute load average leaves this process a core beside its own."""
    try:
        load = os.getloadavg()[0]
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # no load average or affinity here: do not guess
        return False
    return load < cores


def _load_kernels() -> None:
    """The warm-up thread: import and load the passes, handing the GIL back every 0.5 ms
    meanwhile (not every 5 ms) so the run's threads, which mostly wait in numpy, find it free
    at once (the run's interval is back when loading is done)."""
    interval = sys.getswitchinterval()
    sys.setswitchinterval(min(interval, WARM_SWITCH_INTERVAL))
    try:
        from facelsys.core import validate_kernels  # lazy: numba, on the warm-up thread

        validate_kernels.load()
    finally:
        sys.setswitchinterval(interval)


def require_valid(mesh: PolyMesh, context: str) -> ValidationReport:
    """Validate `mesh`; raise `MeshValidityError` naming `context` and every failure."""
    report = validate(mesh)
    if not report.ok:
        raise MeshValidityError(
            f"{context}: not a closed 2-manifold mesh\n{failures_text(report)}", report
        )
    return report


def failures_text(report: ValidationReport) -> str:
    """One indented line per failed check: name and message."""
    return "\n".join(f"  {c.name}: {c.message}" for c in report.failures)
