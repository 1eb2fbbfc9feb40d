"""Per-face geometry over CSR polygon arrays: Newell normals, centroids, areas, sizes, volume.

All functions take plain arrays and return plain arrays (shapes in the docstrings), so each can
be tested and timed alone. Per-corner quantities are kept one coordinate per contiguous row,
shape (3, C): gathers and arithmetic on contiguous rows run several times faster than on (C, 3)
rows. Sums reduce per face with `np.add.reduceat`. Newell vectors use corner positions relative
to the face centroid, so small faces far from the origin keep their precision (fractal detail
is exactly that).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from facelsys.runtime.topology import next_in_faces, uniform_degree

# Corners per block in `measure_faces`: per-block temporaries stay in cache-sized arrays.
MEASURE_BLOCK_CORNERS = 1 << 18


def face_sums(values: np.ndarray, face_offsets: np.ndarray, degree: int | None = -1) -> np.ndarray:
    """(F,) per-face sums of per-corner `values` (C,). `degree` is the faces' common degree
    or None when they differ; -1 finds out."""
    if len(face_offsets) <= 1:
        return np.zeros(0, dtype=values.dtype)
    if degree == -1:
        degree = uniform_degree(face_offsets)
    if degree is not None and degree <= 8:
        # Strided adds beat both reduceat and reshape-sum for small uniform degrees.
        total = values[0::degree].copy()
        for k in range(1, degree):
            total += values[k::degree]
        return total
    return np.add.reduceat(values, face_offsets[:-1])


def corner_positions(vertices: np.ndarray, corner_vertex: np.ndarray) -> np.ndarray:
    """(3, C) position of each corner, one coordinate per row."""
    out = np.empty((3, len(corner_vertex)))
    for k in range(3):
        np.take(vertices[:, k], corner_vertex, out=out[k], mode="clip")
    return out


def edge_vectors(corner_xyz: np.ndarray, next_corner: np.ndarray) -> np.ndarray:
    """(3, C) vector along each corner's outgoing edge."""
    out = np.empty_like(corner_xyz)
    for k in range(3):
        np.take(corner_xyz[k], next_corner, out=out[k], mode="clip")
        out[k] -= corner_xyz[k]
    return out


def face_centroids(
    corner_xyz: np.ndarray, face_offsets: np.ndarray, degree: int | None
) -> np.ndarray:
    """(F, 3) mean of each face's corner positions (`degree` as in `face_sums`)."""
    count = np.diff(face_offsets)
    out = np.empty((len(count), 3))
    for k in range(3):
        out[:, k] = face_sums(corner_xyz[k], face_offsets, degree) / count
    return out


def newell_vectors(
    corner_xyz: np.ndarray,
    edge_xyz: np.ndarray,
    corner_face: np.ndarray,
    face_offsets: np.ndarray,
    centroids: np.ndarray,
    degree: int | None,
) -> np.ndarray:
    """(F, 3) Newell vector of each face: twice its vector area, exact for planar faces and the
    area of the centroid fan for non-planar ones.

    With r_i the corner relative to the centroid and d_i its edge, r_i x r_{i+1} = r_i x d_i.
    A triangle's Newell vector is d_0 x d_1 and a quad's the cross product of its diagonals
    (d_0 + d_1) x (d_1 + d_2): all-triangle and all-quad meshes (`degree` 3 or 4; as in
    `face_sums`) take those shortcuts.
    """
    if degree in (3, 4):
        e = edge_xyz.reshape(3, -1, degree)
        a, b = (
            (e[:, :, 0], e[:, :, 1])
            if degree == 3
            else (e[:, :, 0] + e[:, :, 1], e[:, :, 1] + e[:, :, 2])
        )
        out = np.empty((e.shape[1], 3))
        for k in range(3):
            i, j = (k + 1) % 3, (k + 2) % 3
            np.subtract(a[i] * b[j], a[j] * b[i], out=out[:, k])
        return out
    rel = np.empty_like(corner_xyz)
    for k in range(3):
        if degree is not None:
            shape = (len(centroids), degree)
            np.subtract(
                corner_xyz[k].reshape(shape), centroids[:, k, None], out=rel[k].reshape(shape)
            )
        else:
            np.take(centroids[:, k], corner_face, out=rel[k], mode="clip")
            np.subtract(corner_xyz[k], rel[k], out=rel[k])
    out = np.empty((len(face_offsets) - 1, 3))
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        out[:, k] = face_sums(rel[a] * edge_xyz[b] - rel[b] * edge_xyz[a], face_offsets, degree)
    return out


def row_norms(vectors: np.ndarray) -> np.ndarray:
    """(N,) Euclidean length of each row of an (N, 3) array."""
    x, y, z = vectors[:, 0], vectors[:, 1], vectors[:, 2]
    return np.sqrt(x * x + y * y + z * z)


def unit_normals(newell: np.ndarray) -> np.ndarray:
    """(F, 3) unit normals from Newell vectors; zero where the face has no area."""
    length = row_norms(newell)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = newell / length[:, None]
    unit[length == 0] = 0.0
    return unit


def edge_lengths(edge_xyz: np.ndarray) -> np.ndarray:
    """(C,) length of each corner's outgoing edge from (3, C) edge vectors."""
    x, y, z = edge_xyz
    return np.sqrt(x * x + y * y + z * z)


def signed_volume(centroids: np.ndarray, newell: np.ndarray, origin: np.ndarray) -> float:
    """Volume enclosed by the faces' centroid fans; positive when normals point outward."""
    return float(np.einsum("ij,ij->", centroids - origin, newell) / 6.0)


@dataclass(frozen=True)
class FaceMeasures:
    """Per-face geometry computed without keeping per-corner arrays."""

    centroids: np.ndarray  # (F, 3) mean of the corner positions
    newell: np.ndarray  # (F, 3) Newell vectors (twice the vector area)
    perimeters: np.ndarray  # (F,) sum of edge lengths
    shortest_edges: np.ndarray  # (F,) length of each face's shortest edge


def measure_faces(
    vertices: np.ndarray,
    face_offsets: np.ndarray,
    corner_vertex: np.ndarray,
    block_corners: int = MEASURE_BLOCK_CORNERS,
) -> FaceMeasures:
    """Centroids, Newell vectors and edge lengths of every face, block by block of faces.

    The whole-mesh per-corner arrays (positions and edge vectors: 48 bytes a corner each)
    would be allocated, touched once and dropped; in blocks they stay small and are reused,
    which on millions of faces saves more time than the arithmetic takes. Each block is its
    own small CSR mesh measured by the functions above, so every face gets the same values,
    bit for bit, as from whole-mesh arrays."""
    n_faces = len(face_offsets) - 1
    centroids = np.empty((n_faces, 3))
    newell = np.empty((n_faces, 3))
    perimeters = np.empty(n_faces)
    shortest = np.empty(n_faces)
    columns = np.ascontiguousarray(vertices.T)  # take() copies a strided source per call
    # Blocks take the shortcuts of the whole mesh's degree, so values never depend on blocking.
    degree = uniform_degree(face_offsets)
    for f0, f1, offsets in face_blocks(face_offsets, block_corners):
        xyz = block_positions(columns, corner_vertex[face_offsets[f0] : face_offsets[f1]])
        edges = edge_vectors(xyz, next_in_faces(offsets))
        lengths = edge_lengths(edges)
        shortest[f0:f1] = np.minimum.reduceat(lengths, offsets[:-1])
        perimeters[f0:f1] = face_sums(lengths, offsets, degree)
        centroids[f0:f1] = face_centroids(xyz, offsets, degree)
        corner_face = np.repeat(np.arange(f1 - f0), np.diff(offsets))
        newell[f0:f1] = newell_vectors(xyz, edges, corner_face, offsets, centroids[f0:f1], degree)
    return FaceMeasures(centroids, newell, perimeters, shortest)


def face_blocks(
    face_offsets: np.ndarray, block_corners: int = MEASURE_BLOCK_CORNERS
) -> Iterator[tuple[int, int, np.ndarray]]:
    """Consecutive face ranges (f0, f1) of about `block_corners` corners each, with their
    CSR offsets rebased to 0: per-corner work on millions of faces in cache-sized pieces."""
    n_faces = len(face_offsets) - 1
    cuts = np.searchsorted(face_offsets, np.arange(block_corners, face_offsets[-1], block_corners))
    bounds = np.unique(np.concatenate([[0], cuts, [n_faces]]))
    for f0, f1 in itertools.pairwise(bounds.tolist()):
        yield f0, f1, face_offsets[f0 : f1 + 1] - face_offsets[f0]


def block_positions(columns: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(3, c) positions of `corners` from vertex coordinates stored as (3, V) rows."""
    xyz = np.empty((3, len(corners)))
    for k in range(3):
        np.take(columns[k], corners, out=xyz[k], mode="clip")
    return xyz
