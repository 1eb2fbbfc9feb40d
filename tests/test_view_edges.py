"""The viewer's edge overlay marks exactly the triangle edges that are edges of their polygon
(never a diagonal), for faces of every degree, checked against a per-face reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from facelsys.core import triangulate as triangulate_module
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.core.triangulate import FAN_DEGREE, _fan_safe, triangle_corners, triangulate
from facelsys.driver import generate
from facelsys.ops import apply_operator
from facelsys.testing import closed_meshes
from facelsys.viewer.payload import polygon_edge_mask


def _reference(mesh: PolyMesh, triangles: np.ndarray, tri_face: np.ndarray) -> np.ndarray:
    mask = np.zeros(len(triangles), dtype=np.uint8)
    for t, (corners, f) in enumerate(zip(triangles.tolist(), tri_face.tolist(), strict=True)):
        ring = mesh.face(f).tolist()
        edges = {(ring[i], ring[(i + 1) % len(ring)]) for i in range(len(ring))}
        for k in range(3):
            if (corners[k], corners[(k + 1) % 3]) in edges:
                mask[t] |= 1 << k
    return mask


def _check(mesh: PolyMesh) -> None:
    triangles, tri_face = triangulate(mesh)
    corners, same_faces = triangle_corners(mesh)
    np.testing.assert_array_equal(mesh.corner_vertex[corners], triangles)
    np.testing.assert_array_equal(same_faces, tri_face)
    np.testing.assert_array_equal(
        polygon_edge_mask(mesh, corners, tri_face), _reference(mesh, triangles, tri_face)
    )
    shown, shown_faces = triangle_corners(mesh, for_display=True)
    np.testing.assert_array_equal(shown_faces, tri_face)
    np.testing.assert_array_equal(
        polygon_edge_mask(mesh, shown, tri_face),
        _reference(mesh, mesh.corner_vertex[shown], tri_face),
    )
    _cuts_each_face(mesh, shown, tri_face)


def _cuts_each_face(mesh: PolyMesh, corners: np.ndarray, tri_face: np.ndarray) -> None:
    """Every triangle joins three distinct corners of its own face, and in the face's plane
    the triangles turn its way and add up to its area: a triangulation of the face."""
    first = mesh.face_offsets[tri_face][:, None]
    local = corners - first
    assert np.all((local >= 0) & (local < mesh.face_degree[tri_face][:, None]))
    assert np.all(np.sort(local, axis=1)[:, 1:] != np.sort(local, axis=1)[:, :-1])
    polygons = mesh.face_degree > 3
    for f in np.flatnonzero(polygons)[:400].tolist():  # a sample: this is a Python loop
        ring = mesh.vertices[mesh.face(f)]
        normal = mesh.face_normals[f]
        mine = corners[tri_face == f] - mesh.face_offsets[f]
        a, b, c = (ring[mine[:, k]] for k in range(3))
        signed = np.cross(b - a, c - a) @ normal / 2
        area = np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0) @ normal / 2
        assert np.all(signed >= -1e-12 * max(abs(area), 1e-300)), f
        assert np.isclose(signed.sum(), area, rtol=1e-9, atol=1e-15), f


@settings(max_examples=40, deadline=None)
@given(closed_meshes())
def test_overlay_marks_polygon_edges_only(mesh: PolyMesh) -> None:
    _check(mesh)


def test_large_and_concave_faces() -> None:
    """Faces past FAN_DEGREE corners are halved, not fanned; concave ones are ear-clipped."""
    big = FAN_DEGREE + 7
    mesh = make_seed("prism", big)
    _check(mesh)
    star = mesh.replace(
        vertices=mesh.vertices * np.where(np.arange(mesh.n_vertices) % 2, 0.6, 1.0)[:, None]
    )
    _check(star)  # every other rim vertex pulled in: concave caps, ear-clipped
    _check(apply_operator(star, "extrude", None, height=0.2, scale=0.5).mesh)


def test_star_faces_are_cut_together_for_the_page(tmp_path: Path) -> None:
    """A corner cut around high-valence vertices of an extruded torus makes concave star
    12- and 32-gons; the page's triangulation cuts them all in one call, each face still
    triangulated on its own corners; when that call goes wrong they are cut one at a time."""
    mesh = _star_mesh(tmp_path)
    concave = np.flatnonzero(~_fan_safe(mesh) & (mesh.face_degree > 3))
    assert len(concave) >= 50
    _check(mesh)
    alone, _ = triangle_corners(mesh)
    together, _ = triangle_corners(mesh, for_display=True)
    assert not np.array_equal(alone, together)  # cut together: other diagonals, same faces


def test_a_triangle_across_two_faces_falls_back_to_one_face_at_a_time(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    mesh = _star_mesh(tmp_path)
    alone, _ = triangle_corners(mesh)
    real = triangulate_module.manifold3d.triangulate
    calls: list[int] = []

    def crossing(polygons: list[np.ndarray]) -> np.ndarray:
        calls.append(len(polygons))
        out = np.asarray(real(polygons)).copy()
        if len(polygons) > 1:
            out[0, 0] = len(polygons[0])  # the first corner of the second face
        return out

    monkeypatch.setattr(triangulate_module.manifold3d, "triangulate", crossing)
    shown, _ = triangle_corners(mesh, for_display=True)
    np.testing.assert_array_equal(shown, alone)
    assert calls[0] > 1 and calls[1:] == [1] * (len(calls) - 1) and len(calls) > 50


def _star_mesh(folder: Path) -> PolyMesh:
    path = folder / "stars.flsys"
    path.write_text(
        "seed torus(10, 5)\ngenerations 3\nlabel A #d04030\nlabel B #3070c0\npaint A\n"
        "rule A -> extrude(height: 0.3 * size, scale: 0.6) { top: A, sides: B }\n"
        "rule B -> inset(scale: 0.8) { top: A }\nfinally { corner_cutting(ratio: 0.25) }\n"
    )
    return generate(path)


def test_triangles_and_quads_of_one_mesh() -> None:
    mesh = apply_operator(make_seed("cube"), "stellate", [0, 1]).mesh
    mesh = apply_operator(mesh, "extrude", [2, 3], height=0.3, scale=0.5).mesh
    _check(mesh)
