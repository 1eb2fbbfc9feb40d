"""Throughput of `facelsys sweep`: cases/s and output faces/s on 1 and 2 local workers, on the
process pool and on a Dask LocalCluster (processes, one thread each), in the same run, for two
sizes of case: "large" (spiky-cube at 7 generations, 134,172 faces, 1-2 s a case: the work
dominates) and "tiny" (5 generations, about 7,000 faces, well under 0.1 s a case: the start
and the per-case costs dominate).

Each measurement is the whole command in a new process (`python -m facelsys sweep ...`, its
own output folder, meshes written as PLY, no thumbnails), so the pool's start-up is in it; a
cluster is started before its command and is not (a cluster outlives its sweeps). The
contenders run interleaved in a rotating order, `--runs` times each; the table gives the
median wall time, cases/s and faces/s, how many workers were busy (the cases' own seconds
over the wall time), and the ratios that matter: 2 workers over 1 on each engine, and the
cluster over the pool. `--old DIR` adds the pool of another checkout (e.g. `git archive` of an
earlier commit unpacked in DIR) as further contenders, for an A/B in the same run. The load
average is printed before and after: on a shared machine other processes take cores from the
2-worker runs first.

    python benchmarks/bench_sweep.py                       # large and tiny, 3 runs each
    python benchmarks/bench_sweep.py --sizes large --runs 5 --old /tmp/old
    python benchmarks/bench_sweep.py --gallery 100000      # the gallery's sort and filter

`--gallery ROWS` measures the gallery instead: a page of ROWS made-up rows opened in headless
Chromium (tests/browser.py), then the time from a click on a column's header (or a word typed
in the filter) to the page drawn again, median of 5 per column.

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


# name -> (cases, generations)
SIZES = {"large": (8, 7), "tiny": (16, 5)}


def sweep_once(
    folder: Path, cases: int, gens: int, engine: list[str], root: Path = ROOT
) -> tuple[float, int, float]:
    """One sweep in a new process (facelsys from `root`): its wall time, the faces it wrote
    and the seconds its cases took in their workers (over the wall time: how many workers
    were busy)."""
    import pyarrow.parquet as pq

    words = [sys.executable, "-m", "facelsys", "sweep", str(EXAMPLE), "-o", str(folder)]
    words += ["-D", f"h=0.1..2:{cases}", "--gens", str(gens), "--no-pictures", "-q", *engine]
    env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    started = time.perf_counter()
    subprocess.run(words, check=True, env=env)
    wall = time.perf_counter() - started
    rows = pq.read_table(folder / "results.parquet").to_pylist()
    assert len(rows) == cases and all(r["status"] == "ok" for r in rows), rows[:1]
    return wall, sum(r["faces"] for r in rows), sum(r["seconds"] for r in rows)


def measure(size: str, contenders: dict, runs: int, scratch: Path) -> None:
    """One size's table (see the module docstring)."""
    cases, gens = SIZES[size]
    walls: dict[str, list[float]] = {name: [] for name in contenders}
    busy: dict[str, list[float]] = {name: [] for name in contenders}
    faces = 0
    names = list(contenders)
    print(f"\n{size}: {cases} cases of {EXAMPLE.name} at {gens} generations; load {_load()}")
    for k, (engine, root) in enumerate(contenders.values()):  # warm-up: bytecode, caches
        sweep_once(scratch / f"{size}-warm-{k}", cases, gens, engine, root)
    for run in range(runs):
        for name in names[run % len(names) :] + names[: run % len(names)]:
            folder = scratch / f"{size}-run{run}-{names.index(name)}"
            engine, root = contenders[name]
            wall, faces, work = sweep_once(folder, cases, gens, engine, root)
            walls[name].append(wall)
            busy[name].append(work / wall)
    median = {name: statistics.median(values) for name, values in walls.items()}
    print(f"{'engine':<22} {'median s':>9} {'cases/s':>9} {'faces/s':>10} {'busy':>5}   runs")
    for name, wall in median.items():
        listed = ", ".join(f"{w:.2f}" for w in walls[name])
        working = statistics.median(busy[name])
        print(
            f"{name:<22} {wall:9.2f} {cases / wall:9.2f} {faces / wall:10,.0f} "
            f"{working:5.2f}   {listed}"
        )
    for engine in ("pool", "dask", "old pool"):
        one, two = f"{engine}, 1 worker", f"{engine}, 2 workers"
        if one in median:
            print(f"2 workers over 1, {engine}: {median[one] / median[two]:.2f}x")
    print(
        "dask over pool, 2 workers: "
        f"{median['pool, 2 workers'] / median['dask, 2 workers']:.2f}x (above 1: dask faster)"
    )
    if "old pool, 2 workers" in median:
        for n in ("1 worker", "2 workers"):
            ratio = median[f"old pool, {n}"] / median[f"pool, {n}"]
            print(f"pool over old pool, {n}: {ratio:.2f}x (above 1: the new pool faster)")
    print(f"load after: {_load()}")


def gallery(count: int) -> None:
    """The gallery's sort and filter at `count` rows, in Chromium (see the module docstring)."""
    import random

    sys.path.insert(0, str(ROOT / "tests"))
    from browser import chromium

    from facelsys.sweep.gallery import write_gallery

    draw = random.Random(1)
    rows = [
        {
            "case_id": f"c{k}",
            "param_h": draw.random(),
            "seed": k,
            "generations": 3,
            "status": "ok" if k % 9 else "error",
            "faces": draw.randrange(10**6),
            "volume": draw.random(),
            "seconds": draw.random(),
            "error": None if k % 9 else "rule at t.flsys:4: a height is not finite",
            "mesh": f"meshes/c{k}.ply",
        }
        for k in range(count)
    ]
    print(f"load before: {_load()}; the gallery of {count:,} rows")
    with tempfile.TemporaryDirectory(prefix="bench-gallery-") as scratch:
        page = Path(scratch) / "index.html"
        write_gallery(page, "bench", rows, ["h"], "")
        with chromium() as browser:
            view = browser.new_page()
            started = time.perf_counter()
            view.goto(page.as_uri())
            view.wait_for_selector("#results tbody tr")
            print(
                f"page of {page.stat().st_size / 2**20:.1f} MiB open in "
                f"{time.perf_counter() - started:.2f} s"
            )
            headers = view.eval_on_selector_all("#results th", "hs => hs.map(h => h.textContent)")
            for name in ("h", "faces", "status", "volume"):
                times = []
                for _ in range(5):
                    started = time.perf_counter()
                    view.click(f"#results th:nth-child({headers.index(name) + 1})")
                    view.evaluate("0")  # the click's handler has run and the page is drawn
                    times.append(time.perf_counter() - started)
                print(f"sort by {name:<8} {statistics.median(times) * 1000:7.0f} ms (median of 5)")
            times = []
            for word in ("error", "c12", "ok", "9"):
                started = time.perf_counter()
                view.fill("#filter", word)
                view.evaluate("0")
                times.append(time.perf_counter() - started)
            print(f"filter         {statistics.median(times) * 1000:7.0f} ms (median of 4 words)")
    print(f"load after: {_load()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", choices=list(SIZES), default=list(SIZES))
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--old", type=Path, help="a checkout whose pool is measured beside")
    parser.add_argument("--gallery", type=int, metavar="ROWS", help="measure the gallery")
    args = parser.parse_args()
    if args.gallery:
        gallery(args.gallery)
        return
    from distributed import LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)  # the clusters' closing chatter

    print(f"load before: {_load()}")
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
        "pool, 1 worker": (["-j", "1"], ROOT),
        "pool, 2 workers": (["-j", "2"], ROOT),
        "dask, 1 worker": (["--scheduler", clusters[1].scheduler_address], ROOT),
        "dask, 2 workers": (["--scheduler", clusters[2].scheduler_address], ROOT),
    }
    if args.old is not None:
        contenders["old pool, 1 worker"] = (["-j", "1"], args.old.resolve())
        contenders["old pool, 2 workers"] = (["-j", "2"], args.old.resolve())
    print("busy: the cases' own seconds in their workers over the wall time (workers at work)")
    try:
        with tempfile.TemporaryDirectory(prefix="bench-sweep-") as scratch:
            for size in args.sizes:
                measure(size, contenders, args.runs, Path(scratch))
    finally:
        for cluster in clusters.values():
            cluster.close()


if __name__ == "__main__":
    main()
