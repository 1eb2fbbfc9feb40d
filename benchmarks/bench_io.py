"""Time mesh export and import at about a million triangles, and triangulation of a million
mixed polygons (a quarter of them concave).

    python benchmarks/bench_io.py [--ring 1000 --sides 500]

Prints one line per step, in seconds.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TypeVar

import numpy as np

try:  # plain script before `pip install -e .`: put the repository root on the path
    import facelsys  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.io import load_mesh, save_mesh

T = TypeVar("T")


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


def timed(
    label: str, step: Callable[[], T], repeat: int, note: Callable[[], str] | None = None
) -> T:
    """Run `step` `repeat` times and print the best wall time (the machine is shared, so the
    minimum is the least noisy figure), then `note()`."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        result = step()
        best = min(best, time.perf_counter() - start)
    print(f"{label:<34} {best:6.2f} s  {note() if note else ''}")
    return result


def megabytes(path: Path) -> str:
    return f"{path.stat().st_size / 1e6:.1f} MB"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ring", type=int, default=1000)
    parser.add_argument("--sides", type=int, default=500)
    parser.add_argument("--polygons", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3, help="runs per step; the best is shown")
    args = parser.parse_args()
    n = args.repeat

    mesh = torus_grid(args.ring, args.sides)
    print(f"torus: {mesh.n_faces} quads = {2 * mesh.n_faces} triangles, {mesh.n_vertices} vertices")
    # Every run gets a fresh mesh (same arrays, empty caches), as a one-off export would.
    timed("triangulate (all convex)", lambda: triangulate(mesh.replace()), n)
    with tempfile.TemporaryDirectory() as folder:
        for fmt in ("obj", "ply", "off", "stl", "glb", "3mf"):
            path = Path(folder) / f"torus.{fmt}"
            save = lambda p=path: save_mesh(mesh.replace(), p)  # noqa: E731
            timed(f"save {fmt}", save, n, partial(megabytes, path))
        for fmt in ("obj", "ply", "off"):
            path = Path(folder) / f"torus.{fmt}"
            timed(f"load {fmt} (no validation)", partial(load_mesh, path, validate=False), n)
        timed("load ply (validated)", partial(load_mesh, Path(folder) / "torus.ply"), n)

    polygons = mixed_polygons(args.polygons)
    print(f"mixed: {polygons.n_faces} polygons, a quarter concave")
    tris, _ = timed("triangulate mixed", lambda: triangulate(polygons.replace()), n)
    print(f"{len(tris)} triangles")


if __name__ == "__main__":
    main()
