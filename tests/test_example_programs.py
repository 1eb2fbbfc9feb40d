"""Every example program runs at its default generation count, gives a valid mesh, matches the
face-count prediction (exactly when deterministic, within the bound when stochastic) and is
reproducible bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facelsys.core.validate import validate
from facelsys.driver import compile_program
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict import predict

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.flsys"))


def _run(path: Path, seed: int | None = None):
    program = compile_program(path).program
    interpreter = Interpreter(program, seed)
    start = interpreter.start(path.parent)
    counts = []
    mesh = interpreter.run(
        start, program.generations, progress=lambda g, n, m: counts.append(m.n_faces)
    )
    mesh = interpreter.finish(mesh)
    counts[-1] = mesh.n_faces  # the output is after the `finally` steps, as predicted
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


def test_results_ignore_face_order() -> None:
    """Random choices hash face lineage, not position: shuffling the seed's faces changes the
    order of the output, never its content."""
    from facelsys.core.mesh import PolyMesh
    from facelsys.ops.recipe import LINEAGE

    path = EXAMPLES[0].parent / "rubble.flsys"
    program = compile_program(path).program
    interpreter = Interpreter(program)
    start = interpreter.start(path.parent)
    order = np.random.default_rng(3).permutation(start.n_faces)
    faces = start.faces()
    shuffled = PolyMesh.from_faces(
        start.vertices,
        [faces[k] for k in order],
        start.face_label[order],
        start.labels,
        {name: values[order] for name, values in start.face_attrs.items()},
    )
    a = interpreter.run(start, program.generations)
    b = interpreter.run(shuffled, program.generations)

    def content(mesh):
        by_lineage = {}
        for f, key in enumerate(mesh.face_attrs[LINEAGE].tolist()):
            corners = mesh.vertices[mesh.face(f)]
            by_lineage[key] = (int(mesh.face_label[f]), np.round(corners, 12).tolist())
        return by_lineage

    assert content(a) == content(b)
    assert a.label_counts() == b.label_counts()


def test_family_api_matches_generate() -> None:
    import facelsys

    path = EXAMPLES[0].parent / "spiky-cube.flsys"
    meshes = facelsys.family(path, generations=2)
    assert [m.n_faces for m in meshes] == [6, 30, 96]
    last = facelsys.generate(path, generations=2)
    assert np.array_equal(last.vertices, meshes[-1].vertices)
