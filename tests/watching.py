"""Helpers of the `facelsys watch` tests: a watched rule file served on loopback, a real HTTP
client of it, a raw one (any header, any byte), and the check that nothing is left running.

Every server a test starts goes through `facelsys.watch.routes.serving`, which stops and joins the
accept loop, the worker pool, every open connection and the session's threads however the
test ends (an assertion, a timeout, an exception); `nothing_left` fails a test after which a
facelsys thread is still alive.
"""

from __future__ import annotations

import json
import os
import re
import socket
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from facelsys.watch.routes import serving
from facelsys.watch.server import TOKEN_HEADER, Limits, LoopbackServer
from facelsys.watch.session import Session

PROGRAM = """\
# a cube whose Body faces grow, the Roof faces stay
import "colours.flsys"
seed cube
generations 1
param h = 0.5 in 0.1 .. 2
paint Body   # every seed face starts as Body
rule Body -> extrude(height: h * size) { sides: Side }
"""
COLOURS = """\
label Body #c8c8c8
label Roof #e03c28
label Side #2850e0
"""
# short waits, so the slow-client tests end soon; generous enough for a loaded machine
# Short enough that slow-client tests end fast, long enough that a test's own client, on a
# loaded CI machine, sends its request line within the idle limit.
TEST_LIMITS = Limits(idle_seconds=2.0, request_seconds=4.0, send_seconds=10.0)


def save(path: Path, text: str | bytes) -> None:
    """Save as many editors do (a new file renamed over the old one) in one step the watcher
    sees, its modification time surely later than before."""
    before = path.stat().st_mtime_ns if path.exists() else 0
    fresh = path.with_name(path.name + ".new")
    if isinstance(text, bytes):
        fresh.write_bytes(text)
    else:
        fresh.write_text(text)
    stamp = max(time.time_ns(), before + 10_000_000)
    os.utime(fresh, ns=(stamp, stamp))
    fresh.replace(path)


def wait(condition: Callable[[], Any], what: str, timeout: float = 20.0) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def facelsys_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("facelsys") and t.is_alive()]


@contextmanager
def nothing_left() -> Iterator[None]:
    """After the block, no facelsys thread (server, worker, session) may be left alive: each
    test module's autouse fixture wraps every test in it."""
    before = set(facelsys_threads())
    yield
    left = [t.name for t in facelsys_threads() if t not in before]
    if left:
        pytest.fail(f"threads left running after the test: {left}")


class Client:
    """A real HTTP client of the watch server, sending what the page sends."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.port = int(re.search(r":(\d+)/", url).group(1))
        self._token: str | None = None

    @property
    def token(self) -> str:
        """The token, read from the page as the page's own script reads it."""
        if self._token is None:
            html = self.get("").decode()
            config = re.search(r'id="facelsys-config">(.*?)</script>', html, re.S).group(1)
            self._token = json.loads(config)["token"]
        return self._token

    def get(self, route: str) -> bytes:
        with urllib.request.urlopen(self.url + route, timeout=30) as reply:
            return reply.read()

    def state(self) -> dict[str, Any]:
        return json.loads(self.get("state"))

    def post(self, route: str, data: Any) -> tuple[int, dict[str, Any]]:
        headers = {"Content-Type": "application/json", TOKEN_HEADER: self.token}
        request = urllib.request.Request(self.url + route, json.dumps(data).encode(), headers)
        try:
            with urllib.request.urlopen(request, timeout=30) as reply:
                return reply.status, json.loads(reply.read())
        except urllib.error.HTTPError as error:
            return error.code, json.loads(error.read())

    def header(self, which: str = "result") -> dict[str, Any]:
        blob = self.get(f"mesh/{which}")
        (length,) = np.frombuffer(blob[4:8], "<u4")
        return json.loads(blob[8 : 8 + int(length)])

    def settled(self) -> dict[str, Any]:
        """The state once a run newer than the last one seen (good or not) is published."""
        seen = getattr(self, "runs", 0)

        def ready() -> dict[str, Any] | None:
            state = self.state()
            return state if state["runs"] > seen and not state["building"] else None

        state = wait(ready, f"a run after run {seen}")
        self.runs = state["runs"]
        return state

    # -- raw requests: every header and byte as the test says ---------------------------
    def raw(self, data: bytes, timeout: float = 10.0) -> tuple[int, dict[str, str], bytes]:
        """Send `data` on a new connection, read the answer to its end: status, headers
        (lower-case names), body."""
        with socket.create_connection(("127.0.0.1", self.port), timeout=timeout) as sock:
            sock.sendall(data)
            return parse_answer(read_all(sock))

    def request(
        self,
        method: str,
        route: str,
        headers: dict[str, str | None] | None = None,
        body: bytes = b"",
    ) -> tuple[int, dict[str, str], bytes]:
        """A request with the page's headers (Host, Origin, token, JSON content type), any of
        them replaced by `headers` (None: left out)."""
        base: dict[str, str | None] = {
            "Host": f"127.0.0.1:{self.port}",
            "Origin": f"http://127.0.0.1:{self.port}",
        }
        if method == "POST":
            base |= {
                "Content-Type": "application/json",
                TOKEN_HEADER: self.token,
                "Content-Length": str(len(body)),
            }
        lines = [f"{method} {route} HTTP/1.1"]
        lines += [f"{name}: {value}" for name, value in (base | (headers or {})).items() if value]
        return self.raw(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body)


class EventStream:
    """The page's event stream (GET /events) on a raw socket: its events, as the browser's
    EventSource reads them (comments and `retry` skipped). A context manager."""

    def __init__(self, client: Client, timeout: float = 20.0) -> None:
        self.client, self.timeout = client, timeout
        self.buffer = b""
        self.sock: socket.socket | None = None

    def __enter__(self) -> EventStream:
        self.sock = socket.create_connection(("127.0.0.1", self.client.port), timeout=self.timeout)
        host = f"127.0.0.1:{self.client.port}"
        self.sock.sendall(
            f"GET /events HTTP/1.1\r\nHost: {host}\r\nOrigin: http://{host}\r\n\r\n".encode()
        )
        while b"\r\n\r\n" not in self.buffer:
            self._read()
        head, _, self.buffer = self.buffer.partition(b"\r\n\r\n")
        status, headers, _ = parse_answer(head + b"\r\n\r\n")
        assert status == 200 and headers["content-type"].startswith("text/event-stream"), head
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def _read(self) -> None:
        assert self.sock is not None
        chunk = self.sock.recv(1 << 16)
        if not chunk:
            raise AssertionError("the event stream ended")
        self.buffer += chunk

    def next_event(self) -> tuple[str, Any]:
        while True:
            while b"\n\n" not in self.buffer:
                self._read()
            block, _, self.buffer = self.buffer.partition(b"\n\n")
            fields = dict(
                line.split(": ", 1) for line in block.decode().split("\n") if ": " in line
            )
            if "event" in fields:
                return fields["event"], json.loads(fields["data"])

    def next_state(self) -> dict[str, Any]:
        name, data = self.next_event()
        assert name == "state"
        return data

    def until(self, condition: Callable[[dict[str, Any]], Any]) -> dict[str, Any]:
        """The first state event that meets `condition` (within the stream's timeout)."""
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            state = self.next_state()
            if condition(state):
                return state
        raise AssertionError("timed out waiting for a state event")


def read_all(sock: socket.socket) -> bytes:
    data = b""
    while chunk := sock.recv(1 << 16):
        data += chunk
    return data


def parse_answer(data: bytes) -> tuple[int, dict[str, str], bytes]:
    head, _, body = data.partition(b"\r\n\r\n")
    status_line, *header_lines = head.decode("latin-1").split("\r\n")
    headers = {}
    for line in header_lines:
        name, _, value = line.partition(":")
        headers[name.strip().lower()] = value.strip()
    return int(status_line.split()[1]), headers, body


@contextmanager
def watching(
    program: Path, limits: Limits = TEST_LIMITS, settle: bool = True
) -> Iterator[tuple[LoopbackServer, Client]]:
    """`program` served on a free port for the block; its first run done when `settle`."""
    with serving(Session(program), 0, limits) as server:
        client = Client(server.url)
        if settle:
            client.settled()
        yield server, client


@contextmanager
def watched_cube(tmp_path: Path) -> Iterator[tuple[Path, Client]]:
    """The cube program (and the file it imports) in `tmp_path`, served on a free port."""
    program = tmp_path / "cube.flsys"
    save(tmp_path / "colours.flsys", COLOURS)
    save(program, PROGRAM)
    with watching(program, settle=False) as (_, client):
        yield program, client


# -- the watch page in a browser -----------------------------------------------------------------
def wait_for_page(page: Any, condition: str = "v.ready", timeout: float = 30.0) -> Any:
    """Wait until `condition` (JavaScript over `v`, the page's facelsysViewer) holds; its
    value. Polled through page.evaluate: the watch page's Content-Security-Policy forbids
    the eval that playwright's wait_for_function uses in the page."""
    check = f"(() => {{ const v = window.facelsysViewer; return v && ({condition}); }})()"
    return wait(lambda: page.evaluate(check), f"the viewer: {condition}", timeout)


def faces_on_screen(page: Any, step: int = 20) -> dict[int, list[int]]:
    """Face -> a point of the canvas over it, clear of the panels (the middle of the page)."""
    return {
        int(face): at
        for face, at in page.evaluate(
            f"""() => {{
            const found = new Map();
            const left = document.getElementById("side").getBoundingClientRect().right + 10;
            const right = document.getElementById("right").getBoundingClientRect().left - 10;
            for (let y = 60; y < innerHeight - 60; y += {step})
                for (let x = left; x < right; x += {step}) {{
                    const hit = window.facelsysViewer.pick(x, y);
                    if (hit && !found.has(hit.face)) found.set(hit.face, [x, y]);
                }}
            return [...found.entries()];
        }}"""
        )
    }


def set_generation(page: Any, value: int) -> None:
    """Move the page's generation slider to `value`, as a user's drag ends there."""
    page.evaluate(
        """(value) => {
            const input = document.getElementById("generation");
            input.value = String(value);
            input.dispatchEvent(new Event("input"));
        }""",
        value,
    )
