"""`facelsys view`: one self-contained HTML page, checked in a real headless Chromium."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from browser import canvas_pixels, chromium, colour_share, wait_for_viewer

from facelsys.cli import main
from facelsys.core import seeds
from facelsys.io import save_mesh
from facelsys.testing import PAINTED_CUBE_COLORS, painted_cube
from facelsys.viewer import mesh_payload

COLOURS = list(PAINTED_CUBE_COLORS)


def _read_payload(blob: bytes) -> tuple[dict, dict[str, np.ndarray]]:
    assert blob[:4] == b"FLSV"
    (length,) = struct.unpack("<I", blob[4:8])
    assert (8 + length) % 4 == 0
    header = json.loads(blob[8 : 8 + length])
    arrays = {
        a["name"]: np.frombuffer(blob, a["dtype"], a["count"], 8 + length + a["offset"])
        for a in header["arrays"]
    }
    return header, arrays


def test_payload_is_typed_arrays_with_polygon_edges() -> None:
    header, arrays = _read_payload(mesh_payload(seeds.prism(5)))
    assert header["faces"] == 7 and header["triangles"] == 2 * 3 + 5 * 2
    assert arrays["positions"].dtype == np.float32 and len(arrays["positions"]) == 10 * 3
    assert np.array_equal(np.bincount(arrays["tri_face"]), [3, 3, 2, 2, 2, 2, 2])
    # every polygon edge is marked on exactly one triangle of each of its two faces
    bits = np.unpackbits(arrays["tri_edges"][:, None], axis=1)[:, 5:]
    assert bits.sum() == 2 * 15
    assert "face_seed" not in arrays


def test_view_page_shows_label_colours_from_every_side(tmp_path: Path) -> None:
    mesh_file, page_file = tmp_path / "cube.ply", tmp_path / "cube.html"
    save_mesh(painted_cube(), mesh_file)
    assert main(["view", str(mesh_file), "-o", str(page_file), "-q"]) == 0
    text = page_file.read_text()
    assert "http://" not in text and "https://" not in text  # nothing to fetch: works offline

    with chromium() as browser:
        page = browser.new_page(viewport={"width": 640, "height": 480})
        outside = []
        page.on("request", lambda r: r.url.startswith("file:") or outside.append(r.url))
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        wait_for_viewer(page)
        names = page.locator("#legend li .name").all_inner_texts()
        counts = page.locator("#legend li .count").all_inner_texts()
        assert names == [f"L{k}" for k in range(6)] and counts == ["1"] * 6
        assert page.locator("#paint").is_hidden()  # a static page has nothing to paint into

        page.uncheck("#lighting")  # exact label colours
        wait_for_viewer(page, "v.drawn >= 2")
        front = canvas_pixels(page)
        page.mouse.move(400, 240)
        page.mouse.down()
        page.mouse.move(400 + 393, 240 - 120, steps=4)  # half a turn round, then from below
        page.mouse.up()
        wait_for_viewer(page, "v.drawn >= 3")
        back = canvas_pixels(page)
        assert not errors and not outside

    seen = [{c for c in COLOURS if colour_share(shot, c) > 0.01} for shot in (front, back)]
    assert len(seen[0]) == 3 and len(seen[1]) == 3
    assert seen[0] | seen[1] == set(COLOURS)


def test_view_of_a_rule_file_lit_with_edges(tmp_path: Path) -> None:
    page_file = tmp_path / "spiky.html"
    example = Path(__file__).parent.parent / "examples" / "spiky-cube.flsys"
    assert main(["view", str(example), "-o", str(page_file), "-n", "1", "-q"]) == 0
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 480, "height": 360})
        page.goto(page_file.as_uri())
        wait_for_viewer(page)
        lit = canvas_pixels(page)
        page.uncheck("#edges")
        wait_for_viewer(page, "v.drawn >= 2")
        plain = canvas_pixels(page)
    dark = (lit.max(axis=-1) < 70).mean(), (plain.max(axis=-1) < 70).mean()
    assert dark[0] > dark[1]  # the edge lines
    assert (lit.min(axis=-1) < 250).mean() > 0.05  # a lit shape on the white background


def test_view_refuses_other_outputs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    mesh_file = tmp_path / "cube.ply"
    save_mesh(painted_cube(), mesh_file)
    assert main(["view", str(mesh_file), "-o", str(tmp_path / "cube.png")]) == 2
    assert "HTML" in capsys.readouterr().err
    assert not (tmp_path / "cube.png").exists()


def test_a_palette_label_shows_each_face_in_its_shade(tmp_path: Path) -> None:
    """`label S(k) [#a, #b, #c]`: the page colours each face by the shade its argument
    picks (the payload's face_color), not the label's first colour."""
    program = tmp_path / "shades.flsys"
    program.write_text(
        "seed cube\ngenerations 0\nlabel S(k) [#ff0000, #00ff00, #0000ff]\n"
        "paint S(0)\npaint S(1) where normal.x > 0.5 or normal.x < -0.5\n"
        "paint S(2) where normal.y > 0.5 or normal.y < -0.5\n"
    )
    page_file = tmp_path / "shades.html"
    assert main(["view", str(program), "-o", str(page_file), "-q"]) == 0
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 640, "height": 480})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        wait_for_viewer(page)
        page.uncheck("#lighting")
        wait_for_viewer(page, "v.drawn >= 2")
        shot = canvas_pixels(page)
        assert not errors
    shares = [colour_share(shot, c) for c in ((255, 0, 0), (0, 255, 0), (0, 0, 255))]
    assert all(share > 0.01 for share in shares), shares  # three faces seen, three shades
