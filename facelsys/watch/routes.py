"""The routes of `facelsys watch`: the HTTP face of a `Session` (facelsys/watch/session.py)
on a `LoopbackServer` (facelsys/watch/server.py), the parsing of every request body, and the
command that serves until Ctrl-C.

    GET  /             the viewer page (live mode: it listens to /events), carrying the token
    GET  /events       server-sent events: `state` (the JSON of /state) whenever it changes
                       (a run starts or ends, an error, the report, the paint history)
    GET  /state        JSON: version of the last good mesh, error text, params and overrides,
                       generations and the kept results, warnings, the report's summary
    GET  /mesh/result  the last good result as a viewer payload (facelsys/viewer/payload.py)
    GET  /mesh/seed    its painted seed (generation 0)
    GET  /mesh/generation?g=K   the last good run after K generations (0..N, or `final`
                       after the `finally` steps), from the kept results, built on demand
    GET  /mesh/provenance?g=K   per face of that mesh: int32 rule that made it (-1: the
                       seed), then int32 generation it was made in (for selecting by rule)
    GET  /report       the printability report of the shown result, faces and all
    POST /check        {"version": V}: make the report of a result too large to check
                       unasked (over LIVE_TRIANGLES triangles)
    POST /params       {"name": value, ...}: param overrides (like -D), re-run at once
    POST /reset        {"params": [name, ...]} (empty: all): the file's values again
    POST /paint        {"label": "Roof" or null, "faces": [face, ...], "generation": K,
                       "version": V}: paint faces of the mesh after K generations (or
                       `final`) of run V (default: seed faces) into the file's painted
                       block, by lineage path past generation 0, re-run at once
    POST /undo, /redo  {}: the painted block as it was before (after) the page's last paint

"""

from __future__ import annotations

import argparse
import base64
import errno
import hashlib
import re
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from http import HTTPStatus
from typing import Any

from facelsys.viewer import page
from facelsys.viewer.paint_lines import PaintBlockError
from facelsys.watch.history import HistoryError
from facelsys.watch.server import (
    TOKEN_HEADER,
    Limits,
    LoopbackServer,
    Reply,
    RequestError,
    json_reply,
)
from facelsys.watch.session import FINAL, PortError, Session

PAINT_KEYS = {"label", "faces", "generation", "version"}


def _paint_request(body: Any) -> tuple[str | None, list[int], Any, Any]:
    """The /paint body's label, faces, generation and version, its shape checked."""
    shape = (
        'send {"label": "Name" or null, "faces": [face index, ...], "generation": K, "version": V}'
    )
    if not isinstance(body, dict) or "faces" not in body or set(body) - PAINT_KEYS:
        raise RequestError(400, shape)
    label, faces = body.get("label"), body["faces"]
    generation, version = body.get("generation", 0), body.get("version")
    if label is not None and not isinstance(label, str):
        raise RequestError(400, f"label: {type(label).__name__}, not a string or null; {shape}")
    if not isinstance(faces, list) or not faces:
        raise RequestError(400, f"faces: not a list of face indices; {shape}")
    if not all(type(face) is int for face in faces):
        raise RequestError(400, f"faces: face indices are integers; {shape}")
    if not (type(generation) is int and generation >= 0) and generation != FINAL:
        raise RequestError(400, f"generation: a number 0..N or {FINAL!r}; {shape}")
    if version is not None and type(version) is not int:
        raise RequestError(400, f"version: the run's number; {shape}")
    return label, list(dict.fromkeys(faces)), generation, version


def _params_request(body: Any) -> dict[str, Any]:
    if not isinstance(body, dict):
        raise RequestError(400, 'send {"param name": number, ...}')
    return body


def _reset_request(body: Any) -> list[str]:
    shape = 'send {"params": [name, ...]} (an empty list: every param)'
    if (
        not isinstance(body, dict)
        or set(body) != {"params"}
        or not isinstance(body["params"], list)
    ):
        raise RequestError(400, shape)
    if not all(isinstance(name, str) for name in body["params"]):
        raise RequestError(400, f"params: names are strings; {shape}")
    return body["params"]


def _empty_request(body: Any) -> None:
    if body != {}:
        raise RequestError(400, "send {}")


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


def _no_field_but(query: dict[str, str], *names: str) -> None:
    extra = set(query) - set(names)
    if extra:
        raise RequestError(HTTPStatus.BAD_REQUEST, f"unknown query field {sorted(extra)[0][:40]!r}")


def make_server(session: Session, port: int = 0, limits: Limits | None = None) -> LoopbackServer:
    """The page's HTTP server on 127.0.0.1:`port` (0: any free port); not yet serving."""

    def _page(query: dict[str, str]) -> Reply:
        return Reply(HTTPStatus.OK, viewer_page, "text/html; charset=utf-8", page_headers)

    def _mesh(which: str, query: dict[str, str]) -> Reply:
        _no_field_but(query, "v")
        blob = session.payload(which)
        if blob is None:
            return json_reply({"ok": False, "error": "no good run yet"}, HTTPStatus.NOT_FOUND)
        return Reply(HTTPStatus.OK, blob, "application/octet-stream")

    def _generation(query: dict[str, str], answer: Callable[[str], Reply]) -> Reply:
        _no_field_but(query, "g", "v")
        if "g" not in query:
            raise RequestError(HTTPStatus.BAD_REQUEST, "ask for a generation: ?g=K")
        try:
            return answer(query["g"])
        except ValueError as error:
            raise RequestError(HTTPStatus.BAD_REQUEST, str(error)) from None
        except LookupError as error:
            raise RequestError(HTTPStatus.NOT_FOUND, str(error)) from None

    def _generation_mesh(query: dict[str, str]) -> Reply:
        return _generation(
            query,
            lambda g: Reply(
                HTTPStatus.OK, session.generation_payload(g), "application/octet-stream"
            ),
        )

    def _provenance(query: dict[str, str]) -> Reply:
        def answer(g: str) -> Reply:
            version, blob = session.provenance(g)
            return Reply(
                HTTPStatus.OK,
                blob,
                "application/octet-stream",
                {"X-Facelsys-Version": str(version)},
            )

        return _generation(query, answer)

    def _params(body: Any) -> None:
        try:
            session.set_params(_params_request(body))
        except ValueError as error:
            raise RequestError(HTTPStatus.BAD_REQUEST, str(error)) from None

    def _reset(body: Any) -> None:
        try:
            session.reset_params(_reset_request(body))
        except ValueError as error:
            raise RequestError(HTTPStatus.BAD_REQUEST, str(error)) from None

    def _file_change(change: Callable[[], Any]) -> Any:
        try:
            return change()
        except (PaintBlockError, HistoryError, LookupError) as error:
            raise RequestError(HTTPStatus.CONFLICT, str(error)) from None
        except ValueError as error:
            raise RequestError(HTTPStatus.BAD_REQUEST, str(error)) from None
        except OSError as error:
            raise RequestError(
                HTTPStatus.INTERNAL_SERVER_ERROR,
                f"could not rewrite {session.path}: {error.strerror or error}",
            ) from None

    def _paint(body: Any) -> dict[str, Any]:
        label, faces, generation, version = _paint_request(body)
        return _file_change(lambda: session.paint(label, faces, generation, version))

    def _check(body: Any) -> None:
        if (
            not isinstance(body, dict)
            or set(body) != {"version"}
            or type(body["version"]) is not int
        ):
            raise RequestError(HTTPStatus.BAD_REQUEST, 'send {"version": V}: the run to check')
        _file_change(lambda: session.check(body["version"]))

    def _undo(body: Any) -> None:
        _empty_request(body)
        _file_change(session.undo)

    def _redo(body: Any) -> None:
        _empty_request(body)
        _file_change(session.redo)

    def _plain(answer: Callable[[], Any]) -> Callable[[dict[str, str]], Reply]:
        def page_of(query: dict[str, str]) -> Reply:
            _no_field_but(query, "v")
            return json_reply(answer())

        return page_of

    server = LoopbackServer(
        port,
        pages={
            "/": _page,
            "/state": _plain(lambda: session.state()),
            "/report": _plain(lambda: session.report()),
            "/mesh/result": lambda query: _mesh("result", query),
            "/mesh/seed": lambda query: _mesh("seed", query),
            "/mesh/generation": _generation_mesh,
            "/mesh/provenance": _provenance,
        },
        actions={
            "/params": _params,
            "/reset": _reset,
            "/paint": _paint,
            "/check": _check,
            "/undo": _undo,
            "/redo": _redo,
        },
        limits=limits,
        log=session._say if session.log is not None else None,
        streams={"/events": session.events},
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
    loop, every worker, stream and open connection, the session's run, poll and check
    threads."""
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
    min_feature = getattr(args, "min_feature", None)
    if min_feature is not None and not min_feature > 0:
        raise ValueError(f"--min-feature must be positive, got {min_feature:g}")
    session = Session(
        args.file,
        defines,
        args.seed,
        args.generations,
        args.max_faces,
        args.png,
        None if args.quiet else sys.stderr,
        min_feature,
        getattr(args, "units", None) or "mm",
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
