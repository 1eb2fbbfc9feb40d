"""The 3MF export in PrusaSlicer itself, through its command line (Debian's `prusa-slicer`,
headless: --info, --export-3mf and --export-gcode need no display): it loads the model as one
closed solid at the size asked, keeps the painting of every label through its own re-export,
and slices it into one tool per label in the label's colour.

Without the binary these tests skip, unless FACELSYS_REQUIRE_PRUSASLICER is set (CI sets it in
.ci/run, which installs prusa-slicer), where they fail: a missing slicer must never pass for a
tested print.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from painting import CORE_3MF, SLIC3RPE, paint_label

import facelsys.io.threemf
from facelsys.core.labels import LabelTable
from facelsys.core.seeds import make_seed
from facelsys.core.triangulate import triangulate
from facelsys.io import load_mesh, save_mesh
from facelsys.io.threemf import PAINTED_LABELS
from facelsys.launch import run_command

ROOT = Path(__file__).resolve().parent.parent
SPIKY = ROOT / "examples" / "spiky-cube.flsys"
TIMEOUT = 300  # seconds for one PrusaSlicer command (slicing here takes a few)


@pytest.fixture(scope="module")
def prusa_slicer() -> str:
    found = shutil.which("prusa-slicer")
    if found is None:
        reason = "prusa-slicer is not installed (apt-get install prusa-slicer)"
        if os.environ.get("FACELSYS_REQUIRE_PRUSASLICER"):
            pytest.fail(f"{reason}, and FACELSYS_REQUIRE_PRUSASLICER is set")
        pytest.skip(reason)
    return found


def slicer(binary: str, tmp_path: Path, *args: str) -> str:
    """Run PrusaSlicer with a settings folder of its own (nothing of the machine's profiles
    reaches the test); its output, after checking it succeeded."""
    done = subprocess.run(
        [binary, "--datadir", str(tmp_path / "datadir"), *args],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return done.stdout


@pytest.fixture(scope="module")
def spiky(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """spiky-cube.flsys as `facelsys run --size 80mm` writes it (4 labels)."""
    path = tmp_path_factory.mktemp("spiky") / "spiky.3mf"
    assert run_command(["run", str(SPIKY), "-o", str(path), "-q", "--size", "80mm"]) == 0
    return path


def info(text: str) -> dict[str, str]:
    return dict(
        (key.strip(), value.strip())
        for key, sep, value in (line.partition("=") for line in text.splitlines())
        if sep
    )


def test_prusaslicer_loads_one_closed_solid_at_the_size_asked(
    prusa_slicer: str, spiky: Path, tmp_path: Path
) -> None:
    facts = info(slicer(prusa_slicer, tmp_path, "--info", str(spiky)))
    mesh = load_mesh(spiky)
    assert facts["manifold"] == "yes"
    assert "open_edges" not in facts
    assert int(facts["number_of_facets"]) == mesh.n_faces
    sizes = [float(facts[f"size_{axis}"]) for axis in "xyz"]
    assert max(sizes) == pytest.approx(80.0, abs=1e-4)
    assert sizes == pytest.approx((mesh.bounds[1] - mesh.bounds[0]).tolist(), abs=1e-4)


def painted_triangles(path: Path) -> tuple[list[int | None], np.ndarray]:
    """Per triangle of a 3MF's first object, its painted label; and its corner positions."""
    with zipfile.ZipFile(path) as package:
        root = ET.fromstring(package.read("3D/3dmodel.model"))
    vertices = np.array(
        [[float(v.get(a)) for a in "xyz"] for v in root.iter(f"{{{CORE_3MF}}}vertex")]
    )
    triangles = list(root.iter(f"{{{CORE_3MF}}}triangle"))
    corners = np.array([[int(t.get(f"v{k}")) for k in (1, 2, 3)] for t in triangles])
    labels = [paint_label(t.get(f"{{{SLIC3RPE}}}mmu_segmentation")) for t in triangles]
    return labels, vertices[corners]


def test_prusaslicer_keeps_every_label_s_painting_in_its_own_3mf(
    prusa_slicer: str, spiky: Path, tmp_path: Path
) -> None:
    """PrusaSlicer's re-export (which drops base materials) has one object of one volume
    over every triangle, each triangle painted with its label's extruder, in place."""
    again = tmp_path / "again.3mf"
    slicer(prusa_slicer, tmp_path, "--export-3mf", "--output", str(again), str(spiky))
    mesh = load_mesh(spiky)
    tris, tri_face = triangulate(mesh)
    labels, corners = painted_triangles(again)
    assert labels == mesh.face_label[tri_face].tolist()
    with zipfile.ZipFile(again) as package:
        config = ET.fromstring(package.read("Metadata/Slic3r_PE_model.config"))
        root = ET.fromstring(package.read("3D/3dmodel.model"))
    volumes = config.findall("./object/volume")
    assert [(v.get("firstid"), v.get("lastid")) for v in volumes] == [("0", str(len(tris) - 1))]
    # The same triangles in the object's own coordinates; the build item sets it on the bed.
    np.testing.assert_allclose(corners, mesh.vertices[tris], atol=1e-5)
    item = root.find(f".//{{{CORE_3MF}}}item")
    placement = np.array(item.get("transform").split(), dtype=float).reshape(4, 3)
    np.testing.assert_allclose(placement[:3], np.eye(3))
    assert placement[3][2] == pytest.approx(-mesh.bounds[0][2], abs=1e-5)


def gcode_settings(path: Path) -> dict[str, str]:
    """The `; key = value` lines PrusaSlicer writes at the end of its G-code."""
    found = re.findall(r"^; ([a-z_ \[\]()]+?) = (.*)$", path.read_text(), flags=re.MULTILINE)
    return dict(found)


def slice_with_tools(binary: str, model: Path, tmp_path: Path) -> tuple[dict[str, str], list]:
    """Slice `model` with the settings it carries; the G-code's settings and the tools it
    changes to."""
    gcode = tmp_path / "model.gcode"
    slicer(binary, tmp_path, "--export-gcode", "--output", str(gcode), str(model))
    tools = sorted({int(t) for t in re.findall(r"^T(\d+)\s*$", gcode.read_text(), re.MULTILINE)})
    return gcode_settings(gcode), tools


def test_prusaslicer_slices_one_tool_per_label_in_the_label_s_colour(
    prusa_slicer: str, spiky: Path, tmp_path: Path
) -> None:
    settings, tools = slice_with_tools(prusa_slicer, spiky, tmp_path)
    mesh = load_mesh(spiky)
    colours = ";".join(f"#{r:02X}{g:02X}{b:02X}" for r, g, b in mesh.labels.colors)
    assert settings["extruder_colour"] == colours
    assert settings["filament_colour"] == colours
    assert tools == list(range(len(mesh.labels.names)))
    used = [float(x) for x in settings["filament used [mm]"].split(",")]
    assert len(used) == 4 and all(x > 0 for x in used)  # every label's filament prints


def test_prusaslicer_paints_the_first_16_of_more_labels(prusa_slicer: str, tmp_path: Path) -> None:
    """18 labels: 16 extruders, each printing; the last two labels print with extruder 1."""
    torus = make_seed("torus", 24, 12)
    count = PAINTED_LABELS + 2
    table = LabelTable.from_names(
        [f"L{k}" for k in range(count)], [(k * 13, 200 - k * 7, k * 11) for k in range(count)]
    )
    labels = np.arange(torus.n_faces, dtype=np.int32) % count
    path = tmp_path / "many.3mf"
    save_mesh(torus.replace(labels=table, face_label=labels), path, size="60mm")
    settings, tools = slice_with_tools(prusa_slicer, path, tmp_path)
    assert tools == list(range(PAINTED_LABELS))
    used = [float(x) for x in settings["filament used [mm]"].split(",")]
    assert len(used) == PAINTED_LABELS and all(x > 0 for x in used)


def test_prusaslicer_loads_a_3mf_deflated_by_isal(
    prusa_slicer: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Large models' parts are deflated by ISA-L (facelsys.io.package): PrusaSlicer reads such
    a package as the zlib one, one closed solid with every facet."""
    monkeypatch.setattr(facelsys.io.threemf, "FAST_DEFLATE_BYTES", 0)
    path = tmp_path / "fast.3mf"
    assert run_command(["run", str(SPIKY), "-o", str(path), "-q", "--size", "80mm"]) == 0
    facts = info(slicer(prusa_slicer, tmp_path, "--info", str(path)))
    assert facts["manifold"] == "yes"
    assert int(facts["number_of_facets"]) == load_mesh(path).n_faces
