"""What a user of `facelsys watch` and `facelsys view` waits for, in real headless Chromium.

For each size (about 1k, 100k and 1M faces: a torus, extrude/inset generations, a `finally`
corner cut) it starts `facelsys watch` as a user would (a subprocess, its own interpreter),
opens the page and measures, median of --runs:

- **load**: a plain page load, navigation to the first frame drawn (the reference);
- **save, finally only**: the file saved with a new value of the param only the `finally`
  step reads (kept generations are reused);
- **save, all generations**: saved with a new value of the param the rules read (every
  generation re-runs);
- **slider**: the page's slider of the `finally` param moved (what `change` sends).

Each is split into "in buffers" (the page's `window.facelsysViewer.times.version`: the new
mesh is in WebGL's buffers) and "on screen" (the second animation frame after the page drew
it: WebGL's draw calls return at once and software WebGL, SwiftShader on 2 cores, rasterizes
them later, about 1.2 us a triangle), from the moment the file was written or the slider
moved; a page load from the navigation. Then `facelsys view` of the 1M-face result: opening
the written page.

    python benchmarks/bench_browser.py [--runs 5] [--sizes 1k,100k,1m]

Needs playwright and Chromium (/usr/bin/chromium), as the browser tests do. Nothing here
asserts a time.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from browser import ARGS, chromium_path  # noqa: E402  (the tests' browser flags, one list)

PROGRAM = """seed torus({torus})
generations {generations}
label A #d04030
label B #3070c0
paint A
param r = 0.25 in 0.05 .. 0.45
param h = 0.3 in 0 .. 1
rule A -> extrude(height: h * size, scale: 0.6) {{ top: A, sides: B }}
rule B -> inset(scale: 0.8) {{ top: A }}
finally {{ corner_cutting(ratio: r) }}
"""
SIZES = {  # name -> (torus, generations): 1,000, 100,000 and 1,000,000 faces
    "1k": ("10, 5", 1),
    "100k": ("40, 25", 2),
    "1m": ("50, 40", 3),
}
R_VALUES = (0.3, 0.2, 0.35, 0.15, 0.4, 0.25, 0.33)
H_VALUES = (0.35, 0.25, 0.4, 0.2, 0.3, 0.45, 0.28)

VIEWER_STATE = """() => {
  const v = window.facelsysViewer || {};
  return { version: v.version ?? null, drawn: v.drawn || 0, times: v.times || null,
           error: v.error || null, now: performance.timeOrigin + performance.now() };
}"""


def _state(page) -> dict:
    return page.evaluate(VIEWER_STATE)


ON_SCREEN = """() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(
  () => done(performance.timeOrigin + performance.now()))))"""


def _on_screen(page) -> float:
    """Epoch ms when the frame last drawn is on the screen: the second animation frame after
    it starts only once the compositor has the first (WebGL's draw calls return at once; a
    software rasterizer finishes them later: at 1M faces seconds later)."""
    return page.evaluate(ON_SCREEN)


def _wait_new(
    page, before: dict, started_ms: float, timeout_s: float = 120.0
) -> tuple[float, float]:
    """Milliseconds from `started_ms` (epoch) to the new mesh in the buffers (the page's own
    stamp `times.version`) and to its first frame on the screen."""
    changed = f"window.facelsysViewer && window.facelsysViewer.version !== {before['version']!r}"
    page.wait_for_function(f"() => {changed}", polling=5, timeout=timeout_s * 1000)
    page.wait_for_function(
        "() => { const t = window.facelsysViewer.times; return t.drawn >= t.version; }",
        polling=5,
        timeout=timeout_s * 1000,
    )
    shown = _on_screen(page)
    return _state(page)["times"]["version"] - started_ms, shown - started_ms


def _replace_param(text: str, name: str, value: float) -> str:
    return re.sub(rf"^param {name} = [0-9.]+", f"param {name} = {value}", text, flags=re.M)


class Watch:
    """`facelsys watch FILE --port 0` in its own process; its URL."""

    def __init__(self, path: Path) -> None:
        command = [sys.executable, "-m", "facelsys", "watch", str(path), "--port", "0", "-q"]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, cwd=ROOT)
        line = self.process.stdout.readline()
        match = re.search(r"open (http://\S+)", line)
        if match is None:
            self.stop()
            raise RuntimeError(f"facelsys watch said {line!r}")
        self.url = match.group(1)

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()


def _print(kind: str, timings: list[tuple[float, float]]) -> None:
    buffered = _median([b for b, _ in timings])
    shown = _median([d for _, d in timings])
    print(f"  {kind:24s} in buffers {buffered}   on screen {shown}")


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):7.0f} ms  ({min(values):.0f}-{max(values):.0f})"


def measure(browser, name: str, runs: int) -> dict[str, list[tuple[float, float]]]:
    torus, generations = SIZES[name]
    text = PROGRAM.format(torus=torus, generations=generations)
    results: dict[str, list[tuple[float, float]]] = {}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"live-{name}.flsys"
        path.write_text(text)
        watch = Watch(path)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 700})
            page.goto(watch.url)  # the first run: wait for it, it is not measured
            page.wait_for_function(
                "() => window.facelsysViewer && window.facelsysViewer.drawn > 0", timeout=300_000
            )
            loads = []
            for _ in range(runs):
                started = time.time() * 1000
                page.reload()
                page.wait_for_function(
                    "() => window.facelsysViewer && window.facelsysViewer.drawn > 0",
                    polling=5,
                    timeout=300_000,
                )
                state = _state(page)
                loads.append((state["times"]["version"] - started, _on_screen(page) - started))
            results["load"] = loads
            for kind, param, values in (
                ("save, finally only", "r", R_VALUES),
                ("save, all generations", "h", H_VALUES),
            ):
                timings = []
                for value in values[:runs]:
                    before = _state(page)
                    text = _replace_param(text, param, value)
                    started = time.time() * 1000
                    path.write_text(text)
                    timings.append(_wait_new(page, before, started))
                results[kind] = timings
            timings = []
            for value in R_VALUES[:runs]:
                before = _state(page)
                started = page.evaluate(
                    """(value) => {
                      const input = document.querySelector('input[data-name="r"]');
                      input.value = value;
                      const now = performance.timeOrigin + performance.now();
                      input.dispatchEvent(new Event("change"));
                      return now;
                    }""",
                    value + 0.01,
                )
                timings.append(_wait_new(page, before, started))
            results["slider, finally only"] = timings
            page.close()
        finally:
            watch.stop()
    return results


def view_first_frame(browser, runs: int) -> list[tuple[float, float]]:
    """`facelsys view` of the 1M-face program: its page opened to the mesh in the buffers
    and to the first frame on the screen, in ms."""
    torus, generations = SIZES["1m"]
    with tempfile.TemporaryDirectory() as folder:
        source = Path(folder) / "big.flsys"
        source.write_text(PROGRAM.format(torus=torus, generations=generations))
        html = Path(folder) / "big.html"
        subprocess.run(
            [sys.executable, "-m", "facelsys", "view", str(source), "-o", str(html), "-q"],
            check=True,
            cwd=ROOT,
        )
        print(f"facelsys view page: {html.stat().st_size / 1e6:.0f} MB")
        times = []
        for _ in range(runs):
            page = browser.new_page(viewport={"width": 1000, "height": 700})
            started = time.time() * 1000
            page.goto(html.as_uri())
            page.wait_for_function(
                "() => window.facelsysViewer && window.facelsysViewer.drawn > 0",
                polling=5,
                timeout=300_000,
            )
            state = _state(page)
            times.append((state["times"]["version"] - started, _on_screen(page) - started))
            page.close()
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--sizes", default="1k,100k,1m")
    parser.add_argument("--no-view", action="store_true", help="skip `facelsys view` of 1M")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        sys.exit("no Chromium (apt-get install chromium)")
    print(f"load {os.getloadavg()[0]:.1f}, {args.runs} runs, median (min-max), from the save")
    with sync_playwright() as driver:
        browser = driver.chromium.launch(executable_path=path, args=ARGS)
        try:
            for name in args.sizes.split(","):
                print(f"\n{name} faces ({SIZES[name][0]} torus, {SIZES[name][1]} generations)")
                for kind, timings in measure(browser, name, args.runs).items():
                    _print(kind, timings)
            if not args.no_view:
                _print("view 1m, page opened", view_first_frame(browser, args.runs))
        finally:
            browser.close()


if __name__ == "__main__":
    main()
