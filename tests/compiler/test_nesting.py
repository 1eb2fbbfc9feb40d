"""Deep and long programs (issue 15, class 2): chains of one precedence level are one node
however long, nesting past `facelsys.base.limits` is a located error from the parser, and what is
within the limits goes through every pass (checker, lowering, printer, JSON, evaluation,
prediction) under Python's default recursion limit. Each test failed before: with a
RecursionError, or (the 3,000-term sum) folding every subtree again at every node."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from facelsys.base.limits import MAX_EXPRESSION_DEPTH, MAX_OPERATOR_DEPTH
from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import CompileError, ast, compile_source
from facelsys.compiler.check.expressions import Expressions
from facelsys.compiler.diagnostics import FlsysDepthError, render
from facelsys.compiler.parse import parse
from facelsys.compiler.printer import to_source
from facelsys.lang import ir
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.runtime.predict import predict

CATALOGUE = default_catalogue()

HEAD = "seed cube\nlabel A\nlabel B\n"


def _painted(text: str):
    program = compile_source(text, catalogue=CATALOGUE).program
    return program, painted_seed(program, seed_mesh(program))


def _run(program: ir.Program, generations: int = 1):
    interpreter = Interpreter(program)
    return interpreter.run(interpreter.start(), generations)


def _depth_error(text: str) -> FlsysDepthError:
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert isinstance(error, FlsysDepthError), error
    return error


# -- chains ---------------------------------------------------------------------------------


def test_a_long_or_chain_is_one_node_and_paints() -> None:
    where = " or ".join(f"face == {k}" for k in (1, 4) * 500)  # 1,000 terms, as watch paints
    [paint] = [s for s in parse(f"{HEAD}paint B where {where}\n").statements[3:]]
    assert isinstance(paint.where, ast.Chain) and len(paint.where.operands) == 1000
    program, mesh = _painted(f"{HEAD}paint B where {where}\n")
    assert isinstance(program.paints[0].where, ir.Chain)
    names = [mesh.labels.names[k] for k in mesh.face_label]
    assert [k for k, name in enumerate(names) if name == "B"] == [1, 4]


def test_ten_thousand_terms_go_through_every_pass() -> None:
    where = " or ".join(["normal.z > 0.5"] * 10_000)
    height = " + ".join(["0.0001 * size"] * 10_000)
    text = f"{HEAD}paint B where {where}\nrule A -> extrude(height: {height}) {{ top: B }}\n"
    program, mesh = _painted(text)
    assert (
        compile_source(to_source(program), catalogue=CATALOGUE).program == program
    )  # printer round trip
    assert json.loads(program.to_json())["rules"][0]["node"] == "Rule"
    hash(program.rules[0])  # no RecursionError
    repr(program)
    assert predict(program, mesh).rows[1].faces == 5 * 5 + 1
    assert _run(program).n_faces == 26


def test_a_chain_evaluates_left_to_right_like_the_nested_form() -> None:
    """`a - b - c`, `(a - b) - c` and a left-deep tree give the same IR and values."""
    flat = _painted(f"{HEAD}rule A -> extrude(height: size - 0.1 * size - area / 7 + 0.2)\n")[0]
    nested = _painted(f"{HEAD}rule A -> extrude(height: ((size - 0.1 * size) - area / 7) + 0.2)\n")
    assert flat == nested[0]
    [(_, height)] = flat.rules[0].alternatives[0].apply.args
    assert isinstance(height, ir.Chain) and height.ops == ("-", "-", "+")
    # a constant start folds as the nested form folds: 1 + 2 + size is 3 + size
    short = _painted(f"{HEAD}rule A -> extrude(height: 1 + 2 + size)\n")[0]
    assert short.rules[0].alternatives[0].apply.args[0][1] == ir.Binary(
        "+", ir.Const(3.0), ir.Query("size")
    )


def test_a_sum_of_3000_terms_is_folded_once_per_node(monkeypatch) -> None:
    computed = []
    original = Expressions._computed
    monkeypatch.setattr(
        Expressions, "_computed", lambda *args: computed.append(1) or original(*args)
    )  # fmt: skip
    terms = 3000
    compile_source(
        f"{HEAD}rule A -> extrude(height: {' + '.join(['0.0001'] * terms)})\n", catalogue=CATALOGUE
    )
    # each literal once, each addition once (it folded every subtree at every node: ~n^2/2)
    assert len(computed) <= 2 * terms + 10


# -- depth limits ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("expression", "column"),
    [
        ("not " * 5000 + "normal.z > 0", 15 + 4 * MAX_EXPRESSION_DEPTH),
        # under the comparison: the 100th '-', the 100th 'abs('
        ("-" * 10_000 + "1 > 0", 14 + MAX_EXPRESSION_DEPTH),
        ("abs(" * 1000 + "1" + ")" * 1000 + " > 0", 11 + 4 * MAX_EXPRESSION_DEPTH),
        ("2 ^ " * 1000 + "2 > 0", None),
        ("1 - (" * 1000 + "1" + ")" * 1000 + " > 0", None),
    ],
    ids=["not-5000", "minus-10000", "calls-1000", "power-1000", "brackets-1000"],
)
def test_nesting_past_the_limit_is_a_located_error(expression: str, column: int | None) -> None:
    error = _depth_error(f"{HEAD}paint B where {expression}\n")
    assert error.span is not None and error.span.line == 4
    if column is not None:  # the first node past the limit
        assert error.span.column == column
    assert f"deeper than {MAX_EXPRESSION_DEPTH} levels" in error.message


def test_nesting_at_the_limit_compiles_and_runs() -> None:
    inside = "-" * (MAX_EXPRESSION_DEPTH - 3) + "size"  # with '>' and '*': the limit exactly
    text = f"{HEAD}rule A when 0.1 * {inside} < 1 -> extrude {{ top: B }}\n"
    assert _run(compile_source(text, catalogue=CATALOGUE).program).n_faces == 30
    _depth_error(text.replace("0.1 * ", "0.1 * -"))


def test_operators_nested_past_the_limit_are_a_located_error() -> None:
    def nested(levels: int) -> str:
        return HEAD + "rule A -> " + "inset { top: " * levels + "B" + " }" * levels + "\n"

    error = _depth_error(nested(1000))
    assert error.span is not None and error.span.line == 4
    assert error.span.column == 11 + len("inset { top: ") * MAX_OPERATOR_DEPTH
    assert f"deeper than {MAX_OPERATOR_DEPTH} levels" in error.message
    program, mesh = _painted(nested(MAX_OPERATOR_DEPTH))
    assert predict(program, mesh).rows[1].faces == 6 * (4 * MAX_OPERATOR_DEPTH + 1)
    assert _run(program).n_faces == 6 * (4 * MAX_OPERATOR_DEPTH + 1)


def test_the_deepest_program_needs_far_fewer_frames_than_the_default_limit() -> None:
    """The deepest expression inside the deepest operators, through every pass, with only
    800 frames to spare over the caller (Python's default limit is 1,000)."""
    inner = "(" + "-" * (MAX_EXPRESSION_DEPTH - 3) + "min(size, 0.01)) * 0.1"
    text = (
        "seed cube\nlabel A\nlabel B(k)\n"
        f"paint A where {'not ' * (MAX_EXPRESSION_DEPTH - 2)}normal.z > 2\n"
        "rule A -> " + "inset(scale: 0.9) { top: " * (MAX_OPERATOR_DEPTH - 1)
        + f"inset(scale: 0.9) {{ top: B({inner}), sides: A }}"
        + " }" * (MAX_OPERATOR_DEPTH - 1) + "\n"
    )  # fmt: skip
    depth, frame = 0, sys._getframe()
    while frame is not None:
        depth, frame = depth + 1, frame.f_back
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(depth + 800)
    try:
        program, mesh = _painted(text)
        assert compile_source(to_source(program), catalogue=CATALOGUE).program == program
        json.loads(program.to_json())
        hash(program.rules[0])
        repr(program)
        assert predict(program, mesh).rows[1].faces == 6 * (4 * MAX_OPERATOR_DEPTH + 1)
        out = _run(program)
    finally:
        sys.setrecursionlimit(limit)
    assert out.n_faces == 6 * (4 * MAX_OPERATOR_DEPTH + 1)
    assert np.isclose(out.face_attrs["label_args"].max(), 0.001, atol=1e-3)


@pytest.mark.parametrize("command", ["check", "run", "explain"])
def test_every_front_end_says_where_and_exits_2(command: str, tmp_path: Path, capsys) -> None:
    path = tmp_path / "deep.flsys"
    path.write_text(f"{HEAD}rule A -> extrude(height: {'-' * 10_000}1)\n")
    argv = {
        "check": ["check", "--predict", str(path)],
        "run": ["run", str(path), "-o", str(tmp_path / "x.ply"), "-q"],
        "explain": ["explain", str(path), "--face", "0"],
    }[command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"deep.flsys:4:{27 + MAX_EXPRESSION_DEPTH}: error: expression nested deeper" in err
    assert max(len(line) for line in err.splitlines()) < 400  # the 10,000 '-' not echoed
    assert not (tmp_path / "x.ply").exists()


def test_a_long_line_is_shown_as_a_window_around_the_error() -> None:
    error = _depth_error(f"{HEAD}paint B where {'not ' * 5000}normal.z > 0\n")
    text = render(error, {"<string>": f"{HEAD}paint B where {'not ' * 5000}normal.z > 0\n"})
    line, caret = text.splitlines()[1:3]
    assert line.startswith("    ...") and line.endswith("...") and len(line) < 200
    assert line[caret.index("^") :].startswith("not")
