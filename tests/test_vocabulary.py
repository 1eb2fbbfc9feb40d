"""The paper's and TopMod's names: aliases of operators and schemes, declared with them, that
rule files, `facelsys apply`, `facelsys ops NAME` and the API accept, and that every "did you
mean" offers; `true`/`false` for a switch on the command line."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from facelsys.catalogue import default_catalogue, operators_text
from facelsys.compiler import CompileError, compile_source
from facelsys.core.seeds import make_seed
from facelsys.driver import generate
from facelsys.io import load_mesh, save_mesh
from facelsys.launch import run_command
from facelsys.ops import (
    OPERATORS,
    OperatorError,
    apply_operator,
    get_operator,
    register_operator,
)
from facelsys.ops.registry import OPERATOR_ALIASES, operator_names
from facelsys.schemes import SCHEMES, SchemeError, get_scheme, register_scheme
from facelsys.testing import registered

CATALOGUE = default_catalogue()
# A throwaway operator and scheme to register: copies of stellate and kis as declared (the
# registry derives clamp and ring, so they are left out).
_STELLATE = OPERATORS["stellate"]
TENT = dataclasses.replace(
    _STELLATE,
    name="tent",
    aliases=(),
    params=tuple(p for p in _STELLATE.params if p.name != "clamp"),
    roles=tuple(r for r in _STELLATE.roles if not r.gathers),
)
FAN = dataclasses.replace(SCHEMES["kis"], name="fan", aliases=())

# The names a reader of the paper or a TopMod user writes, and what they are here.
PAPER_OPERATORS = {
    "cubical": "extrude",  # the paper's and TopMod's "cubical extrusion"
    "tetrahedral": "stellate",  # the paper's "tetrahedral extrusion"
    "small_rhombicuboctahedral": "rhombicuboctahedral",  # TopMod's
}
PAPER_SCHEMES = {
    "loop": "loop_style",  # the paper's "Loop style remeshing"
    "vertex_insertion": "catmull_clark",  # "Catmull-Clark ... also called vertex insertion"
    "linear_vertex_insertion": "catmull_clark",  # TopMod's
    "root3": "sqrt3",  # TopMod's "Root-3"
    "pentagonalization": "pentagonal",  # the paper's and TopMod's
    "vertex_truncation": "truncate",  # TopMod's
    "dual_pentagonalization": "dual_pentagonal",  # TopMod's, derived from the alias
    "dual_loop": "dual_loop_style",  # TopMod's "Dual Loop Style"
    "corner_cutting": "corner_cutting",  # the paper's, a scheme's own name
    "simplest": "ambo",
    "honeycomb": "honeycomb",
    "checkerboard": "checkerboard",
}


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = run_command(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("alias", "name"), sorted(PAPER_OPERATORS.items()))
def test_an_operator_alias_is_its_operator(alias: str, name: str, tmp_path: Path) -> None:
    assert OPERATOR_ALIASES[alias] == name and get_operator(alias) is OPERATORS[name]
    text = "seed cube\nlabel A\nlabel B\nrule A -> {op} {{ sides: B }}\n"
    aliased = compile_source(text.format(op=alias), catalogue=CATALOGUE).program
    own = compile_source(text.format(op=name), catalogue=CATALOGUE).program
    assert aliased == own  # the IR knows operators by their names
    paths = []
    for op in (alias, name):
        paths.append(tmp_path / f"{op}.flsys")
        paths[-1].write_text(text.format(op=op))
    a, b = (generate(p) for p in paths)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.face_label, b.face_label)


@pytest.mark.parametrize(("alias", "name"), sorted(PAPER_SCHEMES.items()))
def test_a_scheme_alias_runs_its_scheme(alias: str, name: str) -> None:
    assert get_scheme(alias).kernel is get_scheme(name).kernel
    assert get_scheme(alias).canonical == get_scheme(name).canonical
    text = "seed cube\nlabel A\neach {{ {scheme} }}\n"
    compiled = compile_source(text.format(scheme=alias), catalogue=CATALOGUE)
    assert compiled.program.each[0].name == alias


def test_aliases_give_the_same_mesh_as_their_names(tmp_path: Path) -> None:
    paper = tmp_path / "paper.flsys"
    paper.write_text(
        "seed tetrahedron\ngenerations 2\nlabel A\nlabel B\n"
        "rule A -> tetrahedral(height: 0.4 * size) { sides: B }\n"
        "each { rules loop { corner: A } }\nfinally { vertex_insertion }\n"
    )
    ours = tmp_path / "ours.flsys"
    ours.write_text(
        paper.read_text()
        .replace("tetrahedral", "stellate")
        .replace("loop {", "loop_style {")
        .replace("vertex_insertion", "catmull_clark")
    )
    for fmt in ("ply", "3mf"):
        a, b = tmp_path / f"a.{fmt}", tmp_path / f"b.{fmt}"
        assert run_command(["run", str(paper), "-o", str(a), "-q", "--no-printability"]) == 0
        assert run_command(["run", str(ours), "-o", str(b), "-q", "--no-printability"]) == 0
        assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize(
    ("line", "meant"),
    [
        ("rule A -> tetrahedal", "tetrahedral"),
        ("rule A -> cubicl { top: A }", "cubical"),
        ("rule A -> smal_rhombicuboctahedral", "small_rhombicuboctahedral"),
        ("each { vertex_insertio }", "vertex_insertion"),
        ("each { pentagonalisation }", "pentagonalization"),
        ("each { loops }", "loop"),
    ],
)
def test_did_you_mean_offers_the_aliases_in_a_rule_file(line: str, meant: str) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(f"seed cube\nlabel A\n{line}\n", catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert error.hint == f"did you mean '{meant}'?", error
    assert error.span.line == 3


def test_an_alias_in_the_wrong_place_is_named_for_what_it_is() -> None:
    with pytest.raises(CompileError) as caught:
        compile_source("seed cube\nlabel A\nrule A -> loop\n", catalogue=CATALOGUE)
    assert "'loop' is a global scheme" in caught.value.errors[0].hint
    with pytest.raises(CompileError) as caught:
        compile_source("seed cube\nlabel A\neach { cubical }\n", catalogue=CATALOGUE)
    assert "'cubical' is a face operator" in caught.value.errors[0].hint


def test_the_api_takes_aliases_and_offers_them(tmp_path: Path) -> None:
    cube = make_seed("cube")
    assert apply_operator(cube, "cubical").mesh.n_faces == 30
    with pytest.raises(OperatorError, match="did you mean 'tetrahedral'"):
        apply_operator(cube, "tetrahedal")
    with pytest.raises(SchemeError, match="did you mean 'pentagonalization'"):
        get_scheme("pentagonalisation")


def test_apply_takes_an_alias_and_a_switch_as_true_or_false(tmp_path: Path, capsys) -> None:
    cube, out = tmp_path / "cube.obj", tmp_path / "out.obj"
    save_mesh(make_seed("cube"), cube)
    code, _, err = _cli(capsys, "apply", "cubical", str(cube), "-o", str(out), "-p", "clamp=true")
    assert code == 0, err
    assert load_mesh(out).n_faces == 30
    code, _, err = _cli(capsys, "apply", "cubical", str(cube), "-o", str(out), "-p", "clamp=False")
    assert code == 0, err
    code, _, err = _cli(capsys, "apply", "cubical", str(cube), "-o", str(out), "-p", "clamp=on")
    assert code == 2 and "'on' is not true or false" in err
    code, _, err = _cli(capsys, "apply", "tetrahedal", str(cube), "-o", str(out))
    assert code == 2 and "did you mean 'tetrahedral'" in err
    code, _, err = _cli(capsys, "apply", "cubical", str(cube), "-o", str(out), "-r", "sids=A")
    assert code == 2 and "did you mean 'sides'" in err


def test_ops_lists_the_aliases_and_shows_one_entry_by_any_name(capsys) -> None:
    text = operators_text()
    for alias, name in PAPER_OPERATORS.items():
        block = text[text.index(f"{name}: ") :].split("\n\n")[0]
        assert f"also called {alias}" in block
    code, out, _ = _cli(capsys, "ops", "tetrahedral")
    assert code == 0
    assert out.startswith("tetrahedral is another name for stellate\nstellate: ")
    code, out, _ = _cli(capsys, "ops", "vertex_insertion")
    assert code == 0 and "vertex_insertion is another name for catmull_clark" in out
    code, out, _ = _cli(capsys, "ops", "octahedral")
    assert code == 0 and out.startswith("octahedral: ") and "role ring:" in out
    code, _, err = _cli(capsys, "ops", "tetrahedal")
    assert code == 2 and "did you mean 'tetrahedral'?" in err
    code, _, err = _cli(capsys, "ops", "zzzz")
    assert code == 2 and "`facelsys ops` lists them all" in err


def test_check_json_names_the_alias_hint(tmp_path: Path, capsys) -> None:
    path = tmp_path / "typo.flsys"
    path.write_text("seed cube\nlabel A\nrule A -> cubicle\n")
    code, out, _ = _cli(capsys, "check", "--json", str(path))
    assert code == 2
    [error] = json.loads(out)["diagnostics"]
    assert error["hint"] == "did you mean 'cubical'?"


def test_a_registered_alias_is_in_every_lookup_and_gone_after() -> None:
    with registered(dataclasses.replace(TENT, aliases=("tepee",))):
        assert get_operator("tepee").name == "tent"
        assert "tepee" in operator_names() and "tepee" in CATALOGUE.operators
        program = compile_source(
            "seed cube\nlabel A\nrule A -> tepee\n", catalogue=CATALOGUE
        ).program
        assert program.rules[0].alternatives[0].apply.operator == "tent"
    assert "tepee" not in OPERATOR_ALIASES and "tepee" not in CATALOGUE.operators


@pytest.mark.parametrize(
    ("aliases", "match"),
    [
        (("extrude",), "registered twice"),  # an operator's name
        (("cubical",), "registered twice"),  # another operator's alias
        (("tent",), "aliases repeat"),
        (("peak", "peak"), "aliases repeat"),
        (("2peak",), "not a name a rule file can spell"),
    ],
)
def test_operator_aliases_are_refused_when_taken_or_unspellable(aliases, match) -> None:
    before, names = dict(OPERATORS), dict(OPERATOR_ALIASES)
    with pytest.raises(ValueError, match=match):
        register_operator(dataclasses.replace(TENT, aliases=aliases))
    assert before == OPERATORS and names == OPERATOR_ALIASES  # nothing half-registered


def test_a_scheme_may_not_take_an_operator_alias() -> None:
    with pytest.raises(ValueError, match="an operator has that name"):
        register_scheme(dataclasses.replace(FAN, aliases=("cubical",)))
    assert "fan" not in SCHEMES


def test_the_api_offers_the_nearest_seed_too() -> None:
    with pytest.raises(ValueError, match="did you mean 'icosahedron'"):
        make_seed("icosahedon")
