"""Every example program runs at its default generation count, gives a valid mesh, matches the
face-count prediction (exactly when deterministic, within the bound when stochastic) and is
reproducible bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facelsys.compiler import compile_file
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict import predict
from facelsys.runtime.validate import validate

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.flsys"))


def _run(path: Path, seed: int | None = None):
    program = compile_file(path).program
    interpreter = Interpreter(program, seed)
    start = interpreter.start(path.parent)
    counts = []
    mesh = interpreter.run(
        start, program.generations, progress=lambda g, n, m: counts.append(m.n_faces)
    )
    return program, start, mesh, [start.n_faces, *counts]


def test_there_are_examples() -> None:
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_valid_and_as_predicted(path: Path) -> None:
    program, start, mesh, counts = _run(path)
    report = validate(mesh)
    assert report.ok, str(report)
    assert report.euler_characteristic == validate(start).euler_characteristic
    prediction = predict(program, start)
    faces = [row.faces for row in prediction.rows]
    bound = [row.faces_max for row in prediction.rows]
    if prediction.exact:
        assert counts == faces
        assert mesh.n_vertices == prediction.rows[-1].vertices
    else:
        assert all(c <= b + 1e-9 for c, b in zip(counts, bound, strict=True))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_is_reproducible(path: Path) -> None:
    *_, first, _ = _run(path)
    *_, second, _ = _run(path)
    assert np.array_equal(first.vertices, second.vertices)
    assert np.array_equal(first.corner_vertex, second.corner_vertex)
    assert np.array_equal(first.face_label, second.face_label)
