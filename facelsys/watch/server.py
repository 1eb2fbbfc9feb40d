"""The HTTP server behind `facelsys watch`: loopback only, and wary of what reaches it.

Any page the user has open, and any local program, can send requests to 127.0.0.1, so the
server takes none on trust:

- **who asks.** Every request must name the server itself in `Host` (127.0.0.1:PORT or
  localhost:PORT): a DNS-rebound name such as `evil.example` is refused, so another site can
  never read the page or the meshes. An `Origin` header, when sent, must be the server's own
  origin, and a browser's `Sec-Fetch-Site` must say same-origin (a top-level navigation
  excepted). A state-changing POST also needs the session's random token, which only the
  served page carries (in its config, sent back as `X-Facelsys-Token`), and a `Content-Type:
  application/json`, which no HTML form and no no-cors fetch can send.
- **how much.** A POST needs a `Content-Length` of at most `Limits.max_body` bytes (411 or
  413 otherwise, answered before a byte of the body is read); the request line and headers
  are capped by `http.server` (64 KiB a line, 100 headers). Every read has an idle timeout
  and the whole request a deadline, so a client that sends half a header and waits, or
  trickles a byte at a time, is answered 408 and dropped. Writes go out in chunks, each with
  a timeout.
- **how many.** A fixed pool of worker threads takes accepted connections from a bounded
  queue; past that, a connection is answered 503 at once. An event stream (server-sent
  events, `text/event-stream`) holds its worker for as long as it is open, so the pool has
  `Limits.streams` threads more than `Limits.workers` and at most that many streams are open
  at once (503 beyond): streams never starve ordinary requests. A stream sends only the
  newest event (one it was too slow for is skipped, never queued), a keep-alive comment when
  idle, each chunk within the send timeout, and ends when its client goes away.
  `server_close` ends every stream, shuts down every open connection and joins every thread
  it started.
- **what comes back.** Every answer, errors included, is JSON (`{"ok": false, "error":
  ...}`); a handler that crashes is answered 500, never a dropped connection.

Why the standard library and not a server package: this is a one-user page on loopback, one
small request (or one event stream per open tab) at a time; the defences that matter here
(Host, Origin, token, content type, JSON shapes, the rule file's integrity) are the
application's own in any server, and the rest (timeouts, a bounded pool, bounded bodies,
a capped number of streams) is the few dozen lines below. A dependency for one subcommand
of a geometry library would cost more than it saves. Requests are HTTP/1.0, one per
connection, which keeps the parsing `http.server` does simple.
"""

from __future__ import annotations

import contextlib
import hmac
import io
import json
import queue
import re
import secrets
import selectors
import socket
import socketserver
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, HTTPServer
from typing import Any
from urllib.parse import parse_qsl, urlsplit

TOKEN_HEADER = "X-Facelsys-Token"
# Every answer's, streams too: never cached, never sniffed, never read by another site or
# told where it came from; one request per connection.
ANSWER_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Cross-Origin-Resource-Policy": "same-origin",
    "Referrer-Policy": "no-referrer",
    "Connection": "close",
}


@dataclass(frozen=True)
class Limits:
    """How much one client may take of the server."""

    max_body: int = 1 << 20  # bytes of a POST body
    idle_seconds: float = 5.0  # the longest wait for the next bytes of a request
    request_seconds: float = 10.0  # the longest a whole request (line, headers, body) may take
    send_seconds: float = 10.0  # the longest one chunk of an answer may take to go out
    workers: int = 8  # requests handled at once, besides the event streams
    backlog: int = 64  # accepted connections waiting for a worker; more are answered 503
    streams: int = 6  # event streams open at once (each holds a thread); more are answered 503
    keepalive_seconds: float = 15.0  # an idle stream sends a comment this often
    query_fields: int = 8  # fields of a query string (?g=3&v=2)


@dataclass
class Reply:
    """An answer: status, body and its content type, and any further headers."""

    status: int
    body: bytes
    kind: str = "application/json"
    headers: dict[str, str] = field(default_factory=dict)


def json_reply(data: Any, status: int = HTTPStatus.OK) -> Reply:
    return Reply(status, json.dumps(data).encode())


class RequestError(Exception):
    """A request refused: answered `status` with a JSON error naming `message`."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


Page = Callable[[dict[str, str]], Reply]  # GET route: the query string's fields -> answer
Action = Callable[[Any], Any]  # POST route: the parsed JSON body -> a JSON-able answer or None


def event_text(name: str, data: Any) -> bytes:
    """One server-sent event: its name and its JSON data (one line: JSON has no raw newline)."""
    return f"event: {name}\ndata: {json.dumps(data)}\n\n".encode()


class Broadcast:
    """The newest event of a stream, for any number of listeners.

    `publish` replaces the event and numbers it; a listener asks for the first event after
    the number it has seen, so one too slow for some events gets the newest, and nothing is
    ever queued for it (memory stays one event, however many listeners and however slow)."""

    def __init__(self) -> None:
        self._changed = threading.Condition()
        self._number = 0
        self._event = b""

    def publish(self, event: bytes) -> None:
        with self._changed:
            self._number += 1
            self._event = event
            self._changed.notify_all()

    def wake(self) -> None:
        """Wake every listener without an event (the server is closing)."""
        with self._changed:
            self._changed.notify_all()

    def after(self, seen: int, timeout: float, stop: threading.Event) -> tuple[int, bytes | None]:
        """(number, event) of the newest event when it is not `seen`, waiting at most
        `timeout` seconds; (seen, None) after the wait, or at once when `stop` is set."""
        with self._changed:
            self._changed.wait_for(
                lambda: (self._number != seen and self._number > 0) or stop.is_set(), timeout
            )
            if self._number == seen or self._number == 0 or stop.is_set():
                return seen, None
            return self._number, self._event


class _DeadlineReader(io.RawIOBase):
    """The socket's bytes, each read waiting at most `idle` seconds and none past `deadline`
    (a clock.monotonic time): socket timeouts alone let a client trickle forever."""

    def __init__(self, sock: socket.socket, idle: float, deadline: float) -> None:
        self.sock, self.idle, self.deadline = sock, idle, deadline
        self.expired = False

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        remaining = self.deadline - time.monotonic()
        try:
            if remaining <= 0:
                raise TimeoutError("the request took too long")
            self.sock.settimeout(min(self.idle, remaining))
            return self.sock.recv_into(buffer)
        except TimeoutError:
            self.expired = True
            raise


_LENGTH = re.compile(r"[0-9]{1,18}")


class _Handler(BaseHTTPRequestHandler):
    server: LoopbackServer
    protocol_version = "HTTP/1.0"  # one request per connection
    server_version = "facelsys-watch"
    sys_version = ""

    # -- the connection ------------------------------------------------------------------
    def setup(self) -> None:
        super().setup()
        limits = self.server.limits
        self._reader = _DeadlineReader(
            self.connection, limits.idle_seconds, time.monotonic() + limits.request_seconds
        )
        self._socket_reader, self.rfile = self.rfile, io.BufferedReader(self._reader)
        self._answered = self._body_read = False
        # what http.server sets only once it has read a request line: a client too slow to
        # send one is still answered 408, not dropped by an error in the answer's logging
        self.command = self.requestline = ""

    def finish(self) -> None:
        try:
            super().finish()
        finally:
            self._socket_reader.close()

    def handle(self) -> None:
        super().handle()
        if self._reader.expired and not self._answered:
            with contextlib.suppress(OSError):
                self._write(json_reply(_error("the request was too slow"), 408))
        elif self.command == "POST" and not self._body_read:
            self._linger()

    def _linger(self) -> None:
        """After refusing a POST unread, let the client finish sending (a little of it, for
        a moment) before closing: a close with unread bytes resets the connection, and the
        client may lose the answer."""
        limits = self.server.limits
        deadline = time.monotonic() + min(limits.idle_seconds, 1.0)
        with contextlib.suppress(OSError):
            self.wfile.flush()
            self.connection.shutdown(socket.SHUT_WR)
            drained = 0
            while drained <= limits.max_body and (left := deadline - time.monotonic()) > 0:
                self.connection.settimeout(left)
                chunk = self.connection.recv(1 << 16)
                if not chunk:
                    break
                drained += len(chunk)

    def log_message(self, format: str, *args: Any) -> None:  # no line per request
        pass

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """http.server's own refusals (a malformed request line or headers, an unknown
        method) as JSON too."""
        self.close_connection = True
        text = message or HTTPStatus(code).phrase
        self._write(json_reply(_error(text), code))

    # -- answering -----------------------------------------------------------------------
    def _write(self, reply: Reply) -> None:
        self._answered = True
        self.connection.settimeout(self.server.limits.send_seconds)
        # http.server answers a request it could not read as HTTP/0.9 (a body without
        # status or headers); every answer here is a full one
        self.request_version = "HTTP/1.0"
        self.send_response(reply.status)
        headers = {
            "Content-Type": reply.kind,
            "Content-Length": str(len(reply.body)),
            **ANSWER_HEADERS,
            **reply.headers,
        }
        for name, value in headers.items():
            self.send_header(name, value)
        self.end_headers()
        if self.command != "HEAD":
            body = memoryview(reply.body)
            for start in range(0, len(body), 1 << 20):  # each chunk within send_seconds
                self.wfile.write(body[start : start + (1 << 20)])

    def _answer(self, work: Callable[[], Reply | None]) -> None:
        try:
            reply = work()
            if reply is None:  # answered already (an event stream)
                return
        except RequestError as error:
            reply = json_reply(_error(error.message), error.status)
        except TimeoutError:
            self.close_connection = True
            reply = json_reply(_error("the request was too slow"), 408)
        except Exception as error:  # any crash is answered, never a dropped connection
            failed = f"watch server: {self.command} {self.path} failed"
            self.server.log(f"{failed}\n{traceback.format_exc()}")
            reply = json_reply(_error(f"the server failed: {type(error).__name__}: {error}"), 500)
        self._write(reply)

    def do_GET(self) -> None:
        stream = self.server.streams.get(urlsplit(self.path).path)
        self._answer(self._get if stream is None else lambda: self._stream(stream))

    def do_POST(self) -> None:
        self._answer(self._post)

    # -- the checks ----------------------------------------------------------------------
    def _route(self) -> str:
        if not self.path.startswith("/"):
            raise RequestError(400, "the request target must be a path")
        return urlsplit(self.path).path

    def _check_sender(self, post: bool) -> None:
        """Host for every request; Origin and Sec-Fetch-Site whenever a browser sends them."""
        hosts = self.headers.get_all("Host") or []
        host = hosts[0].strip().lower() if len(hosts) == 1 else None
        if host not in self.server.hosts:
            raise RequestError(
                403,
                f"this server answers only requests to {self.server.url} "
                f"(Host: {', '.join(hosts) or 'none'})",
            )
        origins = self.headers.get_all("Origin")
        if origins is not None and origins != [f"http://{host}"]:
            raise RequestError(403, f"requests from {', '.join(origins)} are not taken")
        site = self.headers.get("Sec-Fetch-Site")
        navigation = not post and self.headers.get("Sec-Fetch-Mode") == "navigate"
        if site is not None and site not in ("same-origin", "none") and not navigation:
            raise RequestError(403, f"requests from another site ({site}) are not taken")

    def _get(self) -> Reply:
        self._check_sender(post=False)
        route = self._route()
        page = self.server.pages.get(route)
        if page is None:
            raise RequestError(404, f"no such page {route}")
        return page(self._query())

    def _query(self) -> dict[str, str]:
        """The query string's fields (each named once, at most `Limits.query_fields`)."""
        most = self.server.limits.query_fields
        try:
            fields = parse_qsl(
                urlsplit(self.path).query, keep_blank_values=True, max_num_fields=most
            )
        except ValueError:
            raise RequestError(400, f"at most {most} query fields are taken") from None
        query = dict(fields)
        if len(query) != len(fields):
            raise RequestError(400, "a query field is named twice")
        return query

    # -- event streams -------------------------------------------------------------------
    def _stream(self, events: Broadcast) -> None:
        """Serve `events` as server-sent events until the client goes away or the server
        closes, holding one of the pool's `Limits.streams` places meanwhile."""
        self._check_sender(post=False)
        self._route()
        server = self.server
        if not server.take_stream_place():
            most = server.limits.streams
            raise RequestError(503, f"{most} event streams are open already; close a page")
        try:
            self._answered = self.close_connection = True
            self.request_version = "HTTP/1.0"
            self.connection.settimeout(server.limits.send_seconds)
            self.send_response(200)
            headers = {"Content-Type": "text/event-stream; charset=utf-8", **ANSWER_HEADERS}
            for name, value in headers.items():
                self.send_header(name, value)
            self.end_headers()
            self._send_events(events)
        except OSError:
            pass  # the client went away, was too slow to take a chunk, or the server closed
        finally:
            server.give_back_stream_place()

    def _send_events(self, events: Broadcast) -> None:
        limits, closing = self.server.limits, self.server.closing
        self.wfile.write(b"retry: 1000\n\n")  # how soon the page's EventSource reconnects
        self.wfile.flush()
        seen, quiet_since = 0, time.monotonic()
        with selectors.DefaultSelector() as hangup:  # readable: the client closed (or misbehaves)
            hangup.register(self.connection, selectors.EVENT_READ)
            while not closing.is_set() and not hangup.select(0):
                seen, event = events.after(seen, min(1.0, limits.keepalive_seconds), closing)
                if event is None and time.monotonic() - quiet_since >= limits.keepalive_seconds:
                    event = b": keep-alive\n\n"
                if event is not None:
                    body = memoryview(event)
                    for start in range(0, len(body), 1 << 20):  # each chunk within send_seconds
                        self.wfile.write(body[start : start + (1 << 20)])
                    self.wfile.flush()
                    quiet_since = time.monotonic()

    def _post(self) -> Reply:
        self._check_sender(post=True)
        route = self._route()
        action = self.server.actions.get(route)
        if action is None:
            raise RequestError(404, f"no such action {route}")
        token = self.headers.get(TOKEN_HEADER, "")
        if not hmac.compare_digest(token.encode(), self.server.token.encode()):
            said = "a wrong" if token else "no"
            raise RequestError(403, f"{said} {TOKEN_HEADER}: only the watch page changes things")
        kind, _, parameters = self.headers.get("Content-Type", "").partition(";")
        charset = re.search(r"charset\s*=\s*\"?([\w-]+)", parameters, re.I)
        if kind.strip().lower() != "application/json" or (
            charset and charset.group(1).lower() not in ("utf-8", "utf8")
        ):
            raise RequestError(415, "send the body as Content-Type: application/json (UTF-8)")
        answer = action(self._read_json())
        return json_reply({"ok": True, **(answer or {})})

    def _read_json(self) -> Any:
        self.close_connection = True
        if self.headers.get("Transfer-Encoding") is not None:
            raise RequestError(411, "send the body with a Content-Length (no Transfer-Encoding)")
        lengths = self.headers.get_all("Content-Length") or []
        if not lengths:
            raise RequestError(411, "send the body with a Content-Length")
        if len(set(lengths)) != 1 or not _LENGTH.fullmatch(lengths[0].strip()):
            raise RequestError(400, f"Content-Length {', '.join(lengths)!r} is not one number")
        length, most = int(lengths[0]), self.server.limits.max_body
        if length > most:
            raise RequestError(413, f"the body is {length:,} bytes; at most {most:,} are taken")
        data = self.rfile.read(length)
        self._body_read = True
        if len(data) < length:
            raise RequestError(400, f"the body ended after {len(data)} of {length} bytes")
        try:
            return json.loads(data.decode("utf-8"), parse_constant=_no_constant)
        except RecursionError:
            raise RequestError(400, "the JSON body is nested too deeply") from None
        except ValueError as error:  # JSONDecodeError, UnicodeDecodeError, huge integers
            raise RequestError(400, f"the body is not JSON: {error}") from None


def _error(text: str) -> dict[str, Any]:
    return {"ok": False, "error": text}


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON has")


class LoopbackServer(HTTPServer):
    """An HTTP server on 127.0.0.1:`port` (0: any free port) answering `pages` (GET path ->
    Reply) and `actions` (POST path -> function of the JSON body) within `limits`.

    `serve_forever` accepts; a pool of `limits.workers` threads answers. `server_close`
    stops everything it started: queued and open connections are shut down, threads joined.
    """

    allow_reuse_address = True
    request_queue_size = 64

    def __init__(
        self,
        port: int,
        pages: dict[str, Page],
        actions: dict[str, Action],
        token: str | None = None,
        limits: Limits | None = None,
        log: Callable[[str], None] | None = None,
        streams: dict[str, Broadcast] | None = None,
    ) -> None:
        self.pages, self.actions = pages, actions
        self.streams = dict(streams or {})
        self.token = token or secrets.token_urlsafe(32)
        self.limits = limits or Limits()
        self.open_streams = 0  # event streams open now, at most `limits.streams`
        self.closing = threading.Event()
        self._log = log
        self._waiting: queue.Queue[tuple[socket.socket, Any] | None] = queue.Queue(
            self.limits.backlog
        )
        self._open: set[socket.socket] = set()
        self._open_lock = threading.Lock()
        self._workers: list[threading.Thread] = []
        super().__init__(("127.0.0.1", port), _Handler)
        self.port = self.server_address[1]
        self.url = f"http://127.0.0.1:{self.port}/"
        names = ("127.0.0.1", "localhost")
        self.hosts = frozenset(
            [f"{name}:{self.port}" for name in names] + (list(names) if self.port == 80 else [])
        )
        for number in range(self.limits.workers + self.limits.streams):
            worker = threading.Thread(target=self._work, name=f"facelsys-http-{number}")
            worker.start()
            self._workers.append(worker)

    def server_bind(self) -> None:
        """Bind without HTTPServer's name lookup of the address (a DNS query for nothing)."""
        socketserver.TCPServer.server_bind(self)
        self.server_name, self.server_port = "127.0.0.1", self.server_address[1]

    def log(self, text: str) -> None:
        if self._log is not None:
            self._log(text)

    def take_stream_place(self) -> bool:
        with self._open_lock:
            if self.open_streams >= self.limits.streams:
                return False
            self.open_streams += 1
            return True

    def give_back_stream_place(self) -> None:
        with self._open_lock:
            self.open_streams -= 1

    def process_request(self, request: Any, client_address: Any) -> None:
        try:
            self._waiting.put_nowait((request, client_address))
        except queue.Full:
            self._refuse(request)

    def _refuse(self, request: socket.socket) -> None:
        body = json.dumps(_error("the server is busy; try again")).encode()
        head = (
            "HTTP/1.0 503 Service Unavailable\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\nRetry-After: 1\r\nConnection: close\r\n\r\n"
        )
        with contextlib.suppress(OSError):
            request.setblocking(False)
            request.send(head.encode() + body)
        self.shutdown_request(request)

    def _work(self) -> None:
        while (item := self._waiting.get()) is not None:
            request, client_address = item
            with self._open_lock:
                self._open.add(request)
            try:
                self.finish_request(request, client_address)
            except OSError:
                pass  # the client went away, or close() shut the connection down
            except Exception:
                self.handle_error(request, client_address)
            finally:
                with self._open_lock:
                    self._open.discard(request)
                self.shutdown_request(request)

    def handle_error(self, request: Any, client_address: Any) -> None:
        """A connection that failed past answering (the client went away mid-answer)."""
        self.log(f"watch server: a connection failed\n{traceback.format_exc()}")

    def server_close(self) -> None:
        super().server_close()  # no more connections accepted
        self.closing.set()
        for events in self.streams.values():  # every stream sees `closing` at once
            events.wake()
        while True:  # queued, never started: closed unanswered
            try:
                item = self._waiting.get_nowait()
            except queue.Empty:
                break
            if item is not None:
                self.shutdown_request(item[0])
        with self._open_lock:
            for request in self._open:  # a read or write blocked in a worker returns at once
                with contextlib.suppress(OSError):
                    request.shutdown(socket.SHUT_RDWR)
        # one None per worker still running, counted before any is put: a worker that takes
        # a None exits, so counting while putting would skip the ones that exited early
        for _ in [worker for worker in self._workers if worker.is_alive()]:
            self._waiting.put(None)
        for worker in self._workers:
            worker.join()
        self._workers = []
