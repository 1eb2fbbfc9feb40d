"""Expressions without a finite real value (issue 14, item 1).

A negative base to a fractional power, division by zero, overflow past ±1.8e308 and the square
root of a negative number mean one thing everywhere: an error that says which operation on
which operands. The checker reports it at file:line:col when the part is constant; the
prediction, when the faces surely get there; the run, naming the rule (or paint line), the
generation and how many faces. Never a traceback, never nan or inf passed on.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from facelsys.base.errors import FacelsysError
from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import CompileError, ast, compile_file, compile_source
from facelsys.compiler.check.expressions import CONSTANT, Expressions
from facelsys.compiler.check.state import State
from facelsys.compiler.diagnostics import FlsysValueError, Span
from facelsys.core.seeds import make_seed
from facelsys.core.validate import MeshValidityError
from facelsys.driver import generate
from facelsys.lang import ir
from facelsys.lang.semantics import BINARY, FUNCTIONS, TRUTH
from facelsys.ops.recipe import lineage_of
from facelsys.runtime.evaluate import ExpressionError, FaceContext, evaluate
from facelsys.runtime.paint import LABEL_ARGS
from facelsys.runtime.predict.counting import Predictor

CATALOGUE = default_catalogue()

# -- the case found ---------------------------------------------------------------------------

FOUND = """seed cube
label A
label C(k)
rule A -> extrude { top: A, sides: C((i - 2) ^ 0.5) }
"""


def test_found_case_is_a_located_error_not_a_traceback(tmp_path: Path, capsys) -> None:
    path = tmp_path / "found.flsys"
    path.write_text(FOUND)
    assert main(["check", str(path)]) == 0  # nothing constant is wrong in it
    capsys.readouterr()
    out = tmp_path / "x.ply"
    assert main(["check", "--predict", str(path)]) == 2
    predicted = capsys.readouterr().err
    assert main(["run", str(path), "-o", str(out), "-q"]) == 2
    ran = capsys.readouterr().err
    for err in (predicted, ran):
        assert f"facelsys: error: rule at {path}:4, role 'sides': argument 1 of label C" in err
        assert "(-2) ^ 0.5 has no real value (a negative number to a fractional power)" in err
        assert "hint: take abs(x) ^ p" in err
        assert "Traceback" not in err
    assert not out.exists()


def test_found_case_in_python_is_an_expression_error(tmp_path: Path) -> None:
    path = tmp_path / "found.flsys"
    path.write_text(FOUND)
    with pytest.raises(ExpressionError, match=r"rule at .*found\.flsys:4, role 'sides'"):
        generate(path)


# -- constants: located compile errors --------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "column", "reason", "hint"),
    [
        ("(-8) ^ 0.5", 11, "(-8) ^ 0.5 has no real value", "abs(x) ^ p"),
        ("(-8) ^ (1 / 3)", 11, "(-8) ^ 0.333333 has no real value", "abs(x) ^ p"),
        ("2 + 1 / 0", 15, "1 / 0 divides by zero", "max(d, 0.001)"),
        ("0 ^ -1", 11, "0 ^ (-1) divides by zero", "base other than 0"),
        ("sqrt(-2)", 11, "sqrt(-2) has no real value", "sqrt(abs(x))"),
        ("1e308 * 10", 11, "1e+308 * 10 is too large", None),
        ("10 ^ 400", 11, "10 ^ 400 is too large", None),
        ("1e999", 11, "this number is too large", None),
    ],
)
def test_constant_without_a_value_is_a_located_error(
    value: str, column: int, reason: str, hint: str | None
) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(f"seed cube\nparam h = {value}\n", catalogue=CATALOGUE)
    (error,) = caught.value.errors
    assert isinstance(error, FlsysValueError)
    assert (error.span.line, error.span.column) == (2, column)
    assert reason in error.message
    assert hint is None or hint in (error.hint or "")


@pytest.mark.parametrize(
    "line",
    [
        "rule A when size > (-1) ^ 0.5 -> keep",  # guard
        "rule A -> extrude(height: size * sqrt(-1))",  # operator argument
        "rule A -> extrude { top: C(i / 0) }",  # label argument, beside a per-face part
        "paint C(1e308 * 10)",  # paint argument
        "paint A where face > 1 / 0",  # paint condition
    ],
)
def test_constant_part_of_a_per_face_expression_is_a_located_error(line: str) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(f"seed cube\nlabel A\nlabel C(k)\n{line}\n", catalogue=CATALOGUE)
    assert [(type(e), e.span.line) for e in caught.value.errors] == [(FlsysValueError, 4)]


@pytest.mark.parametrize(
    ("line", "column", "message"),
    [
        ("random 1e30", 1, "random needs a whole number from 0 to 9007199254740992"),
        ("rule A -> extrude { sides: [A, C(1)] start 1e300 }", 28, "start must be a whole"),
        ("rule A -> extrude { sides: [A, C(1)] start 99999999999999999999999 }", 28, "start"),
    ],
)
def test_huge_random_seed_or_start_is_a_located_error(line: str, column: int, message: str) -> None:
    # They ran into an OverflowError traceback (numpy's int64) at the run.
    with pytest.raises(CompileError) as caught:
        compile_source(f"seed cube\nlabel A\nlabel C(k)\n{line}\n", catalogue=CATALOGUE)
    (error,) = caught.value.errors
    assert (error.span.line, error.span.column) == (4, column)
    assert message in error.message


def test_largest_exact_random_seed_and_start_run(tmp_path: Path) -> None:
    path = tmp_path / "big.flsys"
    path.write_text(
        "seed cube\nrandom 9007199254740992\nlabel A\nlabel C(k)\n"
        "rule A -> extrude { sides: [A, C(1)] start 9007199254740992 }\n"
    )
    assert generate(path).n_faces == 30


# -- the three meanings agree -----------------------------------------------------------------

EDGE = st.sampled_from(
    [0.0, -0.0, 1.0, -1.0, 2.0, -2.0, 0.5, -0.5, 3.0, -8.0, 1e-200, 1e200, 1e308, -1e308, 400.0]
)
VALUES = st.one_of(EDGE, st.floats(-1e6, 1e6), st.integers(-50, 50).map(float))
SPAN = Span("<test>", 1, 1, 1, 2)
CUBE = make_seed("cube")


def checker_value(e: ast.Expr, params: dict[str, float]) -> float | str | None:
    """What the checker folds `e` to with these params, or the reason it has no value."""
    state = State(CATALOGUE, None)
    state.symbols.params.update(params)
    typed = Expressions(state).type(e, CONSTANT)
    if state.symbols.errors:
        return state.symbols.errors[0].message.removeprefix("cannot compute this value: ")
    assert typed is not None
    return typed.value


def three_ways(e_ast: ast.Expr, e_ir: ir.Expr, args: tuple[float, ...]):
    """(checker, run, prediction): a value or the reason it has none, for one face whose
    label arguments are `args` (the checker reads them as constants)."""
    outcomes = [checker_value(e_ast, {f"a{k}": v for k, v in enumerate(args)})]
    ctx = FaceContext(
        CUBE, np.arange(1), lineage_of(CUBE)[:1], 1, 0, np.array([args], dtype=np.float64)
    )
    try:
        outcomes.append(float(evaluate(e_ir, ctx)[0]))
    except ExpressionError as error:
        outcomes.append(error.reason)
    predictor = Predictor(compile_source("seed cube\n", catalogue=CATALOGUE).program)
    try:
        outcomes.append(predictor.static(e_ir, {"args": args}))
    except ExpressionError as error:
        outcomes.append(error.reason)
    return outcomes


def agree(outcomes: list) -> None:
    first = outcomes[0]
    for other in outcomes[1:]:
        if isinstance(first, str) or isinstance(other, str):
            assert first == other, outcomes
        else:
            assert math.isfinite(other) and math.isclose(first, other, rel_tol=1e-12), outcomes


@given(op=st.sampled_from(sorted(BINARY)), a=VALUES, b=VALUES)
def test_checker_run_and_prediction_agree_on_an_operation(op: str, a: float, b: float) -> None:
    sides_ast = [ast.Name(f"a{k}", SPAN) for k in range(2)]
    sides_ir: list[ir.Expr] = [ir.LabelArg(k, f"a{k}") for k in range(2)]
    if BINARY[op].operand == TRUTH:  # a0 != 0 and a1 != 0
        sides_ast = [ast.Binary("!=", side, ast.Number(0.0, SPAN), SPAN) for side in sides_ast]
        sides_ir = [ir.Binary("!=", side, ir.Const(0.0)) for side in sides_ir]
    e_ast = ast.Binary(op, *sides_ast, SPAN)
    e_ir = ir.Binary(op, *sides_ir)
    agree(three_ways(e_ast, e_ir, (a, b)))


@given(name=st.sampled_from(sorted(FUNCTIONS)), values=st.lists(VALUES, min_size=4, max_size=4))
def test_checker_run_and_prediction_agree_on_a_function(name: str, values: list[float]) -> None:
    count = FUNCTIONS[name].fewest + (FUNCTIONS[name].most is None)  # min(a, b, c) too
    names = [ast.Name(f"a{k}", SPAN) for k in range(count)]
    e_ast = ast.Call(name, tuple(names), SPAN)
    e_ir = ir.Func(name, tuple(ir.LabelArg(k, f"a{k}") for k in range(count)))
    agree(three_ways(e_ast, e_ir, tuple(values[:count])))


# -- per-face values: the run names the rule and the faces ------------------------------------


def test_per_face_guard_without_a_value_names_rule_generation_and_faces(tmp_path: Path) -> None:
    path = tmp_path / "guard.flsys"
    path.write_text(
        "seed cube\ngenerations 2\nlabel A\nlabel C(k)\n"
        "rule A -> extrude { top: C(center.z), sides: A }\n"
        "rule C(k) when sqrt(k) > 0 -> extrude { top: C(k) }\n"
    )
    with pytest.raises(ExpressionError) as caught:
        generate(path)
    assert str(caught.value).startswith(
        f"rule at {path}:6: its guard is not a finite real number in generation 2 for 1 of 6 "
        "faces: sqrt(-1.5) has no real value (the square root of a negative number)"
    )


def test_per_face_operator_argument_names_the_parameter(tmp_path: Path) -> None:
    path = tmp_path / "height.flsys"
    path.write_text("seed cube\nlabel A\nrule A -> extrude(height: 1 / (center.z - 0.5))\n")
    with pytest.raises(ExpressionError, match=r"height\.flsys:3: extrude's parameter 'height' "):
        generate(path)


def test_modulus_argument_is_evaluated_for_the_faces_that_take_its_label(tmp_path: Path) -> None:
    # Side i = 1 takes B, so C(1 / (i - 1)) is never computed for it.
    path = tmp_path / "modulus.flsys"
    path.write_text(
        "seed cube\nlabel A\nlabel B\nlabel C(k)\n"
        "rule A -> extrude { top: A, sides: [C(1 / (i - 1)), B] }\n"
    )
    mesh = generate(path)
    values = mesh.face_attrs[LABEL_ARGS][mesh.face_label == 2, 0]
    assert sorted(values.tolist()) == [-1.0] * 6 + [1.0] * 6  # sides 0 and 2 of each face
    assert main(["check", "--predict", str(path)]) == 0  # the prediction agrees


def test_paint_argument_is_evaluated_for_the_faces_it_paints(tmp_path: Path, capsys) -> None:
    good = tmp_path / "good.flsys"
    good.write_text("seed cube\nlabel A\nlabel C(k)\npaint C(1 / (face - 2)) where face != 2\n")
    assert main(["run", str(good), "-o", str(tmp_path / "g.ply"), "-q"]) == 0
    bad = tmp_path / "bad.flsys"
    bad.write_text("seed cube\nlabel A\nlabel C(k)\npaint C(1 / (face - 2))\n")
    assert main(["run", str(bad), "-o", str(tmp_path / "b.ply"), "-q"]) == 2
    assert (
        f"facelsys: error: {bad}:4: paint C: argument 1 of label C is not a finite real number "
        "for 1 of 6 seed faces: 1 / 0 divides by zero" in capsys.readouterr().err
    )


# -- the prediction -----------------------------------------------------------------------------


def test_prediction_reads_a_role_face_own_degree(tmp_path: Path) -> None:
    # Extruding a triangle makes quad sides: `degree` in their label argument is 4, not 3.
    path = tmp_path / "degree.flsys"
    path.write_text(
        "seed prism(3)\ngenerations 2\nlabel A\nlabel C(k)\n"
        "rule A -> extrude { top: A, sides: C(degree) }\n"
        "rule C(k) when k == 3 -> extrude { top: C(k) }\n"
    )
    from facelsys.runtime.paint import painted_seed, seed_mesh
    from facelsys.runtime.predict import predict

    program = compile_file(path, catalogue=CATALOGUE).program
    prediction = predict(program, painted_seed(program, seed_mesh(program)))
    assert prediction.exact
    assert prediction.rows[-1].faces == generate(path).n_faces == 41


def test_prediction_past_the_largest_number_stops_without_a_traceback(
    tmp_path: Path, capsys
) -> None:
    path = tmp_path / "huge.flsys"
    path.write_text("seed cube\ngenerations 600\nlabel A\neach { catmull_clark }\n")
    assert main(["check", "--predict", str(path)]) == 0
    out = capsys.readouterr().out
    assert "generation 511 has more faces than a number can count" in out
    assert main(["run", str(path), "-o", str(tmp_path / "x.ply"), "-q"]) == 2
    assert "over the budget" in capsys.readouterr().err


# -- property: whatever the checker accepts runs or stops with a located error ----------------

RISKY_ATOMS = ["0", "2", "0.5", "3", "1e308", "1e-200", "400", "-2", "(-8)", "(1 / 3)"]


@st.composite
def risky(draw, names: tuple[str, ...], depth: int = 2) -> str:
    """A number-valued expression that may divide by zero, take a modulus of zero, take a
    negative base to a fractional power, overflow or take the square root of a negative
    number, in functions nested in one another."""
    kinds = ["atom", "name", "name", "binary", "power", "negative", "divide", "sqrt", "other"]
    kinds += ["nested", "mod"]
    kind = draw(st.sampled_from(kinds if depth else ["atom", "name"]))
    if kind == "atom" or (kind == "name" and not names):
        return draw(st.sampled_from(RISKY_ATOMS))
    if kind == "name":
        return draw(st.sampled_from(names))
    inner = draw(risky(names, depth - 1))
    if kind == "power":  # below 0 for some faces, to a fractional, negative or huge power
        shift = draw(st.sampled_from(["1", "2", "3.5"]))
        return f"({inner} - {shift}) ^ {draw(st.sampled_from(['0.5', '-1', '1.5', '400']))}"
    if kind == "negative":  # a negative base to a power that may be fractional
        return f"(-abs({inner}) - 1) ^ {draw(st.sampled_from(['(1 / 3)', '0.5', '2', inner]))}"
    if kind == "divide":  # by 0 for some faces
        return f"{inner} / ({draw(risky(names, depth - 1))} - {draw(st.sampled_from(['1', '4']))})"
    if kind == "sqrt":
        return f"sqrt({inner} - {draw(st.sampled_from(['0', '1', '3']))})"
    if kind == "mod":  # a modulus that is 0 for some faces (or all), of a whole part or not
        whole = draw(st.sampled_from(["floor", "ceil", "round", ""]))
        modulus = draw(
            st.sampled_from(["0", "1", "3", f"{whole}({draw(risky(names, depth - 1))})"])
        )
        return f"mod({inner}, {modulus})"
    if kind == "nested":  # functions in functions: min(max(x, 1), sqrt(abs(y)))
        other = draw(risky(names, depth - 1))
        outer, middle = draw(st.sampled_from(["min", "max"])), draw(st.sampled_from(["min", "max"]))
        return f"{outer}({middle}({inner}, 1), sqrt(abs({other})), cos({other}))"
    if kind == "other":
        function = draw(st.sampled_from(["abs", "sin", "min", "max", "floor", "ceil", "round"]))
        return f"{function}({inner}, 1)" if function in ("min", "max") else f"{function}({inner})"
    op = draw(st.sampled_from(["+", "-", "*", "/", "^"]))
    return f"({inner} {op} {draw(risky(names, depth - 1))})"


@st.composite
def risky_programs(draw) -> str:
    """Risky expressions in every context: constants (params and their ranges, seed and
    scheme arguments, a topology-shaping operator argument), paint lines, rule guards, operator
    arguments, label arguments inside and outside roles, scheme role outputs."""
    face = ("size", "degree", "gen", "normal.z", "center.x")
    rule = (*face, "k")  # in rule C(k)
    role = ("i", "n")
    lines = [
        f"seed {draw(st.sampled_from(['cube', 'tetrahedron', 'prism(3)', 'prism(p)']))}",
        f"generations {draw(st.integers(1, 2))}",
        "label A",
        "label C(k)",
    ]
    params: tuple[str, ...] = ()
    for name in ("p", "q")[: draw(st.integers(0, 2))]:  # each may use the params before it
        bounds = draw(st.sampled_from(["", "", f" in {draw(risky(params, 0))} .. 1e6"]))
        lines.append(f"param {name} = {draw(risky(params, 1))}{bounds}")
        params = (*params, name)
    if "prism(p)" in lines[0] and "p" not in params:
        lines[0] = "seed prism(3)"
    if draw(st.booleans()):
        where = (
            f" where {draw(risky(('face', 'center.z', *params)))} > 0"
            if draw(st.booleans())
            else ""
        )
        lines.append(f"paint C({draw(risky(('face', 'normal.x', *params)))}){where}")
    sides = f"C({draw(risky(face + role + params))})"
    if draw(st.booleans()):
        sides = f"[{sides}, A] start {draw(st.integers(0, 2))}"
    segments = draw(
        st.sampled_from(["", "", ", segments: 2", f", segments: {draw(risky(params, 0))}"])
    )
    lines.append(
        f"rule A -> extrude(height: abs({draw(risky(face[:3] + params))}) + 0.1{segments}) "
        f"{{ top: C({draw(risky(face + params))}), sides: {sides} }}"
    )
    guard = f" when {draw(risky(rule + params))} < 1" if draw(st.booleans()) else ""
    top = draw(risky(rule + role + params))
    lines.append(f"rule C(k){guard} -> extrude(height: 0.2) {{ top: C({top}) }}")
    step = draw(st.sampled_from(["", "loop_style", "kis", "smooth"]))
    if step == "loop_style":
        lines.append(
            f"each {{ rules loop_style {{ face: C({draw(risky(face + role + params))}) }} }}"
        )
    elif step:  # a scheme argument is one constant for the whole step
        name = "height" if step == "kis" else "strength"
        lines.append(f"each {{ rules {step}({name}: {draw(risky(params, 0))} / 1e6) }}")
    return "\n".join(lines) + "\n"


HUGE_HEIGHT = """seed cube
label A
label C(k)
rule A -> extrude(height: 2 ^ 400) { top: C(0), sides: C(0) }
"""
LOCATED = re.compile(r"(rule|scheme \w+) at \S+\.flsys:\d+|\.flsys:\d+: paint C: ")
BUDGET = 200_000  # faces: the Python API's budget, as `run --max-faces` would give it


@example(text=FOUND)  # the case found: a TypeError in the prediction
@example(text=HUGE_HEIGHT)  # a finite height that puts vertices past 1e102: an OverflowError
@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(text=risky_programs())
def test_what_check_accepts_runs_or_stops_with_a_located_error(
    text: str, tmp_path: Path, capsys
) -> None:
    path = tmp_path / "risky.flsys"
    path.write_text(text)
    try:
        compile_file(path, catalogue=CATALOGUE)
    except CompileError as error:
        assert all(e.span is not None and e.span.line >= 1 for e in error.errors)
        return
    # The prediction stops where a face surely meets a part without a value, or notes it.
    code = main(["check", "--predict", str(path)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert code == 0 or (code == 2 and LOCATED.search(err)), err
    out = tmp_path / "risky.ply"
    code = main(["run", str(path), "-o", str(out), "-q", "--no-printability"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code == 2:
        assert LOCATED.search(err) or "over the budget" in err, err
    else:
        assert code in (0, 1), err
    # The Python path raises only facelsys's errors, located the same way (or the
    # validator's, naming the generation: a huge but finite height puts vertices past
    # ±1.8e308, a result the validator refuses, as `run` does with exit code 1).
    try:
        generate(path, max_faces=BUDGET)
    except MeshValidityError as error:
        assert code == 1 and str(error).startswith(("generation ", "the result")), error
    except FacelsysError as error:
        assert LOCATED.search(str(error)) or "over the budget" in str(error), error
