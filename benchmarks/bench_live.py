"""What a live `watch` session costs per change, and the page payload's edge overlay.

1. A watch session on a 75k-face program (cube, 5 generations of extrude/inset, a `finally`
   corner cut): the first run, then slider moves of a param the `finally` step alone reads
   (generations 1-5 kept) and of one the rules read (all re-run). Each is `Session._run_once`:
   compile, budget prediction, run, validation, page payload; not the page's transfer or draw.
2. An unchanged re-run of examples/menger-generalized.flsys from kept results, against cold.
3. `polygon_edge_mask` on a 1.4M-face Loop-subdivided torus (mostly triangles) and on 1.1M
   quads, best of 3.

    python benchmarks/bench_live.py

Nothing here asserts a time.
"""

from __future__ import annotations

import io
import tempfile
import time
from pathlib import Path

from facelsys.core.seeds import make_seed
from facelsys.core.triangulate import triangulate
from facelsys.driver import prepare
from facelsys.driver.kept import Kept
from facelsys.schemes.specs import SCHEMES
from facelsys.viewer.payload import polygon_edge_mask
from facelsys.watch.session import Session

ROOT = Path(__file__).resolve().parent.parent
PROGRAM = """seed cube
generations 5
label A #ff0000
label B #00ff00
paint A
param r = 0.25 in 0.05 .. 0.45
param h = 0.3 in 0 .. 1
rule A -> extrude(height: h * size, scale: 0.6) { top: A, sides: B }
rule B -> inset(scale: 0.8) { top: A }
finally { corner_cutting(ratio: r) }
"""


def _timed(action) -> float:
    started = time.perf_counter()
    action()
    return time.perf_counter() - started


def sliders() -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "live.flsys"
        path.write_text(PROGRAM)
        session = Session(path, log=io.StringIO())
        print(f"watch, first run: {_timed(session._run_once):.3f} s")
        for name, values, reads in (("r", (0.3, 0.2, 0.35), "finally"), ("h", (0.4, 0.5), "rules")):
            for value in values:
                session.set_params({name: value})
                seconds = _timed(session._run_once)
                size = len(session.published.result or b"")
                print(
                    f"watch, slider {name}={value} (read by the {reads}): {seconds:.3f} s, "
                    f"{size:,} payload bytes, generations kept: {session.kept.reused}"
                )


def kept_rerun() -> None:
    path = ROOT / "examples" / "menger-generalized.flsys"
    kept = Kept()
    cold = _timed(lambda: kept.result(prepare(path)))
    warm = _timed(lambda: kept.result(prepare(path)))
    print(
        f"menger-generalized: cold {cold:.3f} s, unchanged re-run {warm:.3f} s "
        f"(generations kept: {kept.reused}, {kept.bytes / 1e6:.1f} MB kept)"
    )


def edge_masks() -> None:
    cases = {
        "Loop torus (mostly triangles)": SCHEMES["loop_style"]
        .kernel(make_seed("torus", 500, 560))
        .mesh,
        "quad torus": make_seed("torus", 1000, 1100),
    }
    for name, mesh in cases.items():
        triangles, tri_face = triangulate(mesh)
        times = []
        for _ in range(3):
            started = time.perf_counter()
            polygon_edge_mask(mesh, triangles, tri_face)
            times.append(time.perf_counter() - started)
        print(
            f"edge overlay, {name}: {mesh.n_faces:,} faces, {len(triangles):,} triangles: "
            f"{min(times):.3f} s (best of 3)"
        )


if __name__ == "__main__":
    sliders()
    kept_rerun()
    edge_masks()
