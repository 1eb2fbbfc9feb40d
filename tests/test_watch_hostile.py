"""`facelsys watch` under hostile requests: other sites (CSRF, DNS rebinding), malformed and
oversized bodies, slow clients, concurrent paints, and rule files whose bytes must survive a
paint (odd line breaks, symlinks). Every refused request leaves the rule file's bytes as
they were and is answered JSON."""

from __future__ import annotations

import json
import os
import select
import socket
import threading
import time
import urllib.error
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import browser
import pytest
from hypothesis import given
from hypothesis import strategies as st
from watching import (
    TEST_LIMITS,
    Client,
    nothing_left,
    parse_answer,
    read_all,
    save,
    wait,
    watched_cube,
    watching,
)

from facelsys.driver import compile_program
from facelsys.viewer.paint_lines import BEGIN, END, painted_faces, with_painted_faces
from facelsys.watch.server import TOKEN_HEADER, Limits
from facelsys.watch.session import Session

PAINT = json.dumps({"label": "Roof", "faces": [0]}).encode()


@pytest.fixture(autouse=True)
def _nothing_left() -> Iterator[None]:
    with nothing_left():
        yield


@pytest.fixture
def watched(tmp_path: Path) -> Iterator[tuple[Path, Client]]:
    with watched_cube(tmp_path) as (program, client):
        client.settled()
        yield program, client


def _error_of(body: bytes) -> str:
    answer = json.loads(body)
    assert answer["ok"] is False and isinstance(answer["error"], str) and answer["error"]
    return answer["error"]


# -- who may ask -------------------------------------------------------------------------------
EVIL = "http://evil.example"
REFUSED_POSTS = {
    # curl -H 'Origin: http://evil.example' -H 'Content-Type: text/plain' -d '{...}'
    "curl-style cross-origin": (
        {"Origin": EVIL, "Content-Type": "text/plain", TOKEN_HEADER: None},
        403,
    ),
    "another origin, even with the token": ({"Origin": EVIL}, 403),
    "another port of loopback": ({"Origin": "http://127.0.0.1:1"}, 403),
    "an opaque origin": ({"Origin": "null"}, 403),
    "a browser's cross-site fetch": ({"Origin": None, "Sec-Fetch-Site": "cross-site"}, 403),
    "a same-site page on another port": ({"Origin": None, "Sec-Fetch-Site": "same-site"}, 403),
    "no token": ({TOKEN_HEADER: None}, 403),
    "a wrong token": ({TOKEN_HEADER: "guessed"}, 403),
    "text/plain (a form, a no-cors fetch)": ({"Content-Type": "text/plain"}, 415),
    "a urlencoded form": ({"Content-Type": "application/x-www-form-urlencoded"}, 415),
    "a multipart form": ({"Content-Type": "multipart/form-data; boundary=x"}, 415),
    "no content type": ({"Content-Type": None}, 415),
    "JSON in another charset": ({"Content-Type": "application/json; charset=utf-16"}, 415),
    "a rebound name": ({"Host": "evil.example", "Origin": None}, 403),
    "a rebound name on the port": ({"Host": "evil.example:{port}", "Origin": None}, 403),
    "loopback on another port": ({"Host": "127.0.0.1:1", "Origin": None}, 403),
    "no Host": ({"Host": None, "Origin": None}, 403),
}


@pytest.mark.parametrize("case", list(REFUSED_POSTS))
def test_a_paint_from_anyone_but_the_page_is_refused(
    watched: tuple[Path, Client], case: str
) -> None:
    program, client = watched
    headers, status = REFUSED_POSTS[case]
    headers = {k: v.format(port=client.port) if v else v for k, v in headers.items()}
    before = program.read_bytes()
    answer = client.request("POST", "/paint", headers, PAINT)
    assert answer[0] == status, answer
    _error_of(answer[2])
    assert program.read_bytes() == before
    assert client.request("POST", "/paint", {}, PAINT)[0] == 200  # the page's own is taken
    assert program.read_bytes() != before


def test_two_hosts_in_one_request_are_refused(watched: tuple[Path, Client]) -> None:
    program, client = watched
    before = program.read_bytes()
    port = client.port
    head = (
        f"POST /paint HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nHost: evil.example\r\n"
        f"Content-Type: application/json\r\n{TOKEN_HEADER}: {client.token}\r\n"
        f"Content-Length: {len(PAINT)}\r\n\r\n"
    )
    assert client.raw(head.encode() + PAINT)[0] == 403
    assert program.read_bytes() == before


@pytest.mark.parametrize("route", ["/", "/state", "/mesh/result", "/mesh/seed", "/nowhere"])
@pytest.mark.parametrize("host", ["evil.example", "evil.example:{port}", "127.0.0.1:1", None])
def test_a_rebound_name_gets_neither_page_nor_state_nor_mesh(
    watched: tuple[Path, Client], route: str, host: str | None
) -> None:
    _, client = watched
    host = host.format(port=client.port) if host else None
    status, headers, body = client.request("GET", route, {"Host": host, "Origin": None})
    assert status == 403 and headers["content-type"] == "application/json"
    assert client.token not in body.decode() and "cube.flsys" not in _error_of(body)
    assert client.request("GET", route, {"Origin": None})[0] in (200, 404)  # its own: served


def test_gets_from_another_site_are_refused_navigations_taken(
    watched: tuple[Path, Client],
) -> None:
    _, client = watched
    assert client.request("GET", "/state", {"Origin": EVIL})[0] == 403
    for site in ("cross-site", "same-site"):
        fetched = {"Origin": None, "Sec-Fetch-Site": site, "Sec-Fetch-Mode": "cors"}
        assert client.request("GET", "/state", fetched)[0] == 403
        navigated = {"Origin": None, "Sec-Fetch-Site": site, "Sec-Fetch-Mode": "navigate"}
        assert client.request("GET", "/", navigated)[0] == 200  # a link to the page works


def test_the_page_carries_its_token_and_may_not_be_framed(watched: tuple[Path, Client]) -> None:
    _, client = watched
    status, headers, body = client.request("GET", "/", {"Origin": None})
    assert status == 200 and client.token in body.decode() and len(client.token) >= 32
    policy = headers["content-security-policy"]
    assert "frame-ancestors 'none'" in policy and "connect-src 'self'" in policy
    assert headers["x-frame-options"] == "DENY"
    state = client.request("GET", "/state", {"Origin": None})
    assert state[1]["cross-origin-resource-policy"] == "same-origin"
    assert client.token not in state[2].decode()


class _AttackerPage(BaseHTTPRequestHandler):
    """Another site's page that tries to paint into the watched file."""

    html = ""

    def do_GET(self) -> None:
        body = self.html.encode()
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format: str, *args: Any) -> None:
        pass


def test_a_page_of_another_site_in_a_real_browser_cannot_paint(
    watched: tuple[Path, Client], monkeypatch: pytest.MonkeyPatch
) -> None:
    """evil.example (resolved to loopback, as DNS rebinding would) posts a text/plain form,
    a no-cors fetch and a JSON fetch at the watch server, then loads it by its own name."""
    program, client = watched
    before = program.read_bytes()
    target = f"http://127.0.0.1:{client.port}/paint"
    _AttackerPage.html = f"""<!doctype html><body>
<form id="form" method="POST" action="{target}" enctype="text/plain">
<input name='{{"label":"Roof","faces":[1],"x":"' value='"}}'></form>
<script>
window.tries = Promise.allSettled([
  fetch("{target}", {{ method: "POST", mode: "no-cors", headers: {{ "Content-Type":
    "text/plain" }}, body: JSON.stringify({{ label: "Roof", faces: [2] }}) }}),
  fetch("{target}", {{ method: "POST", headers: {{ "Content-Type": "application/json" }},
    body: JSON.stringify({{ label: "Roof", faces: [3] }}) }}),
]).then((all) => all.map((r) => r.status));
</script></body>"""
    attacker = ThreadingHTTPServer(("127.0.0.1", 0), _AttackerPage)
    serving = threading.Thread(target=attacker.serve_forever, kwargs={"poll_interval": 0.05})
    serving.start()
    rules = "--host-resolver-rules=MAP evil.example 127.0.0.1"
    monkeypatch.setattr(browser, "ARGS", [*browser.ARGS, rules])
    try:
        with browser.chromium() as chromium:
            page = chromium.new_page()
            page.goto(f"http://evil.example:{attacker.server_address[1]}/")
            outcomes = page.evaluate("window.tries")
            assert outcomes[1] == "rejected"  # the JSON fetch's preflight is not answered
            with page.expect_navigation() as navigation:
                page.evaluate("document.getElementById('form').submit()")
            assert navigation.value.status == 403  # the form reached the server: refused
            rebound = page.goto(f"http://evil.example:{client.port}/")
            assert rebound.status == 403 and client.token not in rebound.text()
    finally:
        attacker.shutdown()
        attacker.server_close()
        serving.join()
    assert program.read_bytes() == before


# -- how much ----------------------------------------------------------------------------------
def test_an_oversized_body_is_refused_before_it_is_read(watched: tuple[Path, Client]) -> None:
    """A declared 100 MB body is answered 413 before a byte of it is sent."""
    program, client = watched
    before = program.read_bytes()
    head = (
        f"POST /paint HTTP/1.1\r\nHost: 127.0.0.1:{client.port}\r\n"
        f"Content-Type: application/json\r\n{TOKEN_HEADER}: {client.token}\r\n"
        "Content-Length: 100000000\r\n\r\n"
    )
    with socket.create_connection(("127.0.0.1", client.port), timeout=10) as sock:
        sock.sendall(head.encode())
        status, _, body = parse_answer(read_all(sock))
    assert status == 413 and "at most 1,048,576" in _error_of(body)
    assert program.read_bytes() == before


@pytest.mark.parametrize(
    ("headers", "status"),
    [
        ({"Content-Length": None}, 411),
        ({"Content-Length": None, "Transfer-Encoding": "chunked"}, 411),
        ({"Transfer-Encoding": "chunked"}, 411),
        ({"Content-Length": "-1"}, 400),
        ({"Content-Length": "0x20"}, 400),
        ({"Content-Length": "1" * 40}, 400),
    ],
)
def test_a_body_needs_one_plain_content_length(
    watched: tuple[Path, Client], headers: dict[str, str | None], status: int
) -> None:
    program, client = watched
    before = program.read_bytes()
    answer = client.request("POST", "/paint", headers, PAINT)
    assert answer[0] == status, answer
    _error_of(answer[2])
    assert program.read_bytes() == before


MALFORMED = {
    "not JSON": b"{",
    "empty": b"",
    "not UTF-8": b'{"label": "\xff", "faces": [0]}',
    "a list": b"[0]",
    "a string": b'"paint"',
    "label a number": b'{"label": 5, "faces": [0]}',
    "label a list": b'{"label": ["Roof"], "faces": [0]}',
    "label an object": b'{"label": {"a": 1}, "faces": [0]}',
    "faces a number": b'{"label": "Roof", "faces": 5}',
    "faces an object": b'{"label": "Roof", "faces": {"0": 1}}',
    "faces empty": b'{"label": "Roof", "faces": []}',
    "faces missing": b'{"label": "Roof"}',
    "a face true": b'{"label": "Roof", "faces": [true]}',
    "a face a float": b'{"label": "Roof", "faces": [1.0]}',
    "a face out of range": b'{"label": "Roof", "faces": [6]}',
    "a face negative": b'{"label": "Roof", "faces": [-1]}',
    "a huge face": b'{"label": "Roof", "faces": [' + b"9" * 4000 + b"]}",
    "a face past int's digits": b'{"label": "Roof", "faces": [' + b"9" * 5000 + b"]}",
    "a face 1e400": b'{"label": "Roof", "faces": [1e400]}',
    "a face NaN": b'{"label": "Roof", "faces": [NaN]}',
    "an unknown label": b'{"label": "Nope", "faces": [0]}',
    "another key": b'{"label": "Roof", "faces": [0], "file": "/etc/passwd"}',
    "deep nesting": b'{"label": "Roof", "faces": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
    "deep objects": b'{"faces": ' + b'{"a":' * 50_000 + b"0" + b"}" * 50_000 + b"}",
}
MALFORMED_PARAMS = {
    "a list": b"[1]",
    "true": b'{"h": true}',
    "a string": b'{"h": "1"}',
    "null": b'{"h": null}',
    "a list value": b'{"h": [1]}',
    "Infinity": b'{"h": Infinity}',
    "NaN": b'{"h": NaN}',
    "1e400": b'{"h": 1e400}',
    "a huge integer": b'{"h": ' + b"9" * 400 + b"}",
    "an unknown param": b'{"width": 1}',
    # h is declared in 0.1 .. 2: refused as -D refuses it, not answered ok and run to fail
    "above the range": b'{"h": 99}',
    "below the range": b'{"h": 0.05}',
    "deep nesting": b'{"h": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
}


@pytest.mark.parametrize(
    ("route", "case"),
    [("/paint", case) for case in MALFORMED] + [("/params", case) for case in MALFORMED_PARAMS],
)
def test_a_malformed_body_gets_a_json_4xx(
    watched: tuple[Path, Client], route: str, case: str
) -> None:
    program, client = watched
    before = program.read_bytes()
    body = (MALFORMED if route == "/paint" else MALFORMED_PARAMS)[case]
    status, headers, answer = client.request("POST", route, {}, body)
    assert status == 400 and headers["content-type"] == "application/json", (status, answer)
    _error_of(answer)
    assert program.read_bytes() == before
    assert client.state()["overrides"] == {}


def test_a_crash_in_a_handler_is_answered_500(
    watched: tuple[Path, Client], monkeypatch: pytest.MonkeyPatch
) -> None:
    _, client = watched

    def broken(self: Session) -> dict[str, Any]:
        raise RecursionError("maximum recursion depth exceeded")

    monkeypatch.setattr(Session, "state", broken)
    status, headers, body = client.request("GET", "/state", {"Origin": None})
    assert status == 500 and headers["content-type"] == "application/json"
    assert "RecursionError" in _error_of(body)
    monkeypatch.undo()
    assert client.request("GET", "/state", {"Origin": None})[0] == 200


@pytest.mark.parametrize(
    "request_line",
    [b"GET /state HTTP/1.1\r\nX" + b"y" * 70_000, b"BREW /pot HTTP/1.1", b"GET\x00 / HTTP/9.9"],
)
def test_a_malformed_request_is_answered_json(
    watched: tuple[Path, Client], request_line: bytes
) -> None:
    _, client = watched
    status, headers, body = client.raw(request_line + b"\r\n\r\n")
    assert 400 <= status < 600 and headers["content-type"] == "application/json"
    _error_of(body)


# -- slow clients and many ---------------------------------------------------------------------
def test_a_slow_client_blocks_no_one_and_is_dropped(tmp_path: Path) -> None:
    program = tmp_path / "cube.flsys"
    save(program, "seed cube\nlabel Body\n")
    with (
        watching(program, Limits(idle_seconds=3, request_seconds=6)) as (_, client),
        socket.create_connection(("127.0.0.1", client.port), timeout=30) as slow,
    ):
        slow.sendall(f"GET /state HTTP/1.1\r\nHost: 127.0.0.1:{client.port}\r\nX-Ha".encode())
        for _ in range(5):  # others are answered meanwhile
            assert client.state()["version"] == 1
        assert not select.select([slow], [], [], 0)[0]  # while the slow one still waits
        status, _, body = parse_answer(read_all(slow))  # until the server gives up on it
    assert status == 408 and "too slow" in _error_of(body)


def test_a_client_that_sends_nothing_is_answered_408(watched: tuple[Path, Client]) -> None:
    """Silent past the idle limit before its request line: a 408, not a closed connection
    (http.server's logging of the answer wanted a request line that was never read)."""
    _, client = watched
    with socket.create_connection(("127.0.0.1", client.port), timeout=30) as silent:
        status, _, body = parse_answer(read_all(silent))
    assert status == 408 and "too slow" in _error_of(body)
    assert client.state()["version"] == 1


def test_a_trickling_client_is_dropped_at_the_request_deadline(
    watched: tuple[Path, Client],
) -> None:
    """One byte at a time, each well within the idle timeout: the whole request still has a
    deadline, and the client is cut off before it is done."""
    _, client = watched
    trickle = f"GET /state HTTP/1.1\r\nHost: 127.0.0.1:{client.port}\r\n" + "X-Pad: x\r\n" * 30
    sent, data = 0, b""
    with socket.create_connection(("127.0.0.1", client.port), timeout=30) as slow:
        try:
            for byte in trickle.encode():
                slow.sendall(bytes([byte]))
                sent += 1
                time.sleep(TEST_LIMITS.idle_seconds / 10)
            data = read_all(slow)
        except (BrokenPipeError, ConnectionResetError):
            pass
    assert sent < len(trickle)  # cut off long before it was done
    assert data == b"" or parse_answer(data)[0] == 408
    assert client.state()["version"] == 1


def test_past_the_pool_and_its_queue_a_client_is_answered_503(tmp_path: Path) -> None:
    program = tmp_path / "cube.flsys"
    save(program, "seed cube\nlabel Body\n")
    limits = Limits(idle_seconds=30, request_seconds=30, workers=2, backlog=2, streams=1)
    with watching(program, limits) as (_, client):

        def refused() -> bool:
            """One more connection is answered 503 (one left waiting takes a place in the
            queue, so the next one is surely refused)."""
            try:
                return client.raw(b"GET /state HTTP/1.0\r\n\r\n", timeout=1.0)[0] == 503
            except (TimeoutError, ConnectionResetError, BrokenPipeError):
                return False

        held = []
        try:
            for _ in range(5):  # three taken by the workers (one kept for a stream), two waiting
                held.append(socket.create_connection(("127.0.0.1", client.port), timeout=30))
                held[-1].sendall(b"GET /state HTTP/1.1\r\n")
            wait(refused, "a 503")  # the next ones are refused at once
        finally:
            for sock in held:
                sock.close()

        def answers() -> bool:
            try:
                return client.state()["version"] == 1
            except urllib.error.HTTPError as error:
                if error.code != 503:  # refused while the queue drains: asked again
                    raise
                return False

        wait(answers, "the server to answer again")


def test_concurrent_paints_all_land(tmp_path: Path) -> None:
    """48 paints at once, one seed face each: every one acknowledged is in the file."""
    program = tmp_path / "torus.flsys"
    save(program, "seed torus(8, 8)\ngenerations 0\nlabel Body\nlabel Roof #e03c28\n")
    with watching(program) as (_, client):
        assert client.state()["error"] is None and client.header("seed")["faces"] == 64
        statuses: list[int] = []
        start = threading.Barrier(48)

        def paint(face: int) -> None:
            start.wait()
            statuses.append(client.post("paint", {"label": "Roof", "faces": [face]})[0])

        painters = [threading.Thread(target=paint, args=(f,)) for f in range(48)]
        for painter in painters:
            painter.start()
        for painter in painters:
            painter.join()
    assert statuses == [200] * 48
    assert painted_faces(program.read_text()) == dict.fromkeys(range(48), "Roof")
    assert [p.name for p in tmp_path.iterdir()] == ["torus.flsys"]  # no temporary left


# -- the rule file's bytes ---------------------------------------------------------------------
ODD = (
    "# a cube\f with a form feed; this comment goes on\u2028past U+2028\n"
    "seed\fcube\r\n"
    "label Body #c8c8c8\r\n"
    "label Roof #e03c28\r"  # a lone CR ends a line, as in the compiler's universal newlines
    "# off for now\u2028rule Body -> extrude(height: 5)\n"  # one comment: U+2028 ends no line
    "# and this\frule Body -> extrude(height: 6)\x0b\x1c\x85\n"  # nor does a form feed
    "paint Body\n"
)
MOVED_BLOCK = (
    f"{BEGIN} on seed cube (6 faces); facelsys watch rewrites this block\r\n"
    "paint Roof where face == 1\r\n"
    f"{END}\r\n"
)
AFTER = "# after the block\u2028\x85\x1c still this line\n\f\n# the last line, no newline"


def _rules(program: Path) -> int:
    return len(compile_program(program).program.rules)


def test_a_paint_keeps_every_byte_outside_the_block(watched: tuple[Path, Client]) -> None:
    program, client = watched
    save(program, ODD.encode())
    assert client.settled()["error"] is None and _rules(program) == 0
    assert client.post("paint", {"label": "Roof", "faces": [2]})[0] == 200
    once = program.read_bytes()
    assert once.startswith(ODD.encode()) and _rules(program) == 0  # the comment stays one
    assert painted_faces(once.decode()) == {2: "Roof"}

    save(program, (ODD + MOVED_BLOCK + AFTER).encode())  # the user moved the block up
    client.settled()
    assert client.post("paint", {"label": "Roof", "faces": [3, 4]})[0] == 200
    twice = program.read_bytes()
    assert twice.startswith(ODD.encode()) and twice.endswith(AFTER.encode())
    middle = twice[len(ODD.encode()) : -len(AFTER.encode())].decode()
    assert middle.endswith(f"{END}\r\n") and "\n" not in middle.replace("\r\n", "")
    assert painted_faces(twice.decode()) == {1: "Roof", 3: "Roof", 4: "Roof"}
    assert _rules(program) == 0


def test_a_paint_keeps_bytes_that_are_not_utf8(watched: tuple[Path, Client]) -> None:
    program, client = watched
    raw = b"seed cube\nlabel Body\nlabel Roof\n# \xff\xfe not UTF-8\n"
    save(program, raw)
    client.settled()
    assert client.post("paint", {"label": "Roof", "faces": [0]})[0] == 200
    assert program.read_bytes().startswith(raw)


def test_a_symlinked_rule_file_stays_a_symlink_and_its_target_is_painted(
    tmp_path: Path,
) -> None:
    real = tmp_path / "real"
    real.mkdir()
    target = real / "cube.flsys"
    target.write_text("seed cube\nlabel Body\nlabel Roof #e03c28\n")
    target.chmod(0o640)
    link = tmp_path / "cube.flsys"
    link.symlink_to(os.path.join("real", "cube.flsys"))
    with watching(link) as (_, client):
        assert client.post("paint", {"label": "Roof", "faces": [5]})[0] == 200
        assert client.settled()["error"] is None
    assert link.is_symlink() and os.readlink(link) == os.path.join("real", "cube.flsys")
    assert painted_faces(target.read_text()) == {5: "Roof"}
    assert target.stat().st_mode & 0o777 == 0o640
    assert sorted(p.name for p in real.iterdir()) == ["cube.flsys"]  # no temporary left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cube.flsys", "real"]


# the alphabet has no ">" or "<", so no block marker can appear by chance
_LINES = st.text(alphabet="ab #\r\n\f\t\u2028\x85\x0b\x1c", max_size=60)


@given(before=_LINES, after=_LINES, block=st.booleans(), crlf=st.booleans())
def test_with_painted_faces_keeps_every_byte_outside_the_block(
    before: str, after: str, block: bool, crlf: bool
) -> None:
    newline = "\r\n" if crlf else "\n"
    if not block:
        painted = with_painted_faces(before, [3], "Roof", "cube")
        assert painted.startswith(before) and painted_faces(painted) == {3: "Roof"}
        return
    before = before if before.endswith("\n") or not before else before + "\n"
    text = before + f"{BEGIN} x{newline}paint Body where face == 1{newline}{END}{newline}" + after
    painted = with_painted_faces(text, [3], "Roof", "cube")
    assert painted.startswith(before) and painted.endswith(after)
    assert painted_faces(painted) == {1: "Body", 3: "Roof"}
    erased = with_painted_faces(painted, [1, 3], None, "cube")
    assert erased == before + after
