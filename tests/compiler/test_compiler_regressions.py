"""Regression tests for compiler bugs found by fuzzing and review: each states the input and
what must happen (a located diagnostic, a faithful round trip, the right line)."""

from __future__ import annotations

from pathlib import Path

import pytest

from facelsys.catalogue import default_catalogue
from facelsys.compiler import CompileError, compile_file, compile_source
from facelsys.compiler.diagnostics import FlsysImportError, FlsysValueError
from facelsys.compiler.printer import to_source
from facelsys.lang import ir

CATALOGUE = default_catalogue()


def value_error_at(text: str, line: int, column: int) -> None:
    """A FlsysValueError on `line` (`column` says where the culprit starts; a fix may point
    at the whole expression instead, so only the line is asserted)."""
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    assert any(
        isinstance(e, FlsysValueError) and e.span.line == line and e.span.column <= column
        for e in caught.value.errors
    ), caught.value.errors


# -- constants the checker does not compute crash the lowering ----------------------------


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        pytest.param("seed cube\nlabel A\nrule A when size > 1/0 -> keep\n", 3, 20, id="guard"),
        pytest.param("seed cube\nlabel A\npaint A where size > 1/0\n", 3, 22, id="paint"),
        pytest.param(
            "seed cube\nlabel A(k)\npaint A(0)\nrule A(k) -> extrude { top: A(1/0) }\n",
            4,
            31,
            id="label-argument",
        ),
        pytest.param("seed cube\nlabel A\nrule A when sqrt(-1) < size -> keep\n", 3, 13, id="sqrt"),
        pytest.param("seed cube\nlabel A\nrule A when 10^1000 < size -> keep\n", 3, 13, id="pow"),
    ],
)
def test_uncomputable_constant_outside_arguments_is_a_diagnostic(
    text: str, line: int, column: int
) -> None:
    value_error_at(text, line, column)


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        pytest.param("seed cube\nparam h = (-8) ^ 0.5\n", 2, 11, id="param"),
        pytest.param(
            "seed cube\nlabel A\nrule A -> extrude(height: (-8) ^ 0.5)\n", 3, 27, id="argument"
        ),
        pytest.param(
            "seed cube\nlabel A\nrule A when size > (-8) ^ 0.5 -> keep\n", 3, 20, id="guard"
        ),
    ],
)
def test_negative_base_to_a_fractional_power_is_a_diagnostic(
    text: str, line: int, column: int
) -> None:
    value_error_at(text, line, column)


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        pytest.param("seed cube\ngenerations 1e999\n", 2, 1, id="generations"),
        pytest.param("seed cube\nrandom 1e999\n", 2, 1, id="random"),
        pytest.param("seed cube\nat 1e999 { rules }\n", 2, 1, id="at"),
        pytest.param("seed cube\neach { smooth times 1e999 }\n", 2, 8, id="times"),
        pytest.param(
            "seed cube\nlabel A\nrule A -> extrude { sides: [A] start 1e999 }\n", 3, 28, id="start"
        ),
    ],
)
def test_huge_whole_number_is_a_diagnostic(text: str, line: int, column: int) -> None:
    value_error_at(text, line, column)


@pytest.mark.parametrize(
    "value",
    [
        pytest.param(" + ".join(["1"] * 3000), id="long-sum"),
        pytest.param("- " * 2000 + "1", id="many-minus"),
    ],
)
def test_long_expression_compiles_or_is_a_diagnostic(value: str) -> None:
    try:
        compiled = compile_source(f"seed cube\nparam h = {value}\n", catalogue=CATALOGUE)
    except CompileError:
        return
    assert compiled.program.params[0].value in (3000.0, 1.0)


# -- rule formals do not shadow params in the checker -------------------------------------


def test_formal_shadowing_a_param_is_not_range_checked_as_the_param() -> None:
    text = "seed cube\nlabel A(k)\npaint A(1)\nparam k = 0\nrule A(k) -> extrude(scale: k)\n"
    compile_source(text, catalogue=CATALOGUE)


def test_formal_shadowing_a_param_is_not_a_constant() -> None:
    text = "seed cube\nlabel A(k)\npaint A(1)\nparam k = 3\nrule A(k) -> extrude(segments: k)\n"
    with pytest.raises(CompileError):
        compile_source(text, catalogue=CATALOGUE)


# -- non-finite numbers -------------------------------------------------------------------


@pytest.mark.parametrize("value", ["1e308 * 10", "1e999"])
def test_non_finite_param_is_rejected_or_round_trips(value: str) -> None:
    text = f"seed cube\nparam h = {value}\nlabel A\nrule A -> extrude(height: h * size)\n"
    try:
        program = compile_source(text, catalogue=CATALOGUE).program
    except CompileError:
        return  # rejected: fine
    assert compile_source(to_source(program), catalogue=CATALOGUE).program == program


def test_nan_define_is_outside_every_range() -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(
            "seed cube\nparam h = 1 in 0 .. 2\n", defines={"h": float("nan")}, catalogue=CATALOGUE
        )
    assert isinstance(caught.value.errors[0], FlsysValueError)


# -- the printer ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "steps",
    [
        pytest.param(
            "finally { catmull_clark { child: A(rand()) } }\n"
            "each { catmull_clark { child: A(rand()) } }\n",
            id="finally-before-each",
        ),
        pytest.param(
            "at 3 { catmull_clark { child: A(rand()) } }\n"
            "at 2 { catmull_clark { child: A(rand()) } }\n",
            id="at-out-of-order",
        ),
        pytest.param(
            "each { dual { vertex: A(rand()) } }\n"
            "at 2 { dual { vertex: A(rand()) } }\n"
            "each { dual { vertex: A(rand()) } }\n",
            id="each-after-at",
        ),
    ],
)
def test_rand_draws_survive_the_printer(steps: str) -> None:
    program = compile_source(
        f"seed cube\nlabel A(k)\npaint A(0)\n{steps}", catalogue=CATALOGUE
    ).program
    assert compile_source(to_source(program), catalogue=CATALOGUE).program == program


# -- lines ----------------------------------------------------------------------------------


@pytest.mark.parametrize("odd", ["\f", "\v", "\x1c", "\x85", "\u2028"])
def test_syntax_error_line_after_an_odd_line_break(odd: str) -> None:
    # a form feed is whitespace to the grammar; the others are legal only inside a comment
    where = odd if odd == "\f" else "\n# a comment" + odd
    text = f"seed cube{where}\nlabel A\nrule A -> extrude(height 1)\n"
    expected_line = text[: text.index("rule")].count("\n") + 1
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    assert [(e.span.line, e.span.column) for e in caught.value.errors] == [(expected_line, 26)]


def test_rendered_source_line_after_a_form_feed() -> None:
    with pytest.raises(CompileError) as caught:
        compile_source("seed cube\f\nlabel A\nrule B -> keep\n", catalogue=CATALOGUE)
    assert "<string>:3:6: error: unknown label 'B'\n    rule B -> keep\n" in str(caught.value)


def test_recovery_does_not_split_a_statement_at_a_continuation_line() -> None:
    text = "seed cube\nlabel A\nrule A -> extrude { sides: [A] start\nrandom }\nlabel B C\n"
    compile_source(
        text.replace("label B C", "label B"), catalogue=CATALOGUE
    )  # valid without the real error
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    assert [(e.span.line, e.span.column) for e in caught.value.errors] == [(5, 9)]


# -- lexing ---------------------------------------------------------------------------------


@pytest.mark.parametrize("comment", ["#c0ffee", "#add more later", "#1 the first label"])
def test_comment_on_the_line_after_a_label_is_a_comment(comment: str) -> None:
    program = compile_source(
        f"seed cube\nlabel A\n{comment}\nrule A -> keep\n", catalogue=CATALOGUE
    ).program
    assert program.labels[0].color is None


# -- files ----------------------------------------------------------------------------------


@pytest.mark.parametrize("imported", [False, True], ids=["main-file", "imported-file"])
def test_file_that_is_not_utf8_is_an_import_error(tmp_path: Path, imported: bool) -> None:
    latin = tmp_path / "latin.flsys"
    latin.write_bytes(b"# caf\xe9\nlabel A\n")
    path = latin
    if imported:
        path = tmp_path / "main.flsys"
        path.write_text('import "latin.flsys"\nseed cube\n')
    with pytest.raises(CompileError) as caught:
        compile_file(path, catalogue=CATALOGUE)
    assert isinstance(caught.value.errors[0], FlsysImportError)


# -- questionable -----------------------------------------------------------------------


@pytest.mark.parametrize("seed", ["prism(2)", "pyramid(4, -1)", "torus(3.5, 2, 7)"])
def test_invalid_seed_arguments_are_diagnostics(seed: str) -> None:
    with pytest.raises(CompileError):
        compile_source(f"seed {seed}\n", catalogue=CATALOGUE)


def test_define_reaches_params_derived_from_it() -> None:
    text = "seed cube\nparam a = 1\nparam b = a * 2\n"
    params = compile_source(text, defines={"a": 3}, catalogue=CATALOGUE).program.params
    assert [(p.name, p.value) for p in params] == [("a", 3.0), ("b", 6.0)]


def test_syntax_hint_names_the_unclosed_bracket() -> None:
    text = "seed cube\nlabel A\nrule A -> extrude(height: 0.5 * (size + 1) { top: A }\n"
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert (error.span.line, error.span.column) == (3, 44)
    assert error.hint.startswith("unclosed '(' at 3:18; expected ')'")


@pytest.mark.parametrize(
    "line",
    [
        "rule A -> extrude(height: 2) {}",
        "rule A -> extrude(height: 1) { top: extrude(height: 2) {} }",
    ],
)
def test_empty_outputs_keep_the_arguments_before_them(line: str) -> None:
    # `{}` after the arguments replaced them: extrude(height: 2) {} ran with the default height.
    program = compile_source(f"seed cube\nlabel A\n{line}\n", catalogue=CATALOGUE).program
    apply = program.rules[0].alternatives[0].apply
    while apply.outputs:
        apply = apply.outputs[0][1]
    assert apply.args == (("height", ir.Const(2.0)),)


def test_empty_outputs_keep_a_scheme_step_arguments() -> None:
    program = compile_source(
        "seed cube\nlabel A\neach { sqrt3(smooth: true) {} times 2 }\n", catalogue=CATALOGUE
    ).program
    assert program.each == (ir.Scheme("sqrt3", (("smooth", ir.Const(1.0, True)),), (), 2),)


def test_a_path_paint_beside_an_infinite_at_step_is_an_error_not_a_traceback() -> None:
    # found by the grammar fuzzer: `at 1E310` is infinity, which the path check made an int
    with pytest.raises(CompileError) as caught:
        compile_source("seed cube\nlabel A\npaint A at 0 on 3\nat 1E310 {}\n", catalogue=CATALOGUE)
    assert [e.message for e in caught.value.errors] == ["at needs a whole number >= 1, got inf"]
