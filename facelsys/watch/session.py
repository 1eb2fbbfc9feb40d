"""`facelsys watch`: a live page of a rule file, re-run whenever it or an import is saved.

Four parts, each small: a `Session` that runs the program (in one worker thread, so runs never
overlap) and keeps the last good result beside the latest error; a watcher of the files (the
operating system's notifications, polling where there are none); a checker thread that makes
the printability report of each good result after it is shown (so the mesh never waits for
it; a report a newer run overtook is dropped); and an HTTP server on 127.0.0.1
(facelsys/watch/server.py: Host, Origin and token checks, bounded bodies, timeouts, a bounded
pool, capped event streams) that serves the viewer page and answers it (the routes:
facelsys/watch/routes.py).

A POST needs the page's token (header X-Facelsys-Token) and Content-Type: application/json.
A paint rewrites the rule file under a lock (read, edit, write: concurrent paints all land),
through a symlink to its target, atomically (a temporary file renamed over it), changing no
byte outside the painted block; undo and redo rewrite the block alone too
(facelsys/watch/history.py), so edits made elsewhere in the file meanwhile stay.

Faces carry the attribute `seed_face` from the start, which every operator and scheme copies
from parent to child (seed faces are painted by it), and a lineage path hash (a face of a
later generation is painted by its path, `paint L at K on 3/top/sides.1`, which the runtime
spells out for the page: facelsys/runtime/paths.py).

A slider's override is of the value the file had when the slider moved: a saved change of that
param in the file takes effect and clears the override (the file's word is the newer one).
"""

from __future__ import annotations

import math
import os
import re
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from facelsys.base.atomic import atomic_write
from facelsys.base.errors import FacelsysError
from facelsys.base.limits import DEFAULT_MAX_FACES
from facelsys.base.memory import available_bytes
from facelsys.base.provenance import GENERATION, RULE
from facelsys.compiler.diagnostics import CompileError, render, render_all
from facelsys.core.mesh import PolyMesh
from facelsys.core.printability import printability
from facelsys.driver import compile_program, prepare, validated
from facelsys.driver.kept import Kept
from facelsys.file_watch import stamp, watch_files
from facelsys.lang import ir
from facelsys.printable import AUTO_PAIRS, AUTO_TRIANGLES, SECONDS_PER_TRIANGLE, report_bytes
from facelsys.render import render as render_png
from facelsys.runtime.paths import PathMismatch, face_paths
from facelsys.viewer import SEED_FACE, mesh_payload
from facelsys.viewer.paint_lines import with_painted_faces, with_painted_paths
from facelsys.watch.history import History, edit_of
from facelsys.watch.server import (
    Broadcast,
    event_text,
)

STOP_SECONDS = 10.0  # the longest `Session.stop` waits for a run under way
PAYLOAD_CACHE_BYTES = 512 << 20  # payloads of scrubbed generations kept for the page
LISTED_FACES = 50  # faces of a finding listed in the state (the page's clickable list)
REPORT_FACES = 100_000  # faces of a finding /report sends for highlighting
# A larger result is checked only when the page asks (POST /check): at about 3 us a triangle
# on this machine's two cores a report would slow the next run (measured: 100k faces, 200k
# triangles, a save's new mesh 350-440 ms without it, 520-680 ms with it in the background).
LIVE_TRIANGLES = 100_000
REPORT_QUIET_SECONDS = 0.3  # how long a result is shown before its report starts
FINAL = ir.FINAL  # the generation slider's last stop: after the `finally` steps


class PortError(FacelsysError):
    """`facelsys watch --port N` where N cannot be had: in use, privileged, or no port."""


@dataclass
class Published:
    """What the page is shown: the last good run and the latest error (None when it ran)."""

    version: int = 0  # of the last good run
    runs: int = 0  # every run, good or not
    result: bytes | None = None
    final: PolyMesh | None = None  # the last good result
    meshes: dict[int, PolyMesh] = field(default_factory=dict)  # its kept generations
    generations: int = 0
    has_final: bool = False  # the program has `finally` steps
    seed_faces: int = 0
    error: str | None = None
    building: bool = False
    params: list[dict[str, Any]] = field(default_factory=list)
    paint_labels: list[dict[str, str]] = field(default_factory=list)
    rules: list[str] = field(default_factory=list)  # each rule's label and file:line
    rule_sources: list[str] = field(default_factory=list)  # each rule's file:line
    seed_name: str = ""
    warnings: list[dict[str, Any]] = field(default_factory=list)
    kept: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    report: dict[str, Any] | None = None  # the printability report of `version`
    run: Any = None  # the prepared run of `version` (a driver Run), for the paths of its faces


@dataclass(frozen=True)
class _Shown:
    """The kept meshes of the last good run, as `runtime.paths.face_paths` reads a `Kept`:
    the session's own snapshot, since the live `Kept` may hold a newer run that failed."""

    final: tuple[object, PolyMesh] | None
    meshes: dict[int, PolyMesh]

    def mesh(self, generation: int) -> PolyMesh | None:
        return self.meshes.get(generation)


def _seed_name(program: ir.Program) -> str:
    seed = program.seed
    if isinstance(seed, ir.SeedMesh):
        return f'mesh "{seed.path}"'
    return seed.name + (f"({', '.join(f'{a:g}' for a in seed.args)})" if seed.args else "")


def _label_text(label: ir.Label) -> str:
    """How a paint line names the label: parametric labels with zero arguments."""
    return label.name + (f"({', '.join(['0'] * label.arity)})" if label.arity else "")


def _warning(item: Any, sources: dict[str, str]) -> dict[str, Any]:
    """A compile warning for the page: where, what, and the rendered text (caret, hint)."""
    span = item.span
    return {
        "message": item.message,
        "file": span.file if span else None,
        "line": span.line if span else None,
        "column": span.column if span else None,
        "text": render(item, sources),
    }


class Session:
    """One watched rule file: runs it on request, publishes the result or the error."""

    def __init__(
        self,
        path: Path,
        defines: dict[str, float] | None = None,
        seed: int | None = None,
        generations: int | None = None,
        max_faces: int = DEFAULT_MAX_FACES,
        png: Path | None = None,
        log: Any = None,
        min_feature: float | None = None,
        units: str = "mm",
    ) -> None:
        self.path = Path(path)
        self.defines = dict(defines or {})
        self.overrides: dict[str, float] = {}  # from the page's sliders
        self._override_base: dict[str, float] = {}  # the file's value each override is of
        self.seed = seed
        self.generations = generations
        self.max_faces = max_faces
        self.png = png
        self.log = log
        self.min_feature = min_feature
        self.units = units
        self.published = Published()
        self.kept = Kept()  # each generation of the last run, so an edit re-runs from where it acts
        self.events = Broadcast()  # the state, pushed to the page at every change
        self.history = History()  # the page's paints, for undo and redo
        self.files: set[Path] = {self.path}
        self.lock = threading.Lock()
        self.file_lock = threading.Lock()  # held across a paint's read, edit and write
        self._payloads: OrderedDict[tuple[int, str], bytes] = OrderedDict()
        self._payload_lock = threading.Lock()  # one payload built at a time
        self._wake = threading.Event()
        self._check = threading.Event()  # a printability report is wanted
        self._started_runs = 0  # runs begun; a report overtaken by one is dropped
        self._asked_reports: set[int] = set()  # versions the page asked to check, however large
        self._stopping = False
        self._worker = threading.Thread(target=self._work, name="facelsys-run", daemon=True)
        self._poller = threading.Thread(target=self._poll, name="facelsys-poll", daemon=True)
        self._checker = threading.Thread(
            target=self._check_work, name="facelsys-check", daemon=True
        )
        self._stamps: dict[Path, tuple[int, int] | None] = {}
        self._stopped = threading.Event()
        self.watcher = "starting"  # then "watchfiles" (OS notifications) or "polling"

    # -- threads -----------------------------------------------------------------------
    def start(self) -> None:
        self._remember_stamps()
        self._worker.start()
        self._poller.start()
        self._checker.start()
        self.request_run()

    def stop(self, timeout: float = STOP_SECONDS) -> bool:
        """Stop the worker, the poller and the checker; False when a run or a report under
        way outlasted `timeout` (its daemon thread ends with the process)."""
        self._stopping = True
        self._stopped.set()
        self._wake.set()
        self._check.set()
        threads = (self._worker, self._poller, self._checker)
        for thread in threads:
            if thread.ident is not None:
                thread.join(timeout)
        return not any(thread.is_alive() for thread in threads)

    def request_run(self) -> None:
        with self.lock:
            self.published.building = True
        self._wake.set()
        self.announce()

    def announce(self) -> None:
        """Push the state to every open page."""
        self.events.publish(event_text("state", self.state()))

    def _work(self) -> None:
        while True:
            self._wake.wait()
            if self._stopping:
                return
            self._wake.clear()
            self._run_once()

    def _remember_stamps(self, read: dict[Path, tuple[int, int] | None] | None = None) -> None:
        """The watched files' stamps as the next check compares them. After a run, `read`:
        the stamps the files had before the run read them, so a save that lands while it
        runs (its notification not yet heard) still differs and runs again; files the run
        found new (an import) are stamped now."""
        with self.lock:
            files = set(self.files)
        read = read or {}
        self._stamps = {path: read[path] if path in read else stamp(path) for path in files}

    def _poll(self) -> None:
        """Notice saves (OS notifications, else polling: facelsys/file_watch.py); a run is
        requested only when a stamp really changed."""

        def files() -> set[Path]:
            with self.lock:
                return set(self.files)

        watch_files(
            files, self._check_stamps, self._stopped, lambda how: setattr(self, "watcher", how)
        )

    def _check_stamps(self) -> None:
        with self.lock:
            files = set(self.files)
        stamps = {path: stamp(path) for path in files}
        if stamps != self._stamps:
            self._stamps = stamps
            self.request_run()

    # -- running -----------------------------------------------------------------------
    def _defines(self) -> tuple[dict[str, float], dict[str, float], list[str]]:
        """The -D defines with the page's overrides; the file's own values (with -D); and
        what became of overrides the file overtook. An override stands while the file's
        value of its param is the one it overrode: a saved change of it, or the param gone,
        clears the override."""
        with self.lock:
            overrides = dict(self.overrides)
        if not overrides:
            return self.defines, {}, []
        values = {p.name: p.value for p in compile_program(self.path, self.defines).program.params}
        notes = []
        with self.lock:
            for name in overrides:
                if name not in values:
                    notes.append(f"{name}: no longer a param of the file; its slider is gone")
                elif values[name] != self._override_base.get(name):
                    notes.append(
                        f"{name}: the file now says {values[name]:g} (it said "
                        f"{self._override_base.get(name, math.nan):g} when the slider moved); "
                        f"the slider's {overrides[name]:g} is dropped"
                    )
                else:
                    continue
                self.overrides.pop(name, None)
                self._override_base.pop(name, None)
            kept = dict(self.overrides)
        return {**self.defines, **kept}, values, notes

    def _run_once(self) -> None:
        started = time.perf_counter()
        with self.lock:
            self._started_runs += 1
            watched = set(self.files)
        read = {path: stamp(path) for path in watched}  # before the run reads them
        try:
            run, files, mesh, file_values, notes = self._run_program()
            version = self.published.version + 1
            final = bool(run.program.final)
            meta = self._meta(version, run.generations, final, run.start)
            result_payload = _validated_payload(mesh, run, meta)
        except CompileError as error:
            text = render_all(error.errors, error.sources)
            files = {Path(name) for name in error.sources if not name.startswith("<")}
            count = len(error.errors)
            self._publish_error(f"{text}\n{count} error{'s' if count != 1 else ''}", read, files)
            return
        except FacelsysError as error:  # over the budget, an invalid result, a run that stops
            self._publish_error(str(error), read)
            return
        except Exception as error:  # the page shows any failure; the server keeps running
            self._publish_error(f"{type(error).__name__}: {error}", read)
            return
        program, start = run.program, run.start
        meshes = {g: kept for g in self.kept.numbers if (kept := self.kept.mesh(g)) is not None}
        with self.lock:
            published = self.published
            published.version = version
            published.runs += 1
            published.result, published.final, published.meshes = result_payload, mesh, meshes
            published.generations, published.has_final = run.generations, final
            published.seed_faces = start.n_faces
            published.error = None
            published.params = [
                {
                    "name": p.name,
                    "value": p.value,
                    "low": p.low,
                    "high": p.high,
                    "file": file_values.get(p.name, p.value),
                    "overridden": p.name in self.overrides,
                }
                for p in program.params
            ]
            published.paint_labels = [
                {"name": label.name, "text": _label_text(label)} for label in program.labels
            ]
            published.rules = [
                f"{program.labels[rule.label].name} ({rule.source})" for rule in program.rules
            ]
            published.rule_sources = [rule.source for rule in program.rules]
            published.seed_name = f"{_seed_name(program)} ({start.n_faces} faces)"
            published.warnings = [
                _warning(w, run.compiled.sources)
                for w in [*run.compiled.warnings, *self.kept.warnings]  # paths that name no face
            ]
            published.kept = {
                "bytes": self.kept.bytes,
                "budget": self.kept.budget,
                "generations": sorted(meshes),
                "reused": self.kept.reused,
            }
            published.notes = notes
            published.report = None
            published.run = run
            published.building = self._wake.is_set()
            self.files = files
            self._payloads.clear()  # of older versions: the page asks for this one
        self._remember_stamps(read)
        self._check.set()
        self.announce()
        seconds = time.perf_counter() - started
        reused = f", generations 1-{self.kept.reused} kept" if self.kept.reused else ""
        self._say(f"ran {self.path.name}: {mesh.n_faces:,} faces in {seconds:.2f} s{reused}")
        for note in notes:
            self._say(note)
        if self.png is not None:
            render_png(mesh, self.png)

    def _run_program(self) -> tuple[Any, set[Path], PolyMesh, dict[str, float], list[str]]:
        """The driver's run of the file (its budget; `_validated_payload` validates), from a
        seed whose faces carry `seed_face`: the run, its files, the result, the file's param
        values, notes."""
        defines, file_values, notes = self._defines()
        plan = prepare(
            self.path, defines, self.seed, self.generations, self.max_faces, knob="--max-faces"
        )
        program = plan.program
        files = {Path(name) for name in plan.compiled.sources}
        if isinstance(program.seed, ir.SeedMesh):
            files.add(self.path.parent / program.seed.path)
        start = plan.start.replace(
            face_attrs={
                **plan.start.face_attrs,
                SEED_FACE: np.arange(plan.start.n_faces, dtype=np.int64),
            }
        )
        run = plan.with_start(start)
        mesh = self.kept.result(run)  # validated by `_validated_payload`
        values = file_values or {p.name: p.value for p in program.params}
        return run, files, mesh, values, notes

    @staticmethod
    def _meta(version: int, generations: int, final: bool, start: PolyMesh) -> dict[str, Any]:
        """The result payload's header fields: which run, and which generation it shows."""
        return {
            "summary": "after the finally steps" if final else f"generation {generations}",
            "seed_faces": start.n_faces,
            "version": version,
            "generation": FINAL if final else generations,
        }

    def _publish_error(
        self,
        text: str,
        read: dict[Path, tuple[int, int] | None],
        files: set[Path] | None = None,
    ) -> None:
        with self.lock:
            self.published.error = text
            self.published.runs += 1
            self.published.building = self._wake.is_set()
            if files:
                self.files = self.files | files
        self._remember_stamps(read)
        self._check.set()  # the last good result's report, if a newer run overtook it
        self.announce()
        self._say(f"{self.path.name}: error (the page shows it)\n{text}")

    def _say(self, text: str) -> None:
        if self.log is not None:
            print(text, file=self.log, flush=True)

    # -- the printability report, after the mesh is shown ---------------------------------
    def _check_work(self) -> None:
        while True:
            self._check.wait()
            if self._stopping:
                return
            self._check.clear()
            self._report_once()

    def _wants_report(self) -> bool:
        p = self.published
        return not (p.final is None or p.report is not None or self._wake.is_set() or p.building)

    def _report_once(self) -> None:
        """The report of the shown result, unless it has one, or a run is waiting or under
        way (whose result will want its own); it starts once the result has been shown for
        REPORT_QUIET_SECONDS (a slider dragged through many values is not checked at each),
        and a run begun meanwhile drops it."""
        with self.lock:
            if not self._wants_report():
                return
            version = self.published.version
        if self._stopped.wait(REPORT_QUIET_SECONDS):
            return
        with self.lock:
            p = self.published
            if not self._wants_report() or p.version != version:
                return
            mesh, runs, rules = p.final, self._started_runs, list(p.rule_sources)
            p.report = {"version": version, "status": "checking"}
        self.announce()
        report = self._printability(mesh, rules, version in self._asked_reports)
        with self.lock:
            p = self.published
            if p.version != version:
                return
            if self._started_runs != runs:  # overtaken: asked again once the run is done
                p.report = None
                return
            p.report = {"version": version, **report}
        self.announce()

    def _printability(self, mesh: PolyMesh, rules: list[str], asked: bool) -> dict[str, Any]:
        """The report as the page shows it; above LIVE_TRIANGLES only when the page `asked`
        (it would compete with the next run for the cores), above AUTO_TRIANGLES never."""
        triangles = int(np.maximum(mesh.face_degree - 2, 0).sum())
        if triangles > AUTO_TRIANGLES:
            return {
                "status": "skipped",
                "note": f"printability not checked: {triangles:,} triangles, over "
                f"{AUTO_TRIANGLES:,} (about {SECONDS_PER_TRIANGLE * triangles:.0f} s or more; "
                "facelsys run --printability checks)",
            }
        if triangles > LIVE_TRIANGLES and not asked:
            return {
                "status": "skipped",
                "can_check": True,
                "note": f"printability not checked yet: {triangles:,} triangles (about "
                f"{SECONDS_PER_TRIANGLE * triangles:.0f} s or more)",
            }
        available = available_bytes()
        needed = report_bytes(triangles, every_pair=False)
        if available is not None and needed > 0.8 * available:
            return {
                "status": "skipped",
                "note": f"printability not checked: {triangles:,} triangles need about "
                f"{needed / 2**30:.1f} GiB, more than is free",
            }
        try:  # bounded as run's unasked report: it competes with the next run for the cores
            report = printability(mesh, self.min_feature, self.units, rules, most=AUTO_PAIRS)
        except Exception as error:  # a report that fails says so; the page keeps its mesh
            return {"status": "failed", "note": f"{type(error).__name__}: {error}"}
        findings = [
            {
                "check": f.check,
                "kind": "note" if f.advisory else "defect",
                "message": f.message,
                "count": len(f.faces),
                "faces": np.asarray(f.faces[:REPORT_FACES]).tolist(),
            }
            for f in report.findings
        ]
        return {"status": "done", "findings": findings}

    def check(self, version: Any) -> None:
        """Make the report of run `version` (the shown one) however large its result."""
        with self.lock:
            p = self.published
            if version != p.version:
                raise LookupError(f"run {version} is not the one shown (run {p.version})")
            if p.report is None or not p.report.get("can_check"):
                raise ValueError(f"run {version} needs no check asked for")
            self._asked_reports = {version}
            p.report = None
        self._check.set()

    def report(self) -> dict[str, Any]:
        """The printability report of the shown result, with its faces (up to REPORT_FACES
        a finding) for the page to highlight."""
        with self.lock:
            report = self.published.report
            version = self.published.version
        return report or {"version": version, "status": "waiting"}

    # -- what the page asks --------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        with self.lock:
            p = self.published
            report = None
            if p.report is not None:
                report = {k: v for k, v in p.report.items() if k != "findings"}
                report["findings"] = [
                    {**f, "faces": f["faces"][:LISTED_FACES]} for f in p.report.get("findings", [])
                ]
            return {
                "file": str(self.path),
                "version": p.version,
                "runs": p.runs,
                "building": p.building,
                "error": p.error,
                "params": p.params,
                "overrides": dict(self.overrides),
                "notes": p.notes,
                "paint_labels": p.paint_labels,
                "rules": p.rules,
                "seed": p.seed_name,
                "generations": p.generations,
                "final": p.has_final,
                "faces": p.final.n_faces if p.final is not None else 0,
                "kept": p.kept,
                "warnings": p.warnings,
                "report": report,
                "history": {"undo": len(self.history.done), "redo": len(self.history.undone)},
            }

    def payload(self, which: str) -> bytes | None:
        """The result's payload (`result`) or the seed's (`seed`); None before a good run."""
        if which == "result":
            with self.lock:
                return self.published.result
        with self.lock:
            if self.published.final is None:
                return None
        return self.generation_payload("0")

    def _generation(self, text: str) -> tuple[int, int | str, PolyMesh]:
        """(version, generation, mesh) of the last good run for a page's `g=` (a number
        0..N, or `final`): ValueError for one that is no generation of it, LookupError for
        one the kept results' budget dropped (or no good run yet)."""
        with self.lock:
            p = self.published
            version, count, final, meshes, result = (
                p.version,
                p.generations,
                p.has_final,
                p.meshes,
                p.final,
            )
        if result is None:
            raise LookupError("no good run yet")
        shown = text if len(text) <= 12 else text[:12] + "..."
        if text == FINAL:
            if not final:
                raise ValueError(f"generation {FINAL}: the program has no finally steps")
            return version, FINAL, result
        if not re.fullmatch(r"[0-9]{1,9}", text):
            raise ValueError(f"generation {shown!r}: a generation is 0..{count} or {FINAL}")
        generation = int(text)
        if generation > count:
            raise ValueError(f"generation {generation}: the run has generations 0..{count}")
        if generation == count and not final:
            return version, generation, result
        mesh = meshes.get(generation)
        if mesh is None:
            raise LookupError(
                f"generation {generation} was not kept: the kept results' memory budget "
                f"({self.kept.budget:,} bytes) dropped it; the run keeps generations "
                f"{', '.join(map(str, sorted(meshes))) or 'none'}"
            )
        return version, generation, mesh

    def generation_payload(self, text: str) -> bytes:
        """The viewer payload of the last good run after `text` generations, built once and
        kept (up to PAYLOAD_CACHE_BYTES) for scrubbing back and forth."""
        version, generation, mesh = self._generation(text)
        with self.lock:
            if mesh is self.published.final:
                return self.published.result
            start_faces = self.published.seed_faces
        key = (version, str(generation))
        with self._payload_lock:
            with self.lock:
                blob = self._payloads.get(key)
            if blob is None:
                meta = {
                    "summary": f"generation {generation}",
                    "seed_faces": start_faces,
                    "version": version,
                    "generation": generation,
                }
                blob = mesh_payload(mesh, meta)
            with self.lock:
                if self.published.version == version:
                    self._payloads[key] = blob
                    self._payloads.move_to_end(key)
                    while sum(map(len, self._payloads.values())) > PAYLOAD_CACHE_BYTES:
                        self._payloads.popitem(last=False)
        return blob

    def provenance(self, text: str) -> tuple[int, bytes]:
        """(version, bytes): per face of that generation's mesh, int32 rule then int32
        generation (little-endian; -1 and 0 where a mesh carries none)."""
        version, _, mesh = self._generation(text)
        attrs = mesh.face_attrs
        rule = attrs.get(RULE, np.full(mesh.n_faces, -1))
        made = attrs.get(GENERATION, np.zeros(mesh.n_faces))
        return version, np.asarray(rule).astype("<i4").tobytes() + np.asarray(made).astype(
            "<i4"
        ).tobytes()

    def set_params(self, values: dict[str, Any]) -> None:
        """Override params of the program (name -> finite number), then re-run."""
        numbers: dict[str, float] = {}
        with self.lock:
            declared = {p["name"]: p for p in self.published.params}
            files = {name: p["file"] for name, p in declared.items()}
            for name, value in values.items():
                if name not in files:
                    raise ValueError(f"{str(name)[:40]!r} is not a param of the program")
                number = _finite(value, f"param {name}")
                low, high = declared[name]["low"], declared[name]["high"]
                if (low is not None and number < low) or (high is not None and number > high):
                    # refused here, as -D is, not answered ok and then failing the run
                    span = "..".join("" if b is None else f"{b:g}" for b in (low, high))
                    raise ValueError(f"param {name}: {number:g} is outside its range {span}")
                numbers[name] = number
            self.overrides.update(numbers)
            for name in numbers:
                self._override_base[name] = files[name]
        self.request_run()

    def reset_params(self, names: list[Any]) -> None:
        """Drop the overrides of `names` (all when empty): the file's values again."""
        with self.lock:
            unknown = [name for name in names if name not in self.overrides]
            if unknown:
                raise ValueError(f"{str(unknown[0])[:40]!r} is not overridden")
            for name in names or list(self.overrides):
                self.overrides.pop(name, None)
                self._override_base.pop(name, None)
        self.request_run()

    def paint(
        self,
        label: str | None,
        faces: list[Any],
        generation: Any = 0,
        version: Any = None,
    ) -> dict[str, Any]:
        """Paint `faces` of the last good run's mesh after `generation` generations (or
        `final`) with `label` (a paint line's label, or None to unpaint) in the rule file,
        then re-run; what was written.

        Seed faces (generation 0) are painted as `paint L where face == K` lines; faces of a
        later generation as `paint L at K on PATH, ...` lines, each face named by its
        lineage path (runtime.paths.face_paths), applied after generation K, so the choice
        holds wherever that lineage still exists. A `version` other than the last good
        run's is refused, since its faces are numbered anew. The file is read, edited and
        written under `file_lock`, so paints from many requests all land; a symlink is
        followed and its target replaced atomically (the link stays); bytes outside the
        painted block are kept as they were, undecodable ones too."""
        with self.lock:
            p = self.published
            texts = {entry["text"] for entry in p.paint_labels}
            now, seed_name, run = p.version, p.seed_name, p.run
            shown = _Shown((None, p.final) if p.final is not None else None, dict(p.meshes))
        if label is not None and (not isinstance(label, str) or label not in texts):
            raise ValueError(f"cannot paint with {label!r}: not a label of the program")
        if version is not None and version != now:
            raise LookupError(
                f"the faces are of run {version}, and the page now shows run {now}: "
                "choose them again"
            )
        _, at, mesh = self._generation(str(generation))
        count = mesh.n_faces
        if not faces or not all(type(f) is int and 0 <= f < count for f in faces):
            raise ValueError(f"faces must be face indices in 0..{count - 1}")
        if at == 0:
            seeds = np.unique(np.asarray(mesh.face_attrs[SEED_FACE])[faces]).tolist()
            self._rewrite(lambda text: with_painted_faces(text, seeds, label, seed_name))
            what = f"{len(seeds)} seed face(s)"
            written = {"generation": 0, "faces": len(seeds), "lines": "seed faces"}
        else:
            try:
                paths = face_paths(run, shown, at, faces)
            except PathMismatch as error:
                raise LookupError(f"{error}; the page's mesh is not the run's: reload") from None
            self._rewrite(lambda text: with_painted_paths(text, at, paths, label, seed_name))
            what = f"{len(paths)} face(s) at generation {at}"
            written = {"generation": at, "faces": len(paths), "lines": "paths"}
        self._say(f"painted {what} {label or 'back'} in {self.path.name}")
        self.request_run()
        return written

    def undo(self) -> None:
        """The painted block as it was before the page's last paint (or redo)."""
        self._rewrite(self.history.undo, record=False)
        self.request_run()

    def redo(self) -> None:
        """The painted block as the last undone paint left it."""
        self._rewrite(self.history.redo, record=False)
        self.request_run()

    def _rewrite(self, edit: Callable[[str], str], record: bool = True) -> None:
        """Rewrite the rule file by `edit` of its text, under `file_lock`, through a symlink,
        atomically; the change of its painted block goes into the history (`record`)."""
        with self.file_lock:
            target = Path(os.path.realpath(self.path))
            before = target.read_bytes()
            text = before.decode("utf-8", "surrogateescape")
            after = edit(text)
            written = after.encode("utf-8", "surrogateescape")
            if written != before:
                with atomic_write(target, "wb") as handle:
                    handle.write(written)
            if record:
                self.history.record(edit_of(text, after))
            self._remember_stamps()


def _validated_payload(mesh: PolyMesh, run: Any, meta: dict[str, Any]) -> bytes:
    """The result's page payload, built on a second thread while the driver validates the
    mesh (two cores: a 1M-face result reaches the page about 0.4 s sooner). An invalid
    result raises as `validated` does, and its payload is dropped."""
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="facelsys-payload") as pool:
        building = pool.submit(mesh_payload, mesh, meta)
        validated(mesh, run.program, run.generations)
        return building.result()


def _finite(value: Any, what: str) -> float:
    """`value` as a finite float: a JSON number, not a bool, not too large for a float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{what}: {type(value).__name__} is not a number")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ValueError(f"{what}: {str(value)[:40]} is too large")
    return number
