"""End to end: compile, paint, run a deterministic program to ~5M faces, validate.

Run: python benchmarks/bench_run.py [--ring 80] [--passes 2] [--default-memory] [--no-warm-up]
Prints per-generation times, the end-to-end output faces per second (goal: >= 4M/s including
validation) and the peak memory per output face (max RSS growth / final faces). Like the CLI,
it keeps freed memory in the process, in 4 KB pages, unless --default-memory (see
facelsys/base/memory.py for why, with the figures).

Pass 1 is what `facelsys run` does in a new process; pass 2 repeats it on the memory pass 1
left, so it is the compute alone. They differ by the first touch of fresh memory (pass 1's sys
time, mostly page faults) and by numba's start for the validator's compiled passes: loaded on a
background thread during the generations when a core is spare, as `facelsys run` does
(`validate.warm_up`; the line after predict says whether it started), else by the validator.

What `facelsys run FILE -o out.ply` does beyond this: Python's start and imports (before
pass 1's clock starts), the printability report (on by default up to AUTO_TRIANGLES, 40M; it
uses numba too, so a run pays numba's start once whichever comes first) and the write.
`--output out.ply` times the write too (`save_mesh`, after validation; not in "end to end").
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from facelsys.base.limits import DEFAULT_MAX_FACES
from facelsys.base.memory import run_memory_policy
from facelsys.core.validate import validate, warm_up
from facelsys.driver import compile_program
from facelsys.io import save_mesh
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict import budget_error, predict

PROGRAM = """
# Every face extrudes each generation: faces x5 per generation, labels by modulus.
seed torus({ring}, 100)
generations 4
label Body #c8c8c8
label SideA #2864ff
label SideB #28c864
paint Body
rule Body -> extrude(height: 0.2 * size, scale: 0.8) {{ top: Body, sides: [SideA, SideB] }}
rule SideA -> extrude(height: 0.1 * size) {{ top: SideA, sides: SideB }}
rule SideB -> inset(scale: 0.7) {{ top: Body, sides: SideA }}
"""


def max_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--ring", type=int, default=80, help="torus ring (80 -> ~5M faces)")
    parser.add_argument("--default-memory", action="store_true")
    parser.add_argument(
        "--passes",
        type=int,
        default=2,
        help="run N times in one process (default 2): pass 2 on reuses pass 1's memory, so "
        "it shows the compute alone, without the first touch of fresh memory",
    )
    parser.add_argument(
        "--output", type=Path, help="also write each pass's mesh here (PLY, OBJ, ...), timed"
    )
    parser.add_argument(
        "--no-warm-up",
        action="store_true",
        help="do not load the validator's compiled passes during the generations (as "
        "`facelsys run` does once it has predicted a big result): the validator then waits "
        "for numba's start",
    )
    parser.add_argument(
        "--max-faces",
        type=int,
        default=DEFAULT_MAX_FACES,
        help=f"the face budget, as `facelsys run --max-faces` (default {DEFAULT_MAX_FACES:,})",
    )
    args = parser.parse_args()
    if not args.default_memory:
        run_memory_policy()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.flsys"
        path.write_text(PROGRAM.format(ring=args.ring))
        baseline = max_rss_mb()
        results = []
        for run in range(1, args.passes + 1):
            if args.passes > 1:
                print(f"pass {run}" + (" (memory of pass 1 reused)" if run > 1 else ""))
            faces, total, sys_seconds = one_pass(
                path, args.output, args.max_faces, warm=not args.no_warm_up
            )
            results.append((total, sys_seconds))
            if run == 1:
                peak = max_rss_mb() - baseline
            print(
                f"end to end:   {total:.3f} s for {faces:,} faces = "
                f"{faces / total / 1e6:.2f}M output faces/s (goal >= 4M/s)"
            )
        print(
            f"peak memory:  {peak:,.0f} MB over the baseline = "
            f"{peak * 1e6 / faces:,.0f} bytes per output face"
        )
        if len(results) > 1:
            (first, first_sys), best = results[0], min(total for total, _ in results[1:])
            print(
                f"summary:      a new process {faces / first / 1e6:.2f}M faces/s "
                f"({first_sys:.1f} s of it sys: first touch of fresh memory); "
                f"memory reused {faces / best / 1e6:.2f}M faces/s (the compute alone)"
            )


def one_pass(
    path: Path,
    output: Path | None = None,
    max_faces: int = DEFAULT_MAX_FACES,
    warm: bool = True,
) -> tuple[int, float, float]:
    """Compile, run and validate once (then write to `output`, if given, timed apart);
    print the phases; return (faces, seconds, sys seconds) up to the validation. `warm`:
    load the validator's compiled passes while the generations run, as `facelsys run` does."""
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    program = compile_program(path).program
    interpreter = Interpreter(program)
    mesh = interpreter.start()
    t1 = time.perf_counter()
    print(f"compile + seed: {t1 - t0:.3f} s, {mesh.n_faces:,} seed faces")
    # As `facelsys run` does (driver.run.prepare): predict the face counts, check them against
    # the budget, and start loading the validator's compiled passes for a big result.
    prediction = predict(program, mesh, program.generations, max_faces=max_faces)
    refused = budget_error(prediction, max_faces)
    if refused:
        raise SystemExit(refused)
    started = warm_up(prediction.rows[-1].faces) if warm else None
    last = time.perf_counter()
    state = "started" if started else "not started (done before, or no core to spare)"
    print(f"predict + budget: {last - t1:.3f} s; validator warm-up {state if warm else 'off'}")
    for generation in range(1, program.generations + 1):
        mesh = interpreter.run(mesh, generation, first=generation)
        now = time.perf_counter()
        print(f"generation {generation}: {mesh.n_faces:>11,} faces  {now - last:.3f} s")
        last = now
    report = validate(mesh)
    t2 = time.perf_counter()
    print(f"validate:     {t2 - last:.3f} s ({'valid' if report.ok else 'INVALID'})")
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    print(
        f"cpu:          user {cpu.ru_utime - cpu0.ru_utime:.3f} s, "
        f"sys {cpu.ru_stime - cpu0.ru_stime:.3f} s (sys: mostly page faults), "
        f"{cpu.ru_minflt - cpu0.ru_minflt:,} minor faults"
    )
    if output is not None:
        t3 = time.perf_counter()
        save_mesh(mesh, output)
        t4 = time.perf_counter()
        print(f"write:        {t4 - t3:.3f} s ({output.suffix[1:]}); with it {t4 - t0:.3f} s")
    return mesh.n_faces, t2 - t0, cpu.ru_stime - cpu0.ru_stime


if __name__ == "__main__":
    main()
