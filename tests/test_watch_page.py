"""The `facelsys watch` page in a real headless Chromium, as a user works with it: saves pushed
to the page (no polling), the generation slider, slider overrides, warnings and the
printability report, the error panel, the legend, repainting generated faces with undo and
redo, and a broken file fixed. The rule file is compared byte for byte before and after each
change the page makes."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser import canvas_pixels, chromium, colour_share
from test_watch_live import DENT, SCRUB, _cold_faces
from watching import (
    COLOURS,
    PROGRAM,
    TEST_LIMITS,
    Client,
    EventStream,
    faces_on_screen,
    nothing_left,
    save,
    set_generation,
    wait,
    wait_for_page,
    watched_cube,
    watching,
)

from facelsys.viewer.paint_lines import painted_paths
from facelsys.watch.routes import serving
from facelsys.watch.server import Limits
from facelsys.watch.session import Session

VIEWPORT = {"width": 1100, "height": 760}


@pytest.fixture(autouse=True)
def _nothing_left() -> Iterator[None]:
    with nothing_left():
        yield


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with chromium() as launched:
        yield launched


@pytest.fixture
def watched(tmp_path: Path) -> Iterator[tuple[Path, Client]]:
    with watched_cube(tmp_path) as (program, client):
        client.settled()
        yield program, client


def _open(browser: Any, client: Client) -> tuple[Any, list[str], list[str]]:
    """The page, opened at the server: it, the routes it requested, its script errors."""
    page = browser.new_page(viewport=VIEWPORT)
    routes: list[str] = []
    errors: list[str] = []
    page.on("request", lambda request: routes.append(request.url.split("/", 3)[3]))
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(client.url)
    wait_for_page(page, "v.shown && v.ready")
    return page, routes, errors


def test_saves_are_pushed_to_the_page_without_polling(
    browser: Any, watched: tuple[Path, Client]
) -> None:
    program, client = watched
    page, routes, errors = _open(browser, client)
    assert page.evaluate("window.facelsysViewer.transport") == "events"
    for generations, faces in ((2, 54), (3, 78)):
        before = page.evaluate("window.facelsysViewer.version")
        save(program, PROGRAM.replace("generations 1", f"generations {generations}"))
        wait_for_page(page, f"v.version > {before} && v.meta().faces === {faces}")
        times = page.evaluate("window.facelsysViewer.times")
        assert times["version"] > 1e12  # epoch milliseconds, as a benchmark's clock
        wait_for_page(page, f"v.times.drawn >= {times['version']}")
    assert not [route for route in routes if route.startswith("state")]  # pushed, not polled
    assert sum(route == "events" for route in routes) == 1 and not errors
    page.close()


def test_without_a_stream_the_page_polls_and_takes_the_stream_when_it_can(
    browser: Any, tmp_path: Path
) -> None:
    """Every stream place taken (the page's EventSource is answered 503): the page polls
    /state, still shows each save, and listens again once a place is free."""
    program = tmp_path / "cube.flsys"
    save(tmp_path / "colours.flsys", COLOURS)
    save(program, PROGRAM)
    with watching(program, Limits(idle_seconds=2, request_seconds=4, streams=1)) as (_, client):
        with EventStream(client) as taken:
            taken.next_state()
            page, routes, errors = _open(browser, client)
            assert page.evaluate("window.facelsysViewer.transport") == "polling"
            save(program, PROGRAM.replace("generations 1", "generations 2"))
            wait_for_page(page, "v.meta().faces === 54")
            assert any(route.startswith("state") for route in routes)
        wait_for_page(page, "v.transport === 'events'", timeout=30)
        polled = len([route for route in routes if route.startswith("state")])
        save(program, PROGRAM)
        wait_for_page(page, "v.meta().faces === 30")
        assert len([route for route in routes if route.startswith("state")]) == polled
        assert not errors
        page.close()


def test_a_generation_the_budget_dropped_is_said_in_the_page(browser: Any, tmp_path: Path) -> None:
    program = tmp_path / "scrub.flsys"
    save(program, SCRUB)
    session = Session(program)
    session.kept.budget = 1  # only generation 3 and the final mesh stay
    with serving(session, 0, TEST_LIMITS) as server:
        client = Client(server.url)
        client.settled()
        page, _, errors = _open(browser, client)
        assert "(generations 3)" in page.inner_text("#kept")
        set_generation(page, 1)
        wait(lambda: "was not kept" in page.inner_text("#generation-note"), "the note")
        assert page.evaluate("window.facelsysViewer.meta().generation") == "final"  # still shown
        set_generation(page, 3)
        wait_for_page(page, "v.meta().generation === 3")
        assert page.inner_text("#generation-note") == "" and not errors
        page.close()


def test_the_generation_slider_shows_each_generation_as_a_cold_run(
    browser: Any, tmp_path: Path
) -> None:
    program = tmp_path / "scrub.flsys"
    save(program, SCRUB)
    with watching(program) as (_, client):
        page, _, errors = _open(browser, client)
        assert page.evaluate("window.facelsysViewer.meta().generation") == "final"
        for g in range(4):
            set_generation(page, g)
            faces = wait_for_page(page, f"v.meta().generation === {g} && v.meta().faces")
            assert faces == _cold_faces(program, g, final=False)
            assert page.text_content("#generation-name") == f"{g} of 3"
        set_generation(page, 4)  # the slider's last stop: after the finally steps
        faces = wait_for_page(page, "v.meta().generation === 'final' && v.meta().faces")
        assert faces == _cold_faces(program, 3, final=True)
        assert "kept results:" in page.inner_text("#kept")

        set_generation(page, 2)  # the position survives a re-run ...
        wait_for_page(page, "v.meta().generation === 2")
        save(program, SCRUB.replace("ratio: r", "ratio: 0.3"))
        wait_for_page(page, "v.meta().version === 2 && v.meta().generation === 2")
        save(program, SCRUB.replace("generations 3", "generations 1"))  # ... clamped
        faces = wait_for_page(
            page, "v.meta().version === 3 && v.meta().generation === 1 && v.meta().faces"
        )
        assert faces == _cold_faces(program, 1, final=False)
        assert page.input_value("#generation") == "1" and not errors
        page.close()


def _middle(page: Any) -> Any:
    """The canvas's pixels between the side panels (the legend's swatches are not the mesh)."""
    left, right = page.evaluate(
        "[document.getElementById('side').getBoundingClientRect().right,"
        " document.getElementById('right').getBoundingClientRect().left]"
    )
    return canvas_pixels(page)[:, int(left) + 2 : int(right) - 2]


def _slide(page: Any, name: str, value: float) -> None:
    page.evaluate(
        """([name, value]) => {
            const input = document.querySelector(`#params input[data-name="${name}"]`);
            input.value = String(value);
            input.dispatchEvent(new Event("change"));
        }""",
        [name, value],
    )


def test_an_override_is_shown_reset_and_overtaken_by_the_file(
    browser: Any, watched: tuple[Path, Client]
) -> None:
    program, client = watched
    page, _, _ = _open(browser, client)
    row = page.locator('.param[data-name="h"]')
    assert "overrides" not in row.inner_text()
    _slide(page, "h", 1.5)
    wait(lambda: "overridden" in (row.get_attribute("class") or ""), "the override shown")
    assert "the slider overrides the file's 0.5" in row.inner_text()
    row.locator("button.reset").click()
    wait(lambda: client.state()["overrides"] == {}, "the reset")
    wait(lambda: "overridden" not in (row.get_attribute("class") or ""), "no override shown")

    _slide(page, "h", 1.5)
    wait(lambda: client.state()["overrides"], "the override again")
    wait(lambda: "overridden" in (row.get_attribute("class") or ""), "the override shown")
    row.locator("input").focus()  # the hand still on the slider when the file changes
    before = page.evaluate("window.facelsysViewer.version")
    save(program, PROGRAM.replace("param h = 0.5", "param h = 0.8"))
    wait(lambda: "the file now says 0.8" in page.inner_text("#notes"), "the note")
    wait(lambda: "overridden" not in (row.get_attribute("class") or ""), "the file's value")
    assert row.locator(".value").inner_text() == "0.800"
    assert abs(float(row.locator("input").input_value()) - 0.8) < 0.02  # not the dropped 1.5
    wait_for_page(page, f"v.version > {before}")
    page.close()


def test_warnings_and_findings_are_listed_and_a_finding_is_shown(
    browser: Any, tmp_path: Path
) -> None:
    program = tmp_path / "dent.flsys"
    save(program, DENT)
    with watching(program) as (_, client):
        page, _, errors = _open(browser, client)
        warnings = page.locator("#warnings .finding")
        wait(lambda: warnings.count() == 2, "the warnings")
        assert "line 6: label 'Unused' is never painted" in warnings.first.inner_text()
        warnings.first.click()  # the full warning: the source line and its caret
        assert "^^^" in warnings.first.locator("pre").inner_text()

        finding = page.locator('#report .finding[data-check="self_intersection"]')
        wait(lambda: finding.count() == 1, "the printability finding")
        assert "pairs of faces intersect" in finding.inner_text()
        wait_for_page(page, "v.report.full !== null")
        page.uncheck("#lighting")  # exact colours: the stripes are this magenta
        face = int(finding.locator(".faces button").first.get_attribute("data-face"))
        finding.locator(".faces button").first.click()
        wait_for_page(page, f"v.flownTo === {face} && !v.pendingDraw()")
        assert colour_share(_middle(page), (219, 20, 140), tolerance=12) > 0.005
        x, y = page.evaluate(f"window.facelsysViewer.screenOf({face})")
        assert abs(x - VIEWPORT["width"] / 2) < 5 and abs(y - VIEWPORT["height"] / 2) < 5
        assert not errors
        page.close()


def test_the_error_panel_shows_a_long_message_whole_and_a_fix_recovers(
    browser: Any, watched: tuple[Path, Client]
) -> None:
    program, client = watched
    page, _, errors = _open(browser, client)
    name = "Nowhere" * 120
    save(program, PROGRAM + f"paint {name}\n")
    text = wait(lambda: client.state()["error"], "the error")
    assert name in text
    wait(lambda: page.inner_text("#error") == text, "the whole error in the panel")
    wide = page.evaluate(
        "(() => { const e = document.getElementById('error'); "
        "return [e.scrollWidth, e.clientWidth]; })()"
    )
    assert wide[0] <= wide[1] + 1  # wrapped: nothing hides past the right edge
    assert page.evaluate("window.facelsysViewer.meta().version") == 1  # the last good mesh

    save(program, PROGRAM.replace("generations 1", "generations 2"))  # fixed
    wait_for_page(page, "v.meta().version === 2 && v.meta().faces === 54")
    assert page.inner_text("#error") == "" and not errors
    page.close()


def test_the_legend_hides_and_isolates_a_label(browser: Any, watched: tuple[Path, Client]) -> None:
    _, client = watched
    page, _, _ = _open(browser, client)
    page.uncheck("#lighting")
    body, side = (200, 200, 200), (0x28, 0x50, 0xE0)

    def shares() -> tuple[float, float]:
        wait_for_page(page, "!v.pendingDraw()")
        pixels = _middle(page)
        return colour_share(pixels, body), colour_share(pixels, side)

    both = shares()
    assert both[0] > 0.01 and both[1] > 0.01
    page.locator('#legend li[data-label="Side"] button.hide').click()
    hidden = shares()
    assert hidden[1] == 0 and hidden[0] > 0.01
    page.locator('#legend li[data-label="Side"] button.hide').click()  # shown again
    page.locator('#legend li[data-label="Side"] button.only').click()
    only = shares()
    assert only[0] == 0 and only[1] > 0.01
    page.locator('#legend li[data-label="Side"] button.only').click()  # all again
    again = shares()
    assert again[0] > 0.01 and again[1] > 0.01
    page.click("#fit")
    assert page.evaluate("window.facelsysViewer.camera.yaw") == pytest.approx(-0.95)
    for _ in range(40):  # the wheel zooms within limits
        page.mouse.move(550, 380)
        page.mouse.wheel(0, -2000)
    closest = page.evaluate("window.facelsysViewer.camera.distance")
    extent = page.evaluate("window.facelsysViewer.camera.extent")
    assert closest == pytest.approx(0.02 * extent)
    page.close()


def test_repaint_generated_faces_then_undo_and_redo_in_the_page(
    browser: Any, watched: tuple[Path, Client]
) -> None:
    program, client = watched
    original = program.read_bytes()
    page, _, errors = _open(browser, client)
    assert page.evaluate("window.facelsysViewer.meta().generation") == 1
    page.check("#select-mode")
    face, at = next(
        (face, at)
        for face, at in faces_on_screen(page).items()
        if page.evaluate(f"window.facelsysViewer.labelOf({face})") == "Body"
    )
    page.mouse.click(*at)
    wait_for_page(page, f"v.selection().join() === '{face}'")
    page.click("#select-grow")  # its four sides
    grown = wait_for_page(page, "v.selection().length === 5 && v.selection()")
    page.click("#select-label")  # every face of the labels chosen: Body and Side
    wait_for_page(page, "v.selection().length === 30")
    page.click("#select-clear")
    page.mouse.click(*at)
    page.click("#select-rule")  # every face the extrude rule made: the 6 tops, the 24 sides
    wait_for_page(page, "v.selection().length === 30")
    assert "rule 1" in page.inner_text("#hint")
    page.click("#select-clear")
    page.mouse.click(*at)
    page.click("#select-grow")
    wait_for_page(page, f"v.selection().join() === '{','.join(map(str, grown))}'")
    page.select_option("#paint-label", "Roof")
    page.click("#paint-apply")
    wait(lambda: painted_paths(program.read_text()), "the path paint lines")
    painted = program.read_bytes()
    assert painted.startswith(original) and len(painted_paths(painted.decode())) == 5
    state = client.settled()
    wait_for_page(page, f"v.meta().version === {state['version']}")
    roof = [page.evaluate(f"window.facelsysViewer.labelOf({f})") for f in grown]
    assert roof == ["Roof"] * 5

    wait(lambda: page.is_enabled("#undo"), "undo to be offered")
    page.keyboard.press("Control+z")
    wait(lambda: program.read_bytes() == original, "the undo")
    client.settled()
    wait(lambda: page.is_enabled("#redo"), "redo to be offered")
    page.keyboard.press("Control+Shift+z")
    wait(lambda: program.read_bytes() == painted, "the redo")
    client.settled()
    wait(lambda: page.is_enabled("#undo"), "undo again")
    page.click("#undo")
    wait(lambda: program.read_bytes() == original, "the undo button")
    client.settled()
    wait(lambda: page.is_enabled("#redo"), "redo again")
    page.click("#redo")
    wait(lambda: program.read_bytes() == painted, "the redo button")
    assert not errors
    page.close()
