"""Throughput of `facelsys sweep`: cases/s and output faces/s on 1 and 2 local workers, on the
process pool and on a Dask LocalCluster (processes, one thread each), in the same run.

Each measurement is the whole command in a new process (`python -m facelsys sweep ...`, its
own output folder, meshes written as PLY, no thumbnails), so the pool's start-up is in it; a
cluster is started before its command and is not (a cluster outlives its sweeps). The
contenders run interleaved in a rotating order, `--runs` times each; the table gives the
median wall time, cases/s and faces/s, and the ratios that matter: 2 workers over 1 on each
engine, and the cluster over the pool. The load average is printed before and after: on a
shared machine other processes take cores from the 2-worker runs first.

    python benchmarks/bench_sweep.py                       # 16 cases of spiky-cube, 3 runs
    python benchmarks/bench_sweep.py --cases 48 --gens 4 --runs 5

Nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "spiky-cube.flsys"


def _load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def sweep_once(folder: Path, cases: int, gens: int, engine: list[str]) -> tuple[float, int, float]:
    """One sweep in a new process: its wall time, the faces it wrote and the seconds its
    cases took in their workers (over the wall time: how many workers were busy)."""
    import pyarrow.parquet as pq

    words = [sys.executable, "-m", "facelsys", "sweep", str(EXAMPLE), "-o", str(folder)]
    words += ["-D", f"h=0.1..2:{cases}", "--gens", str(gens), "--no-pictures", "-q", *engine]
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    started = time.perf_counter()
    subprocess.run(words, check=True, env=env)
    wall = time.perf_counter() - started
    rows = pq.read_table(folder / "results.parquet").to_pylist()
    assert len(rows) == cases and all(r["status"] == "ok" for r in rows), rows[:1]
    return wall, sum(r["faces"] for r in rows), sum(r["seconds"] for r in rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=16)
    parser.add_argument("--gens", type=int, default=5)  # ~7,000 faces a case: work, not start-up
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    from distributed import LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)  # the clusters' closing chatter

    print(f"load before: {_load()}; {args.cases} cases of {EXAMPLE.name}, {args.gens} generations")
    clusters = {
        n: LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        for n in (1, 2)
    }
    contenders = {
        "pool, 1 worker": ["-j", "1"],
        "pool, 2 workers": ["-j", "2"],
        "dask, 1 worker": ["--scheduler", clusters[1].scheduler_address],
        "dask, 2 workers": ["--scheduler", clusters[2].scheduler_address],
    }
    walls: dict[str, list[float]] = {name: [] for name in contenders}
    busy: dict[str, list[float]] = {name: [] for name in contenders}
    faces = 0
    try:
        with tempfile.TemporaryDirectory(prefix="bench-sweep-") as scratch:
            names = list(contenders)
            for k, engine in enumerate(contenders.values()):  # warm-up: bytecode, imports
                sweep_once(Path(scratch) / f"warm-{k}", args.cases, args.gens, engine)
            for run in range(args.runs):
                for name in names[run % len(names) :] + names[: run % len(names)]:
                    folder = Path(scratch) / f"run{run}-{names.index(name)}"
                    wall, faces, work = sweep_once(folder, args.cases, args.gens, contenders[name])
                    walls[name].append(wall)
                    busy[name].append(work / wall)
    finally:
        for cluster in clusters.values():
            cluster.close()
    median = {name: statistics.median(values) for name, values in walls.items()}
    print(f"{'engine':<18} {'median s':>9} {'cases/s':>9} {'faces/s':>10} {'busy':>5}   runs")
    for name, wall in median.items():
        runs = ", ".join(f"{w:.2f}" for w in walls[name])
        working = statistics.median(busy[name])
        print(
            f"{name:<18} {wall:9.2f} {args.cases / wall:9.1f} {faces / wall:10,.0f} "
            f"{working:5.2f}   {runs}"
        )
    print("busy: the cases' own seconds in their workers over the wall time (workers at work)")
    print(f"2 workers over 1, pool: {median['pool, 1 worker'] / median['pool, 2 workers']:.2f}x")
    print(f"2 workers over 1, dask: {median['dask, 1 worker'] / median['dask, 2 workers']:.2f}x")
    print(
        "dask over pool, 2 workers: "
        f"{median['pool, 2 workers'] / median['dask, 2 workers']:.2f}x (above 1: dask faster)"
    )
    print(f"load after: {_load()}")


if __name__ == "__main__":
    main()
