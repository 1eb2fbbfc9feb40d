"""The Python API has the command line's checks: the face budget before anything is built,
validation of the result, typed errors (a notebook must not run out of memory where the CLI
refuses at once)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import facelsys
from facelsys.cli import main
from facelsys.runtime import interpreter

SPIKY = Path(__file__).resolve().parents[1] / "examples" / "spiky-cube.flsys"


def test_generate_refuses_what_the_cli_refuses(capsys: pytest.CaptureFixture[str]) -> None:
    assert facelsys.DEFAULT_MAX_FACES == 20_000_000
    started = []
    real_run = interpreter.Interpreter.run
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(
            interpreter.Interpreter, "run", lambda *a, **k: started.append(1) or real_run(*a, **k)
        )
        with pytest.raises(facelsys.BudgetError, match="over the budget of 20,000,000") as error:
            facelsys.generate(SPIKY, generations=12)
        with pytest.raises(facelsys.BudgetError):
            facelsys.family(SPIKY, generations=12)
    assert started == []  # refused before the first generation
    assert "(max_faces= raises it)" in str(error.value)
    assert isinstance(error.value, facelsys.FacelsysError)
    assert main(["run", str(SPIKY), "-n", "12", "-o", "x.ply"]) == 2  # the CLI agrees
    assert "over the budget of 20,000,000" in capsys.readouterr().err


def test_a_budget_of_the_callers_choosing() -> None:
    with pytest.raises(facelsys.BudgetError, match="budget of 50"):
        facelsys.generate(SPIKY, generations=2, max_faces=50)
    assert facelsys.generate(SPIKY, generations=2, max_faces=96).n_faces == 96
    assert facelsys.generate(SPIKY, generations=2, max_faces=None).n_faces == 96


def test_generate_validates_the_result(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(self, mesh, generations=None):  # a face turned over
        corners = mesh.corner_vertex.copy()
        first = slice(int(mesh.face_offsets[0]), int(mesh.face_offsets[1]))
        corners[first] = corners[first][::-1]
        return facelsys.PolyMesh(mesh.vertices, mesh.face_offsets, corners, labels=mesh.labels,
                                 face_label=mesh.face_label)  # fmt: skip

    monkeypatch.setattr(interpreter.Interpreter, "finish", broken)
    with pytest.raises(facelsys.MeshValidityError, match="generation 2: not a closed"):
        facelsys.generate(SPIKY, generations=2)
    assert facelsys.generate(SPIKY, generations=2, validate=False).n_faces == 96
    real_run = interpreter.Interpreter.run
    monkeypatch.setattr(
        interpreter.Interpreter, "run", lambda self, *a, **k: broken(self, real_run(self, *a, **k))
    )
    with pytest.raises(facelsys.MeshValidityError, match="generation 1: not a closed"):
        facelsys.family(SPIKY, generations=1)


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (-1, "-1 generations: need 0 or more"),
        (1001, "1001 generations: at most 1,000"),
        (2.5, "generations must be a whole number, got 2.5"),
        (True, "generations must be a whole number, got True"),
        ("3", "generations must be a whole number, got '3'"),
    ],
)
def test_generations_must_be_a_count(
    bad: object, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """One check of a count, in the command line's words (`-n` says the same)."""
    with pytest.raises(ValueError, match=re.escape(message)):
        facelsys.generate(SPIKY, generations=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=re.escape(message)):
        facelsys.family(SPIKY, generations=bad)  # type: ignore[arg-type]
    if isinstance(bad, int) and not isinstance(bad, bool):
        with pytest.raises(SystemExit):
            main(["run", str(SPIKY), "-n", str(bad), "-o", "x.ply"])
        assert message in capsys.readouterr().err


def test_family_members_are_what_generate_returns(tmp_path: Path) -> None:
    """With `finally` steps too: each member is the run of that many generations."""
    rules = tmp_path / "smooth.flsys"
    rules.write_text(
        "seed cube\nlabel A\nrule A -> extrude(height: 0.3 * size, scale: 0.6) { top: A }\n"
        "finally { catmull_clark }\n"
    )
    members = facelsys.family(rules, generations=2)
    for k, member in enumerate(members):
        alone = facelsys.generate(rules, generations=k)
        assert np.array_equal(member.vertices, alone.vertices)
        assert np.array_equal(member.corner_vertex, alone.corner_vertex)


def test_docstrings_say_parameters_returns_and_errors() -> None:
    for function in (facelsys.generate, facelsys.family):
        text = function.__doc__ or ""
        for word in ("max_faces", "Returns", "BudgetError", "validate"):
            assert word in text or "generate`'s" in text, (function.__name__, word)


def test_a_seed_over_the_budget_is_refused_before_it_is_built(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """`seed torus(100000, 100000)` asked numpy for 74.5 GiB before any budget was checked."""
    import dataclasses

    from facelsys.core import seeds

    built: list[str] = []
    watched = dataclasses.replace(seeds.SEEDS["torus"], build=lambda *a: built.append("torus"))
    monkeypatch.setitem(seeds.SEEDS, "torus", watched)
    rules = tmp_path / "big.flsys"
    rules.write_text("seed torus(3000, 3000)\nlabel A\nrule A -> extrude { top: A }\n")
    with pytest.raises(facelsys.BudgetError, match=r"torus\(3000, 3000\) has 9,000,000 faces"):
        facelsys.generate(rules, max_faces=1000)
    for command in ("run", "explain", "family"):
        extra = {"run": ["-o", str(tmp_path / "x.ply")], "explain": ["--face", "0"],
                 "family": ["-o", str(tmp_path / "fam")]}[command]  # fmt: skip
        assert main([command, str(rules), "--max-faces", "1000", *extra]) == 2
        assert "has 9,000,000 faces, over the budget of 1,000" in capsys.readouterr().err
    assert built == []


def test_absurd_seed_sizes_are_compile_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rules = tmp_path / "huge.flsys"
    for seed in ("prism(1e30)", "torus(100000, 100000)"):
        rules.write_text(f"seed {seed}\nlabel A\n")
        assert main(["check", str(rules)]) == 2
        assert "more than a seed may have (100,000,000)" in capsys.readouterr().err
    with pytest.raises(ValueError, match="more than a seed may have"):
        facelsys.make_seed("torus", 100_000, 100_000)


def test_explain_has_a_budget(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explain", str(SPIKY), "-n", "12", "--face", "0"]) == 2
    assert "over the budget of 2,000,000" in capsys.readouterr().err


def test_generation_counts_are_bounded(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["run", str(SPIKY), "-n", "1000000000", "-o", "x.ply"])
    assert exit_info.value.code == 2
    assert "at most 1,000" in capsys.readouterr().err


def test_generate_gives_the_cli_diagnosis_of_crossing_pits(tmp_path: Path) -> None:
    rules = tmp_path / "pits.flsys"
    rules.write_text("seed cube\nlabel A\nrule A -> extrude(height: -0.6 * size, scale: 0.6)\n")
    with pytest.raises(facelsys.MeshValidityError) as error:
        facelsys.generate(rules, generations=1)
    text = str(error.value)
    assert "pits.flsys:3" in text and "cross each other" in text and "clamp: true" in text
    assert "inside-out)" not in text.replace("not because it is inside-out", "")
    assert not error.value.report.ok


def test_documented_errors_are_facelsys_errors(tmp_path: Path) -> None:
    rules = tmp_path / "bad.flsys"
    rules.write_text(
        "seed cube\nlabel A\nlabel C(k)\nrule A -> extrude { sides: C((i - 2) ^ 0.5) }\n"
    )
    with pytest.raises(facelsys.FacelsysError):
        facelsys.generate(rules)
    with pytest.raises(facelsys.CompileError, match="nothere"):
        facelsys.generate(tmp_path / "nothere.flsys")
    assert issubclass(facelsys.ExpressionError, facelsys.FacelsysError)
    assert issubclass(facelsys.ProgramRunError, facelsys.FacelsysError)
