"""Defective meshes for validator tests, each built from a valid one by one precise change."""

from __future__ import annotations

import numpy as np

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh


def _cube_faces() -> tuple[np.ndarray, list[list[int]]]:
    cube = seeds.cube()
    return cube.vertices.copy(), cube.faces()


def open_cube() -> PolyMesh:
    """A cube with its top face removed."""
    v, faces = _cube_faces()
    return PolyMesh.from_faces(v, faces[:-1])


def flipped_face_cube(face: int = 2) -> PolyMesh:
    """A cube with one face's orientation reversed."""
    v, faces = _cube_faces()
    faces[face] = faces[face][::-1]
    return PolyMesh.from_faces(v, faces)


def inside_out_cube() -> PolyMesh:
    """A cube with every face reversed: consistent, but pointing inward."""
    v, faces = _cube_faces()
    return PolyMesh.from_faces(v, [f[::-1] for f in faces])


def _two_cubes(offset: tuple[float, float, float]) -> PolyMesh:
    """Two unit cubes, the second moved by `offset`, with coincident vertices merged."""
    v, faces = _cube_faces()
    v2 = v + np.array(offset)
    all_v = np.concatenate([v, v2])
    key = np.round(all_v, 9)
    unique, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    merged = [[int(inverse[i]) for i in f] for f in faces]
    merged += [[int(inverse[i + 8]) for i in f] for f in faces]
    return PolyMesh.from_faces(unique, merged)


def cubes_sharing_edge() -> PolyMesh:
    return _two_cubes((1.0, 1.0, 0.0))


def cubes_sharing_vertex() -> PolyMesh:
    return _two_cubes((1.0, 1.0, 1.0))


def separate_cubes() -> PolyMesh:
    return _two_cubes((3.0, 0.0, 0.0))


def nan_vertex_cube() -> PolyMesh:
    v, faces = _cube_faces()
    v[3, 1] = np.nan
    return PolyMesh.from_faces(v, faces)


def sliver_cube() -> PolyMesh:
    """A cube with a zero-area triangle (a, m, b) on edge a-b, m its midpoint: topologically
    perfect, geometrically degenerate."""
    v, faces = _cube_faces()
    # Edge 0 -> 1 belongs to face 0 (-x: 0,1,3,2); face 2 (-y: 0,4,5,1) runs 1 -> 0.
    m = len(v)
    v = np.concatenate([v, [(v[0] + v[1]) / 2]])
    faces[2] = [0, 4, 5, 1, m]  # ... 5 -> 1 -> m -> 0
    faces.append([0, m, 1])  # edges 0->m, m->1, 1->0
    return PolyMesh.from_faces(v, faces)


def duplicated_face_cube() -> PolyMesh:
    v, faces = _cube_faces()
    return PolyMesh.from_faces(v, [*faces, list(faces[1])])


def short_edge_cube(length: float = 1e-12) -> PolyMesh:
    """A cube whose vertex 7 is split in two, `length` apart, with a sliver quad between."""
    v, faces = _cube_faces()
    # Replace the +x face (4,6,7,5) corner 7 by a tiny edge 7 -> n inserted in the face,
    # and glue with a triangle on the +z face side.
    n = len(v)
    v = np.concatenate([v, [v[7] + np.array([0.0, 0.0, -length])]])
    faces[1] = [4, 6, 7, n, 5]
    faces[5] = [1, 5, n, 7, 3]
    return PolyMesh.from_faces(v, faces)


def repeated_vertex_mesh() -> PolyMesh:
    """A face that visits vertex 0 twice (a degree-6 face with a pinch)."""
    v, faces = _cube_faces()
    faces[0] = [0, 1, 3, 2, 0, 1]
    return PolyMesh.from_faces(v, faces)


def loop_edges_cube() -> PolyMesh:
    """Two faces with a corner repeated in place: each makes an edge from a vertex to itself,
    its own reverse, so the two loops pair up no edge however they are counted."""
    v, faces = _cube_faces()
    faces[0] = [faces[0][0], *faces[0]]
    faces[1] = [faces[1][0], *faces[1]]
    return PolyMesh.from_faces(v, faces)


def unused_vertex_cube() -> PolyMesh:
    v, faces = _cube_faces()
    return PolyMesh.from_faces(np.concatenate([v, [(9.0, 9.0, 9.0)]]), faces)


def digon_mesh() -> PolyMesh:
    """Two triangles and a two-cornered face."""
    v = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], float)
    return PolyMesh.from_faces(v, [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3], [0, 1]])
