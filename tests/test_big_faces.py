"""Faces of thousands of corners cost about linear time: the repeated-vertex check sorts
their corners, the triangulation halves them instead of fanning (a fan's slivers made the
self-intersection search quadratic: `validate` of prism(5000) took 65 s, prism(10000) 248 s)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core.intersect import candidate_pairs, default_tolerance, self_intersections
from facelsys.core.mesh import PolyMesh
from facelsys.core.printability import printability
from facelsys.core.seeds import make_seed
from facelsys.core.triangulate import FAN_DEGREE, halving_pattern, triangulate
from facelsys.core.validate import validate
from facelsys.core.validate_checks import PAIRWISE_DEGREE, faces_with_repeated_vertex


@pytest.mark.parametrize("degree", [3, 4, 5, 8, 13, 64, 1001])
def test_halving_triangulates_a_convex_polygon(degree: int) -> None:
    pattern = halving_pattern(degree)
    assert pattern.shape == (degree - 2, 3)
    # On a regular polygon: every triangle counter-clockwise, the areas add up to the polygon's
    angle = 2 * np.pi * np.arange(degree) / degree
    points = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    a, b, c = (points[pattern[:, k]] for k in range(3))
    signed = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    assert np.all(signed > 0)
    assert np.isclose(signed.sum(), 0.5 * degree * np.sin(2 * np.pi / degree))
    # each corner in cyclic order within a triangle, so the winding is the face's
    assert np.all((pattern[:, 0] < pattern[:, 1]) & (pattern[:, 1] < pattern[:, 2]))


def test_many_sided_faces_are_halved_and_small_ones_fanned() -> None:
    mesh = make_seed("prism", 40)
    tris, tri_face = triangulate(mesh)
    caps = np.flatnonzero(mesh.face_degree == 40)
    for cap in caps:
        mine = tris[tri_face == cap]
        corners = mesh.face(int(cap))
        assert len(mine) == 38
        assert set(mine.ravel()) == set(corners.tolist())
        # not a fan: far fewer than all triangles share the first corner
        assert np.count_nonzero(np.any(mine == corners[0], axis=1)) < 10
    area = np.cross(*(mesh.vertices[tris[:, k]] - mesh.vertices[tris[:, 0]] for k in (1, 2)))
    along = np.einsum("ij,ij->i", 0.5 * area, mesh.face_normals[tri_face])
    assert np.all(along > 0)
    assert np.allclose(np.bincount(tri_face, weights=along), mesh.face_areas)
    small = make_seed("prism", FAN_DEGREE)  # at the threshold: still the fan
    tris, tri_face = triangulate(small)
    cap = int(np.flatnonzero(small.face_degree == FAN_DEGREE)[0])
    assert np.all(tris[tri_face == cap][:, 0] == small.face(cap)[0])


def test_the_broad_phase_of_a_big_prism_grows_about_linearly() -> None:
    """Candidate triangle pairs per face stay few as the caps grow (the fan gave ~n^2 / 4)."""
    per_face = []
    for n in (500, 2000, 8000):
        mesh = make_seed("prism", n)
        tris, _ = triangulate(mesh)
        p = mesh.vertices[tris]
        tol = default_tolerance(mesh.vertices)
        boxes = np.concatenate([p.min(axis=1) - tol, p.max(axis=1) + tol], axis=1)
        pairs = sum(len(a) for a, _ in candidate_pairs(boxes, np.ones(len(tris), bool)))
        per_face.append(pairs / mesh.n_faces)
    assert per_face[-1] < 3 * per_face[0] + 20, per_face  # log-like, not linear, growth


def test_big_prisms_validate_and_are_printable() -> None:
    assert validate(make_seed("prism", 20_000)).ok
    # (at 20,000 sides float32 rounding really does collapse the thin walls' edges)
    mesh = make_seed("prism", 3000)
    assert len(self_intersections(mesh)) == 0 and printability(mesh).flawless


def naive_repeats(mesh: PolyMesh) -> list[int]:
    return [f for f in range(mesh.n_faces) if len(set(mesh.face(f).tolist())) < mesh.face_degree[f]]


@settings(max_examples=40, deadline=None)
@given(
    degrees=st.lists(st.integers(3, 3 * PAIRWISE_DEGREE), min_size=1, max_size=6),
    data=st.data(),
)
def test_repeated_vertices_are_found_in_faces_of_any_degree(degrees, data) -> None:
    n_vertices = sum(degrees)
    corners = np.arange(n_vertices)
    offsets = np.concatenate([[0], np.cumsum(degrees)])
    for f, d in enumerate(degrees):  # some faces repeat one of their corners somewhere
        if data.draw(st.booleans()):
            i, j = data.draw(st.lists(st.integers(0, d - 1), min_size=2, max_size=2, unique=True))
            corners[offsets[f] + j] = corners[offsets[f] + i]
    mesh = PolyMesh(np.random.default_rng(0).random((n_vertices, 3)), offsets, corners)
    assert faces_with_repeated_vertex(mesh).tolist() == naive_repeats(mesh)


@pytest.mark.parametrize("degree", [PAIRWISE_DEGREE + 1, 64])
def test_uniform_big_faces_take_the_sorted_path(degree: int) -> None:
    corners = np.arange(2 * degree)
    corners[degree + 5] = corners[degree + 40 % degree]  # face 1 repeats a vertex
    offsets = np.array([0, degree, 2 * degree])
    mesh = PolyMesh(np.zeros((2 * degree, 3)), offsets, corners)
    assert faces_with_repeated_vertex(mesh).tolist() == naive_repeats(mesh) == [1]
