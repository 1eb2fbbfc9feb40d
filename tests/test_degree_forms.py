"""Degree-selective Conway forms: k4 = kis(degree: 4), t3 = truncate(degree: 3), l4 =
loft(degree: 4), and their duals (d k_d d = t_d, d t_d d = k_d)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import validate
from facelsys.schemes import SCHEMES
from facelsys.testing import operated_meshes


def _by_vertex(mesh: PolyMesh, d: int) -> tuple[int, int, int]:
    """(V, E, F) after cutting the d-valent vertices: each becomes d points and a d-gon."""
    cut = int(np.sum(mesh.topology.vertex_valence == d))
    return mesh.n_vertices + (d - 1) * cut, mesh.n_edges + d * cut, mesh.n_faces + cut


def _kis(mesh: PolyMesh, d: int) -> tuple[int, int, int]:
    chosen = int(np.sum(mesh.face_degree == d))
    return mesh.n_vertices + chosen, mesh.n_edges + d * chosen, mesh.n_faces + (d - 1) * chosen


def _loft(mesh: PolyMesh, d: int) -> tuple[int, int, int]:
    chosen = int(np.sum(mesh.face_degree == d))
    return mesh.n_vertices + d * chosen, mesh.n_edges + 2 * d * chosen, mesh.n_faces + d * chosen


FORMS = {
    "kis": _kis,
    "truncate": _by_vertex,
    "loft": _loft,
    "dual_kis": _by_vertex,
    "dual_truncate": _kis,
}


def test_the_forms_are_registered_with_a_degree() -> None:
    for name in FORMS:
        degree = next(p for p in SCHEMES[name].params if p.name == "degree")
        assert degree.default == 0 and degree.integer


@settings(max_examples=25, deadline=None)
@given(operated_meshes(max_steps=2, max_faces=400), st.sampled_from([3, 4, 5, 6]))
def test_degree_forms_keep_a_closed_manifold_with_the_formula_counts(
    mesh: PolyMesh, degree: int
) -> None:
    before = validate(mesh).euler_characteristic
    for name, formula in FORMS.items():
        out = SCHEMES[name].kernel(mesh, degree=degree).mesh
        report = validate(out)
        for check in ("closed", "edge_manifold", "oriented", "vertex_manifold", "connected"):
            assert report.check(check).ok, f"{name}: {report}"
        assert report.euler_characteristic == before
        assert (out.n_vertices, out.n_edges, out.n_faces) == formula(mesh, degree), name


def _same(a: PolyMesh, b: PolyMesh) -> bool:
    return (
        np.array_equal(a.vertices, b.vertices)
        and np.array_equal(a.face_offsets, b.face_offsets)
        and np.array_equal(a.corner_vertex, b.corner_vertex)
    )


@pytest.mark.parametrize("seed", ["cube", "dodecahedron", "torus"])
def test_selecting_every_degree_is_the_plain_form(seed: str) -> None:
    mesh = getattr(seeds, seed)()
    three_valent = SCHEMES["truncate"].kernel(mesh).mesh  # every vertex 3-valent
    assert _same(
        SCHEMES["truncate"].kernel(three_valent, degree=3).mesh,
        SCHEMES["truncate"].kernel(three_valent).mesh,
    )
    triangles = SCHEMES["kis"].kernel(mesh).mesh  # every face a triangle
    for name in ("kis", "loft"):
        assert _same(
            SCHEMES[name].kernel(triangles, degree=3).mesh, SCHEMES[name].kernel(triangles).mesh
        )


@pytest.mark.parametrize("name", ["kis", "truncate", "loft"])
def test_selecting_no_element_keeps_the_mesh(name: str) -> None:
    mesh = seeds.cube()  # quads, 3-valent vertices: nothing of degree 7
    result = SCHEMES[name].kernel(mesh, degree=7)
    assert _same(result.mesh, mesh)
    assert set(result.roles[r] for r in result.role.tolist()) == {"face"}


@settings(max_examples=15, deadline=None)
@given(operated_meshes(max_steps=2, max_faces=300), st.sampled_from([3, 4, 5]))
def test_duals_of_the_selective_forms_are_their_twins(mesh: PolyMesh, degree: int) -> None:
    """d k_d d = t_d and d t_d d = k_d: same counts, face degrees and vertex valences."""

    def shape(out: PolyMesh):
        return Counter(out.face_degree.tolist()), Counter(out.topology.vertex_valence.tolist())

    for dual, twin in (("dual_kis", "truncate"), ("dual_truncate", "kis")):
        a = SCHEMES[dual].kernel(mesh, degree=degree).mesh
        b = SCHEMES[twin].kernel(mesh, degree=degree).mesh
        assert shape(a) == shape(b), dual


def test_truncate_at_one_valence_labels_its_faces() -> None:
    mesh = seeds.pyramid(4)  # apex 4-valent, base corners 3-valent
    result = SCHEMES["truncate"].kernel(mesh, degree=3)
    out = result.mesh
    vertex = result.role_mask("vertex")
    assert vertex.sum() == 4 and np.all(out.face_degree[vertex] == 3)
    face = result.role_mask("face")
    assert np.array_equal(result.parent[face], np.arange(mesh.n_faces))
    # Each side triangle loses its two base corners to two cuts each: a pentagon; the base
    # square becomes an octagon.
    assert sorted(out.face_degree[face].tolist()) == [5, 5, 5, 5, 8]
