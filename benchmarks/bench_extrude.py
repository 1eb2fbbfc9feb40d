"""Benchmark: extrude (and stellate, octahedral) every face of a ~1M-face mesh, beside Blender.

Run from the repository root:

    python benchmarks/bench_extrude.py                 # 1M faces (torus 1000 x 1000 quads)
    python benchmarks/bench_extrude.py --quick         # ~100k faces, 3 runs (< 1 min)
    python benchmarks/bench_extrude.py --faces 250000 --repeat 7 --json out.json
    python benchmarks/bench_extrude.py --no-blender    # facelsys and the Python loop only
    python benchmarks/bench_extrude.py --keep-memory   # compute time without page faults

Every method is timed as the median of `--repeat` runs after one warm-up run, and printed as
seconds, output faces per second and the ratio to facelsys (method time / facelsys time of the
same operator; > 1: facelsys is faster). The in-process numpy methods (facelsys, the numpy
sketch) run interleaved, in an order rotated every round, so drift falls on all alike:

- facelsys: `apply_operator(mesh, "extrude" | "stellate" | "octahedral")` on all faces of a
  fresh `PolyMesh` each run (built outside the timer from the same arrays), so whatever the
  operator needs from the mesh (corner topology, centroids, normals, sizes) is computed inside
  the timer, as in a real run. A second extrude row also times the `PolyMesh(...)` of the
  input: numpy arrays in, numpy arrays out (the output mesh's arrays are numpy already).
- a phase breakdown of each facelsys operator on fresh meshes: corner topology, geometry
  (`face_centroids`, `face_normals`, `face_sizes`), `Selection`, parameter defaults,
  placement, `rewrite()` assembly, the output `PolyMesh` construction (timed by constructing
  it again from the output arrays) and, within the assembly, the lineage hashing.
- numpy sketch: a bench-local ~20-line numpy cubical extrusion (same output arrays and
  positions as facelsys, output faces in another order; no validation, no lineage), to show
  what plain numpy reaches on this machine.
- Blender (`pip install bpy`: Blender 5.0 as a module for Python 3.11, which pins numpy < 2, so
  it lives in its own venv `benchmarks/.blender-venv`, created on first use): the subprocess
  script `benchmarks/blender_extrude.py` reads the same mesh from `.npy` files and times
  `bmesh.ops.extrude_discrete_faces`, and a Geometry Nodes "Extrude Mesh" (Faces, Individual)
  modifier both inside Blender (evaluate the depsgraph, read the evaluated counts) and numpy in
  / numpy out (`foreach_set` -> evaluate -> `foreach_get`), see that file.
- a plain per-face Python loop (lists in, lists out) of cubical extrusion, on at most
  `--python-faces` faces (default 100k) and scaled per face to the full size when smaller.

Output counts are checked: extruding F n-gons with C corners gives V + C vertices and F + C
faces (5F faces for quads), stellate V + F and C, octahedral V + C and F + 2C; Blender's
counts must equal facelsys's, and the Python loop and the numpy sketch must give facelsys's
faces exactly (same vertex ids) and its vertex positions to rounding, on the small mesh.

Machine notes: this kind of machine has 2 cores; Blender's geometry nodes use both, numpy one.
The load average and the cores other processes keep busy (1 s of /proc/stat) are printed at
the start and the end: another process on a core slows Blender most. The load average trails
by a minute, so right after another benchmark it is high with the machine idle.
`--keep-memory` keeps freed memory mapped in this process (glibc mallopt; MALLOC_* variables
for the Blender subprocess), so runs do not pay page faults on fresh memory; without it they
do, as a program mostly does (the `facelsys` CLI keeps freed memory itself).
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

try:  # plain script before `pip install -e .`: put the repository root on the path
    import facelsys  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_common import Sample, Timing, keep_memory, peak_new_memory

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.ops.registry import apply_operator, get_operator

HERE = Path(__file__).resolve().parent
BLENDER_SCRIPT = HERE / "blender_extrude.py"
DEFAULT_VENV = HERE / ".blender-venv"
OPERATORS = ("extrude", "stellate", "octahedral")
GOAL_SECONDS_PER_MILLION = 0.3  # the goal for extruding 1M faces


# -- input mesh -----------------------------------------------------------------------


@dataclass
class Grid:
    """The benchmark mesh as plain arrays: a quad torus of `ring` x `sides` faces."""

    ring: int
    sides: int
    vertices: np.ndarray  # (V, 3) float64
    offsets: np.ndarray  # (F+1,) int64
    corners: np.ndarray  # (C,) int64

    @property
    def n_faces(self) -> int:
        return len(self.offsets) - 1

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_corners(self) -> int:
        return len(self.corners)

    def mesh(self) -> PolyMesh:
        return PolyMesh(self.vertices, self.offsets, self.corners)

    def quads(self) -> np.ndarray:
        return self.corners.reshape(-1, 4)


def torus_grid(faces: int) -> Grid:
    """The quad torus closest to `faces` faces, as square as possible."""
    ring = max(3, round(math.sqrt(faces)))
    sides = max(3, round(faces / ring))
    mesh = seeds.torus(ring, sides)
    return Grid(
        ring,
        sides,
        np.ascontiguousarray(mesh.vertices),
        np.array(mesh.face_offsets),
        np.array(mesh.corner_vertex),
    )


def expected_counts(op: str, grid: Grid) -> tuple[int, int]:
    """(vertices, faces) after `op` on every face of `grid`."""
    v, f, c = grid.n_vertices, grid.n_faces, grid.n_corners
    return {
        "extrude": (v + c, f + c),
        "stellate": (v + f, c),
        "octahedral": (v + c, f + 2 * c),
    }[op]


# -- timing ---------------------------------------------------------------------------


def timed(setup: Callable[[], Any], fn: Callable[[Any], Any], repeat: int) -> Timing:
    """One warm-up then `repeat` runs of fn(setup()); only fn is timed."""
    timing = Timing()
    for r in range(repeat + 1):
        one = timed_once(setup, fn)
        if r:
            timing.samples.extend(one.samples)
        timing.result = one.result
    return timing


def timed_interleaved(
    cases: dict[str, tuple[Callable[[], Any], Callable[[Any], Any]]], repeat: int
) -> dict[str, Timing]:
    """Like `timed` for several (setup, fn) cases at once: one warm-up round, then `repeat`
    rounds, each running every case once in an order rotated by one per round, so that drift
    (background load, the state of the heap) falls on all cases alike."""
    names = list(cases)
    timings = {name: Timing() for name in names}
    for r in range(repeat + 1):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            setup, fn = cases[name]
            one = timed_once(setup, fn)
            if r:
                timings[name].samples.append(one.samples[0])
            timings[name].result = one.result
    return timings


def timed_once(setup: Callable[[], Any], fn: Callable[[Any], Any]) -> Timing:
    arg = setup()
    gc.collect()
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    result = fn(arg)
    t1 = time.perf_counter()
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    del arg
    sample = Sample(
        t1 - t0, r1.ru_utime - r0.ru_utime, r1.ru_stime - r0.ru_stime, r1.ru_minflt - r0.ru_minflt
    )
    return Timing([sample], result=result)


def _load() -> float:
    return os.getloadavg()[0]


def busy_cores(seconds: float = 1.0) -> float:
    """Cores kept busy (by anything) during `seconds` of sleep here: what others use now.
    The load average trails by a minute, so it still counts a benchmark that just ended."""

    def sample() -> tuple[int, int]:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
        return sum(fields), fields[3] + fields[4]  # total, idle + iowait

    try:
        total0, idle0 = sample()
        time.sleep(seconds)
        total1, idle1 = sample()
    except OSError:
        return float("nan")
    return (1.0 - (idle1 - idle0) / max(total1 - total0, 1)) * (os.cpu_count() or 1)


# -- facelsys -------------------------------------------------------------------------


def mesh_counts(mesh: PolyMesh) -> tuple[int, int]:
    return mesh.n_vertices, mesh.n_faces


# Phase steps, accessed one after another on one fresh mesh, so each pays only for what the
# earlier ones have not cached. They mirror `OperatorSpec.plan` and `apply_operators`.
PHASE_DOC = {
    "topology": "corner topology: face_degree, corner_face, corner_index, next_corner",
    "geometry": "face_centroids, face_normals, face_sizes (corner positions, Newell)",
    "selection": "Selection(mesh, all faces)",
    "parameters": "recipe_for + resolve: per-face parameter defaults, range checks",
    "placement": "spec.place: new vertex positions",
    "rewrite": "rewrite(): output arrays, lineage, output PolyMesh",
    "  of which output PolyMesh": "PolyMesh(...) of the output (timed again on its arrays)",
    "  of which lineage hash": "child_lineage over the new faces (timed again alone)",
}


def time_phases(grid: Grid, op: str, repeat: int) -> dict[str, Any]:
    from facelsys.ops.patch import rewrite
    from facelsys.ops.recipe import Rewrite
    from facelsys.ops.selection import Selection

    spec = get_operator(op)
    steps: dict[str, list[float]] = {name: [] for name in PHASE_DOC}
    totals: list[float] = []
    for r in range(repeat + 1):
        mesh = grid.mesh()
        gc.collect()
        times: dict[str, float] = {}
        t = time.perf_counter()
        topo = mesh.topology
        _ = (topo.face_degree, topo.corner_face, topo.corner_index, topo.next_corner)
        times["topology"] = time.perf_counter() - t
        t = time.perf_counter()
        _ = (mesh.face_centroids, mesh.face_normals, mesh.face_sizes)
        times["geometry"] = time.perf_counter() - t
        t = time.perf_counter()
        sel = Selection(mesh, np.arange(mesh.n_faces, dtype=np.int64))
        times["selection"] = time.perf_counter() - t
        t = time.perf_counter()
        recipe = spec.recipe_for({})
        values = spec.resolve(sel, {})
        times["parameters"] = time.perf_counter() - t
        t = time.perf_counter()
        rings, apexes = spec.place(sel, values)
        times["placement"] = time.perf_counter() - t
        t = time.perf_counter()
        result = rewrite(mesh, [Rewrite(recipe, sel, rings, apexes)])
        times["rewrite"] = time.perf_counter() - t
        del rings, apexes, values, sel
        out = result.mesh
        arrays = (
            out.vertices,
            out.face_offsets,
            out.corner_vertex,
            out.face_label,
            out.labels,
            dict(out.face_attrs),
        )
        gc.collect()
        t = time.perf_counter()
        PolyMesh(*arrays)
        times["  of which output PolyMesh"] = time.perf_counter() - t
        times["  of which lineage hash"] = _time_lineage(result)
        del result, out, arrays, mesh
        if r:
            for name, value in times.items():
                steps[name].append(value)
            totals.append(sum(v for k, v in times.items() if not k.startswith(" ")))
    medians = {k: float(statistics.median(v)) for k, v in steps.items() if v}
    return {"steps_median_s": medians, "sum_median_s": float(statistics.median(totals))}


def _time_lineage(result: Any) -> float:
    """The lineage hashing of the new faces, as `rewrite` does it, timed alone (nan if the
    engine's internals moved)."""
    try:
        from facelsys.base.hashing import child_lineage, seed_lineage

        made = np.flatnonzero(result.group >= 0)
        parent = seed_lineage(int(result.parent.max()) + 1)[result.parent[made]]
        code = (result.template[made].astype(np.uint64) + np.uint64(12345)).astype(np.uint64)
        index = result.index[made]
        gc.collect()
        t = time.perf_counter()
        child_lineage(parent, code, index)
        return time.perf_counter() - t
    except Exception:
        return float("nan")


# -- numpy sketch ---------------------------------------------------------------------


def numpy_extrude(
    vertices: np.ndarray, offsets: np.ndarray, corners: np.ndarray, labels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cubical extrusion of every face, height = mean edge length, in plain numpy.

    Output: all side quads (corner order) then all caps; new vertex k is over corner k.
    Positions are computed one coordinate at a time on contiguous (C,) rows."""
    n_faces, n_corners, n_vertices = len(offsets) - 1, len(corners), len(vertices)
    degree = np.diff(offsets)
    face = np.repeat(np.arange(n_faces), degree)
    nxt = np.arange(1, n_corners + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    starts = offsets[:-1]
    p = [np.take(vertices[:, k], corners) for k in range(3)]  # corner positions, (C,) each
    e = [np.take(p[k], nxt) - p[k] for k in range(3)]  # edge vectors
    r = [p[k] - np.take(np.add.reduceat(p[k], starts) / degree, face) for k in range(3)]
    newell = [np.add.reduceat(r[(k + 1) % 3] * e[(k + 2) % 3] - r[(k + 2) % 3] * e[(k + 1) % 3],
                              starts) for k in range(3)]  # fmt: skip
    size = np.add.reduceat(np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2), starts) / degree
    lift = size / np.sqrt(newell[0] ** 2 + newell[1] ** 2 + newell[2] ** 2)
    out_vertices = np.empty((n_vertices + n_corners, 3))
    out_vertices[:n_vertices] = vertices
    for k in range(3):
        out_vertices[n_vertices:, k] = p[k] + np.take(newell[k] * lift, face)
    top = n_vertices + np.arange(n_corners)
    sides = np.stack([corners, corners[nxt], top[nxt], top], axis=1).reshape(-1)
    out_corners = np.concatenate([sides, top])
    out_offsets = np.concatenate([np.arange(0, 4 * n_corners, 4), 4 * n_corners + offsets])
    out_labels = np.concatenate([labels[face], labels])
    return out_vertices, out_offsets, out_corners, out_labels


# -- plain Python loop ----------------------------------------------------------------


def python_extrude(
    vertices: list[list[float]], faces: list[list[int]]
) -> tuple[list[tuple[float, float, float]], list[list[int]]]:
    """Cubical extrusion of every face, one face at a time on lists: the cap is the face moved
    by its mean edge length along its unit Newell normal; side quads (p_i, p_i+1, t_i+1, t_i)
    then the cap, face by face."""
    out_vertices = [(v[0], v[1], v[2]) for v in vertices]
    out_faces: list[list[int]] = []
    sqrt = math.sqrt
    for face in faces:
        n = len(face)
        pts = [vertices[i] for i in face]
        cx = sum(q[0] for q in pts) / n
        cy = sum(q[1] for q in pts) / n
        cz = sum(q[2] for q in pts) / n
        nx = ny = nz = perimeter = 0.0
        for i in range(n):
            a, b = pts[i], pts[(i + 1) % n]
            ax, ay, az = a[0] - cx, a[1] - cy, a[2] - cz
            dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            nx += ay * dz - az * dy
            ny += az * dx - ax * dz
            nz += ax * dy - ay * dx
            perimeter += sqrt(dx * dx + dy * dy + dz * dz)
        length = sqrt(nx * nx + ny * ny + nz * nz)
        h = perimeter / n / length if length > 0 else 0.0
        hx, hy, hz = nx * h, ny * h, nz * h
        first = len(out_vertices)
        for q in pts:
            out_vertices.append((q[0] + hx, q[1] + hy, q[2] + hz))
        top = list(range(first, first + n))
        for i in range(n):
            j = (i + 1) % n
            out_faces.append([face[i], face[j], top[j], top[i]])
        out_faces.append(top)
    return out_vertices, out_faces


def time_python(grid: Grid, repeat: int) -> Timing:
    vertices = grid.vertices.tolist()
    faces = grid.quads().tolist()

    def run(_: Any) -> tuple[int, int]:
        v, f = python_extrude(vertices, faces)
        return len(v), len(f)

    return timed(lambda: None, run, repeat)


def _sorted_quads(corners: np.ndarray, offsets: np.ndarray) -> np.ndarray | None:
    """Faces as sorted rows of 4 vertex ids (None unless every face is a quad)."""
    if not np.all(np.diff(offsets) == 4):
        return None
    rows = corners.reshape(-1, 4)
    return rows[np.lexsort(rows.T[::-1])]


def check_against_facelsys(grid: Grid) -> dict[str, Any]:
    """The Python loop and the numpy sketch against facelsys's extrude, on `grid`."""
    ref = apply_operator(grid.mesh(), "extrude").mesh
    ref_faces = _sorted_quads(np.asarray(ref.corner_vertex), np.asarray(ref.face_offsets))
    out: dict[str, Any] = {"faces": grid.n_faces}
    pv, pf = python_extrude(grid.vertices.tolist(), grid.quads().tolist())
    pv_arr = np.array(pv)
    pf_arr = np.array(pf)
    sv, so, sc, _ = numpy_extrude(
        grid.vertices, grid.offsets, grid.corners, np.zeros(grid.n_faces, np.int32)
    )
    for name, v, faces in (
        ("python", pv_arr, _sorted_quads(pf_arr.reshape(-1), np.arange(0, pf_arr.size + 1, 4))),
        ("numpy sketch", sv, _sorted_quads(sc, so)),
    ):
        same_faces = (
            ref_faces is not None and faces is not None and np.array_equal(faces, ref_faces)
        )
        same_shape = v.shape == ref.vertices.shape
        err = float(np.abs(v - ref.vertices).max()) if same_shape else float("inf")
        out[name] = {"same_faces": bool(same_faces), "max_position_error": err}
    return out


# -- Blender --------------------------------------------------------------------------


def ensure_blender_venv(venv: Path) -> tuple[Path | None, str, float]:
    """The venv's python with `bpy` importable, creating the venv if needed.
    Returns (python or None, message, seconds spent installing)."""
    python = venv / "bin" / "python"
    if python.exists() and _imports_bpy(python):
        return python, f"existing venv {venv}", 0.0
    t0 = time.perf_counter()
    print(f"  creating {venv} and running `pip install bpy` (once; ~400 MB) ...", flush=True)
    if not python.exists():
        # bpy 5.0 wheels are for CPython 3.11: prefer a python3.11 when this is another one.
        base = sys.executable
        if sys.version_info[:2] != (3, 11):
            base = shutil.which("python3.11") or base
        made = subprocess.run([base, "-m", "venv", str(venv)], capture_output=True, text=True)
        if made.returncode != 0:
            return None, f"python -m venv failed: {_tail(made.stderr or made.stdout)}", 0.0
    pip = subprocess.run(
        [str(python), "-m", "pip", "install", "bpy"], capture_output=True, text=True
    )
    seconds = time.perf_counter() - t0
    if pip.returncode != 0:
        return None, f"`pip install bpy` failed: {_tail(pip.stderr or pip.stdout)}", seconds
    if not _imports_bpy(python):
        return None, "`pip install bpy` succeeded but `import bpy` fails in the venv", seconds
    return python, f"created {venv} (pip install bpy: {seconds:.0f} s)", seconds


def _imports_bpy(python: Path) -> bool:
    probe = subprocess.run(
        [str(python), "-c", "import bpy"], capture_output=True, text=True, timeout=300
    )
    return probe.returncode == 0


def _tail(text: str, lines: int = 6) -> str:
    return " | ".join(text.strip().splitlines()[-lines:])


def run_blender(
    python: Path, grid: Grid, repeat: int, keep_memory: bool, skip_bmesh: bool
) -> dict[str, Any]:
    """Write the mesh as .npy, run blender_extrude.py in the venv, parse its JSON line."""
    folder = Path(tempfile.mkdtemp(prefix="bench_extrude_"))
    try:
        np.save(folder / "vertices.npy", grid.vertices)
        np.save(folder / "quads.npy", grid.quads())
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # the project's numpy 2 must not shadow the venv's
        if keep_memory:
            env.update({"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(2**31 - 1)})
        cmd = [str(python), str(BLENDER_SCRIPT), str(folder), "--repeat", str(repeat)]
        if skip_bmesh:
            cmd.append("--skip-bmesh")
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
        if done.returncode != 0:
            raise RuntimeError(f"blender_extrude.py failed: {_tail(done.stderr or done.stdout)}")
        return json.loads(done.stdout.strip().splitlines()[-1])
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# -- report ---------------------------------------------------------------------------


@dataclass
class Row:
    method: str
    operator: str
    in_faces: int
    out_faces: int
    seconds: float
    note: str = ""
    scaled_from: int | None = None  # measured on this many faces, seconds scaled per face
    counts: tuple[int, int] | None = None  # (vertices, faces) actually produced
    detail: dict[str, Any] = field(default_factory=dict)

    @property
    def faces_per_second(self) -> float:
        return self.out_faces / self.seconds if self.seconds > 0 else float("inf")


def _si(value: float) -> str:
    if value >= 1e6:
        return f"{value / 1e6:.2f}M"
    if value >= 1e3:
        return f"{value / 1e3:.1f}k"
    return f"{value:.0f}"


def print_table(rows: list[Row], reference: dict[str, float]) -> None:
    header = (
        f"{'method':<52} {'in faces':>10} {'out faces':>10} {'seconds':>9} "
        f"{'out faces/s':>11} {'vs facelsys':>11}"
    )
    print(header)
    print("-" * len(header))
    for row in rows:
        ref = reference.get(row.operator)
        ratio = (
            "-"
            if ref is None or row.method == "facelsys " + row.operator
            else (f"{row.seconds / ref:.2f}x")
        )
        print(
            f"{row.method:<52} {row.in_faces:>10,} {row.out_faces:>10,} {row.seconds:>9.3f} "
            f"{_si(row.faces_per_second):>11} {ratio:>11}"
        )
        if row.note:
            print(f"{'':<4}{row.note}")
    print(
        "vs facelsys = method seconds / facelsys seconds for the same operator "
        "(> 1: facelsys is faster); seconds are medians."
    )


def print_phases(phases: dict[str, dict[str, Any]], totals: dict[str, float]) -> None:
    for op, ph in phases.items():
        steps, total = ph["steps_median_s"], ph["sum_median_s"]
        print(
            f"\nfacelsys {op}: phases on fresh meshes (medians), sum {total:.3f} s; "
            f"apply_operator median {totals[op]:.3f} s"
        )
        for name, doc in PHASE_DOC.items():
            value = steps.get(name, float("nan"))
            share = value / total * 100 if total else float("nan")
            print(f"  {name:<27} {value:8.4f} s {share:5.1f}%   {doc}")


def goal_lines(rows: list[Row], n_faces: int) -> list[str]:
    by = {r.method: r for r in rows}
    fs = by.get("facelsys extrude")
    if fs is None:
        return []
    scale = n_faces / 1e6
    goal = GOAL_SECONDS_PER_MILLION * scale
    lines = [
        f"goal: extrude {n_faces:,} faces in < {goal:.3f} s "
        f"({GOAL_SECONDS_PER_MILLION} s per 1M faces, > {5 * n_faces / goal / 1e6:.1f}M out "
        f"faces/s): facelsys {fs.seconds:.3f} s, "
        + ("met" if fs.seconds < goal else f"{fs.seconds / goal:.1f}x too slow")
    ]
    gn = by.get("Blender GN Extrude Mesh, in Blender")
    if gn is not None:
        r = fs.seconds / gn.seconds
        lines.append(
            f"goal: within 1.5x of Blender's kernel (GN in Blender {gn.seconds:.3f} s): "
            f"facelsys/GN = {r:.2f}x, " + ("met" if r <= 1.5 else "not met")
        )
    for name in ("Blender GN, numpy in/out", "Blender GN, numpy in/out (classic foreach)"):
        io = by.get(name)
        if io is not None:
            r = io.seconds / fs.seconds
            lines.append(
                f"goal: 5x faster than {name} ({io.seconds:.3f} s): "
                f"{r:.2f}x, " + ("met" if r >= 5 else "not met")
            )
    return lines


def _environment() -> dict[str, Any]:
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_start": list(os.getloadavg()),
        "busy_cores_start": busy_cores(),
        "openblas_env": {
            k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ
        },
    }
    try:
        info["uptime"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
        repo = HERE.parent
        head = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--", "facelsys"],
            capture_output=True,
            text=True,
        ).stdout.strip()
        info["git"] = f"{head}{' + uncommitted facelsys changes' if dirty else ''}"
    except OSError:
        pass
    return info


# -- main -----------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--faces", type=int, default=1_000_000, help="input faces (quad torus)")
    parser.add_argument("--quick", action="store_true", help="~100k faces, 3 runs")
    parser.add_argument("--repeat", type=int, default=None, help="timed runs (default 5; 3 quick)")
    parser.add_argument(
        "--python-faces",
        type=int,
        default=100_000,
        help="faces for the plain Python loop (scaled per face to --faces when smaller)",
    )
    parser.add_argument("--no-blender", action="store_true", help="skip the Blender peers")
    parser.add_argument("--no-bmesh", action="store_true", help="skip bmesh (slowest peer)")
    parser.add_argument("--no-phases", action="store_true", help="skip the phase breakdown")
    parser.add_argument("--blender-venv", type=Path, default=DEFAULT_VENV, metavar="DIR")
    parser.add_argument("--keep-memory", action="store_true", help="no page-fault cost")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = parser.parse_args(argv)
    if args.quick:
        args.faces = min(args.faces, 100_000)
    repeat = args.repeat or (3 if args.quick else 5)
    if repeat < 1 or args.faces < 9:
        parser.error("--repeat must be >= 1 and --faces >= 9")

    env = _environment()
    env["memory"] = "returned to the kernel (default)"
    if args.keep_memory:
        env["memory"] = "kept mapped (--keep-memory)" if keep_memory() else "keep unavailable"
    print(
        f"bench_extrude: facelsys {env.get('git', '?')}, python {env['python']}, numpy "
        f"{env['numpy']}, {env['cpus']} cpus, memory {env['memory']}\n  {env.get('uptime', '')}; "
        f"other processes busy on {env['busy_cores_start']:.2f} cores just now",
        flush=True,
    )
    grid = torus_grid(args.faces)
    n = grid.n_faces
    print(
        f"mesh: torus {grid.ring} x {grid.sides} = {n:,} quads, {grid.n_vertices:,} vertices; "
        f"median of {repeat} runs after 1 warm-up",
        flush=True,
    )
    rows: list[Row] = []
    problems: list[str] = []
    sections: dict[str, Any] = {}

    # facelsys and the numpy sketch, interleaved
    sketch_labels = np.zeros(n, dtype=np.int32)

    def facelsys_run(op: str) -> Callable[[PolyMesh], tuple[int, int]]:
        return lambda mesh: mesh_counts(apply_operator(mesh, op).mesh)

    def numpy_io(_: Any) -> tuple[int, int]:
        out = apply_operator(grid.mesh(), "extrude").mesh
        return out.n_vertices, out.n_faces

    def sketch(_: Any) -> tuple[int, int]:
        v, o, _c, _l = numpy_extrude(grid.vertices, grid.offsets, grid.corners, sketch_labels)
        return len(v), len(o) - 1

    cases: dict[str, tuple[Callable[[], Any], Callable[[Any], Any]]] = {
        f"facelsys {op}": (grid.mesh, facelsys_run(op)) for op in OPERATORS
    }
    cases["facelsys extrude, numpy in/out"] = (lambda: None, numpy_io)
    cases["numpy sketch extrude (bench-local)"] = (lambda: None, sketch)
    load0 = _load()
    timings = timed_interleaved(cases, repeat)
    sections["in-process methods"] = {"load": [load0, _load()]}
    totals: dict[str, float] = {op: timings[f"facelsys {op}"].median() for op in OPERATORS}
    peaks: dict[str, tuple[Callable[[], Any], Callable[[Any], Any]]] = {
        f"facelsys {op}": (grid.mesh, functools.partial(apply_operator, operator=op))
        for op in OPERATORS
    }
    peaks["numpy sketch extrude (bench-local)"] = (lambda: None, sketch)
    notes = {
        "facelsys extrude, numpy in/out": "PolyMesh(vertices, offsets, corners) of the input "
        "+ apply_operator",
        "numpy sketch extrude (bench-local)": "20-line numpy kernel: positions + CSR + labels; "
        "no validation, roles, lineage",
    }
    for name, t in timings.items():
        op = "extrude" if "extrude" in name else name.split()[1]
        counts = t.result
        if counts != expected_counts(op, grid):
            problems.append(f"{name}: counts {counts}, expected {expected_counts(op, grid)}")
        detail = t.summary()
        if name in peaks:
            detail["peak_new_bytes"] = peak_new_memory(*peaks[name])
        rows.append(
            Row(name, op, n, counts[1], t.median(), notes.get(name, ""), counts=counts,
                detail=detail)
        )  # fmt: skip
        print(f"  {name}: {t.median():.3f} s", flush=True)
    order = [f"facelsys {op}" for op in OPERATORS]
    order.insert(1, "facelsys extrude, numpy in/out")
    rows.sort(key=lambda r: order.index(r.method) if r.method in order else len(order))
    phases: dict[str, Any] = {}
    if not args.no_phases:
        for op in OPERATORS:
            phases[op] = time_phases(grid, op, repeat)
        print("  facelsys phases done", flush=True)

    # plain Python
    small = grid if args.python_faces >= n else torus_grid(args.python_faces)
    py_repeat = max(1, min(repeat, 3))
    t = time_python(small, py_repeat)
    scale = n / small.n_faces
    note = "lists in, lists out; one face at a time"
    if small is not grid:
        note += f"; measured on {small.n_faces:,} faces ({t.median():.3f} s), x{scale:.2f}"
    rows.append(
        Row(
            "plain Python loop extrude"
            + (f" ({_si(small.n_faces)} faces, scaled)" if small is not grid else ""),
            "extrude",
            n,
            round(t.result[1] * scale),
            t.median() * scale,
            note,
            scaled_from=small.n_faces if small is not grid else None,
            counts=t.result,
            detail=t.summary(),
        )
    )
    if t.result != expected_counts("extrude", small):
        problems.append(
            f"python loop: counts {t.result}, expected {expected_counts('extrude', small)}"
        )
    check = check_against_facelsys(small)
    for name in ("python", "numpy sketch"):
        c = check[name]
        if not c["same_faces"] or c["max_position_error"] > 1e-9:
            problems.append(f"{name} differs from facelsys extrude on {small.n_faces:,} faces: {c}")
    summary = ", ".join(
        f"{name}: {'same faces' if check[name]['same_faces'] else 'FACES DIFFER'}, positions "
        f"within {check[name]['max_position_error']:.1e}"
        for name in ("python", "numpy sketch")
    )
    print(f"  python loop done; check against facelsys on {small.n_faces:,} faces: {summary}")

    # Blender
    blender: dict[str, Any] = {}
    if args.no_blender:
        blender["missing"] = "skipped (--no-blender)"
    else:
        python, message, install_s = ensure_blender_venv(args.blender_venv)
        blender["venv"] = message
        blender["install_s"] = install_s
        print(f"  Blender venv: {message}", flush=True)
        if python is None:
            blender["missing"] = message
        else:
            try:
                print("  running Blender (bmesh is slow: ~6 s a run at 1M) ...", flush=True)
                data = run_blender(python, grid, repeat, args.keep_memory, args.no_bmesh)
                blender["result"] = data
            except (RuntimeError, subprocess.TimeoutExpired, ValueError) as exc:
                blender["missing"] = str(exc)
    if "result" in blender:
        data = blender["result"]
        version, threads = data["blender"], data["threads"]

        def io_note(key: str, how: str) -> str:
            made, evaluate, read = data[key]["parts_median_s"].values()
            return (
                f"{how}: numpy -> mesh + calc_edges {made:.3f}, evaluate {evaluate:.3f}, "
                f"mesh -> numpy {read:.3f} s"
            )

        from_mesh = data.get("bmesh", {}).get("parts_median_s", {}).values()
        peers = [
            ("gn_in_blender", "Blender GN Extrude Mesh, in Blender",
             f"Blender {version} ({threads} threads): evaluate depsgraph + read counts; cpu "
             f"{data['gn_in_blender']['cpu_per_run_s']:.3f} s per run"),
            ("gn_numpy", "Blender GN, numpy in/out", io_note("gn_numpy", "foreach via attributes")),
            ("gn_numpy_classic", "Blender GN, numpy in/out (classic foreach)",
             io_note("gn_numpy_classic", "vertices.co, loops.vertex_index")),
            ("bmesh", "Blender bmesh.ops.extrude_discrete_faces",
             "bm.faces[:] + op; caps left in place; bm.from_mesh "
             + "".join(f"{v:.3f}" for v in from_mesh) + " s not included"),
        ]  # fmt: skip
        fs_counts = next(r.counts for r in rows if r.method == "facelsys extrude")
        position = next(i for i, r in enumerate(rows) if r.method.startswith("numpy sketch"))
        for key, label, note in peers:
            if key not in data:
                continue
            d = data[key]
            counts = (d["out_vertices"], d["out_faces"])
            if counts != fs_counts:
                problems.append(f"{label}: counts {counts} != facelsys extrude {fs_counts}")
            rows.insert(
                position,
                Row(label, "extrude", n, d["out_faces"], d["median_s"], note, counts=counts,
                    detail=d),
            )  # fmt: skip
            position += 1
    else:
        print(f"  peer missing: Blender ({blender['missing']})")

    reference = {op: totals[op] for op in OPERATORS}
    print(
        f"\nextrude / stellate / octahedral every face of a {n:,}-quad torus; "
        f"load {env['load_start'][0]:.2f} at start, {_load():.2f} now; other processes busy on "
        f"{busy_cores():.2f} cores now"
    )
    print_table(rows, reference)
    if "missing" in blender:
        print(f"peer missing: Blender: {blender['missing']}")
    for line in goal_lines(rows, n):
        print(line)
    print("\nthis process, per run (medians): cpu user + sys (sys: page faults on fresh memory)")
    for r in rows:
        d = r.detail
        if "user_s" not in d:
            continue
        peak = d.get("peak_new_bytes")
        print(
            f"  {r.method:<50} {d['user_s']:6.3f} u + {d['sys_s']:6.3f} s, "
            f"{d['minor_faults']:>9,} faults, runs {d['min_s']:.3f}..{d['max_s']:.3f} s"
            + (f", peak new memory {peak / 2**20:,.0f} MiB" if peak else "")
        )
    if phases:
        print_phases(phases, totals)
    print("\ncounts: " + ("all checks passed" if not problems else "PROBLEMS"))
    for p in problems:
        print(f"  {p}")
    env["load_end"] = list(os.getloadavg())
    if args.json:
        payload = {
            "environment": env,
            "mesh": {"ring": grid.ring, "sides": grid.sides, "faces": n,
                     "vertices": grid.n_vertices},
            "repeat": repeat,
            "rows": [
                {"method": r.method, "operator": r.operator, "in_faces": r.in_faces,
                 "out_faces": r.out_faces, "median_s": r.seconds,
                 "out_faces_per_s": r.faces_per_second,
                 "vs_facelsys": r.seconds / reference[r.operator], "note": r.note,
                 "scaled_from_faces": r.scaled_from, "counts": r.counts, "detail": r.detail}
                for r in rows
            ],
            "phases": phases,
            "checks": {"against_facelsys": check, "problems": problems},
            "blender": {k: v for k, v in blender.items() if k != "result"}
            | {"result": blender.get("result")},
            "goals": goal_lines(rows, n),
            "sections": sections,
        }  # fmt: skip
        Path(args.json).write_text(json.dumps(payload, indent=2))
        print(f"wrote {args.json}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
