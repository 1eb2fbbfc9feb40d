"""Diagnosing an invalid run result: crossing pits are named as crossings (rule, file:line,
and `clamp: true` where the registry allows it), not as an inside-out mesh; a mesh that is
truly inside-out keeps that wording; the crossing search is bounded and says so; the
candidate-pair budget of the detector."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import CompileError, compile_file, compile_source
from facelsys.compiler.printer import expression_text
from facelsys.core.intersect import PairBudget, self_intersections, triangle_intersections
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.core.validate import validate
from facelsys.runtime.diagnose import (
    WINDOWS,
    blame,
    diagnose,
    find_crossings,
)
from facelsys.runtime.interpreter import Interpreter

CATALOGUE = default_catalogue()

PITS = """seed cube
label A
rule A -> extrude(height: -0.6 * size, scale: 0.6) { top: A }
"""
CLAMPED = PITS.replace("scale: 0.6)", "scale: 0.6, clamp: true)")


def write(tmp_path: Path, text: str, name: str = "pits.flsys") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run_file(path: Path, generations: int = 1):
    program = compile_file(path, catalogue=CATALOGUE).program
    interpreter = Interpreter(program)
    mesh = interpreter.start(path.parent)
    mesh = interpreter.finish(interpreter.run(mesh, generations), generations)
    return program, mesh, validate(mesh)


def inverted(mesh: PolyMesh) -> PolyMesh:
    """`mesh` with every face's corners reversed: inside-out, nothing crossing."""
    return PolyMesh.from_faces(mesh.vertices, [face[::-1] for face in mesh.faces()])


# -- the program --------------------------------------------------------------


def test_crossing_pits_are_named_as_crossings_with_their_rule_and_clamp(tmp_path):
    path = write(tmp_path, PITS)
    program, mesh, report = run_file(path)
    assert report.failures and report.failures[0].name == "volume"  # the case of the issue
    diagnosis = diagnose(program, mesh, report)
    assert diagnosis.cause == "crossing"
    assert diagnosis.suffix.startswith(
        f": the faces made by the rule at {path}:3 (extrude, height -0.6 * size) cross each "
        "other: 30 faces intersect (faces 0, 1, 2, 3, 4, 5, 6, 7 and 22 more)"
    )
    assert "a pit deeper than the room beside it crosses its neighbours' pits" in diagnosis.suffix
    assert "`clamp: true` on that extrude limits each extrusion" in diagnosis.suffix
    volume = diagnosis.report.check("volume")
    assert volume.ok is False
    assert "crosses itself" in volume.message and "point inward" not in volume.message
    assert set(volume.faces.tolist()) == set(range(30))
    assert diagnosis.search is not None and diagnosis.search.complete
    expected = self_intersections(mesh).pairs
    assert np.array_equal(diagnosis.search.pairs, expected)
    assert diagnosis.to_dict()["rules"] == [{"rule": 0, "source": f"{path}:3"}]
    # every other check is the validator's own
    for before, after in zip(report.checks, diagnosis.report.checks, strict=True):
        assert before.name == after.name and before.ok == after.ok
        if before.name != "volume":
            assert before == after


def test_clamp_true_makes_the_run_succeed(tmp_path, capsys):
    path = write(tmp_path, CLAMPED)
    out = tmp_path / "x.ply"
    code = main(["run", str(path), "-n", "1", "-o", str(out), "-q"])
    capsys.readouterr()
    assert code == 0 and out.exists()


def test_run_names_the_crossing_rule_and_suggests_clamp(tmp_path, capsys):
    path = write(tmp_path, PITS)
    out = tmp_path / "x.ply"
    code = main(["run", str(path), "-n", "1", "-o", str(out)])
    _, err = capsys.readouterr()
    assert code == 1 and not out.exists()
    assert f"{path}:3" in err
    assert "cross each other" in err
    assert "`clamp: true`" in err
    assert "the faces point inward" not in err


def test_scale_one_or_more_is_not_told_to_clamp(tmp_path):
    # clamp only shortens heights: caps as wide as their faces collide at any height
    # (ClampError), so the advice is a smaller scale first
    text = PITS.replace(", scale: 0.6", "")
    program, mesh, report = run_file(write(tmp_path, text))
    diagnosis = diagnose(program, mesh, report)
    assert diagnosis.cause == "crossing"
    assert "caps as wide as their faces or wider (scale 1)" in diagnosis.suffix
    assert "with a scale below 1, `clamp: true` can limit" in diagnosis.suffix
    assert "`clamp: true` on that extrude" not in diagnosis.suffix


def test_clamp_is_suggested_only_where_the_registry_has_it(tmp_path):
    # the tops are relabelled in generation 2, so the crossing pairs are made by two rules:
    # the extrude (clamp) and the relabel (no clamp parameter)
    text = """seed cube
label A
label B
label C
rule A -> extrude(height: -0.6 * size, scale: 0.6) { top: B, sides: C }
rule B -> relabel { face: C }
"""
    path = write(tmp_path, text)
    program, mesh, report = run_file(path, generations=2)
    diagnosis = diagnose(program, mesh, report)
    assert diagnosis.cause == "crossing"
    assert diagnosis.rules == (0, 1)
    assert f"the rule at {path}:6 (relabel)" in diagnosis.suffix
    assert f"`clamp: true` on the extrude at {path}:5" in diagnosis.suffix
    assert "on the relabel" not in diagnosis.suffix and diagnosis.suffix.count("`clamp: true`") == 1


def test_an_extrude_already_clamped_is_not_told_to_clamp(tmp_path):
    # the crossing mesh of the unclamped program, worded against the clamped one
    _, mesh, report = run_file(write(tmp_path, PITS))
    clamped = compile_file(write(tmp_path, CLAMPED, "clamped.flsys"), catalogue=CATALOGUE).program
    diagnosis = diagnose(clamped, mesh, report)
    assert "already has `clamp: true`" in diagnosis.suffix
    assert "`clamp: true` on that extrude" not in diagnosis.suffix


# -- inside-out stays inside-out --------------------------------------------------------


def test_a_truly_inverted_mesh_still_says_inside_out():
    mesh = inverted(make_seed("cube"))
    report = validate(mesh)
    assert [c.name for c in report.failures] == ["volume"]
    diagnosis = diagnose(None, mesh, report)
    assert diagnosis.cause == "inside_out"
    assert diagnosis.suffix == ""
    assert diagnosis.report == report
    assert "the faces point inward (inside-out)" in diagnosis.report.check("volume").message


def test_an_inverted_mesh_with_provenance_still_says_inside_out(tmp_path):
    program, mesh, _ = run_file(write(tmp_path, CLAMPED))
    flipped = inverted(mesh).replace(face_attrs=mesh.face_attrs)
    report = validate(flipped)
    diagnosis = diagnose(program, flipped, report)
    assert diagnosis.cause == "inside_out"
    assert "the faces point inward (inside-out)" in str(diagnosis.report)
    assert "cross" not in diagnosis.suffix


def test_a_bounded_search_that_finds_nothing_hedges(tmp_path):
    mesh = inverted(make_seed("torus", 24, 12))
    report = validate(mesh)
    diagnosis = diagnose(None, mesh, report)
    assert diagnosis.cause == "inside_out"  # 576 triangles: searched whole
    search = find_crossings(mesh, triangles=100, windows=2)
    assert not search.complete and len(search.pairs) == 0
    hedged = diagnose(None, mesh, report, search_triangles=100)
    message = hedged.report.check("volume").message
    assert hedged.cause == "no_crossing_found"
    assert message.startswith(report.check("volume").message)
    assert "crosses itself where the search for crossings did not look" in message
    assert f"of the 288 faces searched, in {WINDOWS} sampled regions" in message


def test_topology_failures_keep_the_plain_blame(tmp_path):
    path = write(tmp_path, PITS)
    program, mesh, _ = run_file(path)
    open_mesh = PolyMesh(mesh.vertices, mesh.face_offsets[:-1], mesh.corner_vertex[:-4])
    open_mesh = open_mesh.replace(face_attrs={k: v[:-1] for k, v in mesh.face_attrs.items()})
    report = validate(open_mesh)
    assert report.check("closed").ok is False
    diagnosis = diagnose(program, open_mesh, report)
    assert diagnosis.cause == "" and diagnosis.search is None
    assert diagnosis.report is report
    assert diagnosis.suffix == blame(program, open_mesh, report)
    assert diagnosis.suffix == f" (faces made by the rules at {path}:3)"


# -- the bounded search -----------------------------------------------------------------


def test_windowed_search_finds_only_real_pairs_and_says_how_far_it_looked(tmp_path):
    text = """seed cube
label A
at 1 { catmull_clark times 2 rules }
rule A -> extrude(height: -0.6, scale: 0.6) { top: A }
"""
    _, mesh, report = run_file(write(tmp_path, text))
    assert report.check("volume").ok is False
    everything = {tuple(p) for p in self_intersections(mesh).pairs.tolist()}
    search = find_crossings(mesh, triangles=400, windows=2)
    assert search.windows == 2 and not search.complete
    assert 0 < search.searched < search.total == mesh.n_faces
    found = {tuple(p) for p in search.pairs.tolist()}
    assert found and found <= everything
    assert f"of the {mesh.n_faces:,} faces searched, in 2 sampled regions" in search.scope()
    assert find_crossings(mesh, triangles=400, windows=2).pairs.tolist() == search.pairs.tolist()


def test_face_boxes_match_a_face_by_face_reference(monkeypatch):
    import facelsys.runtime.diagnose as module

    torus = make_seed("torus", 8, 6)
    faces = torus.faces()
    mixed = PolyMesh.from_faces(
        torus.vertices, [f[:3] if k % 3 == 0 else f for k, f in enumerate(faces)]
    )
    for mesh in (torus, mixed):
        corners = [mesh.vertices[f] for f in mesh.faces()]
        for chunk in (5, 1 << 18):  # blocks of faces, and all at once
            monkeypatch.setattr(module, "BOX_CHUNK", chunk)
            lo, hi = module._face_boxes(mesh)
            assert np.allclose(lo.T, [c.min(axis=0) for c in corners], atol=1e-6)
            assert np.allclose(hi.T, [c.max(axis=0) for c in corners], atol=1e-6)


def test_pair_budget_cuts_the_search_to_a_subset():
    # two 8 x 8 grids of triangles lying flat on each other: every pair across them touches
    n = 8
    x, y = np.meshgrid(np.arange(n + 1, dtype=float), np.arange(n + 1, dtype=float))
    grid = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    vertices = np.concatenate([grid, grid + np.array([0.5, 0.5, 0.0])])
    cells = [(i * (n + 1) + j) for i in range(n) for j in range(n)]
    tris = [[c, c + 1, c + n + 2] for c in cells] + [[c, c + n + 2, c + n + 1] for c in cells]
    triangles = np.array(tris + [[a + grid.shape[0] for a in t] for t in tris])
    full = {tuple(p) for p in triangle_intersections(vertices, triangles).tolist()}
    roomy = PairBudget(10**9)
    assert {
        tuple(p) for p in triangle_intersections(vertices, triangles, budget=roomy).tolist()
    } == full
    assert not roomy.cut
    tight = PairBudget(50)
    cut = {tuple(p) for p in triangle_intersections(vertices, triangles, budget=tight).tolist()}
    assert tight.cut and cut < full
    empty = PairBudget(0)
    assert len(triangle_intersections(vertices, triangles, budget=empty)) == 0 and empty.cut


# -- expressions as a rule file writes them ---------------------------------------------

EXPRESSIONS = [
    ("-0.6 * size", "-0.6 * size"),
    ("(1 + 2 * size) / 3", "(1 + 2 * size) / 3"),
    ("size - (1 - area)", "size - (1 - area)"),
    ("-(size + 1)", "-(size + 1)"),
    ("2 ^ -degree", "2 ^ -degree"),
    ("max(size, 0.5 * area)", "max(size, 0.5 * area)"),
    ("size / (2 * area) ^ 2", "size / (2 * area) ^ 2"),
    ("normal.z * -size", "normal.z * -size"),
]


def _height(text: str):
    program = compile_source(
        f"seed cube\nlabel A\nrule A -> extrude(height: {text})\n", catalogue=CATALOGUE
    ).program
    return dict(program.rules[0].alternatives[0].apply.args)["height"]


@pytest.mark.parametrize(("source", "expected"), EXPRESSIONS)
def test_expression_text_reads_like_the_source(source, expected):
    assert expression_text(_height(source)) == expected


_ATOMS = st.sampled_from(["size", "area", "degree", "0.5", "2", "normal.z", "gen"])


@st.composite
def _expressions(draw, depth=3):
    if depth == 0 or draw(st.booleans()):
        return draw(_ATOMS)
    op = draw(st.sampled_from(["+", "-", "*", "/", "^", "neg"]))
    left = draw(_expressions(depth=depth - 1))
    if op == "neg":
        return f"-({left})"
    right = draw(_expressions(depth=depth - 1))
    return f"({left}) {op} ({right})"


@settings(max_examples=60, deadline=None)
@given(_expressions())
def test_expression_text_compiles_back_to_the_same_expression(source):
    try:
        expr = _height(source)
    except CompileError:  # e.g. (-1) ^ 0.5, folded: no real value
        assume(False)
    assert _height(expression_text(expr)) == expr


def test_apply_names_the_crossing_and_the_switch(tmp_path: Path, capsys) -> None:
    cube = tmp_path / "cube.ply"
    assert main(["seed", "cube", "-o", str(cube), "-q"]) == 0
    out = tmp_path / "pits.ply"
    argv = ["apply", "extrude", str(cube), "-o", str(out), "-p", "height=-0.6", "-p", "scale=0.6"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "cross each other" in err and "-p clamp=true" in err and not out.exists()
    assert main([*argv, "-p", "clamp=true", "-q"]) == 0
    assert out.exists()


def test_coordinates_too_far_out_are_named_not_searched(tmp_path: Path, capsys) -> None:
    """A height of 1e308 puts vertices where products overflow: the search would meet NaNs
    ('cannot convert float NaN to integer'); the error says what happened instead, at the
    rule that placed them (exit 2, before validation)."""
    rules = tmp_path / "far.flsys"
    rules.write_text(
        "seed cube\ngenerations 1\nlabel A\nrule A -> extrude(height: abs(1e308) + 0.1)\n"
    )
    code = main(["run", str(rules), "-o", str(tmp_path / "far.ply"), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and "too far out to measure" in err and "Traceback" not in err
