"""How long the `facelsys` command takes to start, against bare Python in the same run.

Each case is a new process: `python -c pass`, `facelsys --help`, `facelsys check` and
`facelsys run` of examples/spiky-cube.flsys (3 generations, 384 faces: the work itself is a few
tens of milliseconds, so what is timed is start-up). The cases run interleaved, in a rotating
order, `--runs` times each, so background load falls on all alike; the table gives the median
and the fastest wall time and the median over bare Python, and the same for CPU time (user +
system), which other processes on the machine disturb less. Then, per command, which of the heavy
libraries it imported (what start-up is made of).

    python benchmarks/bench_startup.py            # 9 runs of each
    python benchmarks/bench_startup.py --runs 15

Runs from a checkout without installing: the repository root goes first on PYTHONPATH. The
bytecode of facelsys is cached in a temporary folder (PYTHONPYCACHEPREFIX; the warm-up run
writes it), as an installed package has it, even where PYTHONDONTWRITEBYTECODE is set: without
it every start compiles some 100 modules from source (about 0.3 s here; `--no-bytecode-cache`
measures that). Nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "spiky-cube.flsys"
HEAVY = ("numpy", "scipy", "lark", "trimesh", "hypothesis", "pyvista")
# The goals: within this much of bare Python (seconds).
GOALS = {"--help": 0.2, "check": 0.2, "run": 0.5}


def _facelsys() -> list[str]:
    """The console script beside this interpreter, else `python -m facelsys`."""
    script = shutil.which("facelsys", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "facelsys"]


def _cases(output: Path) -> dict[str, list[str] | None]:
    """name -> the facelsys arguments (None: bare Python)."""
    return {
        "python -c pass": None,
        "--help": ["--help"],
        "check": ["check", str(EXAMPLE)],
        "run": ["run", str(EXAMPLE), "-o", str(output)],
    }


def _environment(cache: Path | None) -> dict[str, str]:
    """This checkout first on the path; bytecode cached under `cache` (None: none at all, every
    module compiled from source at every start, as PYTHONDONTWRITEBYTECODE=1 without .pyc
    files has it)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    path = os.environ.get("PYTHONPATH")
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + path if path else "")
    if cache is None:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env.pop("PYTHONPYCACHEPREFIX", None)
    else:
        env["PYTHONPYCACHEPREFIX"] = str(cache)
    return env


def _time(words: list[str] | None, env: dict[str, str]) -> tuple[float, float]:
    """Wall seconds and CPU seconds (user + system) of one run of the case."""
    argv = [sys.executable, "-c", "pass"] if words is None else [*_facelsys(), *words]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(argv, env=env, capture_output=True, check=False)
    seconds = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)}: exit {done.returncode}\n{done.stderr.decode()}")
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return seconds, cpu


def _imported(words: list[str] | None, env: dict[str, str]) -> list[str]:
    """The heavy libraries a case imports (its entry point run under a probe)."""
    probe = (
        "import atexit, sys\n"
        "atexit.register(lambda: sys.__stderr__.write('\\nloaded ' + ' '.join("
        f"m for m in {HEAVY!r} if m in sys.modules) + '\\n'))\n"
    )
    if words is not None:
        probe += "from facelsys.launch import main\nmain()\n"
    argv = [sys.executable, "-c", probe, *(words or [])]
    done = subprocess.run(argv, env=env, capture_output=True, text=True, check=False)
    line = done.stderr.rstrip().rsplit("\n", 1)[-1]
    return line.removeprefix("loaded").split() if line.startswith("loaded") else ["?"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=9, help="runs of each case (default 9)")
    parser.add_argument(
        "--no-bytecode-cache",
        action="store_true",
        help="compile facelsys from source at every start (PYTHONDONTWRITEBYTECODE=1, no .pyc)",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        cache = None if args.no_bytecode_cache else Path(scratch) / "pycache"
        env = _environment(cache)
        cases = _cases(Path(scratch) / "x.ply")
        names = list(cases)
        times: dict[str, list[float]] = {name: [] for name in names}
        cpus: dict[str, list[float]] = {name: [] for name in names}
        for name in names:  # one warm-up each (file caches, bytecode, the grammar cache)
            _time(cases[name], env)
        for k in range(args.runs):
            for name in names[k % len(names) :] + names[: k % len(names)]:
                wall, cpu = _time(cases[name], env)
                times[name].append(wall)
                cpus[name].append(cpu)
        loaded = {name: _imported(cases[name], env) for name in names}
    bare = statistics.median(times["python -c pass"])
    bare_cpu = statistics.median(cpus["python -c pass"])
    cached = "compiled from source each start" if args.no_bytecode_cache else "bytecode cached"
    print(f"{args.runs} runs each, interleaved, {cached}; {' '.join(_facelsys())}")
    print(
        f"{'case':<16} {'median':>7} {'fastest':>8} {'over bare':>10} {'goal':>5} "
        f"{'cpu':>6} {'over bare':>10}  imports"
    )
    for name in names:
        median, cpu = statistics.median(times[name]), statistics.median(cpus[name])
        goal = GOALS.get(name)
        over = "" if name == "python -c pass" else f"{median - bare:+.3f}"
        over_cpu = "" if name == "python -c pass" else f"{cpu - bare_cpu:+.3f}"
        goal_text = f"{goal:.1f}" if goal else ""
        heavy = ", ".join(loaded[name]) or "none of " + "/".join(HEAVY)
        print(
            f"{name:<16} {median:7.3f} {min(times[name]):8.3f} {over:>10} {goal_text:>5} "
            f"{cpu:6.3f} {over_cpu:>10}  {heavy}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
