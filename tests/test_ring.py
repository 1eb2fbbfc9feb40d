"""The `ring` role: one modulus over all of an operator's new faces but the cap, in their order
around it (the paper's section 3.3 on Platonic extrusions: sides and corners interleaved),
for every operator that makes faces around its cap; the prediction counts it exactly."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from facelsys.catalogue import default_catalogue, ring_text
from facelsys.compiler import CompileError, compile_source
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.io import load_mesh, save_mesh
from facelsys.launch import run_command
from facelsys.ops import OPERATORS, apply_operator
from facelsys.ops.recipe import lineage_of
from facelsys.ops.ring import RING, in_ring, ring_order
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.labelling import RoleLabels, label_roles, role_faces
from facelsys.runtime.paint import LABEL_ARGS, painted_seed, seed_mesh
from facelsys.runtime.predict import predict
from facelsys.runtime.predict.counting import Predictor
from facelsys.runtime.predict.counts import initial_counts

CATALOGUE = default_catalogue()
RINGED = sorted(name for name, spec in OPERATORS.items() if RING in {r.name for r in spec.roles})
# Operators whose ring is one row around the cap: each of its faces shares an edge with the
# next, all the way round.
ONE_ROW = ("octahedral", "dodecahedral", "double_stellate", "stellate", "extrude", "inset")


def test_every_operator_with_faces_around_its_cap_has_a_ring() -> None:
    assert set(RINGED) == {n for n, s in OPERATORS.items() if in_ring(s.recipe_for())}
    assert {"octahedral", "dodecahedral", "icosahedral", "cuboctahedral"} <= set(RINGED)
    assert {"rhombicuboctahedral", "double_stellate", "dome"} <= set(RINGED)
    assert "keep" not in RINGED and "relabel" not in RINGED
    assert ring_text(OPERATORS["octahedral"]) == (
        "at corner i: corners.i, sides.i (ring index 2i to 2i+1)"
    )


def _ring_faces(operator: str, args: str = "") -> tuple[PolyMesh, np.ndarray, int]:
    """The operator applied to a regular heptagon (a prism's cap) with `ring: S(i)`: the
    mesh, the ring faces (label S) and the heptagon's id."""
    program = compile_source(
        "seed prism(7)\nlabel A\nlabel B\nlabel S(k)\npaint B\npaint A where face == 0\n"
        f"rule A -> {operator}{args} {{ ring: S(i) }}\n",
        catalogue=CATALOGUE,
    ).program
    interpreter = Interpreter(program)
    mesh = interpreter.run(interpreter.start(), 1)
    return mesh, np.flatnonzero(mesh.face_label == 2), 0


def _places(mesh: PolyMesh, faces: np.ndarray, seed: PolyMesh, parent: int) -> np.ndarray:
    """Where each face's centroid stands around the parent, in corners (corner k at k)."""
    corners = seed.corner_vertex[seed.face_offsets[parent] : seed.face_offsets[parent + 1]]
    points = seed.vertices[corners]
    centre, normal = points.mean(axis=0), seed.face_normals[parent]
    x = points[0] - centre
    x /= np.linalg.norm(x)
    y = np.cross(normal, x)
    offset = mesh.face_centroids[faces] - centre
    angle = np.arctan2(offset @ y, offset @ x) % (2 * np.pi)
    return angle / (2 * np.pi / len(corners))


@pytest.mark.parametrize(
    ("operator", "args"),
    [(name, "") for name in RINGED] + [("octahedral", "(repeat: 2)"), ("extrude", "(segments: 3)")],
)
def test_the_ring_runs_once_around_the_cap_in_order(operator: str, args: str) -> None:
    mesh, faces, parent = _ring_faces(operator, args)
    seed = make_seed("prism", 7)
    index = mesh.face_attrs[LABEL_ARGS][faces, 0].astype(np.int64)
    recipe = OPERATORS[operator].recipe_for(
        {k: float(v) for k, v in (a.split(":") for a in args.strip("()").split(",") if a)}
    )
    m = ring_order(recipe).per_corner
    assert sorted(index.tolist()) == list(range(7 * m))  # each place once
    order = faces[np.argsort(index)]
    corner = np.sort(index) // m
    # Unwrapped near its corner, each face stands no earlier than the one before it.
    place = _places(mesh, order, seed, parent)
    place = corner + (place - corner + 3.5) % 7 - 3.5
    assert np.all(np.diff(place) > -1e-9), (operator, np.round(place[: 2 * m], 3))
    assert place[-1] - place[0] <= 7 + 1e-9  # once round (a repeat's last ends where it began)


@pytest.mark.parametrize("operator", ONE_ROW)
def test_neighbours_in_a_one_row_ring_share_an_edge(operator: str) -> None:
    mesh, faces, _ = _ring_faces(operator)
    order = faces[np.argsort(mesh.face_attrs[LABEL_ARGS][faces, 0])]
    topo = mesh.topology
    for a, b in zip(order, np.roll(order, -1), strict=True):
        corners = np.arange(mesh.face_offsets[a], mesh.face_offsets[a + 1])
        assert b in topo.face_neighbours[corners], (operator, a, b)


def test_one_modulus_interleaves_corners_and_sides() -> None:
    program = compile_source(
        "seed cube\nlabel A\nlabel B\nlabel C\nlabel D\nlabel E\n"
        "rule A -> octahedral { ring: [B, C, D], top: A }\n",
        catalogue=CATALOGUE,
    ).program
    interpreter = Interpreter(program)
    mesh = interpreter.run(interpreter.start(), 1)
    # corner i has ring index 2i, side i 2i + 1: on a quad, 0 1 2 3 4 5 6 7 -> B C D B C D B C
    counts = Counter(mesh.labels.names[k] for k in mesh.face_label.tolist())
    assert counts == {"A": 6, "B": 6 * 3, "C": 6 * 3, "D": 6 * 2}
    # The same faces as writing the roles out by hand with i: corners 2i, sides 2i + 1.
    by_hand = compile_source(
        "seed cube\nlabel A\nlabel B\nlabel C\nlabel D\nlabel E\nlabel S(k)\n"
        "rule A -> octahedral { corners: S(mod(2 * i, 3)), sides: S(mod(2 * i + 1, 3)), "
        "top: A }\n",
        catalogue=CATALOGUE,
    ).program
    interpreter = Interpreter(by_hand)
    other = interpreter.run(interpreter.start(), 1)
    picked = np.array([1, 2, 3])[other.face_attrs[LABEL_ARGS][:, 0].astype(np.int64)]  # B C D
    expected = np.where(other.face_label == 5, picked, other.face_label)  # S(0) S(1) S(2)
    assert np.array_equal(mesh.face_label, expected)


def test_a_role_named_beside_the_ring_takes_its_own_output(tmp_path: Path) -> None:
    text = (
        "seed cube\nlabel A\nlabel B\nlabel C\nlabel D\nlabel S(k)\n"
        "rule A -> octahedral { ring: S(i), sides: D, top: A }\n"
    )
    program = compile_source(text, catalogue=CATALOGUE).program
    interpreter = Interpreter(program)
    mesh = interpreter.run(interpreter.start(), 1)
    names = mesh.labels.names
    assert Counter(names[k] for k in mesh.face_label.tolist()) == {"A": 6, "D": 24, "S": 24}
    # the corners keep their ring places: 0, 2, 4, 6 on every quad
    values = mesh.face_attrs[LABEL_ARGS][mesh.face_label == names.index("S"), 0]
    assert Counter(values.tolist()) == {0.0: 6, 2.0: 6, 4.0: 6, 6.0: 6}


def test_a_nested_operator_on_the_ring_runs_on_every_face_around() -> None:
    program = compile_source(
        "seed cube\nlabel A\nlabel B\n"
        "rule A -> octahedral(height: 0.3 * size) { ring: stellate(height: 0.1 * size) "
        "{ sides: B }, top: A }\n",
        catalogue=CATALOGUE,
    ).program
    interpreter = Interpreter(program)
    mesh = interpreter.run(interpreter.start(), 1)
    assert mesh.label_counts() == {"A": 6, "B": 6 * 8 * 3}
    prediction = predict(program, painted_seed(program, seed_mesh(program)))
    assert prediction.exact and prediction.rows[-1].faces == mesh.n_faces


def _top(operator: str) -> str:
    """`, top: A` for an operator with a cap."""
    return ", top: A" if "top" in {r.name for r in OPERATORS[operator].roles} else ""


def _groups(mesh: PolyMesh) -> dict:
    args = mesh.face_attrs[LABEL_ARGS]
    keys = zip(
        mesh.face_label.tolist(), map(tuple, args.tolist()), mesh.face_degree.tolist(), strict=True
    )
    return {(label, tuple(a), d): float(c) for (label, a, d), c in Counter(keys).items()}


@pytest.mark.parametrize("operator", RINGED)
@pytest.mark.parametrize(
    "ring",
    ["S(i)", "[B, C, S(mod(i, 4) + n)] start 1", "[B, S(floor(i / 2))]"],
)
def test_the_prediction_counts_the_ring_exactly(operator: str, ring: str) -> None:
    program = compile_source(
        "seed prism(5)\ngenerations 2\nlabel A\nlabel B\nlabel C\nlabel S(k)\n"
        f"rule A -> {operator} {{ ring: {ring}{_top(operator)} }}\n"
        "rule S(k) when k == 1 -> stellate { sides: B }\n",
        catalogue=CATALOGUE,
    ).program
    seed = painted_seed(program, seed_mesh(program))
    interpreter = Interpreter(program)
    first = interpreter.run(interpreter.start(), 1)
    counted = Predictor(program).rules_pass(initial_counts(seed), 1, False)
    assert {g: c for g, c in counted.groups.items() if c} == _groups(first)
    second = interpreter.run(first, 2, first=2)
    prediction = predict(program, seed)
    assert prediction.exact, prediction.notes
    assert prediction.rows[-1].faces == second.n_faces
    assert prediction.rows[-1].vertices == second.n_vertices
    names = second.labels.names
    real = Counter(names[k] for k in second.face_label.tolist())
    assert {k: v for k, v in prediction.rows[-1].per_label.items() if v} == real


@pytest.mark.parametrize("operator", ["octahedral", "icosahedral", "double_stellate"])
def test_a_random_start_is_one_start_around_each_cap(operator: str) -> None:
    cube = make_seed("cube")
    mesh = cube.replace(labels=LabelTable.from_names(["A", "B", "C", "D"]))
    result = apply_operator(mesh, operator)
    labels = label_roles(result, [{RING: RoleLabels((1, 2, 3), None)}], lineage_of(mesh), seed=3)
    faces, position, index = role_faces(result, 0, RING)
    starts = set()
    for parent in range(cube.n_faces):
        mine = position == parent
        # the ring of one parent reads B C D B C D ... from one start s
        places = zip(faces[mine], index[mine], strict=True)
        shifts = {(int(labels[f]) - 1 - int(j)) % 3 for f, j in places}
        assert len(shifts) == 1, (operator, parent)
        starts |= shifts
    assert len(starts) > 1  # drawn per parent, not one start for all


@pytest.mark.parametrize("operator", ["octahedral", "icosahedral", "double_stellate"])
def test_the_prediction_bounds_a_random_start_ring(operator: str) -> None:
    program = compile_source(
        "seed cube\nrandom 3\nlabel A\nlabel B\nlabel C\nlabel D\n"
        f"rule A -> {operator} {{ ring: [B, C, D] start random{_top(operator)} }}\n",
        catalogue=CATALOGUE,
    ).program
    m = ring_order(OPERATORS[operator].recipe_for()).per_corner
    last = predict(program, painted_seed(program, seed_mesh(program))).rows[-1]
    for draw in range(8):
        interpreter = Interpreter(program, seed=draw)
        mesh = interpreter.run(interpreter.start(), 1)
        assert last.faces == pytest.approx(mesh.n_faces)  # the total does not depend on them
        assert mesh.n_faces <= last.faces_max
    for label in ("B", "C", "D"):
        assert last.per_label[label] == pytest.approx(6 * 4 * m / 3)  # expected: a third


def test_apply_labels_the_ring_too(tmp_path: Path) -> None:
    cube, out = tmp_path / "cube.ply", tmp_path / "out.ply"
    save_mesh(make_seed("cube"), cube)
    argv = ["apply", "octahedral", str(cube), "-o", str(out), "-r", "ring=B,C", "-q"]
    assert run_command([*argv, "-r", "top=T"]) == 0
    assert load_mesh(out).label_counts() == {"T": 6, "B": 24, "C": 24}
    assert run_command(["apply", "keep", str(cube), "-o", str(out), "-r", "ring=B", "-q"]) == 2


def test_the_ring_is_refused_where_an_operator_has_none_and_names_no_path() -> None:
    with pytest.raises(CompileError) as caught:
        compile_source("seed cube\nlabel A\nrule A -> keep { ring: A }\n", catalogue=CATALOGUE)
    assert "keep has no role 'ring'" in caught.value.errors[0].message
    # faces a ring labels are named by their own roles: a path never says ring
    with pytest.raises(CompileError) as caught:
        compile_source(
            "seed cube\nlabel A\nlabel B\nrule A -> octahedral { ring: [A, B] }\n"
            "paint B at 1 on 0/ring.1\n",
            catalogue=CATALOGUE,
        )
    assert "makes faces of role 'ring'" in caught.value.errors[0].message
