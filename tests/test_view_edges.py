"""The viewer's edge overlay marks exactly the triangle edges that are edges of their polygon
(never a diagonal), for faces of every degree, checked against a per-face reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.core.triangulate import FAN_DEGREE, triangle_corners, triangulate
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


def test_triangles_and_quads_of_one_mesh() -> None:
    mesh = apply_operator(make_seed("cube"), "stellate", [0, 1]).mesh
    mesh = apply_operator(mesh, "extrude", [2, 3], height=0.3, scale=0.5).mesh
    _check(mesh)
