"""What the random vertex displacement step costs on millions of vertices, best of 3 each,
beside the Loop-style remeshing that comes before it in the terrain:

1. On a 2M-vertex quad torus (its faces' lineages all distinct): the parts (vertex
   identities, the faces' own order the per-vertex sums run in, the normals, the draws) and the
   whole step (`vertex_step`: also the amount read at every vertex, `0.1 * size`, and the
   new mesh), against `loop_style` on the same torus.
2. After `meta` and `dual_checkerboard` (schemes whose faces at old edges and vertices share
   their parent's lineage): how many vertices share their first identity, and the
   identities' time with the refinement by their neighbours that tells them apart, against
   a mesh that needs none (`bevel`).
3. examples/terrain.flsys at 8 generations (1M faces) against the same run without its
   displace step (Loop-style remeshing alone).

    python benchmarks/bench_displace.py

Nothing here asserts a time.
"""

from __future__ import annotations

import re
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import facelsys
from facelsys.base.hashing import splitmix64
from facelsys.core import seeds
from facelsys.lang import ir
from facelsys.runtime.vertex_step import vertex_step
from facelsys.schemes import SCHEMES
from facelsys.schemes.displace import VertexView, _shared, displaced, step_key

ROOT = Path(__file__).resolve().parent.parent
STEP = ir.Scheme(
    "displace",
    (("amount", ir.Binary("*", ir.Const(0.1), ir.Query("size"))),),
    (),
    1,
    "bench",
)


def best(work: Callable[[], object], times: int = 3) -> float:
    found = []
    for _ in range(times):
        started = time.perf_counter()
        work()
        found.append(time.perf_counter() - started)
    return min(found)


def parts(mesh) -> None:
    print(f"quad torus: {mesh.n_vertices:,} vertices, {mesh.n_faces:,} faces")
    mesh.topology.corner_head  # noqa: B018 (what the schemes before it have built already)
    mesh.topology.face_neighbours  # noqa: B018
    loop = best(lambda: SCHEMES["loop_style"].kernel(mesh))
    identity = best(lambda: VertexView(mesh).identity)
    view = VertexView(mesh)
    view.identity  # noqa: B018
    order = best(lambda: VertexView(mesh)._corners)
    normals = best(lambda: VertexView(mesh).face_normals)
    key = step_key(1, 1, 0)
    draws = best(lambda: displaced(view, key, 0.01, 1.0))
    whole = best(lambda: vertex_step(mesh, SCHEMES["displace"], STEP, 1, 1))
    print(f"  loop_style on it          {loop:6.3f} s")
    print(f"  vertex identities         {identity:6.3f} s")
    print(f"  the faces' own order      {order:6.3f} s (with the identities)")
    print(f"  normals (with the above)  {normals:6.3f} s")
    print(f"  free draws and offsets    {draws:6.3f} s")
    print(
        f"  displace(amount: 0.1 * size), whole step: {whole:6.3f} s "
        f"({whole / loop:.2f} x loop_style)"
    )


def refinement(mesh) -> None:
    for name in ("meta", "dual_checkerboard", "bevel"):
        out = SCHEMES[name].kernel(mesh).mesh
        out.topology.corner_head  # noqa: B018 (what the schemes before it have built already)
        view = VertexView(out)
        first = np.zeros(out.n_vertices, dtype=np.uint64)
        np.add.at(first, out.corner_vertex, view.corner_identity)
        shared = int(np.count_nonzero(_shared(splitmix64(first))))
        took = best(lambda out=out: VertexView(out).identity)
        unique = len(np.unique(view.identity))
        print(
            f"after {name}: {out.n_vertices:,} vertices, {shared:,} share their first "
            f"identity; identities {took:.3f} s, {unique:,} distinct"
        )


def terrain() -> None:
    text = (ROOT / "examples" / "terrain.flsys").read_text()
    plain = re.sub(r"\n  displace\(.*?\)\)\)\n", "\n", text, flags=re.S)
    assert "displace" not in plain.split("each {")[1]
    runs = {}
    with tempfile.TemporaryDirectory() as scratch:
        without = Path(scratch) / "plain.flsys"
        without.write_text(plain)
        for name, path in (("with", ROOT / "examples" / "terrain.flsys"), ("without", without)):
            runs[name] = best(
                lambda path=path: facelsys.generate(path, 8, max_faces=None, validate=False), 2
            )
        faces = facelsys.generate(without, 8, max_faces=None, validate=False).n_faces
    print(
        f"terrain, 8 generations ({faces:,} faces): {runs['with']:.2f} s with its displace "
        f"steps, {runs['without']:.2f} s without"
    )


def main() -> None:
    torus = seeds.torus(2000, 1000)
    parts(torus)
    refinement(seeds.torus(500, 250))
    terrain()


if __name__ == "__main__":
    main()
