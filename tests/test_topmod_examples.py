"""The examples that need TopMod's parameters (the paper's pentagonalization without straight
corners, Figure 11's octahedral tree, Figure 12's dodecahedral shape) print: `facelsys run`
reports them printable, as written to STL (validity, the prediction and reproducibility are
tests/test_example_programs.py's, for every example)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import facelsys
from facelsys.cli import main
from facelsys.core.triangulate import triangulate
from facelsys.io import load_mesh

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(capsys, *argv: str) -> tuple[int, dict, str]:
    code = main(["run", *argv, "-q", "--json"])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


@pytest.mark.parametrize(
    ("name", "notes"),
    [
        ("pentagonal-clean", ["non_planar"]),  # offset pulls the edge thirds off the edges
        ("octahedral-tree", []),
        ("dodecahedral-detail", ["non_planar"]),  # hexagons bent where a cap was taken out
    ],
)
def test_example_is_printable(name: str, notes: list[str], tmp_path: Path, capsys) -> None:
    out = tmp_path / f"{name}.stl"
    code, report, err = _run(capsys, str(EXAMPLES / f"{name}.flsys"), "-o", str(out))
    printability = report["printability"]
    assert code == 0 and printability["printable"] is True, printability
    assert "warning: not printable" not in err
    assert [f["check"] for f in printability["findings"]] == notes
    written = load_mesh(out)
    triangles = written.vertices[triangulate(written)[0]]
    areas = np.linalg.norm(
        np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1
    )
    assert areas.min() > 1e-3 * areas.mean()


def test_pentagonalization_without_the_offset_is_not_printable(tmp_path: Path, capsys) -> None:
    """The same program with offset 0: straight corners, so STL triangles without area and
    faces that collapse in float32."""
    path = EXAMPLES / "pentagonal-clean.flsys"
    out = tmp_path / "straight.stl"
    code, report, err = _run(capsys, str(path), "-D", "o=0", "-o", str(out))
    assert code == 0 and report["printability"]["printable"] is False
    assert "not printable" in err
    mesh = facelsys.generate(path, params={"o": 0.0})
    triangles = mesh.vertices[triangulate(mesh)[0]]
    areas = np.linalg.norm(
        np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1
    )
    assert np.any(areas < 1e-12 * areas.mean())
