"""One pass at a time: parse (AST and spans), imports, check (symbols and warnings), lower
(folded params, -D overrides, shadowing), and the diagnostics they share."""

from __future__ import annotations

from pathlib import Path

import pytest

from facelsys.catalogue import default_catalogue
from facelsys.compiler import CompileError, ast, compile_file, compile_source
from facelsys.compiler.check import Checker
from facelsys.compiler.diagnostics import (
    FlsysSyntaxError,
    FlsysWarning,
    Span,
    did_you_mean,
    render,
    to_dict,
)
from facelsys.compiler.imports import load_modules
from facelsys.compiler.lower import Lowering
from facelsys.compiler.parse import parse
from facelsys.lang import ir

CATALOGUE = default_catalogue()

EXAMPLE = (
    "seed prism(6)\n"
    "generations 3\n"
    "label Spike(k) #e03c28\n"
    "param h = 0.5 in 0 .. 1\n"
    "paint Spike(0) where normal.z > 0.9\n"
    "rule Spike(k) when k < 3 -> 70%: stellate(height: size * 0.8 ^ k) "
    "{ sides: [Spike(k + 1), Spike(0)] start random } | 30%: keep\n"
    "each { rules catmull_clark(smooth: true) times 2 }\n"
)


def span(line: int, column: int, end_line: int, end_column: int, file: str = "x.flsys") -> Span:
    return Span(file, line, column, end_line, end_column)


# -- parse --------------------------------------------------------------------------------


def test_parse_builds_typed_nodes_with_spans() -> None:
    module = parse(EXAMPLE, "x.flsys")
    assert module.file == "x.flsys"
    kinds = [type(s) for s in module.statements]
    assert kinds == [
        ast.SeedShape,
        ast.Generations,
        ast.LabelDecl,
        ast.ParamDecl,
        ast.Paint,
        ast.Rule,
        ast.Step,
    ]
    seed, generations, label, param, paint, rule, step = module.statements

    assert seed.name == "prism" and seed.span == span(1, 1, 1, 14)
    assert seed.args == (ast.Number(6.0, span(1, 12, 1, 13)),)
    assert generations.count == 3.0 and generations.span.line == 2
    assert label == ast.LabelDecl("Spike", ("k",), "#e03c28", span(3, 1, 3, 23))
    assert param.name == "h" and isinstance(param.value, ast.Number)
    assert (param.low.value, param.high.value) == (0.0, 1.0)
    assert paint.label == ast.LabelRef("Spike", (ast.Number(0.0, span(5, 13, 5, 14)),),
                                       span(5, 7, 5, 15))  # fmt: skip
    assert isinstance(paint.where, ast.Binary) and paint.where.op == ">"
    assert paint.where.left == ast.Member("normal", "z", span(5, 22, 5, 30))

    assert rule.label == "Spike" and rule.params == ("k",)
    assert rule.label_span == span(6, 6, 6, 11)
    assert rule.guard == ast.Binary(
        "<", ast.Name("k", span(6, 20, 6, 21)), ast.Number(3.0, span(6, 24, 6, 25)),
        span(6, 20, 6, 25),
    )  # fmt: skip
    first, second = rule.alternatives
    assert (first.weight, second.weight) == (70.0, 30.0)
    action = first.action
    assert action.operator == "stellate" and action.name_span == span(6, 34, 6, 42)
    [height] = action.args
    assert height.name == "height" and height.span == span(6, 43, 6, 65)
    # size * 0.8 ^ k: '^' binds tighter than '*'
    assert isinstance(height.value, ast.Binary) and height.value.op == "*"
    assert height.value.right.op == "^"
    [sides] = action.outputs
    assert sides.role == "sides" and isinstance(sides.target, ast.LabelList)
    assert sides.target.start == "random"
    assert [ref.name for ref in sides.target.labels] == ["Spike", "Spike"]
    assert sides.target.labels[0].span == span(6, 77, 6, 89)
    assert second.action == ast.Action("keep", (), (), span(6, 123, 6, 127),
                                       span(6, 123, 6, 127))  # fmt: skip

    assert step.when == "each" and step.generation is None
    marker, scheme = step.items
    assert marker == ast.RulesMarker(span(7, 8, 7, 13))
    assert scheme.name == "catmull_clark" and scheme.times == 2.0
    assert scheme.args[0].value == ast.Bool(True, span(7, 36, 7, 40))


def test_parse_expression_precedence_and_folding_shape() -> None:
    [param] = parse("param x = 1 - 2 - 3 * -4 ^ 2\n").statements
    value = param.value
    # 1 - 2 - (3 * (-(4 ^ 2))): one left-assoc chain, unary minus above '^' on the right
    assert isinstance(value, ast.Chain) and value.ops == ("-", "-")
    product = value.operands[2]
    assert product.op == "*" and isinstance(product.right, ast.Unary)
    assert product.right.operand.op == "^"
    [paint] = parse("paint A where not a > 1 and b < 2 or any neighbour is B\n").statements
    where = paint.where
    assert where.op == "or" and isinstance(where.right, ast.AnyNeighbour)
    assert where.left.op == "and" and isinstance(where.left.left, ast.Unary)


def test_parse_raises_located_syntax_errors() -> None:
    with pytest.raises(CompileError) as caught:
        parse("seed cube\nrule A -> extrude(height 1)\n", "x.flsys")
    [error] = caught.value.errors
    assert isinstance(error, FlsysSyntaxError)
    assert error.span == span(2, 26, 2, 27)
    assert error.hint == "expected ':'"


# -- imports ------------------------------------------------------------------------------


def test_imports_load_each_file_once_before_its_importer(tmp_path: Path) -> None:
    (tmp_path / "base.flsys").write_text("label Base\n")
    (tmp_path / "left.flsys").write_text('import "base.flsys"\nlabel Left\n')
    (tmp_path / "right.flsys").write_text('import "base.flsys"\nlabel Right\n')
    main = tmp_path / "main.flsys"
    main.write_text('import "left.flsys"\nimport "right.flsys"\nseed cube\nlabel Main\n')
    modules, sources = load_modules(main)
    names = [Path(m.file).name for m in modules]
    assert names == ["base.flsys", "left.flsys", "right.flsys", "main.flsys"]
    assert set(sources) == {m.file for m in modules}
    program = compile_file(main, catalogue=CATALOGUE).program
    assert [label.name for label in program.labels] == ["Base", "Left", "Right", "Main"]


# -- check --------------------------------------------------------------------------------


def test_checker_resolves_symbols() -> None:
    module = parse(EXAMPLE, "x.flsys")
    symbols = Checker(CATALOGUE, {"h": 0.25}).check([module])
    assert symbols.errors == []
    assert symbols.params == {"h": 0.25}
    assert symbols.param_ranges == {"h": (0.0, 1.0)}
    assert symbols.seed_args == (6.0,) and symbols.generations == 3
    info = symbols.labels["Spike"]
    assert (info.index, info.arity, info.color) == (0, 1, (0xE0, 0x3C, 0x28))
    assert info.painted and info.produced and info.has_rule


def warnings_of(text: str) -> list[FlsysWarning]:
    return list(compile_source(text, catalogue=CATALOGUE).warnings)


def test_warning_label_never_painted_or_produced() -> None:
    [warning] = warnings_of("seed cube\nlabel A\nlabel Lost #ff0000\nrule A -> keep\n")
    assert warning.message == "label 'Lost' is never painted or produced"
    assert warning.span == Span("<string>", 3, 1, 3, 19)


def test_warning_label_without_rule() -> None:
    text = "seed cube\nlabel A\nlabel Tip\nlabel Rim\nrule A -> extrude { top: Tip, sides: Rim }\n"
    [warning] = warnings_of(text)  # one warning names every end label
    assert warning.message == "labels with no rule, kept as they are: Tip, Rim"
    assert warning.span == Span("<string>", 3, 1, 3, 10)


def test_warning_rule_after_an_unguarded_one() -> None:
    text = "seed cube\nlabel A\nrule A -> keep\nrule A when size > 1 -> inset\n"
    [warning] = warnings_of(text)
    assert warning.message == "rule for 'A' can never apply: the rule before it has no guard"
    assert warning.span == Span("<string>", 4, 1, 4, 30)
    assert warning.hint == "see <string>:3:1"
    rendered = render(warning, {"<string>": text})
    assert rendered.startswith("<string>:4:1: warning: rule for 'A' can never apply")
    assert "    rule A when size > 1 -> inset\n    " + "^" * 29 in rendered


def test_no_warning_for_the_default_label_or_guarded_rules() -> None:
    # label 0 carries the seed faces when nothing is painted; guarded rules fall through
    text = "seed cube\nlabel A\nrule A when size > 1 -> keep\nrule A -> inset { top: A }\n"
    assert warnings_of(text) == []


@pytest.mark.parametrize("comment", ["#gg0000", "#red", "#ff00zz", "#12g"])
def test_warning_comment_that_looks_like_a_colour(comment: str) -> None:
    text = f"seed cube\nlabel A(k)  {comment} # the roof\nrule A(k) -> keep\n"
    [warning] = warnings_of(text)
    assert warning.message == f"'{comment}' after label 'A' is read as a comment, not a colour"
    assert warning.span == Span("<string>", 2, 13, 2, 13 + len(comment))
    assert "#cc0000" in (warning.hint or "") and "'# '" in (warning.hint or "")
    rendered = render(warning, {"<string>": text})
    assert "\n" + " " * 16 + "^" * len(comment) + "\n" in rendered


@pytest.mark.parametrize(
    "line", ["label A # a comment", "label A #cc0000 #gg0000", "label A #comment_here"]
)
def test_no_colour_warning_for_ordinary_comments_or_a_colour(line: str) -> None:
    assert warnings_of(f"seed cube\n{line}\nrule A -> keep\n") == []


@pytest.mark.parametrize(
    ("guard", "shown", "column"),
    [
        ("gen == 0", "gen == 0", 13),
        ("gen < 1", "gen < 1", 13),
        ("gen <= z", "gen <= 0", 13),
        ("1 > gen", "1 > gen", 13),
        ("size > 1 and gen == -2", "gen == -2", 26),
    ],
)
def test_warning_guard_on_gen_that_never_holds(guard: str, shown: str, column: int) -> None:
    text = f"seed cube\nparam z = 0\nlabel A\nrule A when {guard} -> inset {{ top: A }}\n"
    [warning] = warnings_of(text)
    assert warning.message == f"{shown} never holds: gen is 1 in the first generation"
    assert (warning.span.line, warning.span.column) == (4, column)
    assert "gen == 1" in (warning.hint or "")


@pytest.mark.parametrize("guard", ["gen == 1", "gen < 2", "gen <= 1", "gen > 0", "gen != 0"])
def test_no_gen_warning_for_guards_that_can_hold(guard: str) -> None:
    text = f"seed cube\nlabel A\nrule A when {guard} -> inset {{ top: A }}\n"
    assert warnings_of(text) == []


def test_gen_guard_warning_ignores_a_label_parameter_named_gen() -> None:
    text = "seed cube\nlabel A(gen)\npaint A(0)\nrule A(gen) when gen == 0 -> inset { top: A(1) }\n"
    assert warnings_of(text) == []


def test_gen_guard_warning_reads_a_rule_parameter_not_the_param_it_shadows() -> None:
    # `z` in the guard is the rule's own parameter, not the param z = 0: gen < z may hold.
    text = (
        "seed cube\nparam z = 0\nlabel A(k)\npaint A(3)\n"
        "rule A(z) when gen < z -> inset { top: A(z - 1) }\n"
    )
    assert warnings_of(text) == []


def painted_cube_obj(folder: Path, names: list[str]) -> Path:
    """A cube OBJ whose faces carry `names` in turn (as `usemtl` materials)."""
    import numpy as np

    from facelsys import make_seed
    from facelsys.core.labels import LabelTable
    from facelsys.io import save_mesh

    cube = make_seed("cube")
    face_label = (np.arange(cube.n_faces) % len(names)).astype(np.int32)
    save_mesh(
        cube.replace(face_label=face_label, labels=LabelTable.from_names(names)),
        folder / "plots.obj",
    )
    return folder / "plots.obj"


def test_warning_seed_mesh_labels_and_rules_do_not_meet(tmp_path: Path, capsys) -> None:
    from facelsys.cli import main

    painted_cube_obj(tmp_path, ["Ground", "Lawn"])
    path = tmp_path / "p.flsys"
    text = 'seed mesh "plots.obj"\nlabel Plot\nlabel Roof\nrule Plot -> extrude { top: Roof }\n'
    path.write_text(text)
    warnings = list(compile_file(path, catalogue=CATALOGUE).warnings)
    [mismatch] = [w for w in warnings if w.message.startswith("seed mesh")]
    assert mismatch.message == (
        "seed mesh plots.obj: its faces carry Ground, Lawn (no rule), none carries Plot, and "
        "no paint line, global step or rule that can find a face makes them: the rules find "
        "no face"
    )
    assert mismatch.span == Span(str(path), 1, 1, 1, 22)
    assert mismatch.hint is not None and mismatch.hint.startswith(
        "did you mean rule Lawn for rule Plot?"
    )
    assert not any("Plot' is never painted" in w.message for w in warnings)  # said once
    # run says it too, on stderr, and still runs
    assert main(["run", str(path), "-o", str(tmp_path / "out.ply")]) == 0
    assert "seed mesh plots.obj: its faces carry Ground, Lawn" in capsys.readouterr().err


def test_rules_only_unreachable_rules_make_a_label_still_warn(tmp_path: Path) -> None:
    """An unlabelled STL seed: Body is made by a rule of RimA, but no face ever carries RimA
    (it was 'ok, 0 warnings' and every generation kept the seed as it was)."""
    from facelsys import make_seed
    from facelsys.io import save_mesh

    save_mesh(make_seed("cube"), tmp_path / "plain.stl")
    path = tmp_path / "s.flsys"
    path.write_text(
        'seed mesh "plain.stl"\nlabel Body\nlabel RimA\n'
        "rule Body -> extrude { sides: RimA }\nrule RimA -> inset { top: Body }\n"
    )
    [warning] = [
        w
        for w in compile_file(path, catalogue=CATALOGUE).warnings
        if w.message.startswith("seed mesh")
    ]
    assert "none carries Body, RimA" in warning.message
    assert warning.hint == (
        "the file names no labels (STL has none): paint the faces, e.g. paint Body"
    )
    path.write_text(path.read_text() + "paint Body\n")  # reachable now: no warning
    assert not [
        w
        for w in compile_file(path, catalogue=CATALOGUE).warnings
        if w.message.startswith("seed mesh")
    ]


@pytest.mark.parametrize(
    "lines",
    [
        "rule Lawn -> extrude { top: Roof }",  # the rule meets the file's label
        "paint Plot where face == 0\nrule Plot -> extrude { top: Roof }",  # painted on
        "rule Plot -> extrude { top: Roof }\nrule Ground -> relabel { face: Plot }",  # made
    ],
)
def test_no_seed_mesh_warning_when_the_rules_find_faces(tmp_path: Path, lines: str) -> None:
    painted_cube_obj(tmp_path, ["Ground", "Lawn"])
    path = tmp_path / "p.flsys"
    path.write_text(
        f'seed mesh "plots.obj"\nlabel Plot\nlabel Lawn\nlabel Ground\nlabel Roof\n{lines}\n'
    )
    assert not [
        w
        for w in compile_file(path, catalogue=CATALOGUE).warnings
        if w.message.startswith("seed mesh")
    ]


def test_label_not_in_the_seed_mesh_is_never_painted(tmp_path: Path) -> None:
    painted_cube_obj(tmp_path, ["Lawn"])
    path = tmp_path / "p.flsys"
    path.write_text('seed mesh "plots.obj"\nlabel Lawn\nlabel Ghost\nrule Lawn -> keep\n')
    [warning] = compile_file(path, catalogue=CATALOGUE).warnings
    assert warning.message == "label 'Ghost' is never painted or produced"
    assert warning.span.line == 3


def test_compiling_text_does_not_read_the_seed_mesh() -> None:
    compiled = compile_source(
        'seed mesh "no/such/file.obj"\nlabel A\nrule A -> keep\n', catalogue=CATALOGUE
    )
    assert compiled.program.seed.path == "no/such/file.obj"


def test_cli_check_locates_a_missing_seed_mesh(tmp_path: Path, capsys) -> None:
    from facelsys.cli import main

    painted_cube_obj(tmp_path, ["Lawn"])
    path = tmp_path / "m.flsys"
    path.write_text('label A\nseed mesh "plot.obj"\n')
    for command in (["check"], ["run", "-o", str(tmp_path / "x.ply")]):
        assert main([*command, str(path)]) == 2
        err = capsys.readouterr().err
        assert f"{path}:2:1: error: cannot read seed mesh {tmp_path / 'plot.obj'}" in err
        assert '    seed mesh "plot.obj"\n    ' + "^" * 17 in err
        assert "hint: did you mean 'plots.obj'?" in err
        assert "Errno" not in err
    assert not (tmp_path / "x.ply").exists()


def test_cli_check_prints_warnings(tmp_path: Path, capsys) -> None:
    from facelsys.cli import main

    path = tmp_path / "w.flsys"
    path.write_text("seed cube\nlabel A\nlabel Lost\n")
    assert main(["check", str(path)]) == 0
    out, err = capsys.readouterr()
    assert f"{path}:3:1: warning: label 'Lost' is never painted or produced" in err
    assert "ok (0 rules, 1 warning)" in out


# -- lower --------------------------------------------------------------------------------


def first_arg(program: ir.Program, rule: int = 0) -> ir.Expr:
    return program.rules[rule].alternatives[0].apply.args[0][1]


PARAM_H = "seed cube\nlabel A\nparam h = 2\nrule A -> extrude(height: h * size)\n"


def test_lower_folds_params() -> None:
    program = compile_source(PARAM_H, catalogue=CATALOGUE).program
    assert first_arg(program) == ir.Binary("*", ir.Const(2.0), ir.Query("size"))
    assert program.params == (ir.Param("h", 2.0, None, None),)


def test_lower_define_override_changes_the_ir() -> None:
    program = compile_source(PARAM_H, defines={"h": 3}, catalogue=CATALOGUE).program
    assert first_arg(program) == ir.Binary("*", ir.Const(3.0), ir.Query("size"))
    assert program.params == (ir.Param("h", 3.0, None, None),)
    assert program != compile_source(PARAM_H, catalogue=CATALOGUE).program


def test_lower_rule_formals_shadow_params() -> None:
    text = (
        "seed cube\nlabel A(k)\npaint A(0)\nparam k = 5\n"
        "rule A(k) when k < 3 -> extrude(height: k * size) { top: A(k + 1) }\n"
        "rule A(j) -> extrude(height: k * size)\n"
    )
    program = compile_source(text, catalogue=CATALOGUE).program
    shadowed = program.rules[0]
    assert shadowed.guard == ir.Binary("<", ir.LabelArg(0, "k"), ir.Const(3.0))
    assert first_arg(program) == ir.Binary("*", ir.LabelArg(0, "k"), ir.Query("size"))
    top = shadowed.alternatives[0].apply.outputs[0][1]
    assert top == ir.LabelOut(0, (ir.Binary("+", ir.LabelArg(0, "k"), ir.Const(1.0)),))
    # where the rule's formal is called j, k is the param again
    assert first_arg(program, 1) == ir.Binary("*", ir.Const(5.0), ir.Query("size"))


def test_one_face_rule_pass_a_generation_where_rules_places_it() -> None:
    """`rules` in an `at N` block places generation N's face rules (it does not add a second
    pass); elsewhere `each` places them, or they run first."""
    base = "seed cube\nlabel A\npaint A\nrule A -> extrude { top: A }\n"
    placed = compile_source(
        base + "each { smooth rules }\nat 2 { dual rules simplest }\n", catalogue=CATALOGUE
    )
    program = placed.program
    names = [[getattr(s, "name", "rules") for s in program.steps_of(g)] for g in (1, 2)]
    assert names == [["smooth", "rules"], ["smooth", "dual", "rules", "simplest"]]
    first = compile_source(base + "at 1 { rules }\n", catalogue=CATALOGUE).program
    assert [type(s).__name__ for s in first.steps_of(1)] == ["RulesPass"]
    assert [type(s).__name__ for s in first.steps_of(2)] == ["RulesPass"]


def test_lower_resolves_names_and_queries() -> None:
    text = (
        "seed cube\nlabel A\nlabel B(k)\nparam s = 0.25\n"
        "paint B(face) where rand() < 0.5\n"
        "rule A when any neighbour is B and count(neighbours, A) >= 1 and gen < 2 -> "
        "extrude(height: rand(), scale: 2 * s + 0.5, twist: -normal.x) "
        "{ sides: [A, B(i / n)] start 3, top: stellate() { sides: A } }\n"
        "rule B(k) -> 25%: keep | 75%: relabel { face: A }\n"
        "at 3 { smooth }\nat 1 { rules }\neach { catmull_clark }\nat 3 { dual }\n"
        "finally { sqrt3(smooth: true) times 2 }\n"
    )
    program = compile_source(text, catalogue=CATALOGUE).program
    assert program.paints == (
        ir.Paint(ir.LabelOut(1, (ir.Query("face"),)),
                 ir.Binary("<", ir.Rand(1), ir.Const(0.5))),
    )  # fmt: skip
    rule = program.rules[0]
    assert rule.guard == ir.Chain(
        ("and", "and"),
        (ir.Neighbours("any", 1),
         ir.Binary(">=", ir.Neighbours("count", 0), ir.Const(1.0)),
         ir.Binary("<", ir.Query("gen"), ir.Const(2.0))),
    )  # fmt: skip
    apply = rule.alternatives[0].apply
    assert apply.args == (
        ("height", ir.Rand(2)),
        ("scale", ir.Const(1.0)),
        ("twist", ir.Unary("-", ir.Query("normal.x"))),
    )
    assert apply.outputs == (
        (
            "sides",
            ir.Modulus(
                (ir.LabelOut(0), ir.LabelOut(1, (ir.Binary("/", ir.Query("i"), ir.Query("n")),))),
                3,
            ),
        ),
        ("top", ir.Apply("stellate", (), (("sides", ir.LabelOut(0)),))),
    )
    assert rule.alternatives[0].weight == 100.0
    assert [a.weight for a in program.rules[1].alternatives] == [25.0, 75.0]
    assert program.rules[1].params == ("k",)
    assert program.rules[0].source == "<string>:6"
    # at-steps merge per generation and sort; each holds no RulesPass, so rules run first,
    # except in generation 1, where `at 1 { rules }` places them after the each steps
    assert [g for g, _ in program.at] == [1, 3]
    assert [s.name for s in program.at[1][1]] == ["smooth", "dual"]
    assert [type(s).__name__ for s in program.steps_of(1)] == ["Scheme", "RulesPass"]
    assert program.steps_of(2) == (ir.RulesPass(), ir.Scheme("catmull_clark", (), (), 1))
    assert program.final == (ir.Scheme("sqrt3", (("smooth", ir.Const(1.0, True)),), (), 2),)


def test_lower_marks_folded_truth_values() -> None:
    text = "seed cube\nlabel A\nparam h = 1\nrule A when h > 0 and not false -> keep\n"
    assert compile_source(text, catalogue=CATALOGUE).program.rules[0].guard == ir.Const(1.0, True)


def test_lowering_runs_on_checked_symbols() -> None:
    module = parse(PARAM_H, "x.flsys")
    symbols = Checker(CATALOGUE).check([module])
    program = Lowering(symbols, CATALOGUE).program([module])
    assert program == compile_source(PARAM_H, catalogue=CATALOGUE).program


# -- diagnostics --------------------------------------------------------------------------


def test_did_you_mean() -> None:
    assert did_you_mean("extrud", ["extrude", "inset"]) == "did you mean 'extrude'?"
    assert did_you_mean("zzz", ["extrude", "inset"]) is None


def test_diagnostic_json_shape() -> None:
    with pytest.raises(CompileError) as caught:
        compile_source("seed cube\nlabel A\nrule A -> extrud\n", catalogue=CATALOGUE)
    assert to_dict(caught.value.errors[0]) == {
        "severity": "error",
        "type": "FlsysNameError",
        "message": "unknown operator 'extrud'",
        "hint": "did you mean 'extrude'?",
        "span": {"file": "<string>", "line": 3, "column": 11, "end_line": 3, "end_column": 17},
    }


def test_render_without_source_or_span() -> None:
    warning = FlsysWarning("something", None, "a hint")
    assert render(warning, {}) == "warning: something\nhint: a hint"
    located = FlsysWarning("elsewhere", Span("gone.flsys", 2, 3, 2, 4))
    assert render(located, {}) == "gone.flsys:2:3: warning: elsewhere"
