"""What repainting by face path costs (issue 17, deliver 5), best of 3 each:

1. Keeping each face's path hash in a run: the run with the hashing against the same run with
   the hash gathered from the parent only (what any face attribute costs), on three programs.
2. `face_paths` of 100,000 faces of a 1.1M-face generation (a traced re-run and the walk back).
3. A 20,000-face selection written by `with_painted_paths`: the file's size and the compile.
4. Applying that paint line at its generation (a sorted search over the 1.1M faces' hashes).

    python benchmarks/bench_paint_paths.py

Nothing here asserts a time.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from facelsys.driver import prepare
from facelsys.driver.kept import Kept
from facelsys.runtime import interpreter
from facelsys.runtime.path_identity import apply_paints
from facelsys.runtime.paths import face_paths
from facelsys.viewer.paint_lines import with_painted_paths

ROOT = Path(__file__).resolve().parent.parent
BIG = """seed cube
generations 7
label A #ff0000
label B #00ff00
label Picked #0000ff
paint A
rule A -> extrude(height: 0.3 * size, scale: 0.6) { top: A, sides: B }
rule B -> inset(scale: 0.8) { top: A }
"""


def best(work: Callable[[], object], times: int = 3) -> float:
    found = []
    for _ in range(times):
        started = time.perf_counter()
        work()
        found.append(time.perf_counter() - started)
    return min(found)


def _gathered(before, result, trace):  # the parent's hash, no segment: a plain attribute
    return before[result.parent]


def hashing(path: Path) -> None:
    with_hash = best(lambda: prepare(path).built())
    kept = interpreter.rewrite_paths, interpreter.scheme_paths
    interpreter.rewrite_paths = interpreter.scheme_paths = _gathered
    try:
        without = best(lambda: prepare(path).built())
    finally:
        interpreter.rewrite_paths, interpreter.scheme_paths = kept
    faces = prepare(path).built().n_faces
    print(
        f"  {path.name:28} {faces:>9,} faces: {with_hash:.3f} s with path hashes, "
        f"{without:.3f} s without ({100 * (with_hash / without - 1):+.1f}%)"
    )


def main() -> None:
    with tempfile.TemporaryDirectory() as scratch:
        big = Path(scratch) / "big.flsys"
        big.write_text(BIG)
        print("1. path hashes kept in a run")
        for path in (
            ROOT / "examples/nautilus.flsys",
            ROOT / "examples/menger-generalized.flsys",
            big,
        ):
            hashing(path)
        run = prepare(big, max_faces=None)
        kept = Kept()
        kept.result(run)
        mesh = kept.mesh(7)
        faces = np.random.default_rng(0).choice(mesh.n_faces, 100_000, replace=False)
        seconds = best(lambda: face_paths(run, kept, 7, faces))
        print(
            f"2. face_paths of 100,000 of {mesh.n_faces:,} faces at generation 7: {seconds:.2f} s "
            f"(a cold run of 7 generations: {best(lambda: prepare(big).built()):.2f} s)"
        )
        chosen = face_paths(run, kept, 7, faces[:20_000])
        text = with_painted_paths(BIG, 7, chosen, "Picked", "cube")
        seconds = best(lambda: with_painted_paths(BIG, 7, chosen, "Picked", "cube"))
        big.write_text(text)
        compiled = best(lambda: prepare(big, max_faces=None))
        print(
            f"3. 20,000 faces written: {len(text.encode()) - len(BIG):,} bytes, "
            f"{text.count(chr(10)) - BIG.count(chr(10))} lines, {seconds:.3f} s; compile, "
            f"paint the seed and predict: {compiled:.2f} s"
        )
        program = prepare(big, max_faces=None).program
        raw = kept.generations[-1][1].made
        seconds = best(lambda: apply_paints(program, raw, 7, 0, 7))
        print(f"4. the paint line applied to {raw.n_faces:,} faces: {seconds:.3f} s")


if __name__ == "__main__":
    main()
