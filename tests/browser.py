"""Headless Chromium for the viewer, watch and paint tests (Debian's /usr/bin/chromium through
playwright; `playwright install` downloads are not used).

Without a browser the tests skip, unless FACELSYS_REQUIRE_BROWSER is set (CI sets it in
.ci/run), where they fail: a missing browser must never pass for a tested page.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

# Software WebGL (SwiftShader) without a GPU or display; no network chatter of the browser's own.
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def chromium_path() -> str | None:
    """Debian's Chromium (or FACELSYS_CHROMIUM), None when there is none."""
    wanted = os.environ.get("FACELSYS_CHROMIUM", "/usr/bin/chromium")
    return wanted if Path(wanted).exists() else shutil.which("chromium")


def _unavailable(reason: str) -> None:
    if os.environ.get("FACELSYS_REQUIRE_BROWSER"):
        pytest.fail(f"{reason}, and FACELSYS_REQUIRE_BROWSER is set")
    pytest.skip(reason)


@contextmanager
def chromium() -> Iterator[Any]:
    """A launched headless browser (playwright's Browser)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install -e '.[test]')")
    path = chromium_path()
    if path is None:
        _unavailable("no Chromium at /usr/bin/chromium (apt-get install chromium)")
    with sync_playwright() as driver:
        browser = driver.chromium.launch(executable_path=path, args=ARGS)
        try:
            yield browser
        finally:
            browser.close()


def wait_for_viewer(page: Any, condition: str = "v.ready", timeout: float = 30_000) -> None:
    """Wait until `condition` (JavaScript over `v`, the page's facelsysViewer) holds."""
    page.wait_for_function(
        f"(() => {{ const v = window.facelsysViewer; return v && ({condition}); }})()",
        timeout=timeout,
    )


def canvas_pixels(page: Any) -> np.ndarray:
    """(H, W, 3) uint8 screenshot of the viewer's canvas."""
    from io import BytesIO

    from PIL import Image

    png = page.locator("#view").screenshot()
    return np.asarray(Image.open(BytesIO(png)).convert("RGB"))


def colour_share(pixels: np.ndarray, colour: tuple[int, int, int], tolerance: int = 3) -> float:
    """The fraction of pixels within `tolerance` of `colour` in every channel."""
    close = np.all(np.abs(pixels.astype(np.int16) - np.asarray(colour)) <= tolerance, axis=-1)
    return float(close.mean())
