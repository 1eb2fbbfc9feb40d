"""`facelsys watch`: the server on loopback with a real HTTP client, the page's painting in a
real headless Chromium, the painted block of a rule file, and servers that never outlive their
test (tests/watching.py). Hostile requests are in tests/test_watch_hostile.py."""

from __future__ import annotations

import contextlib
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import chromium
from children import default_signals
from watching import (
    COLOURS,
    PROGRAM,
    Client,
    facelsys_threads,
    faces_on_screen,
    nothing_left,
    save,
    set_generation,
    wait,
    wait_for_page,
    watched_cube,
    watching,
)

from facelsys.catalogue import default_catalogue
from facelsys.compiler import compile_file
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.viewer.paint_lines import (
    END,
    PaintBlockError,
    painted_faces,
    painted_paths,
    with_painted_faces,
)
from facelsys.watch.routes import make_server
from facelsys.watch.session import Session

CATALOGUE = default_catalogue()


@pytest.fixture(autouse=True)
def _nothing_left() -> Iterator[None]:
    with nothing_left():
        yield


@pytest.fixture
def watched(tmp_path: Path) -> Iterator[tuple[Path, Client]]:
    with watched_cube(tmp_path) as served:
        yield served


def _counts(header: dict[str, Any]) -> dict[str, int]:
    return {label["name"]: label["faces"] for label in header["labels"]}


def test_watch_serves_each_saved_version_and_its_errors(watched: tuple[Path, Client]) -> None:
    program, client = watched
    state = client.settled()
    assert state["error"] is None and state["version"] == 1
    assert state["params"] == [
        {"name": "h", "value": 0.5, "low": 0.1, "high": 2.0, "file": 0.5, "overridden": False}
    ]
    assert "<canvas" in client.get("").decode()
    assert _counts(client.header()) == {"Body": 6, "Roof": 0, "Side": 24}
    assert client.header("seed")["faces"] == 6

    save(program, PROGRAM.replace("generations 1", "generations 2"))
    state = client.settled()
    assert state["version"] == 2 and client.header()["faces"] == 6 + 24 + 24

    save(program, PROGRAM.replace("extrude(", "extrud("))  # broken: error, last mesh kept
    state = client.settled()
    assert state["version"] == 2
    assert re.search(r"cube\.flsys:7:\d+: error: unknown operator 'extrud'", state["error"])
    assert "^^^" in state["error"] and "did you mean 'extrude'" in state["error"]
    assert client.header()["faces"] == 54

    save(program, PROGRAM)  # fixed: a mesh again
    state = client.settled()
    assert state["error"] is None and state["version"] == 3 and client.header()["faces"] == 30

    save(program.parent / "colours.flsys", COLOURS.replace("#2850e0", "#102030"))  # an import
    state = client.settled()
    assert {"name": "Side", "color": "#102030", "faces": 24} in client.header()["labels"]

    low = client.header()["extent"]
    assert client.post("params", {"h": 1.5}) == (200, {"ok": True})
    state = client.settled()
    assert state["overrides"] == {"h": 1.5} and client.header()["extent"] > low
    # outside the declared range 0.1 .. 2: refused as -D refuses it, the result kept
    status, answer = client.post("params", {"h": 5.0})
    assert status == 400 and "param h: 5 is outside its range 0.1..2" in answer["error"]
    state = client.state()  # no run was asked for
    assert state["error"] is None and state["overrides"] == {"h": 1.5}
    assert client.post("params", {"width": 1})[0] == 400


def test_paint_in_the_page_is_saved_as_paint_lines(watched: tuple[Path, Client]) -> None:
    program, client = watched
    client.settled()
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1000, "height": 700})
        page.goto(client.url)
        wait_for_page(page, "v.shown && v.shown.version === 1 && v.ready")
        set_generation(page, 0)  # paint on the seed itself
        wait_for_page(page, "v.shown.generation === 0 && v.ready")
        (first, a), (second, b), *_ = faces_on_screen(page).items()
        page.check("#select-mode")
        page.mouse.move(*a)
        page.mouse.down()
        page.mouse.move(*b, steps=8)  # a drag selects every face it passes
        page.mouse.up()
        wait_for_page(page, f"v.selection().includes({first}) && v.selection().includes({second})")
        page.select_option("#paint-label", "Roof")
        page.click("#paint-apply")
        wait(lambda: painted_faces(program.read_text()), "the painted block")
        state = client.settled()
        faces = painted_faces(program.read_text())
        assert {first, second} <= set(faces) and set(faces.values()) == {"Roof"}
        wait_for_page(page, f"v.shown.version >= {state['version']}")

        # on the result, a click selects a face of generation 1: painted by its lineage path
        set_generation(page, 1)
        wait_for_page(page, f"v.shown.generation === 1 && v.shown.version === {state['version']}")
        face, at = next(
            (face, at)
            for face, at in faces_on_screen(page).items()
            if page.evaluate(f"window.facelsysViewer.labelOf({face})") == "Body"
        )
        hit = page.evaluate(f"window.facelsysViewer.pick({at[0]}, {at[1]})")
        assert hit["face"] == face and hit["seed"] != face  # the result's faces are numbered anew
        page.mouse.click(*at)
        wait_for_page(page, f"v.selection().length === 1 && v.selection()[0] === {face}")
        page.select_option("#paint-label", "Side")
        page.click("#paint-apply")
        wait(lambda: painted_paths(program.read_text()), "the path paint line")
        ((at_generation, path), label), *_ = painted_paths(program.read_text()).items()
        assert at_generation == 1 and label == "Side" and path.startswith(f"{hit['seed']}/")
        state = client.settled()
        wait_for_page(page, f"v.shown.version === {state['version']} && v.shown.generation === 1")
        shown = page.evaluate(f"window.facelsysViewer.labelOf({face})")
        assert shown == "Side"  # the page shows the face repainted, at generation 1
        # a slider's change is posted as the page's paints are (token, JSON)
        page.evaluate(
            """() => {
                const input = document.querySelector('#params input[data-name="h"]');
                input.value = "1.5";
                input.dispatchEvent(new Event("change"));
            }"""
        )
        # (the range input snaps 1.5 to its nearest step)
        overrides = wait(lambda: client.state()["overrides"], "the slider's override")
        assert list(overrides) == ["h"] and abs(overrides["h"] - 1.5) < 0.01
        client.settled()

    text = program.read_text()
    assert text.startswith(PROGRAM) and "on seed cube (6 faces)" in text
    compiled = compile_file(program, catalogue=CATALOGUE)
    seed = painted_seed(compiled.program, seed_mesh(compiled.program, program.parent))
    names = np.asarray(seed.labels.names)[seed.face_label]
    painted = painted_faces(text)
    assert [names[f] for f in sorted(painted)] == [painted[f] for f in sorted(painted)]
    counts = _counts(client.header())
    assert counts["Roof"] == sum(label == "Roof" for label in painted.values())


@contextmanager
def _watch_command(*arguments: str) -> Iterator[tuple[subprocess.Popen, queue.Queue]]:
    """`facelsys watch ARGUMENTS` in a child process and its stdout lines (a queue, so a
    test waits for a line with a timeout); on the way out it is sent Ctrl-C, and killed if it
    has not stopped in 20 s, whatever the test did."""
    process = subprocess.Popen(
        [sys.executable, "-m", "facelsys.cli", "watch", *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_signals,
    )
    lines: queue.Queue = queue.Queue()
    reader = threading.Thread(target=lambda: [lines.put(line) for line in process.stdout])
    reader.start()
    try:
        yield process, lines
    finally:
        try:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                process.wait(timeout=20)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
            reader.join()


def test_watch_command_rewrites_a_png_and_stops_cleanly_on_ctrl_c(tmp_path: Path) -> None:
    program, picture = tmp_path / "cube.flsys", tmp_path / "cube.png"
    save(tmp_path / "colours.flsys", COLOURS)
    save(program, PROGRAM)
    with _watch_command(str(program), "--port", "0", "--png", str(picture), "-q") as (
        process,
        lines,
    ):
        client = Client(re.search(r"http://\S+/", lines.get(timeout=30)).group(0))
        assert client.settled()["version"] == 1
        wait(picture.exists, "the PNG")
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 0
    assert process.stderr.read() == ""


def test_watch_on_a_port_in_use_names_it_and_suggests_another(tmp_path: Path) -> None:
    program = tmp_path / "cube.flsys"
    save(tmp_path / "colours.flsys", COLOURS)
    save(program, PROGRAM)
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        with _watch_command(str(program), "--port", str(port), "-q") as (process, _):
            assert process.wait(timeout=30) == 2
            error = process.stderr.read()
    assert f"port {port} on 127.0.0.1 is in use" in error
    assert "--port N" in error and "--port 0 for any free port" in error
    assert "Traceback" not in error and error.count("\n") == 1


def test_a_server_is_stopped_and_joined_however_its_test_ends(tmp_path: Path) -> None:
    """A test that times out (here: a wait that fails) with a client hanging on the server
    leaves no thread, no connection and no listening port behind."""
    program = tmp_path / "cube.flsys"
    save(tmp_path / "colours.flsys", COLOURS)
    save(program, PROGRAM)
    before = set(facelsys_threads())
    hanging = None
    with (
        pytest.raises(AssertionError, match="timed out waiting for"),
        watching(program) as (_, client),
    ):
        port = client.port
        assert set(facelsys_threads()) - before  # the server's threads run
        hanging = socket.create_connection(("127.0.0.1", port), timeout=10)
        hanging.sendall(b"GET /state HTTP/1.1\r\nHost: 127.0.0.1")  # and never ends
        wait(lambda: False, "something that never comes", timeout=0.2)
    assert set(facelsys_threads()) <= before
    with hanging, contextlib.suppress(ConnectionResetError):
        assert hanging.recv(1 << 16) == b""  # the server closed it, unanswered
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection(("127.0.0.1", port), timeout=10).close()


def test_a_server_left_running_fails_its_test(tmp_path: Path) -> None:
    """The check every test here is wrapped in finds a server that was not closed."""
    program = tmp_path / "cube.flsys"
    save(tmp_path / "colours.flsys", COLOURS)
    save(program, PROGRAM)
    with pytest.raises(pytest.fail.Exception, match="threads left running"), nothing_left():
        server = make_server(Session(program), 0)  # its workers run until server_close
    server.server_close()


BASE = "seed cube\nlabel A #ff0000  # the body\nlabel B #00ff00\npaint A\n"


def test_painted_block_keeps_the_rest_of_the_file() -> None:
    once = with_painted_faces(BASE, [3, 1], "B", "cube (6 faces)")
    assert once.startswith(BASE) and painted_faces(once) == {1: "B", 3: "B"}
    assert "paint B where face == 1 or face == 3\n" in once
    moved = once + "rule A -> extrude\n"  # the user writes after the block: kept there
    twice = with_painted_faces(moved, [1, 4], "A", "cube (6 faces)")
    assert painted_faces(twice) == {3: "B", 1: "A", 4: "A"}
    assert twice.endswith(f"{END}\nrule A -> extrude\n") and twice.startswith(BASE)
    erased = with_painted_faces(twice, [1, 3, 4], None, "cube (6 faces)")
    assert erased == BASE + "\nrule A -> extrude\n"
    windows = with_painted_faces(BASE.replace("\n", "\r\n"), [2], "B", "cube")
    assert "\n" not in windows.replace("\r\n", "")


def test_painted_block_lines_compile_and_paint() -> None:
    text = with_painted_faces(BASE, range(0, 6, 2), "B", "cube (6 faces)")
    text = with_painted_faces(text, [5], "B", "cube (6 faces)")
    from facelsys.compiler import compile_source

    program = compile_source(text, catalogue=CATALOGUE).program
    seed = painted_seed(program, seed_mesh(program))
    assert seed.face_label.tolist() == [1, 0, 1, 0, 1, 1]


def test_painted_block_without_its_end_is_refused() -> None:
    broken = with_painted_faces(BASE, [1], "B", "cube").replace(END, "")
    with pytest.raises(PaintBlockError, match="no line"):
        with_painted_faces(broken, [2], "B", "cube")
