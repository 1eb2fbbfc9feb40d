"""`facelsys watch`: a live page of a rule file, re-run whenever it or an import is saved.

Three parts, each small: a `Session` that runs the program (in one worker thread, so runs never
overlap) and keeps the last good result beside the latest error; a poller that compares file
modification times a few times a second (no file-system notification library needed); and an
HTTP server on 127.0.0.1 (facelsys/watch/server.py: Host, Origin and token checks, bounded
bodies, timeouts, a bounded pool) that serves the viewer page and answers it:

    GET  /             the viewer page (live mode: it polls /state), carrying the token
    GET  /state        JSON: version of the last good mesh, error text, params, paint labels
    GET  /mesh/result  the last good result as a viewer payload (facelsys/viewer/payload.py)
    GET  /mesh/seed    its painted seed (generation 0), for painting
    POST /params       {"name": value, ...}: param overrides (like -D), re-run at once
    POST /paint        {"label": "Roof" or null, "faces": [seed face, ...]}: rewrite the
                       file's painted block (facelsys/viewer/paint_lines.py), re-run at once

A POST needs the page's token (header X-Facelsys-Token) and Content-Type: application/json.
A paint rewrites the rule file under a lock (read, edit, write: concurrent paints all land),
through a symlink to its target, atomically (a temporary file renamed over it), changing no
byte outside the painted block.

Faces carry the attribute `seed_face` from the start, which every operator and scheme copies
from parent to child, so a click on any face of the result names the seed face it grew from.
"""

from __future__ import annotations

import argparse
import base64
import errno
import hashlib
import math
import os
import re
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http import HTTPStatus
from pathlib import Path
from typing import Any

import numpy as np

from facelsys.base.atomic import atomic_write
from facelsys.base.errors import FacelsysError
from facelsys.base.limits import DEFAULT_MAX_FACES
from facelsys.compiler.diagnostics import CompileError, render_all
from facelsys.core.mesh import PolyMesh
from facelsys.driver import compile_program, prepare, validated
from facelsys.driver.kept import Kept
from facelsys.lang import ir
from facelsys.render import render
from facelsys.viewer import SEED_FACE, mesh_payload, page
from facelsys.viewer.paint_lines import PaintBlockError, with_painted_faces
from facelsys.watch.server import (
    TOKEN_HEADER,
    Limits,
    LoopbackServer,
    Reply,
    RequestError,
    json_reply,
)

POLL_SECONDS = 0.25
NOTIFY_DEBOUNCE_MS = 30  # notifications of one save arrive within this (an editor's rename)
STOP_SECONDS = 10.0  # the longest `Session.stop` waits for a run under way


class PortError(FacelsysError):
    """`facelsys watch --port N` where N cannot be had: in use, privileged, or no port."""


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
        self.kept = Kept()  # each generation of the last run, so an edit re-runs from where it acts
        self.files: set[Path] = {self.path}
        self.lock = threading.Lock()
        self.file_lock = threading.Lock()  # held across a paint's read, edit and write
        self._wake = threading.Event()
        self._stopping = False
        self._worker = threading.Thread(target=self._work, name="facelsys-run", daemon=True)
        self._poller = threading.Thread(target=self._poll, name="facelsys-poll", daemon=True)
        self._stamps: dict[Path, tuple[int, int] | None] = {}
        self._stopped = threading.Event()
        self.watcher = "starting"  # then "watchfiles" (OS notifications) or "polling"

    # -- threads -----------------------------------------------------------------------
    def start(self) -> None:
        self._remember_stamps()
        self._worker.start()
        self._poller.start()
        self.request_run()

    def stop(self, timeout: float = STOP_SECONDS) -> bool:
        """Stop the worker and the poller; False when a run under way outlasted `timeout`
        (its daemon thread ends with the process)."""
        self._stopping = True
        self._stopped.set()
        self._wake.set()
        for thread in (self._worker, self._poller):
            if thread.ident is not None:
                thread.join(timeout)
        return not (self._worker.is_alive() or self._poller.is_alive())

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
        """Notice saves: by the operating system's file notifications (watchfiles, on the
        watched files' folders) where it can, else by polling their stamps every
        POLL_SECONDS. Either way a run is requested only when a stamp really changed."""
        try:
            self._notified()
        except (ImportError, OSError, RuntimeError):  # no watchfiles, or no inotify watches left
            self.watcher = "polling"
            while not self._stopping:
                time.sleep(POLL_SECONDS)
                self._check_stamps()

    def _notified(self) -> None:
        import watchfiles  # lazy: start-up (only `watch` needs it)

        while not self._stopping:
            with self.lock:
                files = set(self.files)
            folders = sorted({str(path.parent) for path in files if path.parent.is_dir()})
            if not folders:
                raise OSError("no folder to watch")
            self.watcher = "watchfiles"
            for _ in watchfiles.watch(
                *folders,
                stop_event=self._stopped,
                debounce=NOTIFY_DEBOUNCE_MS,
                step=10,
                rust_timeout=int(POLL_SECONDS * 1000),
                yield_on_timeout=True,
                raise_interrupt=False,
            ):
                self._check_stamps()  # also on a timeout: a change the notifications missed
                with self.lock:
                    if self.files != files:
                        break  # an import or a seed file came or went: watch its folder too

    def _check_stamps(self) -> None:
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
        declared = {p.name for p in compile_program(self.path, self.defines).program.params}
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
        except FacelsysError as error:  # over the budget, an invalid result, a run that stops
            self._publish_error(str(error))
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
        reused = f", generations 1-{self.kept.reused} kept" if self.kept.reused else ""
        self._say(f"ran {self.path.name}: {mesh.n_faces:,} faces in {seconds:.2f} s{reused}")
        if self.png is not None:
            render(mesh, self.png)

    def _run_program(self) -> tuple[ir.Program, set[Path], PolyMesh, PolyMesh, int]:
        """The driver's run of the file (its budget, its validation), from a seed whose faces
        carry `seed_face`: the program, its files, the seed, the result, its generations."""
        plan = prepare(
            self.path,
            self._defines(),
            self.seed,
            self.generations,
            self.max_faces,
            knob="--max-faces",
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
        mesh = self.kept.result(plan.with_start(start))
        validated(mesh, program, plan.generations)
        return program, files, start, mesh, plan.generations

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
        """Override params of the program (name -> finite number), then re-run."""
        numbers: dict[str, float] = {}
        with self.lock:
            known = {p["name"] for p in self.published.params}
            for name, value in values.items():
                if name not in known:
                    raise ValueError(f"{name!r} is not a param of the program")
                numbers[name] = _finite(value, f"param {name}")
            self.overrides.update(numbers)
        self.request_run()

    def paint(self, label: str | None, faces: list[Any]) -> None:
        """Paint seed `faces` with `label` (a paint line's label, or None to unpaint) in the
        rule file, then re-run.

        The file is read, edited and written under `file_lock`, so paints from many requests
        all land; a symlink is followed and its target replaced atomically (the link stays);
        bytes outside the painted block are kept as they were, undecodable ones too."""
        with self.lock:
            texts = {entry["text"] for entry in self.published.paint_labels}
            count, seed_name = self.published.seed_faces, self.published.seed_name
        if label is not None and (not isinstance(label, str) or label not in texts):
            raise ValueError(f"cannot paint with {label!r}: not a label of the program")
        if not faces or not all(type(f) is int and 0 <= f < count for f in faces):
            raise ValueError(f"faces must be seed face indices in 0..{count - 1}")
        with self.file_lock:
            target = Path(os.path.realpath(self.path))
            before = target.read_bytes()
            text = before.decode("utf-8", "surrogateescape")
            after = with_painted_faces(text, faces, label, seed_name)
            written = after.encode("utf-8", "surrogateescape")
            if written != before:
                with atomic_write(target, "wb") as handle:
                    handle.write(written)
            self._remember_stamps()
        self._say(f"painted {len(faces)} seed face(s) {label or 'back'} in {self.path.name}")
        self.request_run()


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


def _paint_request(body: Any) -> tuple[str | None, list[int]]:
    """The /paint body's label and faces, its shape checked."""
    shape = 'send {"label": "Name" or null, "faces": [seed face index, ...]}'
    if not isinstance(body, dict) or "faces" not in body or set(body) - {"label", "faces"}:
        raise RequestError(400, shape)
    label, faces = body.get("label"), body["faces"]
    if label is not None and not isinstance(label, str):
        raise RequestError(400, f"label: {type(label).__name__}, not a string or null; {shape}")
    if not isinstance(faces, list) or not faces:
        raise RequestError(400, f"faces: not a list of seed face indices; {shape}")
    if not all(type(face) is int for face in faces):
        raise RequestError(400, f"faces: seed face indices are integers; {shape}")
    return label, list(dict.fromkeys(faces))


def _params_request(body: Any) -> dict[str, Any]:
    if not isinstance(body, dict):
        raise RequestError(400, 'send {"param name": number, ...}')
    return body


def _page_headers(html: str) -> dict[str, str]:
    """The page may run its own inline script (by its hash) and talk to this server only;
    no other page may frame it."""
    script = re.search(r"<script>(.*?)</script>", html, re.S)
    if script is None:
        raise RuntimeError("the viewer template lost its inline <script>")
    digest = base64.b64encode(hashlib.sha256(script.group(1).encode()).digest()).decode()
    policy = (
        f"default-src 'none'; script-src 'sha256-{digest}'; style-src 'unsafe-inline'; "
        "connect-src 'self'; img-src 'self' data:; base-uri 'none'; form-action 'none'; "
        "frame-ancestors 'none'"
    )
    return {"Content-Security-Policy": policy, "X-Frame-Options": "DENY"}


def make_server(session: Session, port: int = 0, limits: Limits | None = None) -> LoopbackServer:
    """The page's HTTP server on 127.0.0.1:`port` (0: any free port); not yet serving."""

    def _page() -> Reply:
        return Reply(HTTPStatus.OK, viewer_page, "text/html; charset=utf-8", page_headers)

    def _mesh(which: str) -> Reply:
        blob = session.payload(which)
        if blob is None:
            return json_reply({"ok": False, "error": "no good run yet"}, HTTPStatus.NOT_FOUND)
        return Reply(HTTPStatus.OK, blob, "application/octet-stream")

    def _params(body: Any) -> None:
        try:
            session.set_params(_params_request(body))
        except ValueError as error:
            raise RequestError(HTTPStatus.BAD_REQUEST, str(error)) from None

    def _paint(body: Any) -> None:
        label, faces = _paint_request(body)
        try:
            session.paint(label, faces)
        except PaintBlockError as error:
            raise RequestError(HTTPStatus.CONFLICT, str(error)) from None
        except ValueError as error:
            raise RequestError(HTTPStatus.BAD_REQUEST, str(error)) from None
        except OSError as error:
            raise RequestError(
                HTTPStatus.INTERNAL_SERVER_ERROR,
                f"could not rewrite {session.path}: {error.strerror or error}",
            ) from None

    server = LoopbackServer(
        port,
        pages={
            "/": _page,
            "/state": lambda: json_reply(session.state()),
            "/mesh/result": lambda: _mesh("result"),
            "/mesh/seed": lambda: _mesh("seed"),
        },
        actions={"/params": _params, "/paint": _paint},
        limits=limits,
        log=session._say if session.log is not None else None,
    )
    config = {"mode": "live", "edges": "auto", "token": server.token, "token_header": TOKEN_HEADER}
    viewer_page = page(f"facelsys watch: {session.path.name}", config).encode()
    page_headers = _page_headers(viewer_page.decode())
    return server


@contextmanager
def serving(
    session: Session, port: int = 0, limits: Limits | None = None
) -> Iterator[LoopbackServer]:
    """Serve `session` from a background thread for the `with` block (the session started
    too). However the block ends, everything started is stopped and joined: the accept
    loop, every worker and open connection, the session's run and poll threads."""
    server = make_server(session, port, limits)
    accepting = threading.Thread(
        target=server.serve_forever, kwargs={"poll_interval": 0.05}, name="facelsys-serve"
    )
    try:
        accepting.start()
        session.start()
        yield server
    finally:
        try:
            if accepting.ident is not None:
                server.shutdown()
                accepting.join()
        finally:
            server.server_close()
            session.stop()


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
    server = _bind(session, args.port)
    session.start()
    print(f"watching {args.file}: open {server.url} (Ctrl-C stops)", flush=True)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        session.stop()
    return 0


def _bind(session: Session, port: int) -> LoopbackServer:
    """The server on `port`, or a PortError that says what to do instead."""
    if not 0 <= port <= 65535:
        raise PortError(f"--port {port}: a port is 1..65535 (or 0 for any free port)")
    try:
        return make_server(session, port)
    except OSError as error:
        if error.errno == errno.EADDRINUSE:
            raise PortError(
                f"port {port} on 127.0.0.1 is in use (another facelsys watch?); choose "
                f"another with --port N (e.g. --port {port + 1 if port < 65535 else 8765}) "
                "or --port 0 for any free port"
            ) from None
        if error.errno == errno.EACCES:
            raise PortError(
                f"port {port} on 127.0.0.1 needs privileges this user has not; choose one "
                "above 1023 with --port N, or --port 0 for any free port"
            ) from None
        raise
