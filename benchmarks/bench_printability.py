"""Benchmark: the printability report at full size, each run a fresh process, beside pymeshlab
and CGAL's self-intersection tests on the same triangles.

Run from the repository root:

    python benchmarks/bench_printability.py --peer-path /tmp/bench-peers       # all cases
    python benchmarks/bench_printability.py --cases slivers --repeat 1         # one case

Peers (GPL, not dependencies): `pip install --target /tmp/bench-peers pymeshlab libigl`, then
`--peer-path /tmp/bench-peers`; without them only facelsys is timed.

Cases, built once in this process and handed to the runs as .npz files:
- `run-5M`: the 5M-face result of `bench_run.py`'s program (10M triangles; the walls of
  neighbouring extrusions meet flat, so millions of faces touch);
- `bumpy-5M`: a bumpy torus (20,000 quads, radius rippled) smoothed by Catmull-Clark four
  times: 5.1M faces, 10.2M triangles, curved, no contact at all;
- `slivers`: a cube whose faces are extruded with `repeat: 64, segments: 64, height: 0.01`:
  degenerate slivers stacked 4,096 deep (the report once took 75 s).

Tools, each in a new process that loads the case and times only the call — for facelsys that
includes importing numba and loading the compiled kernels from its cache, 0.4-1.2 s (a fresh
install's first run also compiles them, see bench_intersect.py --compile): `facelsys` the
whole printability report (facelsys.core.printability.printability: self-intersections,
every touching pair, float32 safety, planarity: what --printability asks); `bounded` the
report `run` and `stats` make unasked (the search stops at about AUTO_PAIRS touching pairs
and says "at least"); `verdict` the same as --strict asks (the search stops at its first
pair); `pymeshlab` `compute_selection_by_self_intersections_per_face()`; `cgal`
libigl's `remesh_self_intersections(detect_only=True)`. Runs rotate through the tools
`--repeat` times; printed: the median wall seconds, seconds per million triangles, the peak
memory growth of the run's process, what it found, the ratio of each peer to facelsys (> 1:
facelsys is faster) and the load average when the case ran. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TOOLS = ("facelsys", "bounded", "verdict", "pymeshlab", "cgal")


def build(case: str):
    """The case's mesh (a PolyMesh)."""
    sys.path.insert(0, str(ROOT))
    from facelsys.core import seeds
    from facelsys.ops import apply_operator
    from facelsys.schemes.subdivide import catmull_clark

    if case == "run-5M":
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from bench_run import PROGRAM

        from facelsys.driver.api import generate

        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "bench.flsys"
            path.write_text(PROGRAM.format(ring=80))
            return generate(path, max_faces=None, validate=False)
    if case == "bumpy-5M":
        mesh = seeds.torus(250, 80)
        v = mesh.vertices
        angle, height = np.arctan2(v[:, 1], v[:, 0]), v[:, 2]
        bump = 1.0 + 0.03 * np.sin(9 * angle) * np.cos(40 * height)
        mesh = mesh.replace(vertices=v * np.stack([bump, bump, np.ones_like(bump)], axis=1))
        for _ in range(4):
            mesh = catmull_clark(mesh).mesh
        return mesh
    if case == "slivers":
        return apply_operator(
            seeds.cube(), "extrude", None, height=0.01, segments=64, repeat=64
        ).mesh
    raise ValueError(f"unknown case {case!r}")


def worker(tool: str, path: str, peers: list[str]) -> dict:
    """One timed run in this (fresh) process."""
    import resource

    sys.path.insert(0, str(ROOT))
    sys.path.extend(peers)
    data = np.load(path)
    vertices, offsets, corners = data["vertices"], data["offsets"], data["corners"]
    from facelsys.core.mesh import PolyMesh
    from facelsys.core.triangulate import triangulate

    mesh = PolyMesh(vertices, offsets, corners)
    triangles, tri_face = triangulate(mesh)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    if tool in ("facelsys", "bounded", "verdict"):
        from facelsys.core.printability import printability
        from facelsys.printable import AUTO_PAIRS

        most = AUTO_PAIRS if tool == "bounded" else None
        report = printability(mesh, verdict=tool == "verdict", most=most)
        wall = time.perf_counter() - start
        found = {f.check: len(f.faces) for f in report.findings}
        hits = [f for f in report.findings if f.check == "self_intersection"]
        flagged = len(hits[0].faces) if hits else 0
        extra = {"findings": found, "regions": hits[0].region_count if hits else 0}
    elif tool == "pymeshlab":
        import pymeshlab

        peer = pymeshlab.Mesh(vertices, triangles.astype(np.int32))
        meshset = pymeshlab.MeshSet()
        meshset.add_mesh(peer)
        meshset.compute_selection_by_self_intersections_per_face()
        selected = meshset.current_mesh().face_selection_array()
        wall = time.perf_counter() - start
        flagged = len(np.unique(tri_face[selected]))
        extra = {}
    else:
        from igl.copyleft import cgal

        found = cgal.remesh_self_intersections(vertices, triangles, detect_only=True)[2]
        wall = time.perf_counter() - start
        pairs = np.asarray(found, dtype=np.int64).reshape(-1, 2)
        flagged = len(np.unique(tri_face[pairs])) if len(pairs) else 0
        extra = {}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"wall": wall, "peak_mb": (peak - before) / 1024, "faces": flagged, **extra}


def available(tool: str, peers: list[str]) -> bool:
    if tool in ("facelsys", "bounded", "verdict"):
        return True
    module = "pymeshlab" if tool == "pymeshlab" else "igl.copyleft.cgal"
    code = f"import sys; sys.path.extend({peers!r}); import {module}"
    return subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", default=["run-5M", "bumpy-5M", "slivers"])
    parser.add_argument("--tools", nargs="+", default=list(TOOLS), choices=TOOLS)
    parser.add_argument("--repeat", type=int, default=3, help="runs per tool (median)")
    parser.add_argument("--peer-path", action="append", default=[], metavar="DIR")
    parser.add_argument("--worker", nargs=2, metavar=("TOOL", "NPZ"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(*args.worker, args.peer_path)))
        return 0
    tools = [t for t in args.tools if available(t, args.peer_path)]
    skipped = sorted(set(args.tools) - set(tools))
    print(
        f"tools: {', '.join(tools)}"
        + (f" (not importable: {', '.join(skipped)})" if skipped else "")
    )
    print(
        f"{'case':<9} {'triangles':>11} {'tool':<9} {'median s':>9} {'s/M tri':>7} "
        f"{'peak MB':>8} {'faces':>10} {'ratio':>6}  found"
    )
    with tempfile.TemporaryDirectory() as folder:
        for case in args.cases:
            mesh = build(case)
            path = os.path.join(folder, f"{case}.npz")
            np.savez(
                path, vertices=mesh.vertices, offsets=mesh.face_offsets, corners=mesh.corner_vertex
            )
            n_tri = int(np.maximum(mesh.face_degree - 2, 0).sum())
            del mesh
            runs: dict[str, list[dict]] = {t: [] for t in tools}
            load = Path("/proc/loadavg").read_text().split()[0]
            for r in range(args.repeat):
                for tool in tools[r % len(tools) :] + tools[: r % len(tools)]:
                    command = [sys.executable, __file__, "--worker", tool, path]
                    command += [f"--peer-path={p}" for p in args.peer_path]
                    done = subprocess.run(command, capture_output=True, text=True)
                    if done.returncode:
                        print(f"{case} {tool}: failed: {done.stderr.strip().splitlines()[-1:]}")
                        continue
                    runs[tool].append(json.loads(done.stdout.strip().splitlines()[-1]))
            base = (
                statistics.median(x["wall"] for x in runs["facelsys"])
                if runs.get("facelsys")
                else None
            )
            for tool, results in runs.items():
                if not results:
                    continue
                wall = statistics.median(x["wall"] for x in results)
                peak = max(x["peak_mb"] for x in results)
                ratio = f"{wall / base:6.2f}" if base and tool != "facelsys" else ""
                found = results[-1].get("findings", "")
                regions = (
                    f" in {results[-1]['regions']:,} regions" if results[-1].get("regions") else ""
                )
                print(
                    f"{case:<9} {n_tri:>11,} {tool:<9} {wall:9.2f} {wall / n_tri * 1e6:7.2f} "
                    f"{peak:8,.0f} {results[-1]['faces']:>10,} {ratio:>6}  {found}{regions}"
                )
            print(f"{'':<9} load average {load} (1 min) when the case started")
    return 0


if __name__ == "__main__":
    sys.exit(main())
