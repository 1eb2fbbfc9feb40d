"""The self-intersection detector: exact findings on the defect set, none on clean controls,
agreement with an independent all-pairs reference on random meshes and triangle soups."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from printability_defects import DEFECTS, clean_controls
from reference_intersections import reference_pairs

from facelsys.core import seeds
from facelsys.core.intersect import (
    default_tolerance,
    exact_self_intersections,
    self_intersections,
    triangle_intersections,
)
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.ops import apply_operator

CONTROLS = clean_controls()


def found(mesh: PolyMesh) -> set[tuple[int, int]]:
    return {(int(a), int(b)) for a, b in self_intersections(mesh).pairs}


def reference_faces(mesh: PolyMesh) -> set[tuple[int, int]]:
    triangles, tri_face = triangulate(mesh)
    pairs = reference_pairs(mesh.vertices, triangles, default_tolerance(mesh.vertices))
    return {tuple(sorted((int(tri_face[a]), int(tri_face[b])))) for a, b in pairs}


@pytest.mark.parametrize("name", sorted(DEFECTS))
def test_defects_give_exactly_the_expected_pairs(name):
    defect = DEFECTS[name]()
    assert found(defect.mesh) == defect.pairs
    assert reference_faces(defect.mesh) == defect.pairs


@pytest.mark.parametrize("name", sorted(CONTROLS))
def test_clean_controls_give_nothing(name):
    mesh = CONTROLS[name]
    assert found(mesh) == set()
    if mesh.n_faces < 2000:
        assert reference_faces(mesh) == set()


def test_findings_do_not_depend_on_scale_position_or_face_order():
    defect = DEFECTS["poke_through"]()
    mesh = defect.mesh
    moved = mesh.replace(vertices=mesh.vertices * 1e-3 + np.array([1e3, -2e3, 5e2]))
    assert found(moved) == defect.pairs
    order = np.random.default_rng(3).permutation(mesh.n_faces)
    shuffled = PolyMesh.from_faces(mesh.vertices, [mesh.face(f) for f in order])
    back = {tuple(sorted((int(order[a]), int(order[b])))) for a, b in found(shuffled)}
    assert back == defect.pairs


def test_query_keeps_the_pairs_touching_it():
    defect = DEFECTS["flat_contact"]()
    query = np.zeros(defect.mesh.n_faces, dtype=bool)
    some = max(a for a, b in defect.pairs for a in (a, b))  # one of the extrusion's faces
    query[some] = True
    expected = {p for p in defect.pairs if some in p}
    assert {tuple(map(int, p)) for p in self_intersections(defect.mesh, query).pairs} == expected


def test_many_octaves_of_face_size():
    """Towers whose caps shrink a hundredfold per tier: detail a million times smaller than the
    shape lands in finer grid levels and gives no false finding; a dent far deeper than a
    tier is wide (tiers shrinking tenfold) is found as the reference finds it."""
    for scale, poke in ((0.01, False), (0.1, True)):
        mesh, caps = seeds.cube(), None
        for _ in range(3):
            result = apply_operator(mesh, "extrude", caps, height=0.5, scale=scale)
            mesh, caps = result.mesh, np.flatnonzero(result.role_mask(0, "top"))
        assert found(mesh) == set()
        if poke:
            side = int(np.flatnonzero(result.role_mask(0, "sides"))[0])
            poked = apply_operator(mesh, "extrude", [side], height=-1.0, scale=0.9).mesh
            assert found(poked) == reference_faces(poked) != set()


@st.composite
def extruded_meshes(draw):
    """A seed extruded a few times on random faces with random (also negative) heights."""
    mesh = draw(st.sampled_from([seeds.cube(), seeds.tetrahedron(), seeds.prism(5)]))
    for _ in range(draw(st.integers(1, 3))):
        faces = draw(st.lists(st.integers(0, mesh.n_faces - 1), min_size=1, unique=True))
        op = draw(st.sampled_from(["extrude", "stellate", "octahedral"]))
        params = {"height": draw(st.floats(-1.5, 1.0).filter(lambda h: abs(h) > 0.05))}
        if op == "extrude":
            params["scale"] = draw(st.floats(0.3, 1.3))
        mesh = apply_operator(mesh, op, sorted(faces), **params).mesh
    return mesh


@settings(max_examples=40, deadline=None)
@given(extruded_meshes())
def test_agrees_with_the_reference_on_random_extrusions(mesh):
    assert found(mesh) == reference_faces(mesh)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 40), st.booleans())
def test_agrees_with_the_reference_on_triangle_soups(seed, count, share):
    """Random triangles in a box, some reusing vertices of others (shared vertices, edges)."""
    rng = np.random.default_rng(seed)
    vertices = rng.uniform(-1, 1, (3 * count, 3))
    triangles = np.arange(3 * count).reshape(-1, 3)
    if share:
        triangles = rng.integers(0, max(4, count), (count, 3))
        triangles = triangles[(triangles[:, 0] != triangles[:, 1])]
        triangles = triangles[(triangles[:, 1] != triangles[:, 2])]
        triangles = triangles[(triangles[:, 0] != triangles[:, 2])]
    tol = default_tolerance(vertices)
    mine = {tuple(map(int, p)) for p in triangle_intersections(vertices, triangles, None, tol)}
    duplicates = {
        (i, j)
        for i in range(len(triangles))
        for j in range(i + 1, len(triangles))
        if set(triangles[i]) == set(triangles[j])
    }
    assert mine - duplicates == reference_pairs(vertices, triangles, tol) - duplicates


@settings(max_examples=20, deadline=None)
@given(extruded_meshes())
def test_finds_every_exact_intersection_when_cgal_is_installed(mesh):
    """libigl's CGAL module (GPL, not a dependency) in exact arithmetic, where importable:
    every pair it finds is found. facelsys may find more — contact within its tolerance that
    exact arithmetic separates by rounding (symmetric extrusions touching along an edge)."""
    pytest.importorskip("igl.copyleft.cgal")
    exact = {(int(a), int(b)) for a, b in exact_self_intersections(mesh).pairs}
    assert exact <= found(mesh)
