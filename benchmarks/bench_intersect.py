"""Benchmark: self-intersection detection on 0.5M-1.8M triangles, beside pymeshlab and CGAL.

Run from the repository root:

    python benchmarks/bench_intersect.py --peer-path /tmp/bench-peers   # all cases
    python benchmarks/bench_intersect.py --quick                        # 0.5M case only
    python benchmarks/bench_intersect.py --compile                      # numba's first call

pymeshlab and libigl (GPL, not dependencies): `pip install --target /tmp/bench-peers pymeshlab
libigl`, then pass `--peer-path /tmp/bench-peers`; without them only facelsys is timed. CGAL
runs as libigl's `igl.copyleft.cgal.remesh_self_intersections(V, F, detect_only=True)` (exact
arithmetic; the pairs it returns are counted as flagged triangles).

`--compile` times, each in a fresh process with an empty numba cache (NUMBA_CACHE_DIR in a
temporary folder), the first search of a small mesh (numba compiles the kernels and writes
the cache), then the same in another fresh process (it loads them).

Cases (the meshes of ../shared/reference/validity-and-io.md, and a clean torus):
- `box-poke-0.5M`, `box-poke-1.8M`: a unit box whose inset top is extruded by -1.5 (its walls
  poke through the bottom), Catmull-Clark subdivided (flat) 7 / 8 times, triangulated: large
  coplanar regions, the hardest case for a triangle-pair test;
- `box-flat-0.5M`: the same extruded by exactly -1 (the cap lies flat on the bottom: contact
  without crossing);
- `torus-1M`: a 512 x 1024 quad torus, triangulated: clean, curved, no finding.

Timed calls, inputs made outside the timers: facelsys
`triangle_intersections(vertices, triangles, tol=1e-10 x diagonal)` (frames, hierarchy, pair
tests: everything); pymeshlab `compute_selection_by_self_intersections_per_face()` on a
MeshSet holding the same triangles; CGAL as above. Per case and tool: one warm-up, then the
median of `--repeat` runs in rotating order. Printed: seconds, the ratio peer / facelsys (> 1:
facelsys is faster), how many triangles each flags, and the load average after the case.
Nothing is asserted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

try:  # plain script before `pip install -e .`: put the repository root on the path
    import facelsys  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_common import Timing, keep_memory, timed

from facelsys.core import seeds
from facelsys.core.intersect import default_tolerance, triangle_intersections
from facelsys.core.triangulate import triangulate
from facelsys.ops import apply_operator
from facelsys.schemes.subdivide import catmull_clark


def box_dent(depth: float, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit box with its inset top extruded by `depth`, subdivided, as triangles."""
    mesh = seeds.cube()
    top = int(np.argmax(mesh.face_normals[:, 2]))
    inset = apply_operator(mesh, "inset", [top], scale=0.6)  # walls off the grid lines
    cap = np.flatnonzero(inset.role_mask(0, "top"))
    mesh = apply_operator(inset.mesh, "extrude", cap, height=depth).mesh
    for _ in range(levels):
        mesh = catmull_clark(mesh).mesh
    triangles, _ = triangulate(mesh)
    return np.ascontiguousarray(mesh.vertices), triangles


def torus() -> tuple[np.ndarray, np.ndarray]:
    mesh = seeds.torus(512, 1024)
    triangles, _ = triangulate(mesh)
    return np.ascontiguousarray(mesh.vertices), triangles


def cases(quick: bool) -> dict[str, Callable[[], tuple[np.ndarray, np.ndarray]]]:
    out = {"box-poke-0.5M": lambda: box_dent(-1.5, 7), "box-flat-0.5M": lambda: box_dent(-1.0, 7)}
    if not quick:
        out["torus-1M"] = torus
        out["box-poke-1.8M"] = lambda: box_dent(-1.5, 8)
    return out


def tools(vertices: np.ndarray, triangles: np.ndarray, peers: bool) -> dict[str, Callable]:
    """Each tool's timed call, returning the flagged triangles (bool per triangle)."""
    tol = default_tolerance(vertices)

    def facelsys_run() -> np.ndarray:
        flagged = np.zeros(len(triangles), dtype=bool)
        flagged[triangle_intersections(vertices, triangles, None, tol).reshape(-1)] = True
        return flagged

    out: dict[str, Callable] = {"facelsys": facelsys_run}
    if peers:
        try:
            import pymeshlab
        except ImportError as error:
            print(f"pymeshlab: not importable ({error}); see --peer-path")
            return out
        # Both kept referenced while the MeshSet lives: it reads the Mesh's buffers, and a
        # collected Mesh would leave it reading (and writing) freed memory.
        peer_mesh = pymeshlab.Mesh(vertices, triangles.astype(np.int32))
        meshset = pymeshlab.MeshSet()
        meshset.add_mesh(peer_mesh)

        def pymeshlab_run() -> np.ndarray:
            meshset.compute_selection_by_self_intersections_per_face()
            assert peer_mesh is not None
            return meshset.current_mesh().face_selection_array().copy()

        out["pymeshlab"] = pymeshlab_run
        try:
            from igl.copyleft import cgal
        except ImportError as error:
            print(f"cgal: not importable ({error}); see --peer-path")
            return out

        def cgal_run() -> np.ndarray:
            found = cgal.remesh_self_intersections(vertices, triangles, detect_only=True)[2]
            flagged = np.zeros(len(triangles), dtype=bool)
            flagged[np.asarray(found, dtype=np.int64).reshape(-1)] = True
            return flagged

        out["cgal"] = cgal_run
    return out


COMPILE = """
import time
start = time.perf_counter()
import numpy as np
from facelsys.core import seeds
from facelsys.core.intersect import self_intersections
mesh = seeds.torus(24, 12)
ready = time.perf_counter()
self_intersections(mesh)
print(f"{ready - start:.2f} {time.perf_counter() - ready:.2f}")
"""


def compile_times() -> None:
    """First search in a fresh process: with an empty numba cache, then with it written."""
    import os
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty cache (compiles, writes it)", "cache written (loads it)"):
            done = subprocess.run(
                [sys.executable, "-c", COMPILE], env=env, capture_output=True, text=True
            )
            imports, first = done.stdout.split()
            print(f"fresh process, {label}: imports {imports} s, first search {first} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the 0.5M cases only")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per tool (median)")
    parser.add_argument("--no-peers", action="store_true", help="time facelsys alone")
    parser.add_argument("--peer-path", action="append", default=[], metavar="DIR")
    parser.add_argument("--compile", action="store_true", help="numba's first-call times only")
    args = parser.parse_args(argv)
    if args.compile:
        compile_times()
        return 0
    for path in args.peer_path:
        sys.path.append(path)
    kept = keep_memory()
    print(f"freed memory kept in the process: {kept}; {args.repeat} runs per tool, median")
    header = f"{'case':<15} {'triangles':>10} {'tool':<10} {'median s':>9} {'user s':>7}"
    print(header + f" {'flagged':>9} {'ratio':>7}")
    for name, build in cases(args.quick).items():
        vertices, triangles = build()
        calls = tools(vertices, triangles, not args.no_peers)
        timings = {tool: Timing() for tool in calls}
        for tool, call in calls.items():  # warm-up
            timings[tool].result, sample = timed(call)
            timings[tool].warmup = sample.wall
        for r in range(args.repeat):
            names = list(calls)
            for tool in names[r % len(names) :] + names[: r % len(names)]:
                timings[tool].result, sample = timed(calls[tool])
                timings[tool].samples.append(sample)
        base = timings["facelsys"].median()
        for tool, timing in timings.items():
            ratio = "" if tool == "facelsys" else f"{timing.median() / base:7.2f}"
            print(
                f"{name:<15} {len(triangles):>10,} {tool:<10} {timing.median():9.2f} "
                f"{timing.median('user'):7.2f} {int(np.sum(timing.result)):>9,} {ratio:>7}"
            )
        for peer in ("pymeshlab", "cgal"):
            if peer in timings:
                a, b = timings["facelsys"].result, timings[peer].result
                print(
                    f"{'':<15} flagged by facelsys and {peer} {int(np.sum(a & b)):,}, only "
                    f"facelsys {int(np.sum(a & ~b)):,}, only {peer} {int(np.sum(~a & b)):,}"
                )
        print(f"{'':<15} load average {Path('/proc/loadavg').read_text().split()[0]} (1 min)")
        del vertices, triangles, calls, timings
    return 0


if __name__ == "__main__":
    sys.exit(main())
