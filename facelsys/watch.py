"""`facelsys watch`: a live page of a rule file, re-run whenever it or an import is saved.

Three parts, each small: a `Session` that runs the program (in one worker thread, so runs never
overlap) and keeps the last good result beside the latest error; a poller that compares file
modification times a few times a second (no file-system notification library needed); and a
stdlib `ThreadingHTTPServer` on 127.0.0.1 that serves the viewer page and answers it:

    GET  /             the viewer page (live mode: it polls /state)
    GET  /state        JSON: version of the last good mesh, error text, params, paint labels
    GET  /mesh/result  the last good result as a viewer payload (facelsys/viewer/payload.py)
    GET  /mesh/seed    its painted seed (generation 0), for painting
    POST /params       {"name": value, ...}: param overrides (like -D), re-run at once
    POST /paint        {"label": "Roof" or null, "faces": [seed face, ...]}: rewrite the
                       file's painted block (facelsys/viewer/paint_lines.py), re-run at once

Faces carry the attribute `seed_face` from the start, which every operator and scheme copies
from parent to child, so a click on any face of the result names the seed face it grew from.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import numpy as np

from facelsys.compiler import compile_file, ir
from facelsys.compiler.diagnostics import CompileError, render_all
from facelsys.io.atomic import atomic_write
from facelsys.runtime.interpreter import DEFAULT_MAX_FACES, Interpreter, check_budget
from facelsys.runtime.validate import validate
from facelsys.viewer import SEED_FACE, mesh_payload, page
from facelsys.viewer.paint_lines import with_painted_faces

POLL_SECONDS = 0.25


@dataclass
class Published:
    """What the page is shown: the last good run and the latest error (None when it ran)."""

    version: int = 0  # of the last good run
    runs: int = 0  # every run, good or not
    result: bytes | None = None
    seed: bytes | None = None
    seed_faces: int = 0
    error: str | None = None
    building: bool = False
    params: list[dict[str, Any]] = field(default_factory=list)
    paint_labels: list[dict[str, str]] = field(default_factory=list)
    seed_name: str = ""


def _seed_name(program: ir.Program) -> str:
    seed = program.seed
    if isinstance(seed, ir.SeedMesh):
        return f'mesh "{seed.path}"'
    return seed.name + (f"({', '.join(f'{a:g}' for a in seed.args)})" if seed.args else "")


def _label_text(label: ir.Label) -> str:
    """How a paint line names the label: parametric labels with zero arguments."""
    return label.name + (f"({', '.join(['0'] * label.arity)})" if label.arity else "")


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
    ) -> None:
        self.path = Path(path)
        self.defines = dict(defines or {})
        self.overrides: dict[str, float] = {}  # from the page's sliders
        self.seed = seed
        self.generations = generations
        self.max_faces = max_faces
        self.png = png
        self.log = log
        self.published = Published()
        self.files: set[Path] = {self.path}
        self.lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = False
        self._worker = threading.Thread(target=self._work, name="facelsys-run", daemon=True)
        self._poller = threading.Thread(target=self._poll, name="facelsys-poll", daemon=True)
        self._stamps: dict[Path, tuple[int, int] | None] = {}

    # -- threads -----------------------------------------------------------------------
    def start(self) -> None:
        self._remember_stamps()
        self._worker.start()
        self._poller.start()
        self.request_run()

    def stop(self) -> None:
        self._stopping = True
        self._wake.set()
        self._worker.join(timeout=10)
        self._poller.join(timeout=2)

    def request_run(self) -> None:
        with self.lock:
            self.published.building = True
        self._wake.set()

    def _work(self) -> None:
        while True:
            self._wake.wait()
            if self._stopping:
                return
            self._wake.clear()
            self._run_once()

    @staticmethod
    def _stamp(path: Path) -> tuple[int, int] | None:
        try:
            info = os.stat(path)
        except OSError:
            return None
        return info.st_mtime_ns, info.st_size

    def _remember_stamps(self) -> None:
        with self.lock:
            files = set(self.files)
        self._stamps = {path: self._stamp(path) for path in files}

    def _poll(self) -> None:
        while not self._stopping:
            time.sleep(POLL_SECONDS)
            with self.lock:
                files = set(self.files)
            stamps = {path: self._stamp(path) for path in files}
            if stamps != self._stamps:
                self._stamps = stamps
                self.request_run()

    # -- running -----------------------------------------------------------------------
    def _defines(self) -> dict[str, float]:
        """The -D defines and the page's overrides of params the file still declares."""
        if not self.overrides:
            return self.defines
        declared = {p.name for p in compile_file(self.path, self.defines).program.params}
        kept = {name: v for name, v in self.overrides.items() if name in declared}
        return {**self.defines, **kept}

    def _run_once(self) -> None:
        started = time.perf_counter()
        try:
            outcome = self._run_program()
        except CompileError as error:
            text = render_all(error.errors, error.sources)
            files = {Path(name) for name in error.sources if not name.startswith("<")}
            count = len(error.errors)
            self._publish_error(f"{text}\n{count} error{'s' if count != 1 else ''}", files)
            return
        except Exception as error:  # the page shows any failure; the server keeps running
            self._publish_error(f"{type(error).__name__}: {error}")
            return
        program, compiled_files, start, mesh, generations = outcome
        result_payload = mesh_payload(
            mesh, {"summary": f"generation {generations}", "seed_faces": start.n_faces}
        )
        seed_payload = mesh_payload(start, {"summary": "seed", "seed_faces": start.n_faces})
        with self.lock:
            published = self.published
            published.version += 1
            published.runs += 1
            published.result, published.seed = result_payload, seed_payload
            published.seed_faces = start.n_faces
            published.error = None
            published.params = [
                {"name": p.name, "value": p.value, "low": p.low, "high": p.high}
                for p in program.params
            ]
            published.paint_labels = [
                {"name": label.name, "text": _label_text(label)} for label in program.labels
            ]
            published.seed_name = f"{_seed_name(program)} ({start.n_faces} faces)"
            published.building = self._wake.is_set()
            self.files = compiled_files
        self._remember_stamps()
        seconds = time.perf_counter() - started
        self._say(f"ran {self.path.name}: {mesh.n_faces:,} faces in {seconds:.2f} s")
        if self.png is not None:
            from facelsys.render import render

            render(mesh, self.png)

    def _run_program(self):
        compiled = compile_file(self.path, self._defines())
        program = compiled.program
        files = {Path(name) for name in compiled.sources}
        if isinstance(program.seed, ir.SeedMesh):
            files.add(self.path.parent / program.seed.path)
        generations = program.generations if self.generations is None else self.generations
        interpreter = Interpreter(program, self.seed)
        start = interpreter.start(self.path.parent)
        start = start.replace(
            face_attrs={**start.face_attrs, SEED_FACE: np.arange(start.n_faces, dtype=np.int64)}
        )
        budget_error = check_budget(program, start, generations, self.max_faces)
        if budget_error:
            raise ValueError(budget_error)
        mesh = interpreter.finish(interpreter.run(start, generations), generations)
        report = validate(mesh)
        if not report.ok:
            raise ValueError(f"the result is not a valid mesh\n{report}")
        return program, files, start, mesh, generations

    def _publish_error(self, text: str, files: set[Path] | None = None) -> None:
        with self.lock:
            self.published.error = text
            self.published.runs += 1
            self.published.building = self._wake.is_set()
            if files:
                self.files = self.files | files
        self._remember_stamps()
        self._say(f"{self.path.name}: error (the page shows it)\n{text}")

    def _say(self, text: str) -> None:
        if self.log is not None:
            print(text, file=self.log, flush=True)

    # -- what the page asks --------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        with self.lock:
            p = self.published
            return {
                "file": str(self.path),
                "version": p.version,
                "runs": p.runs,
                "building": p.building,
                "error": p.error,
                "params": p.params,
                "overrides": dict(self.overrides),
                "paint_labels": p.paint_labels,
                "seed": p.seed_name,
            }

    def payload(self, which: str) -> bytes | None:
        with self.lock:
            return self.published.result if which == "result" else self.published.seed

    def set_params(self, values: dict[str, Any]) -> None:
        with self.lock:
            known = {p["name"] for p in self.published.params}
            for name, value in values.items():
                if name not in known or not isinstance(value, int | float):
                    raise ValueError(f"param {name!r}: not a param of the program, or no number")
            self.overrides.update({name: float(v) for name, v in values.items()})
        self.request_run()

    def paint(self, label: str | None, faces: list[Any]) -> None:
        """Paint seed `faces` with `label` (a paint line's label, or None to unpaint) in the
        rule file, then re-run."""
        with self.lock:
            texts = {entry["text"] for entry in self.published.paint_labels}
            count, seed_name = self.published.seed_faces, self.published.seed_name
        if label is not None and label not in texts:
            raise ValueError(f"cannot paint with {label!r}: not a label of the program")
        if not faces or not all(isinstance(f, int) and 0 <= f < count for f in faces):
            raise ValueError(f"faces must be seed face indices in 0..{count - 1}")
        with open(self.path, encoding="utf-8", newline="") as handle:
            text = handle.read()
        with atomic_write(self.path, "w") as handle:
            handle.write(with_painted_faces(text, faces, label, seed_name))
        self._say(f"painted {len(faces)} seed face(s) {label or 'back'} in {self.path.name}")
        self._remember_stamps()
        self.request_run()


def make_server(session: Session, port: int = 0) -> ThreadingHTTPServer:
    """The page's HTTP server on 127.0.0.1:`port` (0: any free port)."""
    title = f"facelsys watch: {session.path.name}"
    viewer_page = page(title, {"mode": "live", "edges": "auto"}).encode()

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:  # no line per request
            pass

        def _send(self, status: int, body: bytes, kind: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, data: Any, status: int = HTTPStatus.OK) -> None:
            self._send(status, json.dumps(data).encode(), "application/json")

        def do_GET(self) -> None:
            route = self.path.split("?", 1)[0]
            if route == "/":
                self._send(HTTPStatus.OK, viewer_page, "text/html; charset=utf-8")
            elif route == "/state":
                self._json(session.state())
            elif route in ("/mesh/result", "/mesh/seed"):
                blob = session.payload(route.rsplit("/", 1)[1])
                if blob is None:
                    self._json({"error": "no good run yet"}, HTTPStatus.NOT_FOUND)
                else:
                    self._send(HTTPStatus.OK, blob, "application/octet-stream")
            else:
                self._json({"error": f"no such page {route}"}, HTTPStatus.NOT_FOUND)

        def do_POST(self) -> None:
            try:
                length = int(self.headers.get("Content-Length", 0))
                body = json.loads(self.rfile.read(length) or b"{}")
                if not isinstance(body, dict):
                    raise ValueError("send a JSON object")
                if self.path == "/params":
                    session.set_params(body)
                elif self.path == "/paint":
                    session.paint(body.get("label"), list(body.get("faces") or []))
                else:
                    self._json({"ok": False, "error": "no such action"}, HTTPStatus.NOT_FOUND)
                    return
            except (ValueError, OSError) as error:
                self._json({"ok": False, "error": str(error)}, HTTPStatus.BAD_REQUEST)
                return
            self._json({"ok": True})

    server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
    server.daemon_threads = True
    return server


def serve(args: argparse.Namespace, defines: dict[str, float]) -> int:
    """`facelsys watch` (its parsed flags and -D defines): serve until Ctrl-C, then exit 0."""
    session = Session(
        args.file,
        defines,
        args.seed,
        args.generations,
        args.max_faces,
        args.png,
        None if args.quiet else sys.stderr,
    )
    server = make_server(session, args.port)
    session.start()
    host, port = server.server_address[:2]
    print(f"watching {args.file}: open http://{host}:{port}/ (Ctrl-C stops)", flush=True)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        session.stop()
    return 0
