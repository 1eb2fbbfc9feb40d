"""Benchmark: Catmull-Clark, Loop, Doo-Sabin and checkerboard on ~1M-face meshes, beside peers.

Run from the repository root:

    python benchmarks/bench_remesh.py                  # 1M faces (see below), ~4-5 minutes
    python benchmarks/bench_remesh.py --quick          # ~100k faces (< 1 min with peers)
    python benchmarks/bench_remesh.py --keep-memory --json remesh.json
    python benchmarks/bench_remesh.py --no-peers       # facelsys alone, with its phases
    python benchmarks/bench_remesh.py --faces 250000 --repeat 5 --budget 20

Meshes, made in numpy from `seeds.torus(ring, sides)` (faces in grid order):

- quads: the `r x r` quad torus (1000 x 1000 = 1M quads at the default `--faces`) for
  Catmull-Clark, Doo-Sabin / corner cutting and checkerboard;
- triangles: the `r x r/2` quad torus with every quad split in two (1000 x 500 -> 1M
  triangles) for Loop, and for Catmull-Clark on triangles (Blender's subdivision of the same
  triangle mesh makes quads, so it is compared with facelsys's Catmull-Clark there).

What is timed (one warm-up run, then the median of up to `--repeat` runs; a method stops
early once its timed runs pass `--budget` seconds, after at least one run; the run count is
printed). In-process methods run interleaved, in an order rotated every round, so that drift
falls on all alike:

- facelsys: the kernel call (`catmull_clark`, `loop_style`, `corner_cutting`, `checkerboard`
  from `facelsys.schemes`) on a fresh `PolyMesh` each run, built outside the timer from
  the same arrays, so the corner topology and geometry the kernel needs are computed inside
  the timer, as in a real run; the output `PolyMesh` (positions, CSR faces, labels, lineage)
  is built inside. Smooth variants (`smooth=1`) are the rows peers are compared with; the
  non-smooth variants are timed too.
- trimesh (installed): `trimesh.remesh.subdivide_loop(vertices, triangles)`, numpy in / out.
- pymeshlab and libigl, each only if it imports from `--peer-path` (default
  `/tmp/bench-peers`; e.g. `pip install --target /tmp/bench-peers pymeshlab libigl`): they run
  in a subprocess (this script with `--worker`) that appends that path to `sys.path`, so the
  main environment is untouched. pymeshlab: `apply_filter(meshing_surface_subdivision_
  catmull_clark | _doo_sabin | _loop, iterations=1)` (Loop with `threshold=
  PercentageValue(0)`, or it skips short edges) on a fresh `MeshSet` holding a copy of the
  input (made outside the timer; numpy -> pymeshlab and pymeshlab -> numpy are timed beside
  it). libigl: `igl.loop(V, F)`, numpy in / out.
- Blender (`pip install bpy` in the venv `benchmarks/.blender-venv`, made the way
  `bench_extrude.py` makes it; it pins numpy < 2): `benchmarks/blender_subdivide.py` times a
  Subdivision Surface modifier (Catmull-Clark, levels 1) inside Blender (evaluate, read the
  evaluated counts) and numpy in / numpy out (attribute API `foreach_set` -> evaluate ->
  `foreach_get` of `position`, `.corner_vert`, `loop_start`). "in Blender" re-evaluates one
  object, whose modifier keeps its OpenSubdiv topology refiner between runs (the topology
  does not change); "in Blender, new object" evaluates a new object on a copy of the mesh
  each run (made outside the timer), so the refiner is built inside, as facelsys builds its
  topology; numpy in / out makes everything anew. On quads with
  `use_limit_surface` on (Blender's default) and off; on triangles off only (on ran out of
  memory here).

Checks (outside every timer; any failure makes the exit status 1): facelsys's vertex and
face counts against the closed-mesh formulas, every peer's counts against facelsys's, and
Loop on triangles: facelsys's vertex positions equal trimesh's to 1e-9 (rows sorted). The
largest position difference to the other peers is printed too (Blender's outputs are float32
and compared by nearest point on a sample; limit-surface positions differ by design).

A phase breakdown of facelsys's smooth Catmull-Clark and Loop (`--phases` picks others)
follows the table: the kernel is called on fresh meshes with timing wrappers installed on
the cached topology and geometry properties and on the kernel's helpers (`assemble`, the
lineage hash, the output `PolyMesh`), and each part's exclusive time is reported: topology,
geometry, kernel body, assembly, lineage, output PolyMesh construction.

Memory: by default freed memory goes back to the kernel, so runs pay page faults (kernel time,
printed as `sys`); `--keep-memory` keeps it mapped (glibc mallopt here; MALLOC_* variables for
the subprocesses), as the facelsys CLI does. Load: `uptime` and the cores other processes
keep busy are printed at the start and the end; the machine has 2 cores, numpy uses one,
Blender both.
"""

from __future__ import annotations

import argparse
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
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
BLENDER_SCRIPT = HERE / "blender_subdivide.py"
DEFAULT_VENV = HERE / ".blender-venv"
DEFAULT_PEER_PATH = Path("/tmp/bench-peers")
JSON_MARK = "BENCH_REMESH_JSON "
# The goals, seconds per 1M input faces, and the schemes they are for.
GOALS = {"Catmull-Clark": 0.7, "Loop": 0.6}


# -- timing (shared by the main process and the worker) -------------------------------


# A method: setup() -> argument made outside the timer; fn(argument) -> (result, {part: s}).
Method = tuple[Callable[[], Any], Callable[[Any], tuple[Any, dict[str, float]]]]


def timed_once(setup: Callable[[], Any], fn: Callable[[Any], Any]) -> tuple[Any, Sample, dict]:
    arg = setup()
    gc.collect()
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    result, parts = fn(arg)
    t1 = time.perf_counter()
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    del arg
    sample = Sample(
        t1 - t0, r1.ru_utime - r0.ru_utime, r1.ru_stime - r0.ru_stime, r1.ru_minflt - r0.ru_minflt
    )
    return result, sample, parts


def timed_interleaved(
    methods: dict[str, Method], repeat: int, budget: float, log: Callable[[str], None]
) -> dict[str, Timing]:
    """One warm-up round, then up to `repeat` rounds running every method once in an order
    rotated by one per round; a method leaves the rounds once it has `repeat` timed runs or
    its timed runs add up to more than `budget` seconds (it always gets one)."""
    names = list(methods)
    timings = {name: Timing() for name in names}
    for name in names:
        setup, fn = methods[name]
        result, sample, _ = timed_once(setup, fn)
        timings[name].warmup = sample.wall
        timings[name].result = result
        log(f"    warm-up {name}: {sample.wall:.3f} s")
    for r in range(repeat):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            t = timings[name]
            if t.samples and (len(t.samples) >= repeat or sum(s.wall for s in t.samples) > budget):
                continue
            setup, fn = methods[name]
            result, sample, parts = timed_once(setup, fn)
            t.samples.append(sample)
            t.result = result
            for key, value in parts.items():
                t.parts.setdefault(key, []).append(value)
    return timings


def _tail(text: str, lines: int = 6) -> str:
    return " | ".join(text.strip().splitlines()[-lines:])


# -- worker: pymeshlab and libigl in a subprocess -------------------------------------

WORKER_TOOLS = ("pymeshlab", "libigl")


def worker_main(folder: Path, repeat: int, budget: float, peer_paths: list[str]) -> int:
    """Time the peers that live outside the main environment; print one JSON line.

    Meshes come from `folder` (quad_vertices.npy, quads.npy, tri_vertices.npy, tris.npy);
    each method's last output positions go to `folder/positions_<key>.npy`."""
    for path in peer_paths:
        sys.path.append(path)
    qv, quads = np.load(folder / "quad_vertices.npy"), np.load(folder / "quads.npy")
    tv, tris = np.load(folder / "tri_vertices.npy"), np.load(folder / "tris.npy")
    out: dict[str, Any] = {"missing": {}, "versions": {}, "methods": {}, "conversion_s": {}}
    methods: dict[str, Method] = {}
    outputs: dict[str, Any] = {}

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    try:
        import pymeshlab

        out["versions"]["pymeshlab"] = _dist_version("pymeshlab")
        t0 = time.perf_counter()
        base_quads = pymeshlab.Mesh(qv, list(quads.astype(np.uint32)))
        out["conversion_s"]["numpy -> pymeshlab polygon mesh (quads)"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        base_tris = pymeshlab.Mesh(tv, tris.astype(np.int32))
        out["conversion_s"]["numpy -> pymeshlab mesh (triangles)"] = time.perf_counter() - t0

        def meshset(base: Any) -> Callable[[], Any]:
            def make() -> Any:
                ms = pymeshlab.MeshSet()
                ms.add_mesh(base)
                return ms

            return make

        def pml(key: str, filter_name: str, polygons: bool, **params: Any):
            def run(ms: Any) -> tuple[Any, dict[str, float]]:
                t0 = time.perf_counter()
                ms.apply_filter(filter_name, iterations=1, **params)
                t1 = time.perf_counter()
                mesh = ms.current_mesh()
                positions = mesh.vertex_matrix()
                faces = mesh.face_matrix()
                t2 = time.perf_counter()
                n_tris = len(faces)
                # MeshLab keeps polygons as triangles with faux edges; every output face here
                # is a quad (a quad mesh in, all valences 4), so polygons = triangles / 2.
                n_faces = n_tris // 2 if polygons else n_tris
                outputs[key] = positions
                counts = (len(positions), n_faces, n_tris)
                return counts, {"filter": t1 - t0, "pymeshlab -> numpy": t2 - t1}

            return run

        # the filter alone is the timed call; conversions are parts of the same run
        methods["pymeshlab_cc"] = (
            meshset(base_quads),
            _only_part(pml("pymeshlab_cc", "meshing_surface_subdivision_catmull_clark", True),
                       "filter"),
        )  # fmt: skip
        methods["pymeshlab_ds"] = (
            meshset(base_quads),
            _only_part(pml("pymeshlab_ds", "meshing_surface_subdivision_doo_sabin", True),
                       "filter"),
        )  # fmt: skip
        methods["pymeshlab_loop"] = (
            meshset(base_tris),
            _only_part(pml("pymeshlab_loop", "meshing_surface_subdivision_loop", False,
                           threshold=pymeshlab.PercentageValue(0)), "filter"),
        )  # fmt: skip
    except ImportError as exc:
        out["missing"]["pymeshlab"] = f"not importable ({exc})"
    try:
        import igl

        out["versions"]["libigl"] = _dist_version("libigl")

        def run_igl(_: Any) -> tuple[Any, dict[str, float]]:
            nv, nf = igl.loop(tv, tris)
            outputs["libigl_loop"] = nv
            return (len(nv), len(nf), len(nf)), {}

        methods["libigl_loop"] = (lambda: None, run_igl)
    except ImportError as exc:
        out["missing"]["libigl"] = f"not importable ({exc})"

    if methods:
        timings = timed_interleaved(methods, repeat, budget, log)
        for key, t in timings.items():
            summary = t.summary()
            part = getattr(methods[key][1], "reported_part", None)
            if part is not None:  # report the filter alone; the whole call stays beside it
                values = t.parts[part]
                summary["call_median_s"] = summary["median_s"]
                summary["median_s"] = float(statistics.median(values))
                summary["min_s"], summary["max_s"] = min(values), max(values)
                summary["runs_s"] = [round(v, 5) for v in values]
            summary["out_vertices"], summary["out_faces"], summary["out_triangles"] = t.result
            out["methods"][key] = summary
            np.save(folder / f"positions_{key}.npy", np.ascontiguousarray(outputs[key]))
    out["load_end"] = list(os.getloadavg())
    sys.stdout.flush()
    print(JSON_MARK + json.dumps(out), flush=True)
    return 0


def _only_part(
    fn: Callable[[Any], tuple[Any, dict[str, float]]], part: str
) -> Callable[[Any], tuple[Any, dict[str, float]]]:
    """Mark a method whose reported time is one of its parts (`worker_main` reads it)."""
    fn.reported_part = part  # type: ignore[attr-defined]
    return fn


def _dist_version(name: str) -> str:
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:
        return "?"


# -- main process ---------------------------------------------------------------------

try:  # plain script before `pip install -e .`: put the repository root on the path
    import facelsys  # noqa: F401
except ImportError:
    sys.path.insert(0, str(HERE.parent))

from bench_common import Sample, Timing, keep_memory, peak_new_memory  # noqa: E402

from facelsys.core import seeds  # noqa: E402
from facelsys.core.mesh import PolyMesh  # noqa: E402
from facelsys.schemes.conway import corner_cutting  # noqa: E402
from facelsys.schemes.subdivide import catmull_clark, checkerboard, loop_style  # noqa: E402


@dataclass
class Grid:
    """One benchmark mesh as plain arrays."""

    name: str
    ring: int
    sides: int
    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, k) int64
    offsets: np.ndarray = field(init=False)
    corners: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n, k = self.faces.shape
        self.offsets = np.arange(0, n * k + 1, k, dtype=np.int64)
        self.corners = np.ascontiguousarray(self.faces.reshape(-1), dtype=np.int64)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_edges(self) -> int:
        return self.faces.size // 2  # closed manifold: every edge has two corners

    def mesh(self) -> PolyMesh:
        return PolyMesh(self.vertices, self.offsets, self.corners)


def build_grids(faces: int) -> tuple[Grid, Grid]:
    """The quad torus closest to `faces` quads, and a triangle torus of about `faces`
    triangles (an r x r/2 quad torus, every quad split in two, next to each other)."""
    ring = max(4, round(math.sqrt(faces)))
    quad = seeds.torus(ring, ring)
    quads = Grid(
        "quads", ring, ring, np.ascontiguousarray(quad.vertices),
        np.array(quad.corner_vertex).reshape(-1, 4),
    )  # fmt: skip
    half = max(3, ring // 2)
    tq = seeds.torus(ring, half)
    q = np.array(tq.corner_vertex).reshape(-1, 4)
    tri = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
    tris = Grid("triangles", ring, half, np.ascontiguousarray(tq.vertices), tri)
    return quads, tris


@dataclass
class Spec:
    """One benchmarked method: `scheme` groups the rows; `reference` is the facelsys row the
    scheme's ratios are taken against."""

    scheme: str
    method: str
    grid: str  # "quads" | "triangles"
    expect: Callable[[Grid], tuple[int, int]] | None = None  # facelsys rows: (V', F')
    reference: bool = False
    note: str = ""
    reuses_topology: bool = False  # peers timed re-evaluating with their topology kept


def _cc_counts(g: Grid) -> tuple[int, int]:
    return g.n_vertices + g.n_edges + g.n_faces, g.faces.size


def _loop_counts(g: Grid) -> tuple[int, int]:
    return g.n_vertices + g.n_edges, g.n_faces + 2 * g.n_edges


def _cut_counts(g: Grid) -> tuple[int, int]:
    return 2 * g.n_edges, g.n_vertices + g.n_edges + g.n_faces


def _board_counts(g: Grid) -> tuple[int, int]:
    return g.n_vertices + 4 * g.n_edges, g.n_faces + 4 * g.n_edges


FACELSYS: dict[str, tuple[Spec, Callable[[PolyMesh], Any]]] = {
    "fs_cc": (Spec("Catmull-Clark", "facelsys catmull_clark(smooth=1)", "quads", _cc_counts,
                   True), lambda m: catmull_clark(m, smooth=1.0)),
    "fs_cc0": (Spec("Catmull-Clark", "facelsys catmull_clark(smooth=0)", "quads", _cc_counts,
                    note="midpoints + centroids"),
               lambda m: catmull_clark(m)),
    "fs_loop": (Spec("Loop", "facelsys loop_style(smooth=1)", "triangles", _loop_counts, True),
                lambda m: loop_style(m, smooth=1.0)),
    "fs_loop0": (Spec("Loop", "facelsys loop_style(smooth=0)", "triangles", _loop_counts,
                      note="midpoint split only"), lambda m: loop_style(m)),
    "fs_ds": (Spec("Doo-Sabin", "facelsys corner_cutting(smooth=1)", "quads", _cut_counts, True,
                   note="Doo-Sabin weights"), lambda m: corner_cutting(m, smooth=1.0)),
    "fs_ds0": (Spec("Doo-Sabin", "facelsys corner_cutting(smooth=0, ratio=0.25)", "quads",
                    _cut_counts), lambda m: corner_cutting(m)),
    "fs_board": (Spec("checkerboard", "facelsys checkerboard(thickness=1/3)", "quads",
                      _board_counts, True, note="no peer"),
                 lambda m: checkerboard(m)),
    "fs_cc_tri": (Spec("Catmull-Clark on triangles", "facelsys catmull_clark(smooth=1)",
                       "triangles", _cc_counts, True, note="3 quads per triangle"),
                  lambda m: catmull_clark(m, smooth=1.0)),
}  # fmt: skip
REFERENCE_KEY = {spec.scheme: key for key, (spec, _) in FACELSYS.items() if spec.reference}

PEERS: dict[str, Spec] = {
    "trimesh_loop": Spec("Loop", "trimesh remesh.subdivide_loop", "triangles",
                         note="numpy in / numpy out"),
    "libigl_loop": Spec("Loop", "libigl igl.loop", "triangles", note="numpy in / numpy out"),
    "pymeshlab_loop": Spec("Loop", "pymeshlab subdivision_loop", "triangles",
                           note="filter only; threshold 0%"),
    "pymeshlab_cc": Spec("Catmull-Clark", "pymeshlab subdivision_catmull_clark", "quads",
                         note="filter only"),
    "pymeshlab_ds": Spec("Doo-Sabin", "pymeshlab subdivision_doo_sabin", "quads",
                         note="filter only"),
}  # fmt: skip
BLENDER_HOW = {
    "in_blender": ("Blender subsurf, in Blender, refiner kept", True),
    "fresh": ("Blender subsurf, in Blender, new object", False),
    "numpy": ("Blender subsurf, numpy in/out", False),
}
for _tag, _grid, _scheme in (
    ("q", "quads", "Catmull-Clark"),
    ("t", "triangles", "Catmull-Clark on triangles"),
):
    for _how, (_name, _kept) in BLENDER_HOW.items():
        for _limit in ("limit", "nolimit") if _tag == "q" else ("nolimit",):
            PEERS[f"blender_{_tag}_{_how}_{_limit}"] = Spec(
                _scheme, _name, _grid, note=f"limit surface {'on' if _limit == 'limit' else 'off'}",
                reuses_topology=_kept,
            )  # fmt: skip
# what each peer's output positions are compared with (facelsys method key)
POSITION_CHECKS = {
    "trimesh_loop": "fs_loop",
    "libigl_loop": "fs_loop",
    "pymeshlab_loop": "fs_loop",
    "pymeshlab_cc": "fs_cc",
    "pymeshlab_ds": "fs_ds",
    "blender_q_nolimit": "fs_cc",
    "blender_t_nolimit": "fs_cc_tri",
}


@dataclass
class Row:
    key: str
    spec: Spec
    in_faces: int
    out_vertices: int
    out_faces: int
    seconds: float
    runs: int
    detail: dict[str, Any] = field(default_factory=dict)

    @property
    def faces_per_second(self) -> float:
        return self.out_faces / self.seconds if self.seconds > 0 else float("inf")


# -- facelsys and trimesh, in this process --------------------------------------------


def run_in_process(
    grids: dict[str, Grid], repeat: int, budget: float, with_trimesh: bool, log
) -> tuple[list[Row], dict[str, np.ndarray], dict[str, str], dict[str, str]]:
    methods: dict[str, Method] = {}
    keep_positions = set(POSITION_CHECKS.values())
    positions: dict[str, np.ndarray] = {}
    for key, (spec, kernel) in FACELSYS.items():
        grid = grids[spec.grid]

        def run(mesh: PolyMesh, kernel=kernel, key=key) -> tuple[Any, dict[str, float]]:
            out = kernel(mesh).mesh
            if key in keep_positions:
                positions[key] = out.vertices
            return (out.n_vertices, out.n_faces), {}

        methods[key] = (grid.mesh, run)
    versions, missing = {}, {}
    if with_trimesh:
        try:
            import trimesh

            versions["trimesh"] = trimesh.__version__
            tri = grids["triangles"]

            def run_trimesh(_: Any) -> tuple[Any, dict[str, float]]:
                v, f = trimesh.remesh.subdivide_loop(tri.vertices, tri.faces)
                positions["trimesh_loop"] = v
                return (len(v), len(f)), {}

            methods["trimesh_loop"] = (lambda: None, run_trimesh)
        except ImportError as exc:
            missing["trimesh"] = f"not importable ({exc})"
    timings = timed_interleaved(methods, repeat, budget, log)
    rows = []
    for key, t in timings.items():
        spec = FACELSYS[key][0] if key in FACELSYS else PEERS[key]
        v, f = t.result
        detail = t.summary()
        if key in FACELSYS:
            detail["peak_new_bytes"] = peak_new_memory(grids[spec.grid].mesh, FACELSYS[key][1])
        rows.append(
            Row(key, spec, grids[spec.grid].n_faces, v, f, t.median(), len(t.samples), detail)
        )
        log(f"  {spec.method} ({spec.grid}): {t.median():.3f} s, {len(t.samples)} runs")
    return rows, positions, versions, missing


# -- peers in subprocesses ------------------------------------------------------------


def run_worker(
    grids: dict[str, Grid], folder: Path, repeat: int, budget: float, keep: bool,
    peer_paths: list[str],
) -> dict[str, Any]:  # fmt: skip
    np.save(folder / "quad_vertices.npy", grids["quads"].vertices)
    np.save(folder / "quads.npy", grids["quads"].faces)
    np.save(folder / "tri_vertices.npy", grids["triangles"].vertices)
    np.save(folder / "tris.npy", grids["triangles"].faces)
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if keep:
        env.update({"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(2**31 - 1)})
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(folder),
           "--repeat", str(repeat), "--budget", str(budget)]  # fmt: skip
    for path in peer_paths:
        cmd += ["--peer-path", path]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(JSON_MARK)]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"worker failed: {_tail(done.stderr or done.stdout)}")
    return json.loads(lines[-1][len(JSON_MARK) :])


def ensure_blender(venv: Path) -> tuple[Path | None, str, float]:
    """The Blender venv's python, made by `bench_extrude.ensure_blender_venv` (one creation
    path for both benchmarks)."""
    sys.path.insert(0, str(HERE))
    try:
        from bench_extrude import ensure_blender_venv
    except ImportError as exc:
        return None, f"cannot import bench_extrude.ensure_blender_venv ({exc})", 0.0
    finally:
        sys.path.remove(str(HERE))
    return ensure_blender_venv(venv)


def run_blender(
    python: Path, grid: Grid, methods: list[str], folder: Path, repeat: int, budget: float,
    keep: bool,
) -> dict[str, Any]:  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    np.save(folder / "vertices.npy", grid.vertices)
    np.save(folder / "faces.npy", grid.faces)
    (folder / "methods.txt").write_text("\n".join(methods) + "\n")
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)  # the project's numpy 2 must not shadow the venv's
    if keep:
        env.update({"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": str(2**31 - 1)})
    cmd = [str(python), str(BLENDER_SCRIPT), str(folder), "--repeat", str(repeat),
           "--budget", str(budget), "--save-positions"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    if done.returncode != 0:
        raise RuntimeError(f"blender_subdivide.py failed: {_tail(done.stderr or done.stdout)}")
    return json.loads(done.stdout.strip().splitlines()[-1])


# -- checks ---------------------------------------------------------------------------


def sorted_rows(points: np.ndarray, decimals: int = 6) -> np.ndarray:
    """Rows ordered by their coordinates rounded to `decimals` (x, then y, then z): two sets
    of the same points in any order line up, whatever last-bit differences they have."""
    key = np.round(points, decimals)
    return points[np.lexsort((key[:, 2], key[:, 1], key[:, 0]))]


def sorted_difference(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return float("inf")
    return float(np.abs(sorted_rows(np.asarray(a, np.float64)) - sorted_rows(b)).max())


def nearest_difference(
    ref: np.ndarray, other: np.ndarray, sample: int = 200_000
) -> tuple[float, float]:
    """Largest and median distance from a sample of `other`'s points to the nearest of
    `ref`'s (for float32 outputs, whose rounding breaks row sorting, and for peers whose
    points differ: then it tells by how much)."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    pick = rng.choice(len(other), size=min(sample, len(other)), replace=False)
    distance, _ = cKDTree(np.asarray(ref)).query(np.asarray(other, np.float64)[pick])
    return float(distance.max()), float(np.median(distance))


# -- facelsys phases ------------------------------------------------------------------


class PhaseProbe:
    """Timing wrappers that record each wrapped call's exclusive time (its own time minus
    that of wrapped calls inside it), installed on module attributes and cached properties
    while `with probe:` runs and removed after."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self._stack: list[float] = []
        self._undo: list[Callable[[], None]] = []
        self.names: dict[str, str] = {}  # label -> phase

    def wrap(self, label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            self._stack.append(0.0)
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - t0
                inner = self._stack.pop()
                self.totals[label] = self.totals.get(label, 0.0) + elapsed - inner
                if self._stack:
                    self._stack[-1] += elapsed

        return wrapper

    def patch_attr(self, owner: Any, name: str, label: str, phase: str) -> None:
        original = getattr(owner, name)
        setattr(owner, name, self.wrap(label, original))
        self._undo.append(lambda: setattr(owner, name, original))
        self.names[label] = phase

    def patch_cached(self, cls: type, phase: str, prefix: str) -> None:
        for name, prop in vars(cls).items():
            if isinstance(prop, cached_property):
                original = prop.func
                prop.func = self.wrap(f"{prefix}{name}", original)
                self._undo.append(lambda prop=prop, original=original: setattr(
                    prop, "func", original))  # fmt: skip
                self.names[f"{prefix}{name}"] = phase

    def __enter__(self) -> PhaseProbe:
        return self

    def __exit__(self, *exc: Any) -> None:
        for undo in reversed(self._undo):
            undo()
        self._undo.clear()


PHASE_ORDER = ("topology", "geometry", "kernel body", "assembly", "lineage", "output PolyMesh")
PHASE_DOC = {
    "topology": "Topology's cached arrays: corners, edge sort, edge ids, opposite, valence",
    "geometry": "PolyMesh's cached geometry: corner positions, centroids (+ Selection...)",
    "kernel body": "the kernel's own lines and helpers: gathers, masks, bincount, stacks",
    "assembly": "assemble(): concatenate blocks, offsets cumsum, label / attribute gathers",
    "lineage": "lineage_of (seed hash of the input faces) + child_lineage over new faces",
    "output PolyMesh": "PolyMesh(...) of the output: argument checks (min/max, diff, labels)",
}


def time_phases(grid: Grid, key: str, repeat: int) -> dict[str, Any]:
    """The kernel `key` on fresh meshes with a PhaseProbe installed: exclusive seconds per
    wrapped part (medians of `repeat` runs after a warm-up), grouped into PHASE_ORDER."""
    import facelsys.schemes.conway as conway
    import facelsys.schemes.result as result_module
    import facelsys.schemes.subdivide as subdivide
    from facelsys.core.topology import Topology

    spec, kernel = FACELSYS[key]
    per_run: list[dict[str, float]] = []
    totals: list[float] = []
    construct: list[float] = []
    for r in range(repeat + 1):
        gc.collect()
        t0 = time.perf_counter()
        mesh = grid.mesh()
        t_construct = time.perf_counter() - t0
        with PhaseProbe() as probe:
            probe.patch_cached(Topology, "topology", "Topology.")
            probe.patch_cached(PolyMesh, "geometry", "PolyMesh.")
            probe.names["PolyMesh.topology"] = "topology"
            for module in (subdivide, conway):
                probe.patch_attr(module, "assemble", "assemble", "assembly")
            probe.patch_attr(result_module, "PolyMesh", "PolyMesh(...) output", "output PolyMesh")
            probe.patch_attr(result_module, "child_lineage", "child_lineage", "lineage")
            probe.patch_attr(result_module, "lineage_of", "lineage_of", "lineage")
            for helper in ("vertex_sums", "_loop_vertices", "_loop_edge_points", "midpoints"):
                probe.patch_attr(subdivide, helper, f"subdivide.{helper}", "kernel body")
            probe.patch_attr(conway, "vertex_block", "conway.vertex_block", "kernel body")
            for helper in ("per_degree_mix", "doo_sabin_weights"):
                probe.patch_attr(conway, helper, f"placement.{helper}", "kernel body")
            body = probe.wrap("kernel (own lines)", kernel)
            probe.names["kernel (own lines)"] = "kernel body"
            t0 = time.perf_counter()
            out = body(mesh)
            total = time.perf_counter() - t0
        del out, mesh
        if r:
            per_run.append(dict(probe.totals))
            totals.append(total)
            construct.append(t_construct)
    labels = sorted({k for run in per_run for k in run}, key=lambda k: (
        PHASE_ORDER.index(probe.names.get(k, "kernel body")), k))  # fmt: skip
    steps = []
    for label in labels:
        steps.append({
            "phase": probe.names.get(label, "kernel body"),
            "step": label,
            "median_s": float(statistics.median(run.get(label, 0.0) for run in per_run)),
        })  # fmt: skip
    phases: dict[str, float] = dict.fromkeys(PHASE_ORDER, 0.0)
    for s in steps:
        phases[s["phase"]] += s["median_s"]
    return {
        "method": spec.method,
        "grid": spec.grid,
        "total_median_s": float(statistics.median(totals)),
        "input_PolyMesh_median_s": float(statistics.median(construct)),
        "steps": steps,
        "phases": phases,
    }


# -- report ---------------------------------------------------------------------------


def _si(value: float) -> str:
    if value >= 1e6:
        return f"{value / 1e6:.2f}M"
    if value >= 1e3:
        return f"{value / 1e3:.1f}k"
    return f"{value:.0f}"


def busy_cores(seconds: float = 1.0) -> float:
    """Cores kept busy (by anything) during `seconds` of sleep here: what others use now."""

    def sample() -> tuple[int, int]:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
        return sum(fields), fields[3] + fields[4]

    try:
        total0, idle0 = sample()
        time.sleep(seconds)
        total1, idle1 = sample()
    except OSError:
        return float("nan")
    return (1.0 - (idle1 - idle0) / max(total1 - total0, 1)) * (os.cpu_count() or 1)


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return f"load {os.getloadavg()}"


SCHEME_ORDER = ("Catmull-Clark", "Loop", "Doo-Sabin", "checkerboard", "Catmull-Clark on triangles")


def print_table(rows: list[Row], grids: dict[str, Grid]) -> None:
    reference = {r.spec.scheme: r.seconds for r in rows if r.key in REFERENCE_KEY.values()}
    header = (
        f"{'scheme':<27} {'method':<62} {'in faces':>10} {'out faces':>10} {'out verts':>10} "
        f"{'median s':>9} {'runs':>4} {'out faces/s':>11} {'vs fs':>7}"
    )
    print(header)
    print("-" * len(header))
    order = {s: i for i, s in enumerate(SCHEME_ORDER)}
    for row in sorted(rows, key=lambda r: (order[r.spec.scheme], r.key not in FACELSYS,
                                           r.seconds if r.key in FACELSYS else 0)):  # fmt: skip
        ref = reference.get(row.spec.scheme)
        ratio = "-" if ref is None or row.key in REFERENCE_KEY.values() else (
            f"{row.seconds / ref:.2f}x")  # fmt: skip
        method = row.spec.method + (f" [{row.spec.note}]" if row.spec.note else "")
        print(
            f"{row.spec.scheme:<27} {method:<62} {row.in_faces:>10,} {row.out_faces:>10,} "
            f"{row.out_vertices:>10,} {row.seconds:>9.3f} {row.runs:>4} "
            f"{_si(row.faces_per_second):>11} {ratio:>7}"
        )
    print(
        "vs fs = method seconds / facelsys smooth seconds for the same scheme (> 1: facelsys "
        "is faster); medians."
    )


def goal_lines(rows: list[Row], n_quads: int, n_tris: int) -> list[str]:
    lines = []
    by_key = {r.key: r for r in rows}
    for scheme, per_million in GOALS.items():
        ref = by_key.get(REFERENCE_KEY[scheme])
        if ref is None:
            continue
        faces = n_quads if ref.spec.grid == "quads" else n_tris
        goal = per_million * faces / 1e6
        verdict = "met" if ref.seconds < goal else f"{ref.seconds / goal:.2f}x too slow"
        lines.append(
            f"goal: {scheme} on {faces:,} faces under {goal:.3f} s: facelsys {ref.seconds:.3f} "
            f"s, {verdict}"
        )
        peers = [r for r in rows if r.spec.scheme == scheme and r.key not in FACELSYS]
        fresh = [r for r in peers if not r.spec.reuses_topology]
        for group, what in ((peers, "every peer"), (fresh, "every peer building its topology")):
            if not group or (what != "every peer" and len(group) == len(peers)):
                continue
            fastest = min(group, key=lambda r: r.seconds)
            ok = fastest.seconds > ref.seconds
            lines.append(
                f"goal: {scheme} faster than {what}: fastest {fastest.spec.method} "
                f"[{fastest.spec.note}] {fastest.seconds:.3f} s = "
                f"{fastest.seconds / ref.seconds:.2f}x facelsys, " + ("met" if ok else "not met")
            )
    return lines


def print_phases(phases: dict[str, Any], medians: dict[str, float]) -> None:
    for key, ph in phases.items():
        total = ph["total_median_s"]
        print(
            f"\n{ph['method']} on {ph['grid']}: phases on fresh meshes (exclusive "
            f"time, medians), kernel call {total:.3f} s (table median "
            f"{medians.get(key, float('nan')):.3f} s); input PolyMesh(...) outside it "
            f"{ph['input_PolyMesh_median_s']:.4f} s"
        )
        for phase in PHASE_ORDER:
            value = ph["phases"][phase]
            print(f"  {phase:<16} {value:8.4f} s {value / total * 100:5.1f}%   {PHASE_DOC[phase]}")
            for s in ph["steps"]:
                if s["phase"] == phase and s["median_s"] >= 0.0005:
                    print(f"      {s['step']:<44} {s['median_s']:8.4f} s")


# -- main -----------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--faces", type=int, default=1_000_000, help="input faces per mesh")
    parser.add_argument("--quick", action="store_true", help="~100k faces")
    parser.add_argument(
        "--repeat", type=int, default=None, help="timed runs at most (default 5; 3 at > 200k)"
    )
    parser.add_argument(
        "--budget", type=float, default=8.0, help="stop timing a method past this many seconds"
    )
    parser.add_argument("--no-peers", action="store_true", help="facelsys alone")
    parser.add_argument("--no-blender", action="store_true", help="skip Blender")
    parser.add_argument("--no-worker", action="store_true", help="skip pymeshlab and libigl")
    parser.add_argument("--no-trimesh", action="store_true", help="skip trimesh")
    parser.add_argument(
        "--phases", default="fs_cc,fs_loop",
        help=f"facelsys methods to break down, comma-separated ({','.join(FACELSYS)}), or none",
    )  # fmt: skip
    parser.add_argument("--blender-venv", type=Path, default=DEFAULT_VENV, metavar="DIR")
    parser.add_argument(
        "--peer-path", action="append", default=None, metavar="DIR",
        help=f"where pymeshlab / libigl are importable from (default {DEFAULT_PEER_PATH})",
    )  # fmt: skip
    parser.add_argument("--keep-memory", action="store_true", help="no page-fault cost")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    peer_paths = args.peer_path or [str(DEFAULT_PEER_PATH)]
    if args.quick:
        args.faces = min(args.faces, 100_000)
    repeat = args.repeat or (5 if args.faces <= 200_000 else 3)
    if repeat < 1 or args.faces < 16:
        parser.error("--repeat must be >= 1 and --faces >= 16")
    if args.worker:
        return worker_main(args.worker, repeat, args.budget, peer_paths)
    phase_keys = [] if args.phases == "none" else [k for k in args.phases.split(",") if k]
    for k in phase_keys:
        if k not in FACELSYS:
            parser.error(f"--phases: unknown method {k!r}; known: {', '.join(FACELSYS)}")

    memory = "returned to the kernel (default)"
    if args.keep_memory:
        memory = "kept mapped (--keep-memory)" if keep_memory() else "keep unavailable"
    env: dict[str, Any] = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
        "memory": memory,
        "uptime_start": _uptime(),
        "busy_cores_start": busy_cores(),
        "openblas_env": {
            k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ
        },
    }
    try:
        head = subprocess.run(["git", "-C", str(HERE.parent), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(HERE.parent), "status", "--porcelain", "--", "facelsys"],
            capture_output=True, text=True,
        ).stdout.strip()  # fmt: skip
        env["git"] = head + (" + uncommitted facelsys changes" if dirty else "")
    except OSError:
        env["git"] = "?"
    wall0 = time.perf_counter()
    print(
        f"bench_remesh: facelsys {env['git']}, python {env['python']}, numpy {env['numpy']}, "
        f"{env['cpus']} cpus, memory {memory}\n  {env['uptime_start']}; other processes busy "
        f"on {env['busy_cores_start']:.2f} cores just now",
        flush=True,
    )

    def log(message: str) -> None:
        print(message, flush=True)

    quads, tris = build_grids(args.faces)
    grids = {"quads": quads, "triangles": tris}
    print(
        f"meshes: quad torus {quads.ring} x {quads.sides} = {quads.n_faces:,} quads, "
        f"{quads.n_vertices:,} vertices; triangle torus {tris.ring} x {tris.sides} x 2 = "
        f"{tris.n_faces:,} triangles, {tris.n_vertices:,} vertices; up to {repeat} runs after "
        f"1 warm-up, budget {args.budget:g} s per method",
        flush=True,
    )
    missing: dict[str, str] = {}
    versions: dict[str, str] = {}
    problems: list[str] = []
    loads: dict[str, Any] = {}

    print("facelsys and trimesh (in this process, interleaved) ...", flush=True)
    loads["in-process start"] = os.getloadavg()[0]
    rows, positions, v_in, m_in = run_in_process(
        grids, repeat, args.budget, not (args.no_peers or args.no_trimesh), log
    )
    versions.update(v_in)
    missing.update(m_in)
    if args.no_peers or args.no_trimesh:
        missing["trimesh"] = "skipped (--no-peers / --no-trimesh)"
    medians = {r.key: r.seconds for r in rows}

    phases: dict[str, Any] = {}
    if phase_keys:
        print("facelsys phase breakdown ...", flush=True)
        for key in phase_keys:
            phases[key] = time_phases(grids[FACELSYS[key][0].grid], key, repeat)

    folder = Path(tempfile.mkdtemp(prefix="bench_remesh_"))
    peer_positions: dict[str, np.ndarray] = {}
    sections: dict[str, Any] = {}
    try:
        if args.no_peers or args.no_worker:
            missing["pymeshlab"] = missing["libigl"] = "skipped (--no-peers / --no-worker)"
        else:
            print(f"pymeshlab and libigl (subprocess, from {', '.join(peer_paths)}) ...",
                  flush=True)  # fmt: skip
            loads["worker start"] = os.getloadavg()[0]
            try:
                data = run_worker(grids, folder, repeat, args.budget, args.keep_memory,
                                  peer_paths)  # fmt: skip
                sections["worker"] = data
                missing.update(data["missing"])
                versions.update(data["versions"])
                for key, d in data["methods"].items():
                    spec = PEERS[key]
                    rows.append(Row(key, spec, grids[spec.grid].n_faces, d["out_vertices"],
                                    d["out_faces"], d["median_s"], d["runs"], d))  # fmt: skip
                    peer_positions[key] = np.load(folder / f"positions_{key}.npy")
                    log(f"  {spec.method}: {d['median_s']:.3f} s, {d['runs']} runs")
            except (RuntimeError, subprocess.TimeoutExpired, ValueError) as exc:
                missing["pymeshlab"] = missing["libigl"] = str(exc)
        if args.no_peers or args.no_blender:
            missing["Blender"] = "skipped (--no-peers / --no-blender)"
        else:
            python, message, _ = ensure_blender(args.blender_venv)
            sections["blender_venv"] = message
            print(f"Blender ({message}) ...", flush=True)
            if python is None:
                missing["Blender"] = message
            else:
                loads["blender start"] = os.getloadavg()[0]
                for tag, grid, methods in (
                    ("q", quads, ["in_blender_limit", "in_blender_nolimit", "fresh_limit",
                                  "fresh_nolimit", "numpy_limit", "numpy_nolimit"]),
                    ("t", tris, ["in_blender_nolimit", "fresh_nolimit", "numpy_nolimit"]),
                ):  # fmt: skip
                    try:
                        data = run_blender(python, grid, methods, folder / f"blender_{tag}",
                                           repeat, args.budget, args.keep_memory)  # fmt: skip
                    except (RuntimeError, subprocess.TimeoutExpired, ValueError) as exc:
                        missing[f"Blender ({grid.name})"] = str(exc)
                        continue
                    sections[f"blender_{grid.name}"] = data
                    versions["Blender"] = f"{data['blender']} ({data['threads']} threads)"
                    for method, d in data["methods"].items():
                        key = f"blender_{tag}_{method}"
                        spec = PEERS[key]
                        d["runs"] = len(d["runs_s"])
                        rows.append(Row(key, spec, grid.n_faces, d["out_vertices"],
                                        d["out_faces"], d["median_s"], d["runs"], d))  # fmt: skip
                        log(f"  {spec.method} [{spec.note}] ({grid.name}): "
                            f"{d['median_s']:.3f} s, {d['runs']} runs")  # fmt: skip
                    saved = folder / f"blender_{tag}" / "positions_nolimit.npy"
                    if saved.exists():
                        peer_positions[f"blender_{tag}_nolimit"] = np.load(saved)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    loads["end"] = os.getloadavg()[0]

    # counts
    by_key = {r.key: r for r in rows}
    for key, (spec, _) in FACELSYS.items():
        r = by_key[key]
        expected = spec.expect(grids[spec.grid])
        if (r.out_vertices, r.out_faces) != expected:
            problems.append(f"{spec.method} on {spec.grid}: (V, F) = "
                            f"{(r.out_vertices, r.out_faces)}, expected {expected}")  # fmt: skip
    counts_ok: list[str] = []
    for r in rows:
        if r.key in FACELSYS:
            continue
        ref = by_key[REFERENCE_KEY[r.spec.scheme]]
        same = (r.out_vertices, r.out_faces) == (ref.out_vertices, ref.out_faces)
        (counts_ok if same else problems).append(
            f"{r.spec.method} [{r.spec.note}]: (V, F) = {(r.out_vertices, r.out_faces)}"
            + ("" if same else f" != facelsys {(ref.out_vertices, ref.out_faces)}")
        )
    # positions
    position_lines: list[str] = []
    deviations: dict[str, float] = {}
    for key, ref_key in POSITION_CHECKS.items():
        if key not in peer_positions and key not in positions:
            continue
        other = positions.get(key, peer_positions.get(key))
        ref = positions[ref_key]
        if other.dtype != np.float32:
            dev, how = sorted_difference(ref, other), "rows sorted"
        else:
            dev, how = float("inf"), "float32"
        if dev > 1e-9 and key != "trimesh_loop":
            near, typical = nearest_difference(ref, other)
            how += f"; nearest point over a 200k sample: max {near:.2e}, median {typical:.2e}"
            dev = near
        deviations[key] = dev
        name = PEERS[key].method if key in PEERS else key.replace("_", " ")
        line = f"{name} vs {FACELSYS[ref_key][0].method} ({FACELSYS[ref_key][0].grid}): " \
               f"max |difference| {dev:.2e} ({how})"  # fmt: skip
        if key == "trimesh_loop" and not dev <= 1e-9:
            problems.append(line + " > 1e-9")
        position_lines.append(line)

    env["uptime_end"] = _uptime()
    env["busy_cores_end"] = busy_cores()
    env["loads"] = loads
    print(
        f"\nremeshing {quads.n_faces:,} quads / {tris.n_faces:,} triangles, one generation; "
        f"memory {memory}\n  start: {env['uptime_start']}\n  end:   {env['uptime_end']}; "
        f"other processes busy on {env['busy_cores_end']:.2f} cores now\n"
        f"  versions: " + ", ".join(f"{k} {v}" for k, v in versions.items())
    )
    print_table(rows, grids)
    for name, why in missing.items():
        print(f"peer missing: {name}: {why}")
    goals = goal_lines(rows, quads.n_faces, tris.n_faces)
    for line in goals:
        print(line)

    print("\nper run (medians): cpu user + sys (sys: page faults on fresh memory), runs, parts")
    for r in rows:
        d = r.detail
        parts = d.get("parts_median_s") or {}
        extra = "; ".join(f"{k} {v:.3f}" for k, v in parts.items())
        cpu = (f"{d['user_s']:6.3f} u + {d['sys_s']:6.3f} s" if "user_s" in d
               else f"cpu {d.get('cpu_per_run_s', float('nan')):6.3f}")  # fmt: skip
        note = f", {r.spec.note}" if r.key not in FACELSYS and r.spec.note else ""
        label = f"{r.spec.method} [{r.spec.grid}{note}]"
        peak = d.get("peak_new_bytes")
        print(
            f"  {label:<75} "
            f"{cpu}, warm-up {d.get('warmup_s', float('nan')):.3f}, runs {d.get('runs_s')}"
            + (f", peak new memory {peak / 2**20:,.0f} MiB" if peak else "")
            + (f"; {extra}" if extra else "")
        )
    if "worker" in sections and sections["worker"].get("conversion_s"):
        conv = sections["worker"]["conversion_s"]
        print("  pymeshlab input conversion (once, not timed in the rows): "
              + "; ".join(f"{k} {v:.3f} s" for k, v in conv.items()))  # fmt: skip
    if phases:
        print_phases(phases, medians)
    print("\nchecks:")
    for line in counts_ok:
        print(f"  counts agree: {line}")
    for line in position_lines:
        print(f"  positions: {line}")
    print("  " + ("all checks passed" if not problems else "PROBLEMS:"))
    for p in problems:
        print(f"  {p}")
    print(f"total wall time {time.perf_counter() - wall0:.0f} s")
    if args.json:
        payload = {
            "environment": env,
            "meshes": {name: {"ring": g.ring, "sides": g.sides, "faces": g.n_faces,
                              "vertices": g.n_vertices} for name, g in grids.items()},
            "repeat": repeat,
            "budget_s": args.budget,
            "rows": [
                {"key": r.key, "scheme": r.spec.scheme, "method": r.spec.method,
                 "note": r.spec.note, "mesh": r.spec.grid, "in_faces": r.in_faces,
                 "out_faces": r.out_faces, "out_vertices": r.out_vertices,
                 "median_s": r.seconds, "runs": r.runs,
                 "out_faces_per_s": r.faces_per_second,
                 "vs_facelsys": r.seconds / by_key[REFERENCE_KEY[r.spec.scheme]].seconds,
                 "detail": r.detail}
                for r in rows
            ],
            "versions": versions,
            "missing": missing,
            "goals": goals,
            "phases": phases,
            "checks": {"counts_agree": counts_ok, "position_deviation": deviations,
                       "problems": problems},
            "sections": {k: v for k, v in sections.items() if k != "worker"}
            | {"worker": {k: v for k, v in sections.get("worker", {}).items()
                          if k != "methods"}},
        }  # fmt: skip
        Path(args.json).write_text(json.dumps(payload, indent=2, default=float) + "\n")
        print(f"wrote {args.json}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
