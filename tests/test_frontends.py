"""Every front end runs a rule file through the driver (facelsys/driver): the Python API, the
command line's run, family, explain, render and view, watch and fuzz all meet the same face
budget, refused before anything is built, in the same words, and the same validation.

The budget test replaces the driver's budget check with one that always refuses: a front end
that checked the budget itself, or skipped it, would run."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from watching import nothing_left, wait

import facelsys
from facelsys.cli import main
from facelsys.driver import run as driver_run
from facelsys.fuzz import fuzz
from facelsys.runtime import interpreter
from facelsys.watch.session import Session

SPIKY = Path(__file__).resolve().parents[1] / "examples" / "spiky-cube.flsys"
REFUSAL = "generation 2 would have up to 96 faces, over the budget of 50"


@pytest.fixture(autouse=True)
def _nothing_left() -> Iterator[None]:
    with nothing_left():
        yield


@pytest.fixture
def runs(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The generations the interpreter started: none, where a run is refused."""
    started: list[int] = []
    real = interpreter.Interpreter.run
    monkeypatch.setattr(
        interpreter.Interpreter,
        "run",
        lambda self, mesh, generations, *a, **k: (
            started.append(generations) or real(self, mesh, generations, *a, **k)
        ),
    )
    return started


def _watched(path: Path, max_faces: int) -> str | None:
    """What `facelsys watch` shows after its first run of `path`: the error, or None."""
    session = Session(path, max_faces=max_faces)
    try:
        session.start()
        state = wait(lambda: (s := session.state())["runs"] and s, "the first run")
    finally:
        session.stop()
    return state["error"]


def _cli_commands(tmp_path: Path) -> dict[str, list[str]]:
    """The commands that run a rule file, each with its own output."""
    return {
        "run": ["-o", str(tmp_path / "x.ply")],
        "family": ["--gens", "0..2", "-o", str(tmp_path / "family")],
        "explain": ["--face", "0"],
        "render": ["-o", str(tmp_path / "x.png")],
        "view": ["-o", str(tmp_path / "x.html")],
    }


def test_every_front_end_asks_the_drivers_budget(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    runs: list[int],
) -> None:
    refusal = "the driver's budget says no"
    monkeypatch.setattr(driver_run, "budget_error", lambda *a, **k: refusal)
    with pytest.raises(facelsys.BudgetError, match=refusal):
        facelsys.generate(SPIKY)
    with pytest.raises(facelsys.BudgetError, match=refusal):
        facelsys.family(SPIKY)
    for command, extra in _cli_commands(tmp_path).items():
        assert main([command, str(SPIKY), *extra]) == 2, command
        assert f"facelsys: error: {refusal}" in capsys.readouterr().err, command
    assert _watched(SPIKY, 20_000_000) == refusal
    with pytest.raises(facelsys.BudgetError, match=refusal):
        fuzz(SPIKY, examples=3)
    assert main(["fuzz", str(SPIKY), "--examples", "3"]) == 2
    assert refusal in capsys.readouterr().err
    assert runs == []  # nothing was built
    assert list(tmp_path.iterdir()) == []  # nor written


def test_the_refusal_reads_the_same_everywhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], runs: list[int]
) -> None:
    """The real prediction, the same message; only the knob differs (the API's keyword)."""
    with pytest.raises(facelsys.BudgetError) as caught:
        facelsys.generate(SPIKY, max_faces=50)
    assert REFUSAL in str(caught.value) and "(max_faces= raises it)" in str(caught.value)
    said = str(caught.value).replace("max_faces=", "--max-faces")
    for command, extra in _cli_commands(tmp_path).items():
        assert main([command, str(SPIKY), "--max-faces", "50", *extra]) == 2, command
        last = capsys.readouterr().err.splitlines()[-1]  # after the file's warnings
        assert last == f"facelsys: error: {said}", command
    assert _watched(SPIKY, 50) == said
    assert runs == []


def test_fuzz_refuses_a_program_over_its_budget_at_the_first_generation(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """It used to assume every case away and end in Hypothesis's Unsatisfiable traceback."""
    assert main(["fuzz", str(SPIKY), "--max-faces", "10", "--examples", "3"]) == 2
    err = capsys.readouterr().err
    assert "generation 1 would have up to 30 faces, over the budget of 10" in err
    assert "Traceback" not in err


def _turned_over(mesh: facelsys.PolyMesh) -> facelsys.PolyMesh:
    """`mesh` with its first face turned over: not oriented."""
    corners = mesh.corner_vertex.copy()
    first = slice(int(mesh.face_offsets[0]), int(mesh.face_offsets[1]))
    corners[first] = corners[first][::-1]
    return mesh.replace(corner_vertex=corners)


def test_every_front_end_validates_through_the_driver(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A result with a face turned over: the API and `run` refuse it with the diagnosis,
    watch shows the same error and fuzz finds it; `view` shows it (an invalid result is
    worth a look)."""
    real_finish = interpreter.Interpreter.finish
    monkeypatch.setattr(
        interpreter.Interpreter,
        "finish",
        lambda self, mesh, generations=None: _turned_over(real_finish(self, mesh, generations)),
    )
    with pytest.raises(facelsys.MeshValidityError) as caught:
        facelsys.generate(SPIKY)
    said = str(caught.value)
    assert said.startswith("generation 3: not a closed 2-manifold mesh (faces made by")
    assert main(["run", str(SPIKY), "-o", str(tmp_path / "x.ply")]) == 1
    err = capsys.readouterr().err
    assert re.search(r"^facelsys: error: the result is not a valid mesh \(faces made by", err, re.M)
    assert "; nothing written (run with --debug to find the generation)" in err
    assert not (tmp_path / "x.ply").exists()
    assert _watched(SPIKY, 20_000_000) == said
    assert main(["fuzz", str(SPIKY), "--examples", "2"]) == 1
    assert "failure: not a valid mesh" in capsys.readouterr().out
    assert main(["view", str(SPIKY), "-o", str(tmp_path / "x.html"), "-q"]) == 0
    assert (tmp_path / "x.html").exists()


def test_generations_pass_the_same_validation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Generation 2 made invalid: a family stops there and leaves no file behind, `run
    --debug` names it, as the API's family does."""
    real_pass = interpreter.Interpreter.rules_pass

    def broken_at_two(self, mesh, generation):
        mesh = real_pass(self, mesh, generation)
        return _turned_over(mesh) if generation == 2 else mesh

    monkeypatch.setattr(interpreter.Interpreter, "rules_pass", broken_at_two)
    with pytest.raises(facelsys.MeshValidityError, match="generation 2: not a closed"):
        facelsys.family(SPIKY)
    out = tmp_path / "family"
    assert main(["family", str(SPIKY), "--gens", "0..2", "-o", str(out)]) == 1
    assert "facelsys: error: generation 2 is not a valid mesh (" in capsys.readouterr().err
    assert list(out.iterdir()) == []
    assert main(["run", str(SPIKY), "--debug", "-o", str(tmp_path / "x.ply")]) == 1
    err = capsys.readouterr().err
    assert "facelsys: error: generation 2 is not a valid mesh (" in err
    assert "--debug to find" not in err
