"""Painting the seed, evaluating expressions over faces, and predicting face counts."""

from __future__ import annotations

import numpy as np
import pytest

from facelsys.catalogue import default_catalogue
from facelsys.compiler import compile_source
from facelsys.ops import apply_operator
from facelsys.ops.recipe import lineage_of
from facelsys.runtime.evaluate import FaceContext, evaluate
from facelsys.runtime.paint import LABEL_ARGS, painted_seed, seed_mesh
from facelsys.runtime.predict import predict

CATALOGUE = default_catalogue()

HEADER = """
seed cube
generations 3
label Body #c8c8c8
label Top(k) #e03c28
label Side
"""


def _painted(text: str):
    program = compile_source(text, catalogue=CATALOGUE).program
    return program, painted_seed(program, seed_mesh(program))


def test_paint_lines_override_in_order() -> None:
    _, mesh = _painted(
        HEADER + "paint Body\npaint Top(7) where normal.z > 0.5\npaint Side where center.x > 0.4\n"
    )
    names = [mesh.labels.names[k] for k in mesh.face_label]
    assert names == ["Body", "Side", "Body", "Body", "Body", "Top"]
    args = mesh.face_attrs[LABEL_ARGS]
    assert args.shape == (6, 1)
    assert args[5, 0] == 7.0 and args[0, 0] == 0.0


def test_evaluate_queries_and_functions() -> None:
    program = compile_source(
        HEADER + "paint Body\nrule Body when max(abs(normal.x), 0.5) > 0.9 and degree == 4 "
        "and not (area < 0.5) and sqrt(size) == 1 -> keep\n",
        catalogue=CATALOGUE,
    ).program
    mesh = painted_seed(program, seed_mesh(program))
    ctx = FaceContext(mesh, np.arange(6), lineage_of(mesh))
    guard = program.rules[0].guard
    assert evaluate(guard, ctx).tolist() == [1, 1, 0, 0, 0, 0]


def test_rand_is_per_face_and_reproducible() -> None:
    program = compile_source(
        HEADER + "paint Body\nrule Body when rand() < 0.5 -> keep\n", catalogue=CATALOGUE
    ).program
    mesh = painted_seed(program, seed_mesh(program))
    ctx = FaceContext(mesh, np.arange(6), lineage_of(mesh), seed=3)
    first = evaluate(program.rules[0].guard.left, ctx)
    assert len(set(first.tolist())) == 6
    assert np.array_equal(first, evaluate(program.rules[0].guard.left, ctx))
    other = FaceContext(mesh, np.arange(6), lineage_of(mesh), seed=4)
    assert not np.array_equal(first, evaluate(program.rules[0].guard.left, other))


def test_neighbour_context() -> None:
    program, mesh = _painted(
        HEADER + "paint Body\npaint Side where normal.z > 0.5\n"
        "rule Body when any neighbour is Side and count(neighbours, Side) == 1 -> keep\n"
    )
    ctx = FaceContext(mesh, np.arange(6), lineage_of(mesh), face_labels=mesh.face_label)
    # Every side face touches the top once; the bottom and the top itself do not.
    assert evaluate(program.rules[0].guard, ctx).tolist() == [1, 1, 1, 1, 0, 0]


def _actual_faces(mesh, operator, generations, **params) -> list[int]:
    counts = [mesh.n_faces]
    for _ in range(generations):
        mesh = apply_operator(mesh, operator, None, **params).mesh
        counts.append(mesh.n_faces)
    return counts


def test_prediction_is_exact_for_deterministic_programs() -> None:
    program, mesh = _painted(HEADER + "paint Body\nrule Body -> extrude(height: 0.1 * size)\n")
    prediction = predict(program, mesh)
    assert prediction.exact
    assert [row.faces for row in prediction.rows] == _actual_faces(mesh, "extrude", 3)
    assert [row.faces for row in prediction.rows] == [6, 30, 150, 750]
    last = prediction.rows[-1]
    assert last.vertices - last.edges + last.faces == 2


def test_prediction_follows_labels_guards_and_modulus() -> None:
    program, mesh = _painted(
        HEADER + "paint Body\n"
        "rule Body -> extrude { top: Top(0), sides: [Side, Body] }\n"
        "rule Top(k) when k < 1 -> stellate { sides: Top(k + 1) }\n"
    )
    rows = predict(program, mesh).rows
    # gen 1: 6 tops + 12 Side + 12 Body; gen 2: 6 tops -> 24 Top(1), 12 Body -> 60, 12 Side kept.
    assert rows[1].per_label == {"Top": 6, "Side": 12, "Body": 12}
    assert rows[2].per_label == {"Top": 24 + 12, "Side": 12 + 24, "Body": 24}
    # gen 3: 24 Top(1) kept (guard false), 12 Top(0) -> 48 Top(1), 36 Side kept,
    # 24 Body -> 24 Top(0) + 48 Side + 48 Body.
    assert rows[3].per_label == {"Top": 24 + 48 + 24, "Side": 36 + 48, "Body": 48}
    assert rows[3].faces == 228


def test_prediction_of_stochastic_rules_gives_expectation_and_bound() -> None:
    program, mesh = _painted(HEADER + "paint Body\nrule Body -> 50%: extrude | 50%: keep\n")
    prediction = predict(program, mesh, generations=1)
    assert not prediction.exact
    assert prediction.rows[1].faces == pytest.approx(6 * (0.5 * 5 + 0.5))
    assert prediction.rows[1].faces_max == 6 * 5  # every face extruded: the most there can be


def test_geometry_guards_make_the_prediction_inexact() -> None:
    program, mesh = _painted(HEADER + "paint Body\nrule Body when size > 0.1 -> extrude\n")
    prediction = predict(program, mesh, generations=1)
    assert not prediction.exact
    assert "reads geometry" in prediction.notes[0]


@pytest.mark.parametrize(
    "steps",
    [
        "each { rules kis(degree: 4) { child: Side } }",
        "each { loop_style { face: Top(1), corner: Side } rules }",
        "at 2 { checkerboard(thickness: 0.25) { face: Side } } finally { catmull_clark }",
        "finally { pentagon_preserving smooth(strength: 0.3) }",
    ],
)
def test_prediction_of_schemes_matches_the_run(steps: str) -> None:
    from facelsys.runtime.interpreter import Interpreter

    text = (
        "seed prism(6)\ngenerations 2\nlabel Body\nlabel Top(k)\nlabel Side\npaint Body\n"
        "rule Top(k) -> extrude(height: 0.2 * size) { top: Body }\n" + steps + "\n"
    )
    program, mesh = _painted(text)
    prediction = predict(program, mesh)
    assert prediction.exact, prediction.notes
    interpreter = Interpreter(program)
    counts = [mesh.n_faces]
    out = interpreter.run(mesh, 2, progress=lambda g, n, m: counts.append(m.n_faces))
    out = interpreter.finish(out)
    counts[-1] = out.n_faces
    assert [row.faces for row in prediction.rows] == counts
    assert prediction.rows[-1].vertices == out.n_vertices
