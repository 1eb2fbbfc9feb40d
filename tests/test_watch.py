"""`facelsys watch`: the server on loopback with a real HTTP client, the page's painting in a
real headless Chromium, and the painted block of a rule file."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import chromium, wait_for_viewer

from facelsys.compiler import compile_file
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.viewer.paint_lines import (
    END,
    PaintBlockError,
    painted_faces,
    with_painted_faces,
)
from facelsys.watch import Session, make_server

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


def _save(path: Path, text: str) -> None:
    """Save as many editors do (a new file renamed over the old one) in one step the watcher
    sees, its modification time surely later than before."""
    before = path.stat().st_mtime_ns if path.exists() else 0
    fresh = path.with_name(path.name + ".new")
    fresh.write_text(text)
    stamp = max(time.time_ns(), before + 10_000_000)
    os.utime(fresh, ns=(stamp, stamp))
    fresh.replace(path)


def _wait(condition: Callable[[], Any], what: str, timeout: float = 20.0) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


class Client:
    """A real HTTP client of the watch server."""

    def __init__(self, url: str) -> None:
        self.url = url

    def get(self, route: str) -> bytes:
        with urllib.request.urlopen(self.url + route, timeout=10) as reply:
            return reply.read()

    def state(self) -> dict[str, Any]:
        return json.loads(self.get("state"))

    def post(self, route: str, data: Any) -> tuple[int, dict[str, Any]]:
        request = urllib.request.Request(
            self.url + route, json.dumps(data).encode(), {"Content-Type": "application/json"}
        )
        try:
            with urllib.request.urlopen(request, timeout=10) as reply:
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

        state = _wait(ready, f"a run after run {seen}")
        self.runs = state["runs"]
        return state


@pytest.fixture
def watched(tmp_path: Path) -> Iterator[tuple[Path, Client]]:
    program = tmp_path / "cube.flsys"
    _save(tmp_path / "colours.flsys", COLOURS)
    _save(program, PROGRAM)
    session = Session(program)
    server = make_server(session, 0)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05})
    thread.start()
    session.start()
    host, port = server.server_address[:2]
    try:
        yield program, Client(f"http://{host}:{port}/")
    finally:
        server.shutdown()
        server.server_close()
        session.stop()
        thread.join()


def _counts(header: dict[str, Any]) -> dict[str, int]:
    return {label["name"]: label["faces"] for label in header["labels"]}


def test_watch_serves_each_saved_version_and_its_errors(watched: tuple[Path, Client]) -> None:
    program, client = watched
    state = client.settled()
    assert state["error"] is None and state["version"] == 1
    assert state["params"] == [{"name": "h", "value": 0.5, "low": 0.1, "high": 2.0}]
    assert "<canvas" in client.get("").decode()
    assert _counts(client.header()) == {"Body": 6, "Roof": 0, "Side": 24}
    assert client.header("seed")["faces"] == 6

    _save(program, PROGRAM.replace("generations 1", "generations 2"))
    state = client.settled()
    assert state["version"] == 2 and client.header()["faces"] == 6 + 24 + 24

    _save(program, PROGRAM.replace("extrude(", "extrud("))  # broken: error, last mesh kept
    state = client.settled()
    assert state["version"] == 2
    assert re.search(r"cube\.flsys:7:\d+: error: unknown operator 'extrud'", state["error"])
    assert "^^^" in state["error"] and "did you mean 'extrude'" in state["error"]
    assert client.header()["faces"] == 54

    _save(program, PROGRAM)  # fixed: a mesh again
    state = client.settled()
    assert state["error"] is None and state["version"] == 3 and client.header()["faces"] == 30

    _save(program.parent / "colours.flsys", COLOURS.replace("#2850e0", "#102030"))  # an import
    state = client.settled()
    assert {"name": "Side", "color": "#102030", "faces": 24} in client.header()["labels"]

    low = client.header()["extent"]
    assert client.post("params", {"h": 1.5}) == (200, {"ok": True})
    state = client.settled()
    assert state["overrides"] == {"h": 1.5} and client.header()["extent"] > low
    assert client.post("params", {"h": 5.0})[0] == 200  # outside the range: a located error
    assert "h" in client.settled()["error"]
    assert client.post("params", {"width": 1})[0] == 400


def _two_seed_faces(page: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """Two points of the canvas, clear of the panels, over two different seed faces."""
    hits = page.evaluate(
        """() => {
            const found = new Map();
            for (let y = 120; y < 460; y += 20) for (let x = 290; x < 620; x += 20) {
                const hit = window.facelsysViewer.pick(x, y);
                if (hit && !found.has(hit.seed)) found.set(hit.seed, { seed: hit.seed, at: [x, y] })
            }
            return [...found.values()];
        }"""
    )
    assert len(hits) >= 2, hits
    return hits[0], hits[1]


def test_paint_in_the_page_is_saved_as_paint_lines(watched: tuple[Path, Client]) -> None:
    program, client = watched
    client.settled()
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 640, "height": 480})
        page.goto(client.url)
        wait_for_viewer(page, "v.version === 1 && v.ready")
        page.check("#show-seed")  # paint on the seed itself
        wait_for_viewer(page, "v.which === 'seed' && v.ready")
        first, second = _two_seed_faces(page)
        page.click("#legend li[data-label=Roof]")
        page.mouse.move(*first["at"])
        page.mouse.down()
        page.mouse.move(*second["at"], steps=8)  # a drag paints every face it passes
        page.mouse.up()
        _wait(lambda: painted_faces(program.read_text()), "the painted block")
        state = client.settled()
        faces = painted_faces(program.read_text())
        assert {first["seed"], second["seed"]} <= set(faces) and set(faces.values()) == {"Roof"}
        wait_for_viewer(page, f"v.version >= {state['version']}")

        # on the result, a click paints the seed face the clicked face grew from
        page.uncheck("#show-seed")
        wait_for_viewer(page, "v.which === 'result' && v.ready")
        hit = page.evaluate("window.facelsysViewer.pick(420, 300)")
        assert hit["seed"] != hit["face"]  # the result's faces are numbered anew
        page.click("#legend li[data-label=Side]")
        page.mouse.click(420, 300)
        _wait(lambda: painted_faces(program.read_text()).get(hit["seed"]) == "Side", "Side")
        client.settled()

    text = program.read_text()
    assert text.startswith(PROGRAM) and "on seed cube (6 faces)" in text
    compiled = compile_file(program)
    seed = painted_seed(compiled.program, seed_mesh(compiled.program, program.parent))
    names = np.asarray(seed.labels.names)[seed.face_label]
    painted = painted_faces(text)
    assert [names[f] for f in sorted(painted)] == [painted[f] for f in sorted(painted)]
    counts = _counts(client.header())
    assert counts["Roof"] == sum(label == "Roof" for label in painted.values())


def test_watch_command_rewrites_a_png_and_stops_cleanly_on_ctrl_c(tmp_path: Path) -> None:
    program, picture = tmp_path / "cube.flsys", tmp_path / "cube.png"
    _save(tmp_path / "colours.flsys", COLOURS)
    _save(program, PROGRAM)
    command = ["watch", str(program), "--port", "0", "--png", str(picture), "-q"]
    process = subprocess.Popen(
        [sys.executable, "-m", "facelsys.cli", *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = process.stdout.readline()
        client = Client(re.search(r"http://\S+/", line).group(0))
        assert client.settled()["version"] == 1
        _wait(picture.exists, "the PNG")
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=20) == 0
    assert process.stderr.read() == ""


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

    program = compile_source(text).program
    seed = painted_seed(program, seed_mesh(program))
    assert seed.face_label.tolist() == [1, 0, 1, 0, 1, 1]


def test_painted_block_without_its_end_is_refused() -> None:
    broken = with_painted_faces(BASE, [1], "B", "cube").replace(END, "")
    with pytest.raises(PaintBlockError, match="no line"):
        with_painted_faces(broken, [2], "B", "cube")
