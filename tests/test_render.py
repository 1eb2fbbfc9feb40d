"""Offscreen pictures: the requested size, every label's colour visible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from facelsys.cli import main
from facelsys.core import seeds
from facelsys.render import contact_sheet, render
from facelsys.testing import PAINTED_CUBE_COLORS, painted_cube

COLORS = list(PAINTED_CUBE_COLORS)


def _colours(path: Path) -> set[tuple[int, int, int]]:
    pixels = np.asarray(Image.open(path).convert("RGB")).reshape(-1, 3)
    return {tuple(int(c) for c in row) for row in np.unique(pixels, axis=0)}


@pytest.mark.parametrize("view", ["iso", "top", "front"])
def test_render_size_and_label_colours(tmp_path: Path, view: str) -> None:
    target = tmp_path / "cube.png"
    render(painted_cube(), target, size=(320, 240), view=view, edges=False, lighting=False)
    image = Image.open(target)
    assert image.size == (320, 240)
    seen = _colours(target)
    visible = {"iso": [1, 2, 5], "top": [5], "front": [2]}[view]  # +x, -y, +z / +z / -y
    for k in visible:
        assert COLORS[k] in seen, (view, COLORS[k])


def test_contact_sheet_has_a_panel_per_mesh(tmp_path: Path) -> None:
    target = tmp_path / "sheet.png"
    meshes = [(f"gen {g}", seeds.cube()) for g in range(3)]
    contact_sheet(meshes, target, panel=(200, 150))
    assert Image.open(target).size == (600, 150)


def test_render_command(tmp_path: Path, capsys) -> None:
    examples = Path(__file__).resolve().parents[1] / "examples"
    target = tmp_path / "spiky.png"
    assert (
        main(
            [
                "render",
                str(examples / "spiky-cube.flsys"),
                "-o",
                str(target),
                "--size",
                "200x150",
                "-n",
                "1",
            ]
        )
        == 0
    )
    assert Image.open(target).size == (200, 150)
    assert (
        main(["render", str(examples / "spiky-cube.flsys"), "-o", str(target), "--size", "huge"])
        == 2
    )
