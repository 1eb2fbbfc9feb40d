"""`facelsys.notebook.live(path)`: a rule file as a live notebook widget (anywidget), with a
slider per param, a generation slider, and a re-run whenever the file or an import is saved.

Every run goes through the driver, as in every front end: `prepare` (compile, paint the seed,
the face budget against the prediction), the generations kept by `Kept` (a slider move or an
edit re-runs from the first generation whose inputs changed), `validated`. A compile error,
a budget refusal or an invalid mesh becomes the widget's `error` (located, the compiler's
text) and `diagnostics` (the same as data), never a traceback; the last good mesh stays.

The generation slider shows generation g of the last run from its kept meshes (generation g
with the `finally` steps applied, what `facelsys run -n g` writes), validated too. The shown
mesh goes to the front end (live.js) as the viewer's binary payload in a bytes trait, which
the widget protocol sends as a binary buffer, not as text. The front end draws it with the
viewer's own page (facelsys/viewer) in a sandboxed frame.
"""

from __future__ import annotations

import json
import struct
import threading
import time
import weakref
from pathlib import Path
from typing import Any

import anywidget
import traitlets

from facelsys.base.errors import FacelsysError
from facelsys.base.limits import DEFAULT_MAX_FACES
from facelsys.compiler import Compiled
from facelsys.compiler.diagnostics import CompileError, render_all, to_dict
from facelsys.core.mesh import PolyMesh
from facelsys.driver import compile_program, prepare, validated
from facelsys.driver.kept import Kept
from facelsys.driver.run import Run
from facelsys.file_watch import POLL_SECONDS, stamp, watch_files
from facelsys.lang import ir
from facelsys.viewer import mesh_payload, page

LIVE_FACES = 500_000  # a bigger generation is not sent to the front end (show_faces= raises it)
KEPT_BYTES = 512 << 20  # generations kept per widget (a notebook may hold several)
HEIGHT = 480
MESH_SLOT = '<script type="application/octet-stream" id="facelsys-mesh">'

# The widget watching each file: a re-run cell's new widget takes over from the old one,
# so re-running a cell does not leave one more watcher re-running the file on every save.
_WATCHERS: dict[Path, weakref.ref[Live]] = {}
_WATCHERS_LOCK = threading.Lock()


def payload_header(payload: bytes) -> dict[str, Any]:
    """The JSON header of a viewer payload (faces, vertices, labels, summary, arrays)."""
    if payload[:4] != b"FLSV":
        raise ValueError("not a facelsys viewer payload")
    (length,) = struct.unpack("<I", payload[4:8])
    return json.loads(payload[8 : 8 + length])


def _page_parts(title: str) -> tuple[str, str]:
    """The static viewer page around the place of its base64 mesh, which stays empty: the
    front end loads the page once and posts it each mesh (`meshes_from_parent`), so the
    camera stays where the user turned it and no mesh is ever base64 in the browser."""
    text = page(title, {"mode": "static", "edges": "auto", "meshes_from_parent": True}, None)
    head, found, tail = text.partition(MESH_SLOT)
    if not found:
        raise RuntimeError("the viewer page has no mesh slot (facelsys/viewer/viewer.html)")
    return head + MESH_SLOT, tail


def _mib(count: int) -> str:
    return f"{count / 2**20:.1f} MiB" if count >= 2**20 else f"{-(-count // 1024)} KiB"


class Live(anywidget.AnyWidget):
    """A live rule file. Set `overrides` (param name -> value, like `-D`) or `generation`
    from Python or with the sliders; `rerun()` runs an edited file when not watching.

    State the front end and tests read: `params` (each param's name, value in force, the
    file's value, range), `generations` (N: the slider's end), `payload` (the shown mesh as
    the viewer's binary blob), `faces`/`vertices` (of the shown mesh), `error` and
    `diagnostics` (the last run's failure; empty when it ran), `warnings`, `status`."""

    _esm = Path(__file__).with_name("live.js")
    _css = Path(__file__).with_name("live.css")

    file = traitlets.Unicode("").tag(sync=True)
    page_head = traitlets.Unicode("").tag(sync=True)
    page_tail = traitlets.Unicode("").tag(sync=True)
    height = traitlets.Int(HEIGHT).tag(sync=True)
    params = traitlets.List(traitlets.Dict()).tag(sync=True)
    overrides = traitlets.Dict().tag(sync=True)
    generation = traitlets.Int(0).tag(sync=True)
    generations = traitlets.Int(0).tag(sync=True)
    payload = traitlets.Bytes(b"").tag(sync=True)
    faces = traitlets.Int(0).tag(sync=True)
    vertices = traitlets.Int(0).tag(sync=True)
    error = traitlets.Unicode("").tag(sync=True)
    diagnostics = traitlets.List(traitlets.Dict()).tag(sync=True)
    warnings = traitlets.Unicode("").tag(sync=True)
    status = traitlets.Unicode("").tag(sync=True)
    watching = traitlets.Bool(False).tag(sync=True)
    runs = traitlets.Int(0).tag(sync=True)  # runs finished, good or not (tests wait on it)

    def __init__(
        self,
        path: str | Path,
        defines: dict[str, float] | None = None,
        seed: int | None = None,
        generations: int | None = None,
        max_faces: int | None = DEFAULT_MAX_FACES,
        show_faces: int = LIVE_FACES,
        watch: bool = True,
        height: int = HEIGHT,
    ) -> None:
        self.path = Path(path)
        head, tail = _page_parts(self.path.name)
        super().__init__(file=str(self.path), page_head=head, page_tail=tail, height=height)
        self.defines = dict(defines or {})
        self.seed = seed
        self.generation_count = generations
        self.max_faces = max_faces
        self.show_faces = show_faces
        self.kept = Kept(budget=KEPT_BYTES)
        self._plan: Run | None = None  # the last good run, and its result
        self._result: PolyMesh | None = None
        self._run_failure: tuple[str, list[dict[str, Any]]] | None = None  # the last run's
        self._files: set[Path] = {self.path.resolve()}
        self._lock = threading.RLock()  # one run at a time: the sliders' and the watcher's
        self._quiet = False  # set while a run sets traits it observes itself
        self._stop = threading.Event()
        self._watcher: threading.Thread | None = None
        self.rerun()
        if watch:
            self._start_watching()

    # -- running -------------------------------------------------------------------------
    def rerun(self) -> None:
        """Run the file now (its params with `overrides`), from the first generation whose
        inputs changed; the outcome is in the widget's state."""
        with self._lock:
            started = time.perf_counter()
            try:
                compiled, file_values = self._compiled()
                plan = prepare(
                    self.path,
                    seed=self.seed,
                    generations=self.generation_count,
                    max_faces=self.max_faces,
                    compiled=compiled,
                )
                self._files = self._sources(plan)
                result = self.kept.result(plan)
            except (FacelsysError, ValueError, OSError) as error:
                self._run_failure = _failure(error)
                if isinstance(error, CompileError):  # an import's error: watch that file too
                    named = {Path(n).resolve() for n in error.sources if n[:1] != "<"}
                    self._files = self._files | named  # a new set: the watcher reads it
                self._say(*self._run_failure)
                self.runs += 1
                return
            seconds = time.perf_counter() - started
            at_end = self._plan is None or self.generation >= self._plan.generations
            self._plan, self._result, self._run_failure = plan, result, None
            self._quiet = True
            try:
                self.params = [_param_state(p, file_values) for p in plan.program.params]
                self.generations = plan.generations
                if at_end or self.generation > plan.generations:
                    self.generation = plan.generations  # the slider follows the last one
                # the compiler's, and the paint lines that named no face of this run
                found = [*compiled.warnings, *self.kept.warnings]
                self.warnings = render_all(found, compiled.sources)
            finally:
                self._quiet = False
            reused = f", generations 1-{self.kept.reused} kept" if self.kept.reused else ""
            self._show(self.generation, f"ran in {seconds:.2f} s{reused}")
            self.runs += 1

    def _compiled(self) -> tuple[Compiled, dict[str, float]]:
        """The file compiled with the defines and the overrides of params it declares (a
        param taken out of the file drops its slider's override), and each param's value
        without the overrides (what a slider's reset goes back to)."""
        compiled = compile_program(self.path, self.defines)
        values = {p.name: p.value for p in compiled.program.params}
        kept = {name: v for name, v in self.overrides.items() if name in values}
        if kept:
            compiled = compile_program(self.path, {**self.defines, **kept})
        return compiled, values

    def _sources(self, plan: Run) -> set[Path]:
        files = {Path(name).resolve() for name in plan.compiled.sources}
        if isinstance(plan.program.seed, ir.SeedMesh):
            files.add((self.path.parent / plan.program.seed.path).resolve())
        return files

    def _say(self, error: str, diagnostics: list[dict[str, Any]]) -> None:
        """Show a failure: the text, the diagnostics, and that the mesh shown is older."""
        self.error, self.diagnostics = error, diagnostics
        shown = "the last good mesh is shown" if self.payload else "nothing to show yet"
        self.status = f"{self.path.name}: error ({shown})"

    def _mesh_of(self, generation: int) -> PolyMesh:
        """Generation `generation` of the last run with its `finally` steps: the kept mesh,
        or, where the kept budget dropped it, run on from the latest kept one before it."""
        plan = self._plan
        assert plan is not None and self._result is not None
        if generation == plan.generations:
            return self._result
        mesh = self.kept.mesh(generation)
        if mesh is None:
            earlier = [g for g in self.kept.numbers if g < generation]
            latest = earlier[-1] if earlier else 0
            start = self.kept.mesh(latest) or plan.start  # generation 0 is the painted seed
            mesh = plan.interpreter.run(start, generation, first=latest + 1)
        return plan.interpreter.finish(mesh, generation)  # as `Run.built` for g generations

    def _show(self, generation: int, ran: str = "") -> None:
        """Send generation `generation` of the last good run to the front end, validated;
        a mesh that is invalid or too big to send leaves the shown one and says why. The
        last run's failure (a compile error, ...) stays said while older meshes are shown."""
        plan = self._plan
        if plan is None:
            return
        try:
            mesh = self._mesh_of(generation)
            if mesh.n_faces > self.show_faces:
                raise ValueError(
                    f"generation {generation}: {mesh.n_faces:,} faces, over the "
                    f"{self.show_faces:,} this widget sends to the page; move the generation "
                    f"slider down, or make the widget with show_faces={mesh.n_faces}"
                )
            validated(mesh, plan.program, generation, whole=generation == plan.generations)
        except (FacelsysError, ValueError) as error:
            self._say(*_failure(error))
            return
        summary = f"generation {generation} of {plan.generations}"
        self.payload = mesh_payload(mesh, {"summary": summary})
        self.faces, self.vertices = mesh.n_faces, mesh.n_vertices
        if self._run_failure is not None:
            self._say(*self._run_failure)
            return
        kept = f"generations kept: {_mib(self.kept.bytes)} of {_mib(self.kept.budget)}"
        self.status = " · ".join(part for part in (summary, ran, kept) if part)
        self.error, self.diagnostics = "", []

    @traitlets.observe("overrides")
    def _overrides_changed(self, change: dict[str, Any]) -> None:
        if not self._quiet:
            self.rerun()

    @traitlets.validate("generation")
    def _generation_in_range(self, proposal: dict[str, Any]) -> int:
        """A generation outside 0..N stays where it was, and the widget says why."""
        value, count = proposal["value"], self.generations
        if self._plan is not None and not 0 <= value <= count:
            self._say(*_failure(ValueError(f"generation {value}: the program runs 0..{count}")))
            return self.generation
        return value

    @traitlets.observe("generation")
    def _generation_changed(self, change: dict[str, Any]) -> None:
        if not self._quiet:
            with self._lock:
                self._show(change["new"])

    # -- watching the file ---------------------------------------------------------------
    def _start_watching(self) -> None:
        key = self.path.resolve()
        with _WATCHERS_LOCK:
            older = _WATCHERS.get(key)
            if older is not None and (widget := older()) is not None and widget is not self:
                widget.stop_watching(f"a newer widget of {self.path.name} watches it")
            _WATCHERS[key] = weakref.ref(self)
        self._stop.clear()
        self._watcher = threading.Thread(target=self._watch, name="facelsys-live", daemon=True)
        self._watcher.start()
        self.watching = True

    def stop_watching(self, why: str = "") -> None:
        """Stop re-running on saves (`rerun()` still runs the file)."""
        self._stop.set()
        if self._watcher is not None and self._watcher is not threading.current_thread():
            self._watcher.join(2 * POLL_SECONDS + 1)
        self._watcher = None
        self.watching = False
        if why:
            self.status = f"not watching: {why}"

    def close(self) -> None:
        self.stop_watching()
        super().close()

    def _watch(self) -> None:
        """Re-run when a file of the program changes (facelsys/file_watch.py: the OS's file
        notifications where it can, else polling stamps)."""
        stamps = {path: stamp(path) for path in self._files}

        def changed() -> None:
            nonlocal stamps
            now = {path: stamp(path) for path in self._files}
            if now != stamps:
                self.rerun()  # a save during the run differs from `now`: it runs again
                stamps = {path: now.get(path) or stamp(path) for path in self._files}

        watch_files(lambda: set(self._files), changed, self._stop)


def _param_state(param: ir.Param, file_values: dict[str, float]) -> dict[str, Any]:
    """A param as the front end shows it: the value in force (an override's, when a slider
    or `overrides` set one), the file's own value (with the defines), and its range."""
    return {
        "name": param.name,
        "value": param.value,
        "file": file_values[param.name],
        "low": param.low,
        "high": param.high,
    }


def _failure(error: Exception) -> tuple[str, list[dict[str, Any]]]:
    """An error's text for the widget (the compiler's located rendering, or the driver's
    message) and its diagnostics as data (spans for a compile error; none otherwise)."""
    if isinstance(error, CompileError):
        count = len(error.errors)
        text = render_all(error.errors, error.sources)
        counted = f"{text}\n{count} error{'s' if count != 1 else ''}"
        return counted, [to_dict(e) for e in error.errors]
    message = str(error)
    return message, [
        {"severity": "error", "type": type(error).__name__, "message": message, "span": None}
    ]


def live(
    path: str | Path,
    defines: dict[str, float] | None = None,
    *,
    seed: int | None = None,
    generations: int | None = None,
    max_faces: int | None = DEFAULT_MAX_FACES,
    show_faces: int = LIVE_FACES,
    watch: bool = True,
    height: int = HEIGHT,
) -> Live:
    """A live widget of the rule file at `path`: `defines` as `-D` (the sliders start
    there), `seed` and `generations` as `--seed` and `-n`, `max_faces` the run's budget and
    `show_faces` the most faces sent to the page; with `watch` it re-runs on every save."""
    return Live(path, defines, seed, generations, max_faces, show_faces, watch, height)
