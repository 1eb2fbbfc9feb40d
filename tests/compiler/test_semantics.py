"""The one table of expression semantics (`facelsys.lang.semantics`): every query, function
and operator in it is what the checker accepts, what the run computes and what the
prediction knows; a new entry is covered here without another list to edit."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from facelsys.catalogue import default_catalogue
from facelsys.compiler import CompileError, ast, compile_source
from facelsys.compiler.diagnostics import FlsysNameError, FlsysTypeError
from facelsys.compiler.parse import parse
from facelsys.core.seeds import make_seed
from facelsys.driver import generate
from facelsys.lang import ir, semantics
from facelsys.lang.catalogue import Catalogue
from facelsys.lang.semantics import (
    BINARY,
    FUNCTIONS,
    NUMBER,
    QUERIES,
    TRUTH,
    UNARY,
    VECTOR,
    Context,
)
from facelsys.ops.recipe import lineage_of
from facelsys.runtime.evaluate import FaceContext, evaluate
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.runtime.predict import predict

CATALOGUE = default_catalogue()
HEAD = "seed prism(5)\ngenerations 2\nlabel A\nlabel B\nlabel C(k)\n"
# Where each context's names can be read, as a line of a program ({q}: the query).
USES = {
    Context.FACE: "rule A when {q} > -1e9 -> extrude {{ top: B }}",
    Context.GENERATION: "rule A when {q} > -1e9 -> extrude {{ top: B }}",
    Context.ROLE: "rule A -> extrude {{ sides: C({q}) }}\nrule C(k) when k > 2 -> stellate",
    Context.PAINT: "paint C({q})",
}
NUMBERS = [
    name if query.type == NUMBER else f"{name}.{field}"
    for name, query in QUERIES.items()
    for field in (query.fields or ("",))
]


def _query(name: str):
    return QUERIES[name.partition(".")[0]]


@pytest.mark.parametrize("name", NUMBERS)
def test_a_query_is_read_in_its_context_and_refused_in_a_constant(name: str) -> None:
    query = _query(name)
    compile_source(HEAD + USES[query.context].format(q=name) + "\n", catalogue=CATALOGUE)
    with pytest.raises(CompileError) as caught:
        compile_source(f"{HEAD}param p = {name}\n", catalogue=CATALOGUE)
    [error] = caught.value.errors
    if query.type == NUMBER:
        assert isinstance(error, FlsysNameError)
        assert error.hint == query.context.absent.format(name=name)
    else:
        assert isinstance(error, FlsysTypeError) and "is per face" in error.message


@pytest.mark.parametrize("name", sorted(QUERIES))
def test_a_query_cannot_be_a_param(name: str) -> None:
    with pytest.raises(CompileError, match="is a per-face query and cannot be a param"):
        compile_source(f"seed cube\nparam {name} = 1\n", catalogue=CATALOGUE)


def test_a_vector_is_read_by_its_fields_only() -> None:
    for name, query in QUERIES.items():
        if query.type == VECTOR:
            with pytest.raises(CompileError, match=f"unknown query '{name}.w'") as caught:
                compile_source(f"{HEAD}rule A when {name}.w > 0 -> keep\n", catalogue=CATALOGUE)
            assert all(f"{name}.{'/'.join(query.fields)}" in e.hint for e in caught.value.errors)


@pytest.mark.parametrize("name", NUMBERS)
def test_the_run_computes_a_query_for_every_face(name: str) -> None:
    mesh = make_seed("prism", 5)
    faces = np.arange(mesh.n_faces)
    ctx = FaceContext(
        mesh,
        faces,
        lineage_of(mesh),
        generation=2,
        role_index=faces % 3,
        role_count=np.full(mesh.n_faces, 3),
    )
    values = evaluate(ir.Query(name), ctx)
    assert values.shape == (mesh.n_faces,) and values.dtype == np.float64
    assert np.all(np.isfinite(values))
    if _query(name).positive:
        assert np.all(values > 0)
    if name == "degree":
        assert sorted(values.tolist()) == [4.0] * 5 + [5.0] * 2


@pytest.mark.parametrize("name", [n for n in NUMBERS if _query(n).context != Context.PAINT])
def test_the_prediction_is_exact_where_it_knows_the_query(name: str) -> None:
    # Paint lines are evaluated on the seed before the prediction: it never reads `face`.
    text = HEAD + USES[_query(name).context].format(q=name) + "\n"
    program = compile_source(text, catalogue=CATALOGUE).program
    prediction = predict(program, painted_seed(program, seed_mesh(program)))
    assert prediction.exact is _query(name).known, prediction.notes


def test_the_readme_names_every_query_and_function() -> None:
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    paragraph = text[text.index("**Expressions**") :].split("\n\n")[0]
    for name, query in QUERIES.items():
        written = f"{name}.{'/'.join(query.fields)}" if query.fields else name
        assert re.search(rf"`{re.escape(written)}`", paragraph), name
    for name in (*FUNCTIONS, "rand"):
        assert re.search(rf"\b{name}\b", paragraph), name


# -- functions and operators --------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_a_function_takes_its_arity(name: str) -> None:
    function = FUNCTIONS[name]
    args = ", ".join(["0.5"] * function.fewest)
    compile_source(f"seed cube\nparam p = {name}({args})\n", catalogue=CATALOGUE)
    with pytest.raises(CompileError, match=f"{name} takes"):
        compile_source(f"seed cube\nparam p = {name}()\n", catalogue=CATALOGUE)
    if function.most is not None:
        too_many = ", ".join(["0.5"] * (function.most + 1))
        with pytest.raises(CompileError, match=f"{name} takes"):
            compile_source(f"seed cube\nparam p = {name}({too_many})\n", catalogue=CATALOGUE)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_a_function_folds_runs_and_predicts_alike(name: str) -> None:
    function = FUNCTIONS[name]
    args = [0.3 + 0.2 * k for k in range(function.fewest)]
    folded = (
        compile_source(
            f"seed cube\nparam p = {name}({', '.join(map(str, args))})\n", catalogue=CATALOGUE
        )
        .program.params[0]
        .value
    )
    mesh = make_seed("cube")
    ctx = FaceContext(mesh, np.arange(1), lineage_of(mesh)[:1], 1, 0, np.array([args]))
    expr = ir.Func(name, tuple(ir.LabelArg(k, f"a{k}") for k in range(len(args))))
    assert math.isclose(folded, float(evaluate(expr, ctx)[0]), rel_tol=1e-15)
    assert math.isclose(folded, function.scalar(*args), rel_tol=1e-15)


# The whole-number functions of the paper's modulus regrouping, by their definitions: the
# floored remainder (the sign of the divisor), and rounding with halves away from 0.
WHOLE_NUMBER_VALUES = [
    ("mod", (7.0, 3.0), 1.0),
    ("mod", (-1.0, 3.0), 2.0),
    ("mod", (-7.0, 3.0), 2.0),
    ("mod", (1.0, -3.0), -2.0),
    ("mod", (5.5, 2.0), 1.5),
    ("mod", (-7.5, 2.0), 0.5),
    ("mod", (6.0, 3.0), 0.0),
    ("mod", (2.0, 0.5), 0.0),
    ("floor", (-0.5,), -1.0),
    ("floor", (2.0,), 2.0),
    ("floor", (2.999,), 2.0),
    ("ceil", (-0.5,), 0.0),
    ("ceil", (0.1,), 1.0),
    ("ceil", (-2.0,), -2.0),
    ("round", (2.5,), 3.0),
    ("round", (-2.5,), -3.0),
    ("round", (1.5,), 2.0),
    ("round", (0.49999999999999994,), 0.0),  # 0.5 - 2^-54: x + 0.5 would round it up
    ("round", (-0.4,), 0.0),
    ("round", (1e300,), 1e300),
]


@pytest.mark.parametrize(("name", "args", "expected"), WHOLE_NUMBER_VALUES)
def test_whole_number_functions_fold_run_and_predict_to_their_values(
    name: str, args: tuple[float, ...], expected: float
) -> None:
    text = ", ".join(repr(a) if a >= 0 else f"({a!r})" for a in args)
    program = compile_source(f"seed cube\nparam p = {name}({text})\n", catalogue=CATALOGUE)
    assert program.program.params[0].value == expected  # the checker's folding
    mesh = make_seed("cube")
    ctx = FaceContext(mesh, np.arange(1), lineage_of(mesh)[:1], 1, 0, np.array([args]))
    expr = ir.Func(name, tuple(ir.LabelArg(k, f"a{k}") for k in range(len(args))))
    assert float(evaluate(expr, ctx)[0]) == expected  # the run's array form
    assert semantics.value(expr, {}, args) == expected  # the prediction's


def test_a_modulus_of_zero_is_a_located_error_never_nan(tmp_path: Path) -> None:
    head = "seed cube\nlabel A\nlabel S(k)\n"
    with pytest.raises(CompileError, match=r"mod\(3, 0\) divides by zero \(a modulus of 0\)"):
        compile_source(head + "param p = mod(3, 0)\n", catalogue=CATALOGUE)
    # whatever i is: the modulus is 0 for every face
    with pytest.raises(CompileError) as caught:
        compile_source(head + "rule A -> extrude { sides: S(mod(i, 0)) }\n", catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert (error.span.line, error.span.column) == (4, 30)  # at mod(i, 0)
    assert "divides by zero (a modulus of 0) for every face" in error.message
    assert error.hint == "the modulus must not be 0, e.g. mod(x, max(m, 1))"
    # 0 for some faces only: the run (and the prediction, which knows i) stops, located
    path = tmp_path / "mod.flsys"
    path.write_text(head + "rule A -> extrude { sides: S(mod(i, i - 1)) }\n")
    with pytest.raises(semantics.ExpressionError) as stopped:
        generate(path)
    assert "mod(1, 0) divides by zero (a modulus of 0)" in str(stopped.value)
    assert f"{path}:4" in str(stopped.value)


def test_the_diagnosis_reads_the_sign_of_a_function_by_its_row() -> None:
    from facelsys.runtime.diagnose import _sign

    positive, negative, unknown = ir.Const(0.5), ir.Const(-0.5), ir.Query("normal.z")
    assert _sign(ir.Func("ceil", (positive,))) == 1.0  # ceil(0.5) = 1
    assert _sign(ir.Func("ceil", (negative,))) is None  # ceil(-0.5) = 0
    assert _sign(ir.Func("floor", (negative,))) == -1.0
    assert _sign(ir.Func("floor", (positive,))) is None  # floor(0.5) = 0
    assert _sign(ir.Func("min", (positive, negative))) == -1.0
    assert _sign(ir.Func("min", (positive, unknown))) is None
    assert _sign(ir.Func("max", (unknown, positive))) == 1.0
    for name in ("abs", "sqrt", "round", "mod"):
        assert _sign(ir.Func(name, (positive,) * FUNCTIONS[name].fewest)) is None  # maybe 0


def _operand(kind: str) -> str:
    return "(1 < 2)" if kind == TRUTH else "3"


@pytest.mark.parametrize("symbol", sorted(BINARY))
def test_a_binary_operator_parses_types_and_folds_by_the_table(symbol: str) -> None:
    op = BINARY[symbol]
    text = f"{_operand(op.operand)} {symbol} {_operand(op.operand)}"
    [statement] = parse(f"param p = {text}\n").statements
    assert isinstance(statement, ast.ParamDecl) and isinstance(statement.value, ast.Binary)
    assert statement.value.op == symbol
    # a param is a number: a truth-valued operator is refused there, by its result type
    source = f"seed cube\nparam p = {text}\n"
    if op.result == NUMBER:
        compile_source(source, catalogue=CATALOGUE)
    else:
        with pytest.raises(CompileError, match="must be a number, got a truth value"):
            compile_source(source, catalogue=CATALOGUE)
    wrong = "(1 < 2)" if op.operand == NUMBER else "3"
    with pytest.raises(CompileError, match=re.escape(f"the left side of {symbol} must be")):
        compile_source(f"seed cube\nparam p = {wrong} {symbol} {wrong}\n", catalogue=CATALOGUE)


@pytest.mark.parametrize("symbol", sorted(UNARY))
def test_a_unary_operator_parses_and_types_by_the_table(symbol: str) -> None:
    op = UNARY[symbol]
    [statement] = parse(f"param p = {symbol} {_operand(op.operand)}\n").statements
    assert isinstance(statement, ast.ParamDecl) and isinstance(statement.value, ast.Unary)
    assert statement.value.op == symbol
    wrong = "(1 < 2)" if op.operand == NUMBER else "3"
    with pytest.raises(CompileError, match=re.escape(f"the operand of {symbol} must be")):
        compile_source(f"seed cube\nparam p = {symbol} {wrong}\n", catalogue=CATALOGUE)


def test_chained_operators_of_one_level_are_one_chain() -> None:
    for symbol, op in BINARY.items():
        if op.chains:
            a = _operand(op.operand)
            [statement] = parse(f"param p = {a} {symbol} {a} {symbol} {a}\n").statements
            assert isinstance(statement, ast.ParamDecl)
            assert isinstance(statement.value, ast.Chain), symbol


# -- the catalogue ------------------------------------------------------------------------


def test_the_compiler_knows_only_the_operators_of_its_catalogue() -> None:
    text = "seed cube\nlabel A\nrule A -> extrude { top: A }\n"
    compile_source(text, catalogue=CATALOGUE)
    only_stellate = Catalogue(
        {"stellate": CATALOGUE.operators["stellate"]},
        {},
        CATALOGUE.seeds,
        CATALOGUE.check_seed,
        CATALOGUE.seed_files,
    )
    with pytest.raises(CompileError) as caught:
        compile_source(text + "each { dual }\n", catalogue=only_stellate)
    assert [e.message for e in caught.value.errors] == [
        "unknown operator 'extrude'",
        "unknown scheme 'dual'",
    ]
    assert caught.value.errors[0].hint == "operators: stellate"
