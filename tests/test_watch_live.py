"""`facelsys watch` as a live session, through its HTTP API (the page's own requests, no
browser): the pushed event stream, scrubbing generations from the kept results, overrides
that a file edit overtakes, warnings and the printability report, painting generated faces,
and undo and redo of the painted block. The page itself is in tests/test_watch_page.py."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from watching import (
    PROGRAM,
    TEST_LIMITS,
    Client,
    EventStream,
    nothing_left,
    save,
    wait,
    watched_cube,
    watching,
)

from facelsys.driver import prepare
from facelsys.viewer.paint_lines import (
    BEGIN,
    END,
    painted_faces,
    painted_paths,
    with_painted_faces,
)
from facelsys.watch.history import History, HistoryError, edit_of
from facelsys.watch.routes import serving
from facelsys.watch.server import Broadcast, Limits, LoopbackServer, event_text, json_reply
from facelsys.watch.session import Session


@pytest.fixture(autouse=True)
def _nothing_left() -> Iterator[None]:
    with nothing_left():
        yield


@pytest.fixture
def watched(tmp_path: Path) -> Iterator[tuple[Path, Client]]:
    with watched_cube(tmp_path) as (program, client):
        client.settled()
        yield program, client


# -- the event stream ----------------------------------------------------------------------------
def test_the_state_is_pushed_at_once_and_at_every_change(watched: tuple[Path, Client]) -> None:
    program, client = watched
    with EventStream(client) as events:
        first = events.next_state()
        assert first["version"] == 1 and first["error"] is None
        save(program, PROGRAM.replace("generations 1", "generations 2"))
        state = events.until(lambda s: s["version"] == 2 and not s["building"])
        assert state["generations"] == 2 and state["faces"] == 54
        save(program, PROGRAM.replace("extrude(", "extrud("))  # broken: the error is pushed
        broken = events.until(lambda s: s["error"] is not None)
        assert "unknown operator 'extrud'" in broken["error"] and broken["version"] == 2
        save(program, PROGRAM)  # fixed: pushed again
        events.until(lambda s: s["error"] is None and s["version"] == 3)


def test_an_event_stream_takes_the_checks_every_request_takes(
    watched: tuple[Path, Client],
) -> None:
    _, client = watched
    for headers in (
        {"Host": "evil.example", "Origin": None},
        {"Origin": "http://evil.example"},
        {"Origin": None, "Sec-Fetch-Site": "cross-site", "Sec-Fetch-Mode": "cors"},
    ):
        status, answer_headers, body = client.request("GET", "/events", headers)
        assert status == 403 and answer_headers["content-type"] == "application/json"
        assert json.loads(body)["ok"] is False


def test_streams_past_their_cap_are_refused_and_ordinary_requests_still_answered(
    tmp_path: Path,
) -> None:
    program = tmp_path / "cube.flsys"
    save(program, "seed cube\nlabel Body\n")
    limits = Limits(idle_seconds=2, request_seconds=4, workers=2, backlog=4, streams=3)
    with watching(program, limits) as (server, client):
        streams = [EventStream(client) for _ in range(limits.streams)]
        try:
            for stream in streams:
                stream.__enter__()
                assert stream.next_state()["version"] == 1
            for _ in range(20):  # many more: each refused at once, none waits
                status, _headers, body = client.request("GET", "/events", {"Origin": None})
                assert status == 503 and "event streams are open" in json.loads(body)["error"]
            for _ in range(10):  # the workers not held by streams answer the rest
                assert client.state()["version"] == 1
            streams[0].__exit__(None, None, None)  # a page closed: its place is free again
            wait(lambda: server.open_streams == limits.streams - 1, "the closed stream's place")
            with EventStream(client) as again:
                assert again.next_state()["version"] == 1
        finally:
            for stream in streams[1:]:
                stream.__exit__(None, None, None)


def test_a_stream_that_does_not_read_is_dropped_and_blocks_no_one() -> None:
    """A client that never reads its stream (a tiny receive buffer) while big events are
    published: each chunk's send times out, the stream ends, its place is free, and other
    streams and requests go on; memory stays one event (the newest) however slow it is."""
    events = Broadcast()
    limits = Limits(send_seconds=0.5, streams=2, workers=2, keepalive_seconds=0.2)
    server = LoopbackServer(
        0,
        {"/state": lambda query: json_reply({"ok": 1})},
        {},
        limits=limits,
        streams={"/events": events},
    )
    accepting = threading.Thread(
        target=server.serve_forever, kwargs={"poll_interval": 0.05}, name="facelsys-serve"
    )
    accepting.start()
    client = Client(server.url)
    try:
        slow = socket.socket()
        slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        slow.connect(("127.0.0.1", server.port))
        slow.sendall(f"GET /events HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n\r\n".encode())
        wait(lambda: server.open_streams == 1, "the slow stream to open")
        for number in range(600):  # big events until the slow one is dropped (about 30 s at most)
            events.publish(event_text("state", {"n": number, "pad": "x" * 200_000}))
            if server.open_streams == 0:
                break
            assert json.loads(client.get("state")) == {"ok": 1}  # others are served meanwhile
            time.sleep(0.05)
        assert server.open_streams == 0
        with EventStream(client) as reader:  # its place is free: the newest event comes at once
            assert reader.next_state()["n"] == number
        slow.close()
    finally:
        server.shutdown()
        accepting.join()
        server.server_close()


def test_server_close_ends_open_streams_at_once(tmp_path: Path) -> None:
    """A page left open does not hold the server up: closing ends its stream (the keep-alive
    is far off) and joins every thread (the autouse check)."""
    program = tmp_path / "cube.flsys"
    save(program, "seed cube\nlabel Body\n")
    limits = Limits(idle_seconds=2, request_seconds=4, keepalive_seconds=60)
    with watching(program, limits) as (_, client):
        stream = EventStream(client).__enter__()
        assert stream.next_state()["version"] == 1
        started = time.monotonic()
    took = time.monotonic() - started
    with pytest.raises(AssertionError, match="ended"):
        stream.next_event()
    stream.__exit__(None, None, None)
    assert took < limits.keepalive_seconds


# -- scrubbing generations ---------------------------------------------------------------------
SCRUB = """seed cube
generations 3
label A #d04030
label B #3070c0
paint A
param r = 0.25 in 0.05 .. 0.45
rule A -> extrude(height: 0.3 * size, scale: 0.6) { top: A, sides: B }
rule B -> inset(scale: 0.8) { top: A }
finally { corner_cutting(ratio: r) }
"""


def _cold_faces(program: Path, generations: int, final: bool) -> int:
    run = prepare(program, generations=generations)
    mesh = run.built() if final else run.interpreter.run(run.start, generations)
    return mesh.n_faces


def test_every_generation_is_what_a_cold_run_of_that_many_gives(tmp_path: Path) -> None:
    program = tmp_path / "scrub.flsys"
    save(program, SCRUB)
    with watching(program) as (_, client):
        state = client.state()
        assert state["generations"] == 3 and state["final"] is True
        assert state["kept"]["generations"] == [0, 1, 2, 3] and state["kept"]["bytes"] > 0
        for g in range(4):
            header = client.header(f"generation?g={g}")
            assert header["generation"] == g and header["version"] == 1
            assert header["faces"] == _cold_faces(program, g, final=False)
        final = client.header("generation?g=final")
        assert final["faces"] == _cold_faces(program, 3, final=True) == client.header()["faces"]
        assert client.header("seed")["faces"] == 6
        made = client.get("mesh/provenance?g=2")
        faces = client.header("generation?g=2")["faces"]
        rule = np.frombuffer(made, "<i4", faces)
        generation = np.frombuffer(made, "<i4", faces, 4 * faces)
        assert set(rule.tolist()) <= {-1, 0, 1} and generation.max() == 2

        save(program, SCRUB.replace("generations 3", "generations 1"))
        state = client.settled()
        assert state["generations"] == 1
        assert client.request("GET", "/mesh/generation?g=3", {"Origin": None})[0] == 400


BAD_GENERATIONS = [
    "abc",
    "-1",
    "4",
    "1e3",
    "",
    "9" * 40,
    "%00",
    "1.0",
    "%201",
    "+1",
    "finale",
    "final%00",
]


@pytest.mark.parametrize("g", BAD_GENERATIONS)
def test_a_bad_generation_is_a_located_400(watched: tuple[Path, Client], g: str) -> None:
    _, client = watched
    for route in ("/mesh/generation", "/mesh/provenance"):
        status, headers, body = client.request("GET", f"{route}?g={g}", {"Origin": None})
        assert status == 400 and headers["content-type"] == "application/json", (g, body)
        error = json.loads(body)["error"]
        assert "generation" in error and len(error) < 200


@pytest.mark.parametrize(
    "query",
    ["", "?v=1", "?g=1&g=0", "?g=1&x=2", "&".join(["?g=1"] + [f"a{k}=1" for k in range(20)])],
)
def test_a_malformed_generation_query_is_a_400(watched: tuple[Path, Client], query: str) -> None:
    _, client = watched
    status, _headers, body = client.request("GET", f"/mesh/generation{query}", {"Origin": None})
    assert status == 400 and json.loads(body)["ok"] is False


def test_a_generation_the_budget_dropped_says_so(tmp_path: Path) -> None:
    program = tmp_path / "scrub.flsys"
    save(program, SCRUB)
    session = Session(program)
    session.kept.budget = 1  # only the last generation and the final mesh stay
    with serving(session, 0, TEST_LIMITS) as server:
        client = Client(server.url)
        state = client.settled()
        assert state["kept"]["generations"] == [3] and state["kept"]["budget"] == 1
        status, _, body = client.request("GET", "/mesh/generation?g=1", {"Origin": None})
        assert status == 404 and "was not kept" in json.loads(body)["error"]
        assert client.header("generation?g=3")["faces"] == _cold_faces(program, 3, final=False)


# -- params: overrides, reset, the file's word ----------------------------------------------------
def test_an_override_says_so_is_reset_and_yields_to_a_file_edit(
    watched: tuple[Path, Client],
) -> None:
    program, client = watched
    assert client.post("params", {"h": 1.5}) == (200, {"ok": True})
    state = client.settled()
    (h,) = state["params"]
    assert h == {
        "name": "h",
        "value": 1.5,
        "low": 0.1,
        "high": 2.0,
        "file": 0.5,
        "overridden": True,
    }
    assert client.post("reset", {"params": ["h"]}) == (200, {"ok": True})
    state = client.settled()
    assert state["overrides"] == {} and state["params"][0]["value"] == 0.5
    assert not state["params"][0]["overridden"]

    assert client.post("params", {"h": 1.5})[0] == 200
    client.settled()
    save(program, PROGRAM.replace("param h = 0.5", "param h = 0.8"))  # the file says anew
    state = client.settled()
    assert state["overrides"] == {} and state["params"][0]["value"] == 0.8
    assert "the file now says 0.8" in state["notes"][0]
    save(
        program,
        PROGRAM.replace("param h = 0.5", "param h = 0.8").replace("generations 1", "generations 2"),
    )
    assert client.settled()["params"][0]["value"] == 0.8

    assert client.post("params", {"h": 1.2})[0] == 200  # an edit elsewhere keeps an override
    client.settled()
    save(program, PROGRAM.replace("param h = 0.5", "param h = 0.8"))
    state = client.settled()
    assert state["overrides"] == {"h": 1.2} and state["params"][0]["value"] == 1.2
    for body in ({"params": ["nope"]}, {"params": "h"}, {"params": [1]}, {}, []):
        assert client.post("reset", body)[0] == 400


# -- warnings and the printability report ------------------------------------------------------
DENT = """seed cube
generations 2
label Body #c0c0c0
label Dent #e03c28
label Floor #404040
label Unused
paint Body
param d = 1.2 in 0.1 .. 2
rule Body when normal.z > 0.9 -> inset(scale: 0.5) { top: Dent, sides: Floor }
rule Dent -> extrude(height: -d) { top: Floor, sides: Floor }
"""


def test_warnings_and_the_report_reach_the_page_after_the_mesh(tmp_path: Path) -> None:
    program = tmp_path / "dent.flsys"
    save(program, DENT)
    with watching(program) as (_, client):
        state = wait(
            lambda: (s := client.state())["report"] and s["report"]["status"] == "done" and s,
            "the report",
        )
        unused, floor = state["warnings"]
        assert unused["line"] == 6 and "'Unused' is never painted" in unused["message"]
        assert unused["text"].startswith(f"{program}:6:1: warning:") and "^^^" in unused["text"]
        assert floor["line"] == 5 and "Floor" in floor["message"]
        (finding,) = state["report"]["findings"]
        assert finding["check"] == "self_intersection" and finding["kind"] == "defect"
        assert "4 pairs of faces intersect" in finding["message"]
        assert f"the rule at {program}:10 (generation 2)" in finding["message"]
        full = json.loads(client.get("report"))
        assert full["version"] == state["version"] == 1
        assert sorted(full["findings"][0]["faces"]) == sorted(finding["faces"])
        assert max(finding["faces"]) < state["faces"]

        assert client.post("params", {"d": 0.3})[0] == 200  # shallow: printable
        wait(
            lambda: (
                (s := client.state())["version"] == 2
                and s["report"]
                and s["report"]["status"] == "done"
                and s["report"]["findings"] == []
            ),
            "the clean report",
        )


def test_a_paint_line_whose_faces_are_gone_is_a_located_warning_in_the_page(
    tmp_path: Path,
) -> None:
    """An edit that removes the lineage a repaint names: the page lists the run's warning
    (file:line, the path, the generation) beside the compile warnings; the mesh is shown."""
    program = tmp_path / "gone.flsys"
    text = (
        "seed cube\ngenerations 2\nlabel A #ff0000\nlabel B #0000ff\npaint A\n"
        "rule A -> extrude(height: 0.2, scale: 0.5) { top: A }\n"
        "paint B at 1 on 0/sides.2\n"
    )
    save(program, text)
    with watching(program) as (_, client):
        state = wait(lambda: (s := client.state())["version"] and s, "the first run")
        assert state["warnings"] == [] and state["error"] is None
        save(program, text.replace("rule A ->", "rule A when gen > 1 ->"))  # none in gen 1
        state = wait(lambda: (s := client.state())["version"] == 2 and s, "the edited run")
        assert state["error"] is None
        (gone,) = state["warnings"]
        assert gone["line"] == 7 and "0/sides.2" in gone["message"], gone
        assert gone["text"].startswith(f"{program}:7:"), gone


def test_the_report_checks_thin_walls_with_a_min_feature(tmp_path: Path) -> None:
    """`watch --min-feature X`: walls thinner than X are findings too (a floor 0.1 thick)."""
    program = tmp_path / "thin.flsys"
    save(program, DENT.replace("param d = 1.2", "param d = 0.9"))
    with serving(Session(program, min_feature=0.2), 0, TEST_LIMITS) as server:
        client = Client(server.url)
        state = wait(
            lambda: (s := client.state())["report"] and s["report"]["status"] == "done" and s,
            "the report",
        )
    (finding,) = state["report"]["findings"]
    assert finding["check"] == "thin_wall" and "thinner than 0.2 mm" in finding["message"]


def test_a_large_result_is_checked_when_the_page_asks(tmp_path: Path, monkeypatch) -> None:
    from facelsys.watch import session as live

    monkeypatch.setattr(live, "LIVE_TRIANGLES", 10)  # the dent's 28 triangles are "large"
    program = tmp_path / "dent.flsys"
    save(program, DENT)
    with watching(program) as (_, client):
        report = wait(lambda: client.state()["report"], "the report")
        assert report["status"] == "skipped" and report["can_check"]
        assert "not checked yet: 28 triangles" in report["note"]
        for body, code in (({"version": 7}, 409), ({}, 400), ({"version": "1"}, 400)):
            assert client.post("check", body)[0] == code
        assert client.post("check", {"version": 1}) == (200, {"ok": True})
        report = wait(
            lambda: (r := client.state()["report"]) and r["status"] == "done" and r, "the check"
        )
        assert report["findings"][0]["check"] == "self_intersection"
        assert client.post("check", {"version": 1})[0] == 400  # done: nothing to ask


def test_a_report_a_newer_run_overtakes_is_dropped(tmp_path: Path, monkeypatch) -> None:
    """The report of run 1 is slow; run 2 starts meanwhile: run 1's report is never shown,
    run 2's is."""
    from facelsys.printable import AUTO_PAIRS
    from facelsys.watch import session as live

    program = tmp_path / "dent.flsys"
    save(program, DENT)
    gate, entered = threading.Event(), threading.Event()
    checked: list[int] = []
    bounds: list[int | None] = []
    real = live.printability

    def slow(mesh: Any, *args: Any, **kwargs: Any) -> Any:
        checked.append(mesh.n_faces)
        bounds.append(kwargs.get("most"))
        if len(checked) == 1:
            entered.set()
            gate.wait(20)
        return real(mesh, *args, **kwargs)

    monkeypatch.setattr(live, "printability", slow)
    with watching(program) as (_, client):
        entered.wait(20)
        assert client.state()["report"]["status"] == "checking"
        save(program, DENT.replace("generations 2", "generations 1"))  # a newer run
        wait(lambda: client.state()["version"] == 2, "run 2")
        gate.set()
        state = wait(
            lambda: (s := client.state())["report"] and s["report"]["status"] == "done" and s,
            "run 2's report",
        )
        assert state["report"]["version"] == 2 and len(checked) == 2
    # bounded as run's unasked report: a live page never waits for every touching pair
    assert bounds == [AUTO_PAIRS, AUTO_PAIRS]


# -- painting generated faces, undo and redo ----------------------------------------------------
def _arrays(blob: bytes) -> dict[str, np.ndarray]:
    (length,) = np.frombuffer(blob[4:8], "<u4")
    header = json.loads(blob[8 : 8 + int(length)])
    return {
        a["name"]: np.frombuffer(blob, a["dtype"], a["count"], 8 + int(length) + a["offset"])
        for a in header["arrays"]
    }


def test_faces_of_a_generation_are_painted_by_their_lineage_paths(
    watched: tuple[Path, Client],
) -> None:
    program, client = watched
    before = program.read_bytes()
    chosen = [0, 5, 7]
    status, answer = client.post(
        "paint", {"label": "Roof", "faces": chosen, "generation": 1, "version": 1}
    )
    assert (status, answer) == (200, {"ok": True, "generation": 1, "faces": 3, "lines": "paths"})
    text = program.read_text()
    assert program.read_bytes().startswith(before)
    paths = painted_paths(text)
    assert len(paths) == 3 and {at for at, _ in paths} == {1} and set(paths.values()) == {"Roof"}
    state = client.settled()
    assert state["error"] is None and state["history"] == {"undo": 1, "redo": 0}
    header = client.header("generation?g=1")
    roof = [label["name"] for label in header["labels"]].index("Roof")
    labels = _arrays(client.get("mesh/generation?g=1"))["face_label"]
    assert np.flatnonzero(labels == roof).tolist() == chosen  # those faces, and no other
    assert client.header("generation?g=0")["labels"][roof]["faces"] == 0  # the seed: as it was

    # generation 0 is the seed: its faces are painted as seed faces
    assert client.post("paint", {"label": "Roof", "faces": [2], "generation": 0})[0] == 200
    assert (
        painted_faces(program.read_text()) == {2: "Roof"}
        and len(painted_paths(program.read_text())) == 3
    )
    client.settled()
    for body, code in (
        ({"label": "Roof", "faces": [0], "generation": 1, "version": 1}, 409),  # runs ago
        ({"label": "Roof", "faces": [0], "generation": 7}, 400),
        ({"label": "Roof", "faces": [0], "generation": -1}, 400),
        ({"label": "Roof", "faces": [0], "generation": "1"}, 400),
        ({"label": "Roof", "faces": [0], "generation": True}, 400),
        ({"label": "Roof", "faces": [30], "generation": 1}, 400),
        ({"label": "Roof", "faces": [0], "generation": "final"}, 400),  # no finally steps
        ({"label": "Roof", "faces": [0], "version": "2"}, 400),
    ):
        assert client.post("paint", body)[0] == code, body
    assert len(painted_paths(program.read_text())) == 3


def test_undo_and_redo_restore_the_block_and_keep_edits_elsewhere(
    watched: tuple[Path, Client],
) -> None:
    program, client = watched
    original = program.read_bytes()
    assert client.post("undo", {})[0] == 409  # nothing to undo yet
    assert client.post("paint", {"label": "Roof", "faces": [1]})[0] == 200
    once = program.read_bytes()
    client.settled()
    assert client.post("paint", {"label": "Side", "faces": [2, 3]})[0] == 200
    twice = program.read_bytes()
    client.settled()

    assert client.post("undo", {}) == (200, {"ok": True})
    assert program.read_bytes() == once
    client.settled()
    assert client.post("undo", {})[0] == 200
    assert program.read_bytes() == original  # the block and the blank line before it gone
    assert client.settled()["history"] == {"undo": 0, "redo": 2}
    assert client.post("redo", {})[0] == 200
    assert program.read_bytes() == once
    client.settled()

    # the user edits the file elsewhere: undo and redo leave that edit as it is
    edited = b"# my own note\n" + program.read_bytes().replace(b"generations 1", b"generations 2")
    save(program, edited)
    client.settled()
    assert client.post("redo", {})[0] == 200
    assert program.read_bytes() == b"# my own note\n" + twice.replace(
        b"generations 1", b"generations 2"
    )
    client.settled()
    assert client.post("undo", {})[0] == 200
    assert client.post("undo", {})[0] == 200
    assert program.read_bytes() == b"# my own note\n" + original.replace(
        b"generations 1", b"generations 2"
    )
    client.settled()

    # a block changed by hand is the user's: undo refuses, and the history is cleared
    assert client.post("redo", {})[0] == 200
    client.settled()
    save(program, program.read_bytes().replace(b"face == 1", b"face == 5"))
    client.settled()
    status, answer = client.post("undo", {})
    assert status == 409 and "changed in the file since" in answer["error"]
    assert client.state()["history"] == {"undo": 0, "redo": 0}
    assert client.post("undo", {"x": 1})[0] == 400


_TEXT = st.text(alphabet="ab #\r\n\f\t", max_size=40)


@given(before=_TEXT, faces=st.lists(st.integers(0, 5), min_size=1, max_size=8))
def test_undo_gives_back_the_file_byte_for_byte(before: str, faces: list[int]) -> None:
    """Paints and unpaints, then as many undos: the text it began with; then as many redos:
    the text after the last paint; an edit outside the block survives both."""
    history = History()
    texts = [before]
    for k, face in enumerate(faces):
        label = None if k % 3 == 2 else "Roof"
        texts.append(with_painted_faces(texts[-1], [face], label, "cube"))
        history.record(edit_of(texts[-2], texts[-1]))
    text = texts[-1]
    for _ in history.done[:]:
        text = history.undo(text)
    assert text == before
    for _ in history.undone[:]:
        text = history.redo(text)
    assert text == texts[-1]
    with pytest.raises(HistoryError):
        history.redo(text)
    edited = "# mine\n" + text  # the user writes above the block: undo keeps it
    for _ in history.done[:]:
        edited = history.undo(edited)
    assert edited == "# mine\n" + before


def test_history_refuses_a_block_edited_by_hand() -> None:
    history = History()
    base = "seed cube\nlabel A\nlabel B\n"
    painted = with_painted_faces(base, [1], "B", "cube")
    history.record(edit_of(base, painted))
    by_hand = painted.replace("face == 1", "face == 2")
    with pytest.raises(HistoryError, match="changed in the file"):
        history.undo(by_hand)
    assert not history.done and not history.undone
    assert BEGIN in painted and END in painted
