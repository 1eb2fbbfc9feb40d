"""Benchmark: topology build + full validation of ~100k and ~1M-face meshes, beside peers.

Run from the repository root:

    python benchmarks/bench_validate.py            # 100k and 1M cases
    python benchmarks/bench_validate.py --quick    # 100k cases only (< 30 s)
    python benchmarks/bench_validate.py --repeat 9 --json bench.json
    python benchmarks/bench_validate.py --compiled  # numba loaded first, as after a warm-up

Which path facelsys takes: meshes of COMPILED_CORNERS corners or more (the 1M cases) pair
edges, walk fans and find pieces compiled (facelsys/core/validate_kernels.py) once numba is in
the process (`--compiled` loads it first, outside the timers, as a run's warm-up does), and
below COLD_CORNERS take the numpy and scipy path otherwise (the default here).

Every case is timed as the median of `--repeat` runs after one warm-up run, each run on
fresh objects so that no derived data is cached between runs:

- facelsys:   `PolyMesh(vertices, face_offsets, corner_vertex)` then `validate(mesh)`;
- trimesh:    `trimesh.Trimesh(vertices, faces, process=False)` then `is_watertight` and
              `is_winding_consistent`;
- manifold3d: `manifold3d.Manifold(manifold3d.Mesh(vert_properties=f32, tri_verts=u32))`
              then `.status()`;
- libigl:     `igl.is_edge_manifold(F)`, only if `import igl` works (it is not a project
              dependency; e.g. `pip install --target /tmp/bench-peers libigl` and run with
              `PYTHONPATH=/tmp/bench-peers`, or pass `--peer-path /tmp/bench-peers`).

Within each repeat the tools run one after another in a rotating order, so background load
falls on all of them alike; ratios (peer time / facelsys time, > 1: facelsys is faster) come
from the same run. Nothing here asserts a wall-clock time: the numbers are only printed.

Memory: by default the process frees large arrays back to the kernel as usual, so every run
pays the page faults of the memory it touches; on these VMs that is kernel time which grows
with how long the memory sat free (free pages are handed back to the host), and it is printed
per tool as `sys`. `--keep-memory` tells glibc malloc to keep freed memory mapped in the
process (mallopt M_MMAP_MAX=0, M_TRIM_THRESHOLD=max), which leaves the compute time alone.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import resource
import statistics
import sys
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

from bench_common import Sample, keep_memory, timed

from facelsys.core import seeds, topology
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import validate
from facelsys.core.validate_checks import component_labels, faces_with_repeated_vertex

WHAT_IS_CHECKED = {
    "facelsys": (
        "13 checks: finite coords, face degree >= 3, repeated vertex in a face, unused "
        "vertex, closed, edge-manifold, oriented, vertex-manifold (one fan per vertex), "
        "connected, Euler/genus per piece, short edges, zero-area faces, positive volume"
    ),
    "trimesh": (
        "is_watertight: every edge in exactly 2 faces; is_winding_consistent: those 2 run "
        "opposite ways (one grouping pass; no vertex-manifold, connectivity or volume check)"
    ),
    "manifold3d": (
        "Manifold(mesh).status(): finite coords, indices in range, every halfedge paired "
        "with a reversed one (closed, edge-manifold, oriented); also builds its halfedge "
        "structure, face normals and BVH collider, and reorders faces by Morton code; "
        "no vertex-manifold, connectivity or volume-sign check"
    ),
    "libigl": (
        "is_edge_manifold: no edge in more than 2 faces (boundary edges allowed: not a "
        "closedness check); also returns edge list, edge map and per-edge flags"
    ),
}


# -- meshes ---------------------------------------------------------------------------


@dataclass
class Case:
    name: str
    vertices: np.ndarray  # (V, 3) float64
    face_offsets: np.ndarray  # (F+1,) int64
    corner_vertex: np.ndarray  # (C,) int64
    triangles: np.ndarray | None  # (F, 3) int64 when every face is a triangle
    note: str = ""
    # peer inputs, converted outside the timers
    tri_f32: np.ndarray | None = field(default=None, repr=False)
    tri_u32: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_faces(self) -> int:
        return len(self.face_offsets) - 1

    def __post_init__(self) -> None:
        if self.triangles is not None:
            self.tri_f32 = np.ascontiguousarray(self.vertices, dtype=np.float32)
            self.tri_u32 = np.ascontiguousarray(self.triangles, dtype=np.uint32)


def _torus_quads(ring: int, sides: int) -> tuple[np.ndarray, np.ndarray]:
    quad = seeds.torus(ring, sides)
    return np.array(quad.vertices), np.array(quad.corner_vertex).reshape(-1, 4)


def _split_quads(quads: np.ndarray) -> np.ndarray:
    """Each quad (a, b, c, d) -> triangles (a, b, c), (a, c, d), kept next to each other."""
    return np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1).reshape(-1, 3)


def _shuffled(vertices: np.ndarray, faces: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The same surface with vertex ids and face order randomly permuted."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(vertices))  # new vertex i is old vertex order[i]
    new_id = np.empty_like(order)
    new_id[order] = np.arange(len(order))
    faces = new_id[faces][rng.permutation(len(faces))]
    return np.ascontiguousarray(vertices[order]), np.ascontiguousarray(faces)


def _case(name: str, vertices: np.ndarray, faces: np.ndarray, note: str) -> Case:
    k = faces.shape[1]
    offsets = np.arange(0, k * len(faces) + 1, k, dtype=np.int64)
    corners = np.ascontiguousarray(faces.reshape(-1), dtype=np.int64)
    triangles = np.ascontiguousarray(faces, dtype=np.int64) if k == 3 else None
    return Case(name, np.ascontiguousarray(vertices), offsets, corners, triangles, note)


def build_cases(quick: bool, seed: int) -> list[Case]:
    # (ring, sides) of the quad torus: 250 x 200 quads -> 100k triangles; 1000 x 500 -> 1M.
    sizes = [("100k", (250, 200), (500, 200))]
    if not quick:
        sizes.append(("1M", (1000, 500), (2000, 500)))
    cases = []
    for label, tri_grid, quad_grid in sizes:
        vertices, quads = _torus_quads(*tri_grid)
        tris = _split_quads(quads)
        cases.append(
            _case(
                f"torus-{label}-tri",
                vertices,
                tris,
                f"torus {tri_grid[0]}x{tri_grid[1]} quads split in two, grid order",
            )
        )
        sv, sf = _shuffled(vertices, tris, seed)
        cases.append(
            _case(
                f"torus-{label}-tri-shuffled",
                sv,
                sf,
                "same mesh, vertex ids and face order randomly permuted",
            )
        )
        qv, qf = _torus_quads(*quad_grid)
        cases.append(
            _case(
                f"torus-{label}-quad",
                qv,
                qf,
                f"torus {quad_grid[0]}x{quad_grid[1]} quads (polygon input: facelsys only)",
            )
        )
    return cases


# -- tools ----------------------------------------------------------------------------


def _run_facelsys(case: Case) -> bool:
    mesh = PolyMesh(case.vertices, case.face_offsets, case.corner_vertex)
    return validate(mesh).ok


def _load_peers() -> tuple[dict[str, Callable[[Case], bool]], dict[str, str], dict[str, str]]:
    """Peer runners that import here, their versions, and why the others are skipped."""
    runners: dict[str, Callable[[Case], bool]] = {}
    versions: dict[str, str] = {}
    missing: dict[str, str] = {}
    try:
        import trimesh

        def run_trimesh(case: Case) -> bool:
            tm = trimesh.Trimesh(case.vertices, case.triangles, process=False)
            return bool(tm.is_watertight) and bool(tm.is_winding_consistent)

        runners["trimesh"] = run_trimesh
        versions["trimesh"] = trimesh.__version__
    except ImportError as exc:
        missing["trimesh"] = f"not importable ({exc})"
    try:
        import manifold3d

        def run_manifold(case: Case) -> bool:
            mesh = manifold3d.Mesh(vert_properties=case.tri_f32, tri_verts=case.tri_u32)
            return manifold3d.Manifold(mesh).status() == manifold3d.Error.NoError

        runners["manifold3d"] = run_manifold
        versions["manifold3d"] = _dist_version("manifold3d")
    except ImportError as exc:
        missing["manifold3d"] = f"not importable ({exc})"
    try:
        import igl

        def run_igl(case: Case) -> bool:
            result = igl.is_edge_manifold(case.triangles)
            return bool(result[0] if isinstance(result, tuple) else result)

        runners["libigl"] = run_igl
        versions["libigl"] = _dist_version("libigl")
    except ImportError as exc:
        missing["libigl"] = f"not importable ({exc}); see --peer-path"
    return runners, versions, missing


def _dist_version(name: str) -> str:
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:
        return "?"


# -- timing ---------------------------------------------------------------------------


def _median(samples: list[Sample], attr: str) -> float:
    return float(statistics.median(getattr(s, attr) for s in samples))


def time_tools(
    case: Case, tools: dict[str, Callable[[Case], bool]], repeat: int
) -> dict[str, dict[str, Any]]:
    names = list(tools)
    verdicts: dict[str, bool] = {}
    for name in names:  # warm-up, one run each
        verdicts[name], _ = timed(lambda name=name: tools[name](case))
    samples: dict[str, list[Sample]] = {name: [] for name in names}
    for r in range(repeat):
        k = r % len(names)
        for name in names[k:] + names[:k]:  # rotate the order each repeat
            ok, sample = timed(lambda name=name: tools[name](case))
            verdicts[name] = verdicts[name] and ok
            samples[name].append(sample)
    return {
        name: {
            "valid": verdicts[name],
            "median_s": _median(samples[name], "wall"),
            "min_s": min(s.wall for s in samples[name]),
            "max_s": max(s.wall for s in samples[name]),
            "user_s": _median(samples[name], "user"),
            "sys_s": _median(samples[name], "sys"),
            "minor_faults": int(_median(samples[name], "minflt")),
            "runs_s": [round(s.wall, 5) for s in samples[name]],
        }
        for name in names
    }


# -- facelsys phases ------------------------------------------------------------------

# (phase, sub-step, accessor): accessed one after another on one fresh mesh, so each step
# pays only for what the earlier ones have not cached yet.
PHASES: list[tuple[str, str, Callable[[PolyMesh], Any]]] = [
    ("construct", "PolyMesh(...) argument checks", lambda m: m),
    (
        "faces",
        "repeated vertex in a face",
        lambda m: faces_with_repeated_vertex(m),
    ),
    (
        "edge pairing",
        "is_closed_manifold_edges (sparse CSR, or compiled rows)",
        lambda m: m.topology.is_closed_manifold_edges,
    ),
    ("fans", "vertex_valence (row lengths)", lambda m: m.topology.vertex_valence),
    ("fans", "pinched_vertices (fan walk; compiled: with the pairing)", lambda m: _pinched(m)),
    ("components", "component_labels (scipy csgraph, or union-find)", lambda m: _components(m)),
    ("geometry", "solid_measures (volume, edges, flatness, bounds)", lambda m: m.solid_measures),
    ("checks", "validate() on the cached mesh (recomputes components)", lambda m: validate(m)),
]
REPEATED_IN_CHECKS = "components"  # not cached: validate() computes it again


def _pinched(mesh: PolyMesh) -> Any:
    return mesh.topology.pinched_vertices


def _components(mesh: PolyMesh) -> Any:
    topo = mesh.topology
    manifold = topo.is_closed_manifold_edges and len(topo.pinched_vertices) == 0
    return component_labels(mesh, manifold)


def time_phases(case: Case, repeat: int) -> dict[str, Any]:
    names = [f"{phase}: {step}" for phase, step, _ in PHASES]
    per_step: dict[str, list[float]] = {n: [] for n in names}
    totals: list[float] = []
    cpu: list[tuple[float, float]] = []
    for r in range(repeat + 1):  # first pass is the warm-up
        gc.collect()
        times = []
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        mesh = PolyMesh(case.vertices, case.face_offsets, case.corner_vertex)
        times.append(time.perf_counter() - t0)
        for _, _, access in PHASES[1:]:
            t = time.perf_counter()
            access(mesh)
            times.append(time.perf_counter() - t)
        del mesh
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        if r == 0:
            continue
        cpu.append((r1.ru_utime - r0.ru_utime, r1.ru_stime - r0.ru_stime))
        for n, t in zip(names, times, strict=True):
            per_step[n].append(t)
        totals.append(
            sum(
                t
                for (phase, _, _), t in zip(PHASES, times, strict=True)
                if phase != REPEATED_IN_CHECKS
            )
        )
    steps = [
        {"phase": phase, "step": step, "median_s": float(statistics.median(per_step[n]))}
        for (phase, step, _), n in zip(PHASES, names, strict=True)
    ]
    phases: dict[str, float] = {}
    for s in steps:
        phases[s["phase"]] = phases.get(s["phase"], 0.0) + s["median_s"]
    return {
        "steps": steps,
        "phases": phases,
        "total_median_s": float(statistics.median(totals)),
        "user_s": float(statistics.median(u for u, _ in cpu)),
        "sys_s": float(statistics.median(s for _, s in cpu)),
    }


# -- report ---------------------------------------------------------------------------


def _fmt(seconds: float | None) -> str:
    return "-" if seconds is None else f"{seconds:.3f}"


def _environment(peer_versions: dict[str, str], missing: dict[str, str]) -> dict[str, Any]:
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled")
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_start": list(os.getloadavg()),
        "peers": peer_versions,
        "peers_missing": missing,
        "openblas_env": {
            k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ
        },
        "transparent_hugepage": thp.read_text().strip() if thp.exists() else None,
    }


def print_report(
    results: list[dict[str, Any]], env: dict[str, Any], peer_names: list[str], repeat: int
) -> None:
    out = sys.stdout
    out.write(
        f"\nfacelsys validation benchmark: median of {repeat} runs after 1 warm-up, fresh "
        f"objects each run; numpy {env['numpy']}, {env['cpus']} cpus, load "
        f"{env['load_start'][0]:.2f} at start, {env['load_end'][0]:.2f} at end\n"
        f"memory: {env['memory']}\npath: {env['path']}\n"
    )
    for name, why in env["peers_missing"].items():
        out.write(f"  skipped peer {name}: {why}\n")
    header = f"{'mesh':<24} {'faces':>9} {'facelsys s':>10}"
    for p in peer_names:
        header += f" {p + ' s':>13}"
    for p in peer_names:
        header += f" {p + '/fs':>13}"
    out.write("\n" + header + "\n" + "-" * len(header) + "\n")
    for res in results:
        tools = res["tools"]
        fs = tools["facelsys"]["median_s"]
        line = f"{res['case']:<24} {res['faces']:>9,} {_fmt(fs):>10}"
        for p in peer_names:
            line += f" {_fmt(tools[p]['median_s']) if p in tools else 'n/a':>13}"
        for p in peer_names:
            ratio = f"{tools[p]['median_s'] / fs:.2f}x" if p in tools else "n/a"
            line += f" {ratio:>13}"
        bad = [t for t, v in tools.items() if not v["valid"]]
        if bad:
            line += "  (said INVALID: " + ", ".join(bad) + ")"
        out.write(line + "\n")
    out.write(
        "ratio = peer time / facelsys time; > 1 means facelsys is faster. "
        "n/a: polygon input, the peers need triangles.\n"
    )

    out.write("\nCPU time per run (median; user + sys, minor page faults):\n")
    for res in results:
        parts = []
        for t, v in res["tools"].items():
            parts.append(
                f"{t} {v['user_s']:.3f}u+{v['sys_s']:.3f}s/{v['minor_faults']}pf"
                f" (wall {v['min_s']:.3f}..{v['max_s']:.3f})"
            )
        out.write(f"  {res['case']:<24} " + "; ".join(parts) + "\n")

    out.write("\nWhat each one checks:\n")
    for t in ["facelsys", *peer_names]:
        out.write(f"  {t:<11} {WHAT_IS_CHECKED[t]}\n")

    for res in results:
        ph = res["phases"]
        if not ph["steps"]:
            continue
        out.write(
            f"\nfacelsys phases, {res['case']} ({res['faces']:,} faces), median of "
            f"{repeat} fresh meshes run back to back; sum {ph['total_median_s']:.3f} s "
            f"without the * lines (cpu per pass {ph['user_s']:.3f} user + "
            f"{ph['sys_s']:.3f} sys, * lines included):\n"
        )
        for s in ph["steps"]:
            share = s["median_s"] / ph["total_median_s"] * 100
            mark = " *" if s["phase"] == REPEATED_IN_CHECKS else ""
            out.write(
                f"  {s['phase']:<14} {s['step']:<58} {s['median_s']:8.4f} s {share:5.1f}%{mark}\n"
            )
        totals = ", ".join(f"{k} {v:.3f}" for k, v in ph["phases"].items())
        out.write(f"  by phase: {totals}\n  * also spent again inside the checks line\n")
    out.flush()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="100k-face cases only")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per tool (median)")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--seed", type=int, default=1234, help="seed of the shuffled cases")
    parser.add_argument("--no-peers", action="store_true", help="time facelsys alone")
    parser.add_argument("--no-phases", action="store_true", help="skip the phase breakdown")
    parser.add_argument(
        "--keep-memory",
        action="store_true",
        help="keep freed memory mapped (glibc mallopt): time without page faults",
    )
    parser.add_argument(
        "--compiled",
        action="store_true",
        help="load numba's compiled passes first (outside the timers): the 1M cases then "
        "validate as in a run that warmed them up",
    )
    parser.add_argument(
        "--peer-path",
        action="append",
        default=[],
        metavar="DIR",
        help="extra directory to import peers from (e.g. a pip --target dir)",
    )
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    for path in args.peer_path:
        sys.path.append(path)
    memory = "returned to the kernel after each run (default)"
    if args.keep_memory:
        memory = (
            "kept mapped in the process (--keep-memory)"
            if keep_memory()
            else "--keep-memory unavailable (not glibc): returned to the kernel"
        )

    if args.compiled:
        from facelsys.core import validate_kernels  # lazy: numba, only when asked

        validate_kernels.load()
    runners, versions, missing = ({}, {}, {}) if args.no_peers else _load_peers()
    peer_names = list(runners)
    env = _environment(versions, missing)
    env["memory"] = memory
    env["path"] = (
        f"compiled passes from {topology.COMPILED_CORNERS:,} corners (--compiled)"
        if args.compiled
        else f"numpy and scipy below {topology.COLD_CORNERS:,} corners"
    )
    print(
        f"building meshes ({'quick: 100k only' if args.quick else '100k and 1M'}) ...", flush=True
    )
    cases = build_cases(args.quick, args.seed)

    results = []
    for case in cases:
        tools: dict[str, Callable[[Case], bool]] = {"facelsys": _run_facelsys}
        if case.triangles is not None:
            tools.update(runners)
        print(
            f"  {case.name}: {case.n_faces:,} faces, {len(case.vertices):,} vertices ...",
            flush=True,
        )
        timed = time_tools(case, tools, args.repeat)
        phases = None if args.no_phases else time_phases(case, args.repeat)
        results.append(
            {
                "case": case.name,
                "note": case.note,
                "faces": case.n_faces,
                "vertices": len(case.vertices),
                "corners": len(case.corner_vertex),
                "tools": timed,
                "ratios": {
                    p: timed[p]["median_s"] / timed["facelsys"]["median_s"]
                    for p in timed
                    if p != "facelsys"
                },
                "phases": phases,
            }
        )
    env["load_end"] = list(os.getloadavg())

    if args.no_phases:
        for res in results:
            res["phases"] = {"steps": [], "phases": {}, "total_median_s": None}
    print_report(results, env, peer_names, args.repeat)
    if args.json:
        payload = {
            "repeat": args.repeat,
            "environment": env,
            "checks": WHAT_IS_CHECKED,
            "results": results,
        }
        Path(args.json).write_text(json.dumps(payload, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
