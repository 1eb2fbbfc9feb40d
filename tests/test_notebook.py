"""facelsys in Jupyter: examples/notebook.ipynb executed cell by cell in a fresh kernel of this
venv's python (nbclient), the widget's model state read as the front end receives it after
each cell; the inline viewer and the widget's front end (live.js) checked in headless
Chromium; and start-up without IPython.

The notebook and its rule file run from a copy in a temporary folder, so a test that edits
the rule file never touches the repository's. nbclient, nbformat, ipykernel and anywidget are
test dependencies: without them these tests fail rather than skip.
"""

from __future__ import annotations

import base64
import html
import json
import re
import shutil
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import nbclient
import nbformat
import pytest
import watchfiles
from browser import chromium
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager

import facelsys
from facelsys.notebook import live, show
from facelsys.notebook.display import embedded_bytes
from facelsys.notebook.widget import payload_header
from facelsys.viewer import mesh_payload

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "notebook.ipynb"
PROGRAM = "spiky-cube.flsys"  # what the notebook runs: seed cube, 3 generations, param h
FACES = [6, 30, 96, 384]  # its faces after 0..3 generations, whatever h
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


@dataclass
class Executed:
    """The executed notebook, and after each cell the widget models' state as sent to the
    front end (nbclient keeps what the kernel's comm messages carried) and their binary
    buffers (path -> bytes)."""

    cells: list[Any]
    state: list[dict[str, dict[str, Any]]] = field(default_factory=list)
    buffers: list[dict[str, dict[tuple[str, ...], bytes]]] = field(default_factory=list)
    kernel_python: str = ""

    def cell(self, source_start: str) -> int:
        return next(i for i, c in enumerate(self.cells) if c.source.startswith(source_start))


def _kernel() -> KernelManager:
    """A kernel of this venv's python: only the native kernelspec (ipykernel's, whose argv
    is sys.executable), never a `python3` kernelspec installed elsewhere on the machine."""
    specs = KernelSpecManager(kernel_dirs=[])
    return KernelManager(kernel_name="python3", kernel_spec_manager=specs)


# Cells the test adds after the notebook's own: a run over the face budget, and the rule
# file broken and fixed on disk while the widget watches it (the kernel's state is printed:
# a watcher thread's comm messages belong to no cell, so nbclient does not record them).
EXTRA_CELLS = [
    'big = live("spiky-cube.flsys", generations=9, max_faces=10_000, watch=False)\nbig',
    textwrap.dedent(
        """\
        import json, pathlib, time

        def saved(text):
            runs = spiky.runs
            pathlib.Path("saving.tmp").write_text(text)  # saved as editors do: renamed over
            pathlib.Path("saving.tmp").replace("spiky-cube.flsys")
            deadline = time.monotonic() + 60
            while spiky.runs == runs and time.monotonic() < deadline:
                time.sleep(0.02)
            return {"runs": spiky.runs - runs, "error": spiky.error, "faces": spiky.faces,
                    "diagnostics": spiky.diagnostics, "watching": spiky.watching}

        good = pathlib.Path("spiky-cube.flsys").read_text()
        print(json.dumps([saved(good.replace("rule Spike", "rule Spike Spike")),
                          saved(good.replace("generations 3", "generations 2"))]))"""
    ),
]


@pytest.fixture(scope="module")
def executed(tmp_path_factory: pytest.TempPathFactory) -> Executed:
    folder = tmp_path_factory.mktemp("notebook")
    shutil.copy(NOTEBOOK, folder / NOTEBOOK.name)
    shutil.copy(ROOT / "examples" / PROGRAM, folder / PROGRAM)
    notebook = nbformat.read(folder / NOTEBOOK.name, as_version=4)
    notebook.cells += [nbformat.v4.new_code_cell(source) for source in EXTRA_CELLS]
    km = _kernel()
    client = nbclient.NotebookClient(
        notebook, km=km, timeout=180, resources={"metadata": {"path": str(folder)}}
    )
    run = Executed(notebook.cells)
    with client.setup_kernel():
        run.kernel_python = km.kernel_spec.argv[0]
        for index, cell in enumerate(notebook.cells):
            client.execute_cell(cell, index)
            run.state.append(json.loads(json.dumps(client.widget_state)))
            run.buffers.append(
                {
                    model: {path: base64.b64decode(b["data"]) for path, b in kept.items()}
                    for model, kept in client.widget_buffers.items()
                }
            )
    return run


def _widget(run: Executed, index: int, of_cell: int) -> tuple[dict[str, Any], dict]:
    """The state and buffers (after cell `index`) of the widget cell `of_cell` shows."""
    outputs = run.cells[of_cell].outputs
    model = next(
        o.data[WIDGET_VIEW]["model_id"] for o in outputs if WIDGET_VIEW in o.get("data", {})
    )
    return run.state[index][model], run.buffers[index].get(model, {})


def _shown(run: Executed, index: int, of_cell: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """The widget's state and the header of the mesh payload it sent, after cell `index`."""
    state, buffers = _widget(run, index, of_cell)
    assert "payload" not in state, "the payload must travel as a binary buffer, not in JSON"
    return state, payload_header(buffers[("payload",)])


def _embedded_payload(page: str) -> bytes:
    """The mesh payload a viewer page carries (base64 in its mesh script element)."""
    found = re.search(r'id="facelsys-mesh">([A-Za-z0-9+/=\s]*)</script>', page)
    assert found, "no mesh in the page"
    return base64.b64decode(found.group(1))


def _inline_page(output_html: str) -> str:
    found = re.search(r'<iframe srcdoc="([^"]*)" sandbox="allow-scripts"', output_html)
    assert found, output_html[:300]
    return html.unescape(found.group(1))


def test_the_kernel_is_this_venvs_python(executed: Executed) -> None:
    assert executed.kernel_python == sys.executable


def test_no_cell_raised(executed: Executed) -> None:
    """Errors of the program are the widget's state: no cell shows a traceback."""
    errors = [o for c in executed.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in errors if o.output_type == "error"]


def test_a_polymesh_shows_itself_in_the_viewer_with_its_mesh(executed: Executed) -> None:
    cell = executed.cells[executed.cell("mesh = facelsys.generate")]
    (result,) = [o for o in cell.outputs if o.output_type == "execute_result"]
    text = result.data["text/plain"]
    assert text.startswith("PolyMesh: 384 faces, 350 vertices; labels Body ")
    assert "Spike" in text and "RimA" in text
    page = _inline_page(result.data["text/html"])
    assert "http://" not in page and "https://" not in page  # nothing to fetch: offline
    header = payload_header(_embedded_payload(page))
    assert header["faces"] == 384 and header["vertices"] == 350
    assert {label["name"]: label["faces"] for label in header["labels"]} == {
        name: count for name, count in _label_counts(text).items()
    }


def _label_counts(text: str) -> dict[str, int]:
    listed = text.split("; labels ", 1)[1].split(", ")
    return {name: int(count.replace(",", "")) for name, count in (p.split(" ") for p in listed)}


def test_the_live_widget_starts_at_the_last_generation(executed: Executed) -> None:
    at = executed.cell("spiky = live(")
    state, header = _shown(executed, at, at)
    assert state["params"] == [{"name": "h", "value": 0.6, "file": 0.6, "low": 0.1, "high": 2.0}]
    assert (state["generation"], state["generations"]) == (3, 3)
    assert state["faces"] == header["faces"] == FACES[3]
    assert state["error"] == "" and state["watching"] is True
    assert "labels with no rule" in state["warnings"]  # RimB: the file's own warning
    assert state["page_head"].endswith('id="facelsys-mesh">')  # the viewer's page, once
    assert "facelsysViewer" in state["page_head"] + state["page_tail"]


def test_moving_sliders_in_python_changes_the_model(executed: Executed) -> None:
    at = executed.cell("spiky = live(")
    _, before = _shown(executed, at, at)
    moved = executed.cell('spiky.overrides = {"h": 1.2}')
    state, header = _shown(executed, moved, at)
    assert state["overrides"] == {"h": 1.2}
    assert state["params"][0]["value"] == 1.2 and state["params"][0]["file"] == 0.6
    assert header["faces"] == FACES[3] and header["extent"] > before["extent"] * 1.2  # taller

    scrubbed = executed.cell("spiky.generation = 1")
    state, header = _shown(executed, scrubbed, at)
    assert state["generation"] == 1 and state["faces"] == header["faces"] == FACES[1]
    assert header["summary"] == "generation 1 of 3"
    (result,) = executed.cells[scrubbed].outputs
    assert result.data["text/plain"].startswith("(30, 'generation 1 of 3")


def test_an_error_is_widget_state_and_the_last_mesh_stays(executed: Executed) -> None:
    at = executed.cell("spiky = live(")
    wrong = executed.cell('spiky.overrides = {"h": 5}')
    state, header = _shown(executed, wrong, at)
    assert state["error"].startswith(f"{PROGRAM}:14:1: error: -D h=5 is outside the param's")
    assert state["error"].endswith("1 error")
    (diagnostic,) = state["diagnostics"]
    assert diagnostic["span"]["line"] == 14 and diagnostic["severity"] == "error"
    assert header["faces"] == FACES[1]  # generation 1 of the last good run, still shown
    assert "error" in state["status"]
    (printed,) = executed.cells[wrong].outputs
    assert "outside the param's range 0.1..2" in printed.text

    reset = executed.cell("spiky.overrides = {}")
    state, header = _shown(executed, reset, at)
    assert state["error"] == "" and state["diagnostics"] == []
    assert state["params"][0]["value"] == 0.6 and state["generation"] == 3
    assert header["faces"] == FACES[3]


def test_a_run_over_the_budget_is_refused_in_the_widget(executed: Executed) -> None:
    at = executed.cell("big = live(")
    state, buffers = _widget(executed, at, at)
    assert state["error"].startswith("generation 6 would have up to 30,540 faces, over the ")
    assert state["diagnostics"][0]["type"] == "BudgetError"
    assert state["faces"] == 0 and not buffers.get(("payload",))


def test_saving_the_file_reruns_the_watching_widget(executed: Executed) -> None:
    at = executed.cell("import json, pathlib, time")
    broken, fewer = json.loads(executed.cells[at].outputs[0].text)
    assert broken["runs"] == 1 and broken["watching"]
    assert f"{PROGRAM}:17:" in broken["error"] and broken["diagnostics"][0]["span"]["line"] == 17
    assert broken["faces"] == FACES[3]  # the last good mesh stays
    assert fewer["runs"] == 1 and fewer["error"] == "" and fewer["faces"] == FACES[2]


# ---- the widget and the inline form without a kernel ---------------------------------------


def test_each_generation_shown_is_the_run_of_that_many_generations(tmp_path: Path) -> None:
    """The generation slider shows what `facelsys run -n g` writes: the `finally` steps
    applied (menger smooths its result), the same payload byte for byte, also where the kept
    budget dropped the generation and the widget runs on from an earlier one."""
    shutil.copy(ROOT / "examples" / "menger.flsys", tmp_path / "menger.flsys")
    program = tmp_path / "menger.flsys"
    widget = live(program, watch=False)
    starved = live(program, watch=False)
    starved.kept.budget = 1  # keeps the last generation only
    starved.rerun()  # kept under the new budget
    assert starved.kept.numbers == [2]
    for g in (0, 1, 2):
        cold = facelsys.generate(program, generations=g)
        for shown in (widget, starved):
            shown.generation = g
            assert shown.error == "" and shown.faces == cold.n_faces
            summary = {"summary": f"generation {g} of 2"}
            assert shown.payload == mesh_payload(cold, summary)
    assert widget.faces == 4056 and starved.status.endswith("of 1 KiB")


def test_a_generation_too_big_to_send_is_refused_and_a_smaller_one_shown(tmp_path: Path) -> None:
    shutil.copy(ROOT / "examples" / PROGRAM, tmp_path / PROGRAM)
    widget = live(tmp_path / PROGRAM, show_faces=100, watch=False)
    assert widget.error.startswith("generation 3: 384 faces, over the 100 this widget sends")
    assert "show_faces=384" in widget.error and widget.payload == b""
    widget.generation = 1
    assert widget.error == "" and payload_header(widget.payload)["faces"] == FACES[1]
    widget.generation = 7  # out of range: it stays, and says why
    assert widget.generation == 1 and "runs 0..3" in widget.error


def test_a_new_widget_of_a_file_takes_over_its_watching(tmp_path: Path) -> None:
    """Re-running a cell makes a new widget: the old one stops watching, so saves do not
    re-run the file once more for every time the cell ran."""
    shutil.copy(ROOT / "examples" / PROGRAM, tmp_path / PROGRAM)
    first = live(tmp_path / PROGRAM)
    second = live(tmp_path / PROGRAM)
    try:
        assert second.watching and not first.watching
        assert first.status == f"not watching: a newer widget of {PROGRAM} watches it"
        other = live(tmp_path / "missing.flsys", watch=False)  # an error, not a traceback
        assert other.error and other.diagnostics[0]["severity"] == "error"
    finally:
        second.close()
        first.close()
    assert not second.watching


def test_without_file_notifications_the_widget_polls(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_notifications(*folders: str, **options: Any) -> Iterator[set]:
        raise OSError("inotify watch limit reached")

    monkeypatch.setattr(watchfiles, "watch", no_notifications)
    shutil.copy(ROOT / "examples" / PROGRAM, tmp_path / PROGRAM)
    widget = live(tmp_path / PROGRAM)
    try:
        runs = widget.runs
        text = (tmp_path / PROGRAM).read_text()
        (tmp_path / PROGRAM).write_text(text.replace("generations 3", "generations 1"))
        deadline = time.monotonic() + 30
        while widget.runs == runs and time.monotonic() < deadline:
            time.sleep(0.02)
        assert (widget.generations, widget.faces, widget.error) == (1, FACES[1], "")
    finally:
        widget.close()


def test_a_big_mesh_is_not_embedded_and_the_output_says_how_to_show_it() -> None:
    mesh = facelsys.generate(ROOT / "examples" / PROGRAM)
    refused = show(mesh, max_faces=100)._repr_mimebundle_()["text/html"]
    assert "<iframe" not in refused and "Not drawn inline: over 100 faces" in refused
    assert "show(mesh, max_faces=384)" in refused
    page = _inline_page(show(mesh, max_faces=None, height=300)._repr_mimebundle_()["text/html"])
    embedded = len(base64.b64encode(_embedded_payload(page)))
    assert 0.8 < embedded_bytes(mesh) / embedded < 1.2  # the size the refusal quotes


# ---- the front ends in a browser ------------------------------------------------------------


def _blocked(page: Any) -> list[str]:
    """Abort every request the page makes (it must need none) and list them."""
    made: list[str] = []

    def refuse(route: Any) -> None:
        made.append(route.request.url)
        route.abort()

    page.route("**/*", refuse)
    return made


def _viewer_frame(page: Any, condition: str, timeout: float = 30_000) -> Any:
    """The frame whose viewer satisfies `condition` (JavaScript over `v`)."""
    probe = f"(() => {{ const v = window.facelsysViewer; return !!(v && ({condition})); }})()"
    for _ in range(int(timeout / 100)):
        for frame in page.frames[1:]:
            try:
                if frame.evaluate(probe):
                    return frame
            except Exception:  # a frame replaced while asked
                continue
        page.wait_for_timeout(100)
    raise AssertionError(f"no viewer frame with {condition}")


def test_the_inline_viewer_draws_offline(executed: Executed) -> None:
    cell = executed.cells[executed.cell("mesh = facelsys.generate")]
    output = next(o for o in cell.outputs if o.output_type == "execute_result").data["text/html"]
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 800, "height": 600})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        made = _blocked(page)
        page.set_content(f"<!doctype html><body>{output}</body>")
        frame = _viewer_frame(page, "v.drawn >= 1")
        assert "384 faces" in frame.locator("#status").text_content()
        assert frame.locator("#legend li").count() == 4
        assert page.locator("iframe").bounding_box()["height"] >= 400
        assert not errors and not made


# The widget's front end with a stand-in for anywidget's model (get, set, on, off,
# save_changes; bytes as a DataView, as the widget protocol delivers them), loaded from a
# routed origin: the test plays the kernel, handing what the page saves to a real widget.
HARNESS = """<!doctype html><html><head><link rel="stylesheet" href="live.css"></head>
<body><div id="widget" style="width: 760px"></div><script type="module">
import widget from "./live.js";
const listeners = {};
const decode = (text) => { const b = atob(text); const a = new Uint8Array(b.length);
  for (let i = 0; i < b.length; i++) a[i] = b.charCodeAt(i); return new DataView(a.buffer); };
const model = {
  state: {}, saved: [],
  get(key) { return this.state[key]; },
  set(key, value) {
    this.state[key] = value;
    (listeners["change:" + key] || []).forEach((f) => f());
  },
  save_changes() {
    this.saved.push({ overrides: this.state.overrides, generation: this.state.generation });
  },
  on(event, f) { (listeners[event] = listeners[event] || []).push(f); },
  off(event, f) { listeners[event] = (listeners[event] || []).filter((g) => g !== f); },
};
const sent = {};  // as the kernel last sent each key: a change event only when it changes
window.update = (changes) => {
  for (const [key, value] of Object.entries(changes)) {
    if (JSON.stringify(value) === sent[key]) continue;
    sent[key] = JSON.stringify(value);
    model.set(key, key === "payload" ? decode(value) : value);
  }
};
window.model = model;
window.start = (state) => {
  for (const [key, value] of Object.entries(state)) {
    sent[key] = JSON.stringify(value);
    model.state[key] = key === "payload" ? decode(value) : value;
  }
  widget.render({ model, el: document.getElementById("widget") });
};
window.loaded = true;
</script></body></html>"""
SYNCED = [
    "file", "page_head", "page_tail", "height", "params", "overrides", "generation",
    "generations", "payload", "faces", "vertices", "error", "diagnostics", "warnings",
    "status", "watching", "runs",
]  # fmt: skip


def _state(widget: Any) -> dict[str, Any]:
    state = {name: getattr(widget, name) for name in SYNCED}
    state["payload"] = base64.b64encode(widget.payload).decode()
    return state


@pytest.fixture
def widget(tmp_path: Path) -> Iterator[Any]:
    shutil.copy(ROOT / "examples" / PROGRAM, tmp_path / PROGRAM)
    made = live(tmp_path / PROGRAM, watch=False)
    yield made
    made.close()


def test_the_widgets_front_end_round_trip(widget: Any) -> None:
    files = resources.files("facelsys.notebook")
    served = {
        "harness.html": (HARNESS, "text/html"),
        "live.js": (files.joinpath("live.js").read_text(), "text/javascript"),
        "live.css": (files.joinpath("live.css").read_text(), "text/css"),
    }
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 800, "height": 900})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        outside: list[str] = []

        def serve(route: Any) -> None:
            name = route.request.url.removeprefix("http://facelsys.test/")
            if name not in served:
                outside.append(route.request.url)
                return route.abort()
            body, kind = served[name]
            route.fulfill(status=200, body=body, content_type=kind)

        page.route("**/*", serve)
        page.goto("http://facelsys.test/harness.html")
        page.wait_for_function("window.loaded === true")
        page.evaluate("(state) => window.start(state)", _state(widget))
        frame = _viewer_frame(page, "v.drawn >= 1")
        assert "generation 3 of 3 · 384 faces" in frame.locator("#status").text_content()
        frame.evaluate("window.turnedByTheUser = true")  # the frame a later mesh must reuse

        h = page.locator('input[name="h"]')
        assert (h.get_attribute("min"), h.get_attribute("max")) == ("0.1", "2")
        generation = page.locator('input[name="generation"]')
        assert generation.get_attribute("max") == "3" and generation.input_value() == "3"

        def move(locator: Any, value: float) -> dict[str, Any]:
            """Move a slider as a person would (input, then change on release); what the
            page saved goes to the real widget, and the widget's new state comes back."""
            locator.evaluate(
                "(input, value) => { input.value = value;"
                " input.dispatchEvent(new Event('input'));"
                " input.dispatchEvent(new Event('change')); }",
                value,
            )
            saved = page.evaluate("window.model.saved.at(-1)")
            widget.overrides, widget.generation = saved["overrides"], saved["generation"]
            page.evaluate("(state) => window.update(state)", _state(widget))
            return saved

        assert move(h, 1.2)["overrides"] == {"h": 1.2}
        assert widget.params[0]["value"] == 1.2
        assert page.locator(".facelsys-live-row.overridden button").is_visible()  # a reset
        assert move(generation, 1)["generation"] == 1
        frame = _viewer_frame(
            page, "document.getElementById('status').textContent.includes('30 faces')"
        )
        assert "generation 1 of 3" in frame.locator("#status").text_content()
        page.wait_for_function("document.querySelectorAll('iframe').length === 1")
        # set in place in the same page (the camera stays), not a new page per mesh
        assert frame.evaluate("window.turnedByTheUser === true && window.facelsysViewer.version")
        assert frame.evaluate("window.facelsysViewer.version") >= 3

        widget.overrides = {"h": 5}  # from Python: the page shows the located error
        page.evaluate("(state) => window.update(state)", _state(widget))
        error = page.locator(".facelsys-live-error")
        assert error.is_visible() and ":14:1: error: -D h=5 is outside" in error.inner_text()
        assert page.locator("iframe").count() == 1  # the last good mesh stays

        page.locator(".facelsys-live-row.overridden button").click()  # reset h
        saved = page.evaluate("window.model.saved.at(-1)")
        assert saved["overrides"] == {}
        assert not errors and not outside


def test_start_up_imports_no_notebook_libraries() -> None:
    """`import facelsys` and the command line load no IPython, anywidget or ipywidgets
    (the notebook parts load in a kernel, where IPython is there already)."""
    probe = (
        "import sys, facelsys, facelsys.notebook; from facelsys.launch import main;"
        "sys.argv = ['facelsys', 'check', sys.argv[1]]; code = main();"
        "print(sorted(m for m in ('IPython', 'anywidget', 'ipywidgets', 'traitlets')"
        " if m in sys.modules)); sys.exit(code)"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe, str(ROOT / "examples" / PROGRAM)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[-1] == "[]"


def test_inside_ipython_a_mesh_registers_its_display() -> None:
    """The same import inside IPython registers the formatter, by class name: the
    viewer is not imported until a mesh is shown."""
    probe = (
        "from IPython.testing.globalipapp import start_ipython\n"
        "shell = start_ipython()\n"
        "import sys, facelsys\n"
        "formatter = shell.display_formatter.mimebundle_formatter\n"
        "print('facelsys.viewer' in sys.modules,"
        " ('facelsys.core.mesh', 'PolyMesh') in formatter.deferred_printers)\n"
        "from facelsys.core.seeds import make_seed\n"
        "data, _ = shell.display_formatter.format(make_seed('cube'))\n"
        "print(sorted(data), data['text/plain'])\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=False
    )
    assert result.returncode == 0, result.stderr
    registered, shown = result.stdout.splitlines()[-2:]
    assert registered == "False True"
    assert shown == "['text/html', 'text/plain'] PolyMesh: 6 faces, 8 vertices; labels L0 6"
