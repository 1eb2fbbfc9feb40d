"""Helpers of the `facelsys watch` tests: a watched rule file served on loopback, a real HTTP
client of it, a raw one (any header, any byte), and the check that nothing is left running.

Every server a test starts goes through `facelsys.watch.session.serving`, which stops and joins the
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

from facelsys.watch.server import TOKEN_HEADER, Limits, LoopbackServer
from facelsys.watch.session import Session, serving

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
TEST_LIMITS = Limits(idle_seconds=0.5, request_seconds=2.0, send_seconds=10.0)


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
