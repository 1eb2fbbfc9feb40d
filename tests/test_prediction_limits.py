"""Prediction and budgets under hostile input (issue 15, class 1): prediction work grows with
the program's size, not with the faces it makes; steady counts end it early, so does a face
budget; what is too much to count or to run is refused before anything is built; and the
checker caps `generations` and `times`. Work is counted (`Predictor.work`, calls of the
rules pass), never timed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facelsys.base.limits import MAX_GENERATIONS, MAX_PREDICTION_WORK, MAX_SCHEME_STEPS, MAX_TIMES
from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import CompileError, compile_source
from facelsys.compiler.diagnostics import FlsysValueError
from facelsys.driver import generate
from facelsys.runtime import interpreter as interpreter_module
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict import budget_error, check_budget, predict
from facelsys.runtime.predict.counting import Predictor

CATALOGUE = default_catalogue()

HEAD = "seed cube\nlabel A\nlabel B\n"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _program(text: str):
    program = compile_source(text, catalogue=CATALOGUE).program
    interpreter = Interpreter(program)
    return program, interpreter, interpreter.start()


@pytest.fixture
def predictors(monkeypatch) -> list:
    """Every `Predictor` made while the test runs (their `work` counts the counting)."""
    made: list = []
    original = Predictor.__init__

    def init(self, program) -> None:
        original(self, program)
        made.append(self)

    monkeypatch.setattr(Predictor, "__init__", init)
    return made


def _nested_sides(levels: int) -> str:
    return HEAD + "rule A -> " + "extrude { sides: " * levels + "B" + " }" * levels + "\n"


@pytest.mark.parametrize("levels", [1, 2, 3])
def test_nested_operators_are_counted_exactly(levels: int) -> None:
    program, interpreter, start = _program(_nested_sides(levels))
    prediction = predict(program, start)
    mesh = interpreter.run(start, 1)
    assert prediction.exact and prediction.rows[1].faces == mesh.n_faces
    assert prediction.rows[1].vertices == mesh.n_vertices


def test_prediction_work_grows_with_the_nesting_not_the_faces(predictors) -> None:
    """15 levels of `sides:` make 4^15 faces per face (it took minutes to count them one by
    one, 2.5x longer per level); 60 levels take four times the work of 15."""
    work = {}
    for levels in (15, 60):
        predictors.clear()
        program, _, start = _program(_nested_sides(levels))
        prediction = predict(program, start)
        assert prediction.exact
        top, sides = 1, 4  # each level: a top that stays A, four sides made by the next
        faces = 0
        for _ in range(levels):
            faces += top
            top, sides = sides, sides * 4
        assert prediction.rows[1].faces == 6 * (faces + top)
        work[levels] = sum(p.work for p in predictors)
    assert work[60] <= 4.5 * work[15] and work[60] < 5000


def test_the_nested_program_is_refused_over_a_small_budget(tmp_path: Path, capsys) -> None:
    path = tmp_path / "nested.flsys"
    path.write_text(_nested_sides(15))
    out = tmp_path / "nested.ply"
    assert main(["run", str(path), "-o", str(out), "-q", "--max-faces", "1000"]) == 2
    assert "over the budget of 1,000" in capsys.readouterr().err
    assert not out.exists()


def test_steady_counts_end_the_prediction(predictors) -> None:
    """A program that changes nothing is counted once, however many generations."""
    text = "seed cube\nlabel A(k)\npaint A(0)\nrule A(k) when k > 5 -> extrude\n"
    works = []
    for generations in (2, MAX_GENERATIONS):
        predictors.clear()
        program, _, start = _program(text)
        prediction = predict(program, start, generations)
        assert len(prediction.rows) == generations + 1 and prediction.exact
        assert {row.faces for row in prediction.rows} == {6.0}
        works.append(sum(p.work for p in predictors))
    assert works[0] == works[1]


def test_counts_that_wait_for_a_generation_are_not_cut_short() -> None:
    program, _, start = _program(HEAD + "rule A when gen == 500 -> extrude { top: B }\n")
    rows = predict(program, start, 600).rows
    assert rows[499].faces == 6 and rows[500].faces == 30 and rows[600].faces == 30
    program, _, start = _program(HEAD + "at 700 { kis }\n")
    rows = predict(program, start, 800).rows
    assert [rows[k].faces for k in (1, 2, 699, 700, 701, 800)] == [6, 6, 6, 24, 24, 24]


def test_a_face_budget_ends_the_prediction_at_the_first_generation_over_it() -> None:
    program, _, start = _program((EXAMPLES / "spiky-cube.flsys").read_text())
    prediction = predict(program, start, 480, max_faces=20_000_000)
    assert prediction.rows[-1].faces_max > 20_000_000 >= prediction.rows[-2].faces_max
    assert len(prediction.rows) < 20
    message = check_budget(program, start, 480, 20_000_000)
    assert message and f"generation {prediction.rows[-1].generation} would have" in message


def test_too_much_to_count_is_refused_as_over_the_budget(tmp_path: Path, capsys) -> None:
    """Label arguments that number every face: 4x more groups each generation."""
    text = (
        "seed cube\ngenerations 12\nlabel A(k)\nlabel B\npaint A(0)\n"
        "rule A(k) -> extrude(height: 0.01) { sides: A(k * 4 + i), top: B }\n"
    )
    program, _, start = _program(text)
    prediction = predict(program, start, max_faces=20_000_000)
    assert prediction.unpredicted.startswith(f"generation {len(prediction.rows)} is more")
    assert f"over {MAX_PREDICTION_WORK:,} steps" in prediction.unpredicted
    assert not prediction.exact
    message = budget_error(prediction, 20_000_000)
    assert message and message.endswith("refused before anything is built")
    path = tmp_path / "numbered.flsys"
    path.write_text(text)
    out = tmp_path / "numbered.ply"
    assert main(["run", str(path), "-o", str(out), "-q"]) == 2
    assert "is more than the prediction can count" in capsys.readouterr().err
    assert not out.exists()


def test_too_many_scheme_steps_are_refused_before_counting(predictors, capsys) -> None:
    times = MAX_SCHEME_STEPS // MAX_GENERATIONS + 1
    text = HEAD + f"generations {MAX_GENERATIONS}\neach {{ dual times {times} }}\n"
    program, _, start = _program(text)
    prediction = predict(program, start)
    assert len(prediction.rows) == 1 and not predictors  # nothing counted
    steps = f"{MAX_GENERATIONS * times:,}"
    assert prediction.unpredicted.startswith(f"the run would apply global schemes {steps} times")
    assert check_budget(program, start, MAX_GENERATIONS, 20_000_000)
    assert check_budget(program, start, MAX_GENERATIONS // 2, 20_000_000) is None


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("generations 1000000000", f"generations needs a whole number from 0 to {MAX_GENERATIONS}"),
        ("generations 1e26", f"generations needs a whole number from 0 to {MAX_GENERATIONS}"),
        ("each { dual times 1e30 }", f"times needs a whole number from 1 to {MAX_TIMES}"),
        ("each { dual times 1000000 }", f"times needs a whole number from 1 to {MAX_TIMES}"),
    ],
)
def test_the_checker_caps_generations_and_times(line: str, message: str) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(f"{HEAD}{line}\n", catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert isinstance(error, FlsysValueError) and error.message.startswith(message)
    assert error.span is not None and error.span.line == 4
    compile_source(
        f"{HEAD}generations {MAX_GENERATIONS}\neach {{ dual times {MAX_TIMES} }}\n",
        catalogue=CATALOGUE,
    )


def test_generations_past_the_limit_are_refused_by_the_api(tmp_path: Path) -> None:
    path = tmp_path / "static.flsys"
    path.write_text(HEAD)
    with pytest.raises(ValueError, match=f"at most {MAX_GENERATIONS:,}"):
        generate(path, MAX_GENERATIONS + 1)
    program, _, start = _program(HEAD)
    with pytest.raises(ValueError, match=f"at most {MAX_GENERATIONS:,}"):
        predict(program, start, 10**9)


def test_a_run_that_rewrites_nothing_stops_early(monkeypatch) -> None:
    passes = []
    original = Interpreter.rules_pass

    def counted(self, mesh, generation):
        passes.append(generation)
        return original(self, mesh, generation)

    monkeypatch.setattr(Interpreter, "rules_pass", counted)
    _, interpreter, start = _program(HEAD + "rule A when normal.z > 2 -> extrude\n")
    shown = []
    mesh = interpreter.run(start, MAX_GENERATIONS, lambda g, n, m: shown.append(g))
    assert passes == [1] and shown == [1, MAX_GENERATIONS] and mesh is start
    # gen, rand() or an `at` step to come: every generation runs
    for text, count in [
        (HEAD + "rule A when gen > 40 -> extrude { top: B, sides: B }\n", 50),
        (HEAD + "rule A when rand() < 0.0001 -> extrude { top: B, sides: B }\n", 50),
        (HEAD + "rule A when normal.z > 2 -> extrude\nat 30 { dual }\n", 31),
    ]:
        passes.clear()
        _, interpreter, start = _program(text)
        interpreter.run(start, 50)
        assert len(passes) == count, text


def test_a_run_stopped_early_is_the_run_in_full(monkeypatch) -> None:
    text = (
        "seed cube\nlabel A(k)\nlabel B\npaint A(0)\n"
        "rule A(k) when k < 3 -> extrude(height: 0.1) { top: A(k + 1), sides: B }\n"
    )  # grows for three generations, then no rule applies
    _, interpreter, start = _program(text)
    early = interpreter.run(start, 40)
    monkeypatch.setattr(interpreter_module, "_repeats_from", lambda program: None)
    _, interpreter, start = _program(text)
    full = interpreter.run(start, 40)
    assert early.n_faces == full.n_faces == 6 + 6 * 3 * 4
    assert np.array_equal(early.vertices, full.vertices)
    assert np.array_equal(early.face_label, full.face_label)
