"""Writers at full size, against trimesh's in the same run; then reading and triangulating.

    python benchmarks/bench_io.py [--sizes 100k,5M] [--repeat 3] [--no-trimesh]

Writers: the result of `bench_run.py`'s program (4 generations of extrusions and insets on
torus(ring, 100): ring 80 makes 5M quads with 3 labels; 100k is ring 8 at 3 generations),
saved by `facelsys.io.save_mesh` in every format, each run on a fresh copy of the mesh (empty
caches, as a one-off export). trimesh exports the same surface as its own triangle mesh (the
facelsys triangulation, `process=False`), which is what it can hold: the ratio is facelsys's
time over trimesh's in the same run, contenders alternating, medians of `--repeat` runs after
one warm-up each (the first call pays numba's import and cache load, about 0.5 s; printed
apart). trimesh's OBJ and 3MF keep fewer digits than facelsys's round-trip ones, and its
OBJ and PLY carry no labels.

Then, at 1M faces of a quad torus: loading (with and without validation) and triangulating a
million mixed polygons, a quarter of them concave.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

try:  # plain script before `pip install -e .`: put the repository root on the path
    import facelsys  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_run import PROGRAM

from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.driver.api import generate
from facelsys.io import load_mesh, save_mesh

FORMATS = ("ply", "stl", "glb", "obj", "off", "3mf")
SIZES = {"100k": (8, 3), "1M": (16, 4), "5M": (80, 4)}  # name -> (ring, generations)


def program_result(folder: Path, ring: int, generations: int) -> PolyMesh:
    path = folder / "bench.flsys"
    path.write_text(PROGRAM.format(ring=ring))
    return generate(path, generations=generations, validate=False)


def load() -> str:
    return open("/proc/loadavg").read().split()[0]


def timed(step: Callable[[], object]) -> float:
    start = time.perf_counter()
    step()
    return time.perf_counter() - start


def writers(mesh: PolyMesh, folder: Path, repeat: int, peers: bool) -> None:
    """Per format: facelsys's first call, median, file size; trimesh's median; the ratio."""
    import trimesh  # the peer

    tris, _ = triangulate(mesh)
    peer = trimesh.Trimesh(mesh.vertices, tris, process=False)
    print(f"{mesh.n_faces:,} faces ({len(tris):,} triangles), {mesh.n_vertices:,} vertices")
    print(
        f"{'format':<6} {'first':>7} {'facelsys':>9} {'size':>9} {'trimesh':>9} {'ratio':>6}  load"
    )
    for fmt in FORMATS:
        ours, theirs = folder / f"ours.{fmt}", folder / f"theirs.{fmt}"
        mine = lambda ours=ours: save_mesh(mesh.replace(), ours)  # noqa: E731
        other = lambda theirs=theirs: peer.export(theirs)  # noqa: E731
        first = timed(mine)
        if peers:
            timed(other)
        ours_times, peer_times = [], []
        for k in range(repeat):  # alternate which goes first
            order = [(mine, ours_times), (other, peer_times)] if peers else [(mine, ours_times)]
            for step, times in order if k % 2 == 0 else order[::-1]:
                times.append(timed(step))
        mine_s = statistics.median(ours_times)
        size = f"{ours.stat().st_size / 1e6:.0f} MB"
        if peers:
            peer_s = statistics.median(peer_times)
            columns = f"{peer_s:8.2f}s {mine_s / peer_s:6.2f}"
        else:
            columns = f"{'':>9} {'':>6}"
        print(f"{fmt:<6} {first:6.2f}s {mine_s:8.2f}s {size:>9} {columns}  {load()}", flush=True)


def torus_grid(ring: int, sides: int, labels: int = 4) -> PolyMesh:
    """A closed torus of ring x sides quads, labels in diagonal bands."""
    i, j = np.meshgrid(np.arange(ring), np.arange(sides), indexing="ij")
    a, b = 2 * np.pi * i / ring, 2 * np.pi * j / sides
    r = 2.0 + np.cos(b)
    v = np.stack([r * np.cos(a), r * np.sin(a), np.sin(b)], axis=-1).reshape(-1, 3)
    i1, j1 = (i + 1) % ring, (j + 1) % sides
    quads = np.stack([i * sides + j, i1 * sides + j, i1 * sides + j1, i * sides + j1], axis=-1)
    table = LabelTable.from_names([f"band{k}" for k in range(labels)])
    return PolyMesh.from_faces(v, quads.reshape(-1, 4), ((i + j) % labels).reshape(-1), table)


def mixed_polygons(count: int) -> PolyMesh:
    """`count` separate polygons in tilted planes: 3/4 convex quads, 1/4 concave L hexagons."""
    quad = np.array([[0, 0], [1, 0], [1.2, 1], [0, 0.8]])
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
    blocks = count // 4
    xy = np.tile(np.concatenate([quad, quad, quad, ell]), (blocks, 1))
    degree = np.tile([4, 4, 4, 6], blocks)
    polygon = np.repeat(np.arange(len(degree)), degree)
    shift, tilt = polygon * 3.0, (polygon % 7) * 0.1
    vertices = np.stack([xy[:, 0] + shift, xy[:, 1] * np.cos(tilt), xy[:, 1] * np.sin(tilt)], 1)
    offsets = np.zeros(len(degree) + 1, dtype=np.int64)
    np.cumsum(degree, out=offsets[1:])
    return PolyMesh(vertices, offsets, np.arange(len(vertices)))


def best(label: str, step: Callable[[], object], repeat: int) -> None:
    print(f"{label:<34} {min(timed(step) for _ in range(repeat)):6.2f} s  load {load()}")


def readers(folder: Path, repeat: int) -> None:
    mesh = torus_grid(1000, 500)
    print(f"torus: {mesh.n_faces:,} quads")
    best("triangulate (all convex)", lambda: triangulate(mesh.replace()), repeat)
    for fmt in ("obj", "ply", "off"):
        save_mesh(mesh, folder / f"torus.{fmt}")
        best(
            f"load {fmt} (no validation)",
            lambda f=fmt: load_mesh(folder / f"torus.{f}", False),
            repeat,
        )
    best("load ply (validated)", lambda: load_mesh(folder / "torus.ply"), repeat)
    polygons = mixed_polygons(1_000_000)
    print(f"mixed: {polygons.n_faces:,} polygons, a quarter concave")
    best("triangulate mixed", lambda: triangulate(polygons.replace()), repeat)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100k,5M", help=f"of {', '.join(SIZES)}")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per step")
    parser.add_argument("--no-trimesh", action="store_true", help="facelsys's writers only")
    parser.add_argument("--no-readers", action="store_true", help="skip the 1M-face reading")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        for name in args.sizes.split(","):
            ring, generations = SIZES[name]
            print(
                f"\n== writers, {name}: bench_run's program, ring {ring}, {generations} generations"
            )
            mesh = program_result(folder, ring, generations)
            writers(mesh, folder, args.repeat, not args.no_trimesh)
        if not args.no_readers:
            print("\n== readers and triangulation, 1M faces")
            readers(folder, args.repeat)


if __name__ == "__main__":
    main()
