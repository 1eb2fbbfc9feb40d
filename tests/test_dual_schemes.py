"""`dual_X` = d X d for every scheme X: closed manifolds with the counts of the explicit
composition, roles that say where each of X's vertices was made (checked against the faces
around it), and programs that use them matching their prediction."""

from __future__ import annotations

from collections import Counter, defaultdict

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.catalogue import default_catalogue
from facelsys.compiler import compile_source
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import validate
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.runtime.predict import predict
from facelsys.runtime.predict.prediction import predict_once
from facelsys.schemes import SCHEMES, Elements
from facelsys.schemes.census import SWAPPED
from facelsys.testing import operated_meshes

CATALOGUE = default_catalogue()

DUALIZABLE = [n for n, s in SCHEMES.items() if not s.dual_of and f"dual_{n}" in SCHEMES]
SELECTIVE = [n for n in DUALIZABLE if any(p.name == "degree" for p in SCHEMES[n].params)]


def vertex_layout(name: str, mesh: PolyMesh, args: dict) -> list[tuple[str, int]]:
    """Scheme `name`'s new vertices on `mesh` as its census lays them out: (kind, count)."""
    runs = SCHEMES[name].census.layout(Elements.of(mesh), args).vertices
    return [(run.kind, len(run.sizes)) for run in runs]


def test_every_scheme_but_dual_has_a_dual() -> None:
    """`dual` is left out: d d d is d; so is `displace`, which moves vertices and makes no
    face. `dual_pentagonal` is d pentagonal d, snub's dual is `dual_snub`."""
    plain = [n for n, s in SCHEMES.items() if not s.dual_of]
    assert [n for n in plain if f"dual_{n}" not in SCHEMES] == ["dual", "displace"]
    assert all(SCHEMES[f"dual_{n}"].dual_of == SCHEMES[n].canonical for n in DUALIZABLE)
    assert not any(n.startswith("dual_") for n in plain)


@settings(max_examples=25, deadline=None)
@given(operated_meshes(max_steps=1, max_faces=200), st.sampled_from([3, 4, 5]))
def test_dual_schemes_are_the_composition_with_roles_by_layout(mesh: PolyMesh, degree: int) -> None:
    before = validate(mesh).euler_characteristic
    d = SCHEMES["dual"].kernel
    dual_mesh = d(mesh).mesh
    for name in DUALIZABLE:
        for args in [{}, {"degree": degree}] if name in SELECTIVE else [{}]:
            result = SCHEMES[f"dual_{name}"].kernel(mesh, **args)
            out = result.mesh
            report = validate(out)
            for check in ("closed", "edge_manifold", "oriented", "vertex_manifold", "connected"):
                assert report.check(check).ok, (name, args, report)
            assert report.euler_characteristic == before
            composed = d(SCHEMES[name].kernel(dual_mesh, **args).mesh).mesh
            assert (out.n_vertices, out.n_edges, out.n_faces) == (
                composed.n_vertices,
                composed.n_edges,
                composed.n_faces,
            ), (name, args)
            assert sorted(out.face_degree.tolist()) == sorted(composed.face_degree.tolist())
            expected: dict[str, int] = defaultdict(int)
            for kind, count in vertex_layout(name, dual_mesh, args):
                expected[SWAPPED[kind]] += count
            roles = Counter(result.roles[r] for r in result.role.tolist())
            assert dict(roles) == {k: v for k, v in expected.items() if v}, (name, args)
            assert set(roles) <= {r.name for r in SCHEMES[f"dual_{name}"].roles}


def _element_vertices(mesh: PolyMesh, kind: str, count: int) -> list[np.ndarray] | None:
    """Per new vertex of a layout run, the old vertices of the element it was made at (a
    face's or a corner's face's vertices, an edge's ends, a vertex). Runs of one or two
    points per element keep them together in element order; None for bevel's four points per
    edge, laid out by the edges of the ambo mesh in between (one kind: nothing to tell)."""
    topo = mesh.topology
    per = {"vertex": mesh.n_vertices, "edge": mesh.n_edges, "face": mesh.n_faces}
    per["corner"] = mesh.n_corners
    if count not in (per[kind], 2 * per[kind]):
        return None
    ids = np.arange(count) // (count // per[kind])
    faces = mesh.faces()
    if kind == "vertex":
        return [np.array([k]) for k in ids]
    if kind == "edge":
        return [topo.edge_vertices[k] for k in ids]
    if kind == "face":
        return [np.asarray(faces[k]) for k in ids]
    return [np.asarray(faces[topo.corner_face[k]]) for k in ids]


@settings(max_examples=20, deadline=None)
@given(operated_meshes(max_steps=1, max_faces=150))
def test_vertex_layouts_say_where_each_vertex_was_made(mesh: PolyMesh) -> None:
    """The new faces around a vertex of kind k at element x all come from old faces touching
    x: so the layout's runs are in the kernel's order, and each run is the kind it says."""
    touching = defaultdict(set)
    for f, face in enumerate(mesh.faces()):
        for v in face:
            touching[int(v)].add(f)
    for name in DUALIZABLE:
        result = SCHEMES[name].kernel(mesh)
        out = result.mesh
        around = defaultdict(set)
        parents = result.parent[out.topology.corner_face]
        for u, p in zip(out.corner_vertex.tolist(), parents.tolist(), strict=True):
            around[u].add(p)
        start = 0
        for kind, count in vertex_layout(name, mesh, {}):
            elements = _element_vertices(mesh, kind, count)
            for j in range(count if elements is not None else 0):
                allowed = set().union(*(touching[int(v)] for v in elements[j]))
                assert around[start + j] <= allowed, (name, kind, j)
            start += count
        assert start == out.n_vertices, name


def _run(text: str) -> tuple[list[PolyMesh], object, object]:
    program = compile_source(text, catalogue=CATALOGUE).program
    seed = painted_seed(program, seed_mesh(program, None), program.random_seed)
    interpreter = Interpreter(program)
    meshes = [interpreter.start()]
    out = interpreter.run(meshes[0], program.generations, lambda g, n, m: meshes.append(m))
    meshes[-1] = interpreter.finish(out)
    return meshes, predict(program, seed), predict_once(program, seed, None, None)[0]


def _matches(prediction, meshes: list[PolyMesh]) -> bool:
    names = meshes[-1].labels.names
    last = {names[k]: float(c) for k, c in Counter(meshes[-1].face_label.tolist()).items()}
    return (
        [row.faces for row in prediction.rows] == [m.n_faces for m in meshes]
        and prediction.rows[-1].vertices == meshes[-1].n_vertices
        and {k: v for k, v in prediction.rows[-1].per_label.items() if v} == last
    )


@pytest.mark.parametrize("name", [f"dual_{n}" for n in DUALIZABLE])
def test_dual_schemes_run_in_programs_as_predicted(name: str) -> None:
    """Every role mapped to a label of its own: the census alone is exact on a painted cube,
    and after an extrusion of some faces the prediction (with real connectivity) still is."""
    roles = [r.name for r in SCHEMES[name].roles]
    labels = [f"R{k}" for k in range(len(roles))]
    mapping = ", ".join(f"{role}: {label}" for role, label in zip(roles, labels, strict=True))
    head = "seed cube\nlabel A\nlabel B\n" + "".join(f"label {x}\n" for x in labels)
    plain = head + f"generations 1\npaint A\nfinally {{ {name} {{ {mapping} }} }}\n"
    grown = head + (
        "generations 1\npaint A\npaint B where face == 0\nrule B -> extrude { top: A }\n"
        f"each {{ rules {name} {{ {mapping} }} }}\n"
    )
    for text, census_exact in ((plain, True), (grown, False)):
        meshes, prediction, census = _run(text)
        assert validate(meshes[-1]).ok, text
        assert prediction.exact and _matches(prediction, meshes), text
        if census_exact:
            assert census.exact and _matches(census, meshes), text
        made = dict(zip(roles, labels, strict=True))
        used = {meshes[-1].labels.names[k] for k in np.unique(meshes[-1].face_label)}
        dual_seed = SCHEMES["dual"].kernel(meshes[0]).mesh  # X's vertex kinds there: the roles
        plain = {SWAPPED[kind] for kind, count in vertex_layout(name[5:], dual_seed, {}) if count}
        assert used == {made[r] for r in plain}, text
