"""`facelsys sweep`: every case of a grid run through the driver on an engine, its files and
its row written by the client as results come back, resumable.

Before anything is written: the case count is checked against MAX_SWEEP_CASES, the rule
file is compiled with each `-D` param at its least and its greatest value (unknown names and
values outside a declared range are the compiler's located errors), and the output folder is
checked (a folder, new or empty or a sweep's own, of the same program and settings).

Then `DIR/sweep.json` records what the sweep is of (the program's digest, the settings), and
cases already in `DIR/results.parquet` are skipped (with `retry_failed`, only those that
succeeded). Results are written as they come, by a writer thread: each case's mesh and
thumbnail atomically, then its row; the table (both files at once) at least every
FLUSH_SECONDS and at the end, also after a Ctrl-C (a second one waits for that commit), so an
interrupted sweep leaves a table of the cases finished and a second run does the rest.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from facelsys.base.atomic import atomic_files, atomic_write, check_target
from facelsys.base.files import path_kind
from facelsys.compiler import Compiled, CompileError
from facelsys.driver import compile_program
from facelsys.progress import ProgressLine
from facelsys.sweep.bundle import Bundle, bundle_of, identity
from facelsys.sweep.cases import Case, Grid
from facelsys.sweep.engine import Crashed, Engine, check_scheduler, run_tasks
from facelsys.sweep.gallery import write_gallery
from facelsys.sweep.table import PARAM_PREFIX, columns, read_rows, write_rows
from facelsys.sweep.worker import CRASHED, OK, TIMED_OUT, Settings, Task, run_case

MANIFEST = "sweep.json"
GALLERY = "index.html"
# The table is rewritten at most this often while cases finish (and always at the end).
FLUSH_SECONDS = 2.0
# Finished cases waiting for the writer thread (their files in memory) before the client
# waits for it.
WRITE_QUEUE = 32
# The estimate of the time left waits for this many cases and seconds after the first result
# (the first results of a pool come together, and say little of the pace).
ETA_AFTER_CASES = 5
ETA_AFTER_SECONDS = 5.0
# The longest --case-timeout: a week (a longer one is no limit; a larger number is a typo).
MAX_CASE_TIMEOUT = 7 * 24 * 3600
# What a sweep's folder may hold besides its own files (a new folder holds nothing).
_OWN = {MANIFEST, GALLERY, "results.parquet", "results.csv", "meshes", "pictures"}


@dataclass
class Tally:
    """What a sweep did: cases run (and of them failed, by status), skipped as done."""

    total: int = 0
    run: int = 0
    skipped: int = 0
    failed: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False

    @property
    def failures(self) -> int:
        return sum(self.failed.values())


@dataclass(frozen=True)
class Plan:
    """A sweep checked and ready to run: nothing written yet."""

    path: Path
    folder: Path
    compiled: Compiled
    bundle: Bundle
    grid: Grid
    settings: Settings
    engine: Engine
    retry_failed: bool = False

    @property
    def params(self) -> list[str]:
        return [p.name for p in self.compiled.program.params]

    def manifest(self) -> dict[str, Any]:
        return {
            "file": str(self.path),
            "program": identity(self.compiled, self.bundle),
            "files": self.bundle.digests(),
            "params": self.params,
            "settings": {k: v for k, v in asdict(self.settings).items() if k != "picture_faces"},
        }


def plan_sweep(
    path: Path,
    folder: Path,
    grid: Grid,
    settings: Settings,
    engine: Engine,
    retry_failed: bool = False,
) -> Plan:
    """The sweep checked (see the module docstring); a ValueError or CompileError otherwise."""
    grid = grid.checked()
    _check_folder(folder)
    if settings.min_feature is not None and not settings.min_feature > 0:
        raise ValueError(f"--min-feature must be positive, got {settings.min_feature:g}")
    if settings.max_faces is not None and settings.max_faces < 1:
        raise ValueError(f"--max-faces {settings.max_faces}: need 1 or more")
    if engine.scheduler is None and not 1 <= engine.jobs <= 1024:
        raise ValueError(f"--jobs {engine.jobs}: need 1 to 1024")
    if engine.timeout is not None and not 0 < engine.timeout <= MAX_CASE_TIMEOUT:
        raise ValueError(
            f"--case-timeout {engine.timeout:g}: need more than 0 and at most "
            f"{MAX_CASE_TIMEOUT:,} seconds (a week)"
        )
    if engine.scheduler is not None:
        check_scheduler(engine.scheduler)
    compiled = compile_program(path)
    for end in (0, 1):
        _check_defines(path, grid.defines_at(end))
    grid.sampled(compiled.program)
    plan = Plan(
        path, folder, compiled, bundle_of(path, compiled), grid, settings, engine, retry_failed
    )
    _check_manifest(plan)
    return plan


def _check_defines(path: Path, defines: dict[str, float]) -> None:
    """Every -D name declared, every value in its declared range: the compiler's located
    errors (with its did-you-mean) about the -D values; what else a value breaks (an
    expression it makes undefined) is that case's own failure, recorded in its row."""
    try:
        compile_program(path, defines)
    except CompileError as error:
        about = [e for e in error.errors if e.message.startswith("-D ")]
        if about:
            raise CompileError(about, error.sources) from None


def _check_folder(folder: Path) -> None:
    """-o names a folder to make, an empty one, or a sweep's own."""
    kind = path_kind(folder)
    if kind is not None:
        if kind != "a folder":
            raise ValueError(
                f"-o {folder}: {kind}, not a folder (a sweep writes a folder of files)"
            )
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ValueError(f"-o {folder}: cannot write in this folder")
        strangers = sorted(e.name for e in folder.iterdir() if e.name not in _OWN)
        if strangers and not (folder / MANIFEST).is_file():
            raise ValueError(
                f"-o {folder}: the folder holds other files ({strangers[0]}, ...), not a "
                "sweep's: name a new or empty folder"
            )
    else:
        parent = folder.parent
        above = path_kind(parent)
        if above != "a folder":
            raise ValueError(f"-o {folder}: {parent} is {above or 'missing'}, not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"-o {folder}: cannot make a folder in {parent}")


def _check_manifest(plan: Plan) -> None:
    """A folder of an earlier sweep is resumed only for the same program and settings."""
    path = plan.folder / MANIFEST
    if not path.is_file():
        return
    try:
        earlier = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: unreadable ({error}); name a new folder") from None
    now = plan.manifest()
    if not isinstance(earlier, dict):
        raise ValueError(f"{path}: not a sweep's record; name a new folder")
    # a folder of an earlier facelsys records the digest of the files' bytes (the bundle key)
    if earlier.get("program") not in (now["program"], plan.bundle.key):
        was = earlier.get("files")
        was = was if isinstance(was, dict) else {}
        changed = sorted(n for n in {*was, *now["files"]} if was.get(n) != now["files"].get(n))
        what = (
            f"{', '.join(changed)} changed since"
            if was and changed
            else "the files it reads changed since"
        )
        raise ValueError(
            f"-o {plan.folder}: it holds a sweep of another version of the program ({what}, "
            "not only in comments or spacing: its results would differ): name a new folder to "
            "sweep this one"
        )
    if earlier.get("settings") != now["settings"]:
        changed = sorted(
            k for k in now["settings"] if earlier.get("settings", {}).get(k) != now["settings"][k]
        )
        raise ValueError(
            f"-o {plan.folder}: it holds a sweep with other settings ({', '.join(changed)}): "
            "name a new folder, or give the same flags to resume it"
        )


def _case_columns(case: Case) -> dict[str, Any]:
    row: dict[str, Any] = {"case_id": case.id, "seed": case.seed, "generations": case.generations}
    row.update({PARAM_PREFIX + name: value for name, value in case.params})
    return row


def run_sweep(plan: Plan, progress: ProgressLine) -> Tally:
    """Run the plan's cases not already done (see the module docstring)."""
    folder = plan.folder
    schema = columns(plan.params)
    earlier = read_rows(folder) if (folder / MANIFEST).is_file() else []
    rows: dict[str, dict[str, Any]] = {row["case_id"]: row for row in earlier}
    order: dict[str, int] = {}
    tally = Tally()

    def todo() -> Iterator[Task]:
        for case in plan.grid.cases(plan.compiled.program):
            key = case.id
            if key in order:  # the same values twice in the flags: one case
                continue
            order[key] = len(order)
            tally.total += 1
            if _done(rows.get(key), folder, plan.retry_failed):
                tally.skipped += 1
                continue
            yield Task(plan.bundle, case, plan.settings)

    folder.mkdir(parents=True, exist_ok=True)
    with atomic_write(folder / MANIFEST, "w") as handle:
        json.dump(plan.manifest(), handle, indent=2)

    def flush() -> None:
        ranked = sorted(rows.values(), key=lambda r: order.get(r["case_id"], len(order)))
        write_rows(folder, ranked, schema)

    first_result: float | None = None
    expected = plan.grid.count()
    writer = _Writer(folder, rows, flush)
    results = run_tasks(run_case, todo(), plan.engine)
    failure: BaseException | None = None
    try:
        for task, result in results:
            row = _case_columns(task.case)
            files: dict[str, bytes] = {}
            if isinstance(result, Crashed) and result.timed_out:
                row.update(status=TIMED_OUT, error_kind="timeout", error=result.message)
            elif isinstance(result, Crashed):
                row.update(status=CRASHED, error_kind="WorkerCrash", error=result.message)
            else:
                row.update(result.row)
                files = result.files
            writer.put(task.case.id, row, files)
            tally.run += 1
            if row["status"] != OK:
                tally.failed[row["status"]] = tally.failed.get(row["status"], 0) + 1
            now = time.perf_counter()
            first_result = now if first_result is None else first_result
            _report(progress, _progress_text(tally, expected, now - first_result))
    except KeyboardInterrupt:
        tally.interrupted = True
    finally:
        # the rows first (the writer's queue written, then the table committed), a second
        # Ctrl-C held off until then: the cases finished are not lost to an impatient key;
        # then the workers end
        with _interrupts_held(progress, tally.interrupted) as pressed:
            failure = writer.close()
            flush()
        tally.interrupted = tally.interrupted or bool(pressed)
        results.close()
    if failure is not None:
        raise failure
    if not tally.interrupted:
        progress.phase(_progress_text(tally, expected, None))
        progress.phase("writing the gallery")
        note = (
            f"{plan.path.name}: {tally.total:,} cases on {plan.engine.describe()}; "
            f"{len(rows):,} rows in results.parquet and results.csv."
        )
        ranked = sorted(rows.values(), key=lambda r: order.get(r["case_id"], len(order)))
        write_gallery(
            folder / GALLERY, f"facelsys sweep of {plan.path.name}", ranked, plan.params, note
        )
    return tally


class _Writer:
    """A thread that writes each finished case's files, then records its row, and commits
    the table after the first row and then at least every FLUSH_SECONDS (never more than a
    tenth of the time: a big table takes a while to write). So the client's main thread only
    reads results and keeps the workers fed, and a worker's next case never waits for an
    fsync; a mesh is on disk before its row can be committed. At most WRITE_QUEUE cases wait
    (their bytes in memory). An error of the writer (a full disk) stops it; `put` and
    `close` then return it to the main thread."""

    def __init__(self, folder: Path, rows: dict[str, dict[str, Any]], flush) -> None:
        self.folder, self.rows, self.flush = folder, rows, flush
        self.queue: queue.Queue = queue.Queue(maxsize=WRITE_QUEUE)
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, name="sweep-writer", daemon=True)
        self.thread.start()

    def put(self, key: str, row: dict[str, Any], files: dict[str, bytes]) -> None:
        while self.error is None:
            try:
                self.queue.put((key, row, files), timeout=0.5)
                return
            except queue.Full:
                continue
        raise self.error

    def close(self) -> BaseException | None:
        """Every queued case written and recorded (or the writer's error)."""
        while self.thread.is_alive():
            try:
                self.queue.put(None, timeout=0.5)
                break
            except queue.Full:
                continue
        self.thread.join()
        return self.error

    def _run(self) -> None:
        last, cost, first = time.perf_counter(), 0.0, True
        try:
            while (item := self.queue.get()) is not None:
                key, row, files = item
                _write_files(self.folder, files)
                self.rows[key] = row
                now = time.perf_counter()
                if first or now - last >= max(FLUSH_SECONDS, 10 * cost):
                    self.flush()
                    first, last = False, time.perf_counter()
                    cost = last - now
        except BaseException as error:  # re-raised in the main thread
            self.error = error


@contextlib.contextmanager
def _interrupts_held(progress: ProgressLine, interrupted: bool) -> Iterator[list[bool]]:
    """SIGINT held while the table is committed (on the main thread), so a second Ctrl-C
    during the close cannot cut it: one meanwhile says so and is noted in the list yielded
    (the sweep is then interrupted, answered after the commit); after a first Ctrl-C the
    wait is said."""
    pressed: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield pressed
        return

    def note(signum: int, frame: Any) -> None:
        if not pressed:
            print("\nfacelsys: writing the table of the finished cases first", file=sys.stderr)
        pressed.append(True)

    if interrupted:
        progress.phase("writing the table of the finished cases")
    previous = signal.signal(signal.SIGINT, note)
    try:
        yield pressed
    finally:
        signal.signal(signal.SIGINT, previous)


def _done(row: dict[str, Any] | None, folder: Path, retry_failed: bool) -> bool:
    """Whether a case's earlier row stands: recorded, not to be retried, its files there."""
    if row is None:
        return False
    if row.get("status") != OK:
        return not retry_failed
    mesh = row.get("mesh")
    return mesh is None or (folder / mesh).is_file()


def _write_files(folder: Path, files: dict[str, bytes]) -> None:
    """A case's files (a mesh and its companion at once, a thumbnail), each atomically; their
    subfolder made by the first (none for a sweep that writes no such file)."""
    for name in files:
        (folder / name).parent.mkdir(exist_ok=True)
    meshes = {name: data for name, data in files.items() if name.startswith("meshes/")}
    if meshes:
        targets = [folder / name for name in meshes]
        for target in targets:
            check_target(target)
        with atomic_files(targets, "wb") as handles:
            for handle, data in zip(handles, meshes.values(), strict=True):
                handle.write(data)
    for name, data in files.items():
        if name not in meshes:
            with atomic_write(folder / name, "wb") as handle:
                handle.write(data)


def _report(progress: ProgressLine, text: str) -> None:
    """A case's progress: on a terminal the line rewritten at once; in a log, where a line a
    case would be thousands, the text kept for the progress ticker, which adds a line every
    LOG_TICK seconds (as `facelsys run` in a log)."""
    if progress.stream.isatty():
        progress.phase(text)
    else:
        with progress.lock:
            progress.current = text


def _progress_text(tally: Tally, expected: int, since_first: float | None) -> str:
    """The count of cases, with the time left once the pace is known: the cases finished
    after the first result over the `since_first` seconds since it (not counting the start
    of the workers, nor the first batch of a pool arriving together)."""
    todo = max(expected - tally.skipped, tally.run)
    eta = ""
    paced = tally.run - 1
    if (
        since_first is not None
        and todo > tally.run
        and paced >= ETA_AFTER_CASES
        and since_first >= ETA_AFTER_SECONDS
    ):
        eta = f", about {_duration(since_first / paced * (todo - tally.run))} left"
    return (
        f"{tally.run:,}/{todo:,} cases run ({tally.failures:,} failed, "
        f"{tally.skipped:,} skipped){eta}"
    )


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
