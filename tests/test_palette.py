"""Colours for parametric labels: a palette or a ramp declared with the label, so per-index
groups S(0), S(1), ... show in pictures, in the viewer and in every coloured file (one label,
material and extruder per colour its faces take, bounded); a label without one writes what it
always wrote."""

from __future__ import annotations

import json
import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest
from browser import chromium, wait_for_viewer

from facelsys.base.colours import MAX_SHADES, RAMP_STEPS, Shades
from facelsys.catalogue import default_catalogue
from facelsys.compiler import CompileError, compile_source
from facelsys.compiler.printer import to_source
from facelsys.core.labels import (
    LABEL_ARGS,
    LabelTable,
    face_colors,
    shade_colors,
    shade_indices,
    split_shades,
)
from facelsys.core.seeds import make_seed
from facelsys.driver import generate
from facelsys.io import colored_by_shade, load_mesh, save_mesh
from facelsys.io.threemf import painted_labels
from facelsys.launch import run_command
from facelsys.viewer.payload import mesh_payload

CATALOGUE = default_catalogue()
RED, BLUE, GREEN = (0xE0, 0x3C, 0x28), (0x28, 0x78, 0xE0), (0x28, 0xB0, 0x40)
# Modulus 3 by hand: octahedral's eight faces around a quad's cap, S(i) with i = 0 .. 7
PROGRAM = """seed cube
label A #c8c8c8
label S(k) [#e03c28, #2878e0, #28b040]
label T(k) #000000 .. #ffffff in 0 .. 15
rule A -> octahedral(height: 0.3 * size) { ring: S(i), top: T(15) }
"""


def _header(blob: bytes) -> dict:
    (length,) = struct.unpack("<I", blob[4:8])
    return json.loads(blob[8 : 8 + length])


def _array(blob: bytes, name: str) -> np.ndarray:
    header = _header(blob)
    start = 8 + struct.unpack("<I", blob[4:8])[0]
    entry = next(a for a in header["arrays"] if a["name"] == name)
    dtype = np.dtype(entry["dtype"]).newbyteorder("<")
    offset = start + entry["offset"]
    return np.frombuffer(blob[offset : offset + entry["count"] * dtype.itemsize], dtype=dtype)


# -- the language -------------------------------------------------------------------------


def test_a_palette_and_a_ramp_are_declared_with_the_label() -> None:
    program = compile_source(PROGRAM, catalogue=CATALOGUE).program
    a, s, t = program.labels
    assert a.shades is None and a.color == (200, 200, 200)
    assert s.shades == Shades((RED, BLUE, GREEN))
    assert t.shades == Shades(((0, 0, 0), (255, 255, 255)), ramp=True, low=0.0, high=15.0)
    source = to_source(program)
    assert "label S(p0) [#e03c28, #2878e0, #28b040]" in source
    assert "label T(p0) #000000 .. #ffffff in 0 .. 15" in source
    assert compile_source(source, catalogue=CATALOGUE).program == program  # round trip


def test_a_ramp_range_may_name_params_and_runs_through_every_stop() -> None:
    program = compile_source(
        "seed cube\nparam top = 4\nlabel R(k) #ff0000 .. #00ff00 .. #0000ff in 0 .. top * 2\n",
        catalogue=CATALOGUE,
    ).program
    shades = program.labels[0].shades
    assert shades is not None and (shades.low, shades.high) == (0.0, 8.0)
    colours = shade_colors(shades)
    assert len(colours) == RAMP_STEPS
    assert colours[0].tolist() == [255, 0, 0] and colours[-1].tolist() == [0, 0, 255]
    # halfway along is the middle stop's colour, once the steps are odd in number
    assert colours[RAMP_STEPS // 2].tolist()[1] > 200


@pytest.mark.parametrize(
    ("line", "message", "column", "hint"),
    [
        (
            "label B [#e03c28, #2878e0]",
            "label 'B' has no argument to pick its palette's colours by",
            9,
            "label B(k) [#e03c28, #2878e0]",
        ),
        (
            "label B #e03c28 .. #2878e0",
            "label 'B' has no argument to pick its ramp's colours by",
            9,
            "label B(k) #e03c28 .. #2878e0",
        ),
        ("label S(k) [#e03c28, #2878e]", "colour #2878e is not of the form #rrggbb", 22, "six"),
        (
            "label S(k) #ff0000 .. #0000ff in 5 .. 1",
            "the ramp's range 5 .. 1 is empty",
            34,
            "1 .. 5",
        ),
        ("label S(k) #ff0000 .. #0000ff in 2 .. 2", "the ramp's range 2 .. 2 is empty", 34, None),
        ("label S(k) #ff0000 .. #0000ff in 0 .. size", "unknown name 'size'", 39, "per face"),
        ("label S(k) #ff0000 .. #0000ff in 0 .. 1 / 0", "divides by zero", 39, None),
    ],
)
def test_a_malformed_palette_or_ramp_is_a_located_error_with_a_hint(
    line: str, message: str, column: int, hint: str | None
) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(f"seed cube\n{line}\n", catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert message in error.message, error
    assert (error.span.line, error.span.column) == (2, column), error
    if hint is not None:
        assert hint in (error.hint or ""), error


def test_too_many_colours_are_refused_so_a_file_holds_a_bounded_number() -> None:
    colours = ", ".join(f"#{k:06x}" for k in range(MAX_SHADES + 1))
    with pytest.raises(CompileError, match=f"a palette of {MAX_SHADES + 1} colours: at most"):
        compile_source(f"seed cube\nlabel S(k) [{colours}]\n", catalogue=CATALOGUE)
    fits = ", ".join(f"#{k:06x}" for k in range(MAX_SHADES))
    compile_source(f"seed cube\nlabel S(k) [{fits}]\n", catalogue=CATALOGUE)


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("label S(k) [#e03c28 #2878e0]", "expected ',' or ']'"),
        ("label S(k) []", "expected a colour #rrggbb"),
        ("label S(k) #ff0000 ..", "expected a colour #rrggbb"),
        ("label S(k) #ff0000 .. #0000ff in 3", "expected '..'"),
    ],
)
def test_a_palette_or_ramp_that_does_not_parse_says_what_was_expected(line, expected) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(f"seed cube\n{line}\n", catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert error.span.line == 2 and expected in (error.hint or ""), error


def test_a_colour_comment_after_a_palette_is_a_comment() -> None:
    program = compile_source(
        "seed cube\nlabel S(k) [#e03c28, #2878e0] # #00ff00 is not one of them\n",
        catalogue=CATALOGUE,
    )
    assert program.program.labels[0].shades == Shades((RED, BLUE))
    assert not program.warnings


# -- which face takes which colour --------------------------------------------------------


def test_a_palette_cycles_by_the_whole_part_of_the_first_argument() -> None:
    table = LabelTable.from_names(["P", "S"], [None, None], [None, Shades((RED, BLUE, GREEN))])
    face_label = np.array([0, 1, 1, 1, 1, 1, 1])
    first = np.array([9.0, 0.0, 1.0, 2.5, 3.0, -1.0, 1e9])
    assert shade_indices(table, face_label, first).tolist() == [0, 0, 1, 2, 0, 2, 1]
    colours = face_colors(table, face_label, first)
    assert colours[1:].tolist() == [
        list(RED),
        list(BLUE),
        list(GREEN),
        list(RED),
        list(GREEN),
        list(BLUE),
    ]
    assert colours[0].tolist() == list(table.colors[0])  # P has no palette: its own colour


def test_a_ramp_spans_its_range_or_else_the_label_faces_own() -> None:
    fixed = Shades(((0, 0, 0), (255, 255, 255)), ramp=True, low=0.0, high=10.0)
    free = Shades(((0, 0, 0), (255, 255, 255)), ramp=True)
    table = LabelTable.from_names(["F", "G"], shades=[fixed, free])
    face_label = np.array([0, 0, 0, 0, 1, 1, 1])
    first = np.array([-5.0, 0.0, 5.0, 50.0, 2.0, 3.0, 4.0])
    steps = shade_indices(table, face_label, first).tolist()
    assert steps[:4] == [0, 0, 8, RAMP_STEPS - 1]  # below and above the range: its ends
    assert steps[4:] == [0, 8, RAMP_STEPS - 1]  # G's faces run from 2 to 4
    same = LabelTable.from_names(["G"], shades=[free])
    assert shade_indices(same, np.zeros(3, int), np.full(3, 7.0)).tolist() == [0, 0, 0]


def test_split_shades_makes_a_label_per_colour_used_and_keeps_the_rest() -> None:
    table = LabelTable.from_names(
        ["A", "S", "U", "S.1"],
        [None, None, None, None],
        [None, Shades((RED, BLUE, GREEN)), Shades((RED,)), None],
    )
    face_label = np.array([0, 1, 1, 1, 1, 3])
    first = np.array([0.0, 2.0, 0.0, 5.0, 3.0, 0.0])
    labels, split = split_shades(table, face_label, first)
    # S's faces take shades 2, 0, 2, 0; U has none, so it stays one entry; a name taken
    # already ("S.1" of a seed mesh, say) is not reused
    assert split.names == ("A", "S.0", "S.2", "U", "S.1")
    assert split.colors[1:3] == (RED, GREEN)
    assert split.names[labels[1]] == "S.2" and split.names[labels[2]] == "S.0"
    assert labels.tolist() == [0, 2, 1, 2, 1, 4]
    assert not split.shades
    plain = LabelTable.from_names(["A"])
    assert split_shades(plain, face_label[:1], first[:1])[1] is plain


def test_a_table_without_shades_is_the_table_of_old() -> None:
    old = LabelTable(("A", "B"), ((1, 2, 3), (4, 5, 6)))
    assert LabelTable(("A", "B"), ((1, 2, 3), (4, 5, 6)), (None, None)) == old
    assert old.with_label("C").shades == ()
    shaded = LabelTable.from_names(["A"], shades=[Shades((RED, BLUE))])
    assert shaded.colors == (RED,)  # one colour where one is needed: its first
    assert shaded.with_label("C").shades == (Shades((RED, BLUE)), None)
    with pytest.raises(ValueError, match="one entry"):
        LabelTable(("A", "B"), ((1, 2, 3), (4, 5, 6)), (Shades((RED,)),))


# -- every picture and file ---------------------------------------------------------------


@pytest.fixture
def grown(tmp_path: Path):
    path = tmp_path / "palette.flsys"
    path.write_text(PROGRAM)
    return path, generate(path)


def test_every_coloured_format_writes_a_label_per_colour(grown, tmp_path: Path) -> None:
    path, _ = grown
    # ring index i = 0 .. 7 on each of 6 quads: i mod 3 = 0, 1, 2 for 3, 3, 2 faces a quad
    expected = {"A": 0, "S.0": 18, "S.1": 18, "S.2": 12, "T.15": 6}
    colours = {"S.0": RED, "S.1": BLUE, "S.2": GREEN, "T.15": (255, 255, 255)}
    for fmt in ("ply", "obj", "off", "glb", "3mf"):
        out = tmp_path / f"palette.{fmt}"
        assert run_command(["run", str(path), "-o", str(out), "-q", "--no-printability"]) == 0
        back = load_mesh(out)
        counts = back.label_counts()
        by_colour: dict[tuple[int, ...], int] = {}
        for k, c in enumerate(back.labels.colors):
            by_colour[tuple(c)] = by_colour.get(tuple(c), 0) + counts.get(back.labels.names[k], 0)
        triangles = 2 if fmt in ("glb", "3mf") else 1  # the caps are quads
        for name, colour in colours.items():
            faces = expected[name] * (triangles if name == "T.15" else 1)
            if fmt != "glb":  # read back by colour (facelsys reads a GLB's material names)
                assert by_colour.get(colour) == faces, (fmt, name, by_colour)
            if fmt != "off":  # read back by name (OFF has colours only)
                assert counts.get(name) == faces, (fmt, name, counts)
    mtl = (tmp_path / "palette.mtl").read_text()
    assert "newmtl S.0\nKd 0.8784313725490196 0.23529411764705882 0.1568627450980392" in mtl
    with zipfile.ZipFile(tmp_path / "palette.3mf") as package:
        config = package.read("Metadata/Slic3r_PE.config").decode()
        model = package.read("3D/3dmodel.model").decode()
    assert "extruder_colour = #E03C28;#2878E0;#28B040;#FFFFFF" in config
    assert '<base name="S.2" displaycolor="#28B040FF"/>' in model
    glb = (tmp_path / "palette.glb").read_bytes()
    (length,) = struct.unpack("<I", glb[12:16])
    materials = {m["name"]: m for m in json.loads(glb[20 : 20 + length])["materials"]}
    factor = materials["S.1"]["pbrMetallicRoughness"]["baseColorFactor"]
    linear = [((c / 255 + 0.055) / 1.055) ** 2.4 for c in BLUE]  # sRGB #2878e0 decoded
    assert factor[:3] == pytest.approx(linear)


def test_files_hold_a_bounded_number_of_colours(tmp_path: Path) -> None:
    path = tmp_path / "many.flsys"
    path.write_text(
        "seed prism(40)\nlabel A\nlabel S(k) [#ff0000, #00ff00]\nlabel R(k) #000000 .. #ffffff\n"
        "rule A -> octahedral { corners: S(i * 7), sides: R(i * i) }\n"
    )
    mesh = generate(path)
    split = colored_by_shade(mesh)
    names = set(split.labels.names)
    assert {n for n in names if n.startswith("S.")} == {"S.0", "S.1"}
    ramp = {n for n in names if n.startswith("R.")}
    assert 2 < len(ramp) <= RAMP_STEPS  # 40 distinct i * i, 16 colours at most
    out = tmp_path / "many.3mf"
    save_mesh(mesh, out)
    tri = load_mesh(out)
    assert len(painted_labels(tri.labels, tri.face_label)) <= 1 + 2 + RAMP_STEPS + 1


def test_a_label_without_shades_writes_what_it_wrote(tmp_path: Path) -> None:
    mesh = make_seed("cube")
    assert colored_by_shade(mesh) is mesh
    plain = tmp_path / "plain.flsys"
    plain.write_text(
        "seed cube\nlabel A #c8c8c8\nlabel S(k) #e03c28\nrule A -> extrude { sides: S(i) }\n"
    )
    grown_plain = generate(plain)
    assert colored_by_shade(grown_plain) is grown_plain
    blob = mesh_payload(grown_plain)
    assert "face_color" not in {a["name"] for a in _header(blob)["arrays"]}
    assert all("shades" not in entry for entry in _header(blob)["labels"])


def test_the_viewer_payload_lists_the_shades_and_each_face_colour(grown) -> None:
    _, mesh = grown
    blob = mesh_payload(mesh)
    header = _header(blob)
    s = next(entry for entry in header["labels"] if entry["name"] == "S")
    assert s["color"] == "#e03c28" and s["faces"] == 48  # the label as before, all its faces
    # ring index k = 0 .. 7: k mod 3 = 0 for 0, 3, 6; 1 for 1, 4, 7; 2 for 2, 5
    assert s["ramp"] is False and s["size"] == 3
    assert s["shades"] == [
        {"shade": 0, "color": "#e03c28", "faces": 18, "k": [0.0, 6.0]},
        {"shade": 1, "color": "#2878e0", "faces": 18, "k": [1.0, 7.0]},
        {"shade": 2, "color": "#28b040", "faces": 12, "k": [2.0, 5.0]},
    ]
    t = next(entry for entry in header["labels"] if entry["name"] == "T")
    assert t["ramp"] is True and t["shades"] == [
        {"shade": RAMP_STEPS - 1, "color": "#ffffff", "faces": 6, "k": [15.0, 15.0]}
    ]
    colours = _array(blob, "face_color").reshape(-1, 3)
    first = mesh.face_attrs[LABEL_ARGS][:, 0]
    assert np.array_equal(colours, face_colors(mesh.labels, mesh.face_label, first))
    assert np.array_equal(_array(blob, "face_label"), mesh.face_label)  # labels as before


def test_a_picture_shows_each_face_in_its_shade(grown) -> None:
    pytest.importorskip("pyvista")
    from facelsys.render import polydata

    _, mesh = grown
    rgb = np.asarray(polydata(mesh).cell_data["rgb"])
    s = mesh.face_label == mesh.labels.names.index("S")
    shades = {tuple(c) for c in rgb[s].tolist()}
    assert shades == {RED, BLUE, GREEN}


def test_the_page_legend_lists_each_shade_with_its_groups(grown, tmp_path: Path) -> None:
    path, _ = grown
    page_file = tmp_path / "palette.html"
    assert run_command(["view", str(path), "-o", str(page_file), "-q"]) == 0
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 640, "height": 480})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        wait_for_viewer(page)
        rows = page.locator("#legend li.shades")
        assert rows.count() == 2  # S's palette and T's ramp, each under its label
        chips = rows.nth(0).locator(".shade")
        assert chips.all_inner_texts() == ["0..6", "1..7", "2..5"]
        assert "18 faces" in chips.nth(0).get_attribute("title")
        assert "floor(k) mod 3 = 2" in chips.nth(2).get_attribute("title")
        colours = chips.locator(".swatch").evaluate_all(
            "s => s.map(e => getComputedStyle(e).backgroundColor)"
        )
        assert colours == ["rgb(224, 60, 40)", "rgb(40, 120, 224)", "rgb(40, 176, 64)"]
        assert rows.nth(1).locator(".shade").all_inner_texts() == ["15"]
        assert not errors
