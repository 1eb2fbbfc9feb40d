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

from facelsys.core.topology import next_in_faces, uniform_degree

# Corners per block in `measure_faces` and `measure_solid`: a (3, block) array of doubles
# (768 KB) stays in L2, which measured 1.3-1.6x faster on 5M quads than 2^18 corners.
MEASURE_BLOCK_CORNERS = 1 << 15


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
    corner_face: np.ndarray | None,
    face_offsets: np.ndarray,
    centroids: np.ndarray | None,
    degree: int | None,
) -> np.ndarray:
    """(F, 3) Newell vector of each face: twice its vector area, exact for planar faces and the
    area of the centroid fan for non-planar ones (`corner_face` and `centroids` are not used,
    and may be None, for degree 3 and 4).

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


def flatness(newell: np.ndarray, perimeters: np.ndarray) -> np.ndarray:
    """(F,) area / perimeter^2 of each face: scale-free, 1/16 for a square, 0 for a face
    without area or perimeter, and 0 where the ratio overflows to NaN (coordinates near
    1e154 and beyond): such a face cannot be shown to have an area."""
    area = 0.5 * row_norms(newell)
    squared = perimeters * perimeters
    ratio = np.divide(area, squared, out=np.zeros_like(area), where=squared > 0)
    ratio[np.isnan(ratio)] = 0.0
    return ratio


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


@dataclass(frozen=True)
class SolidMeasures:
    """Whole-mesh geometry a validator needs, with no per-face array: each field is a
    reduction over faces."""

    volume: float  # signed volume of the centroid fans; positive when normals point outward
    shortest_edge: float  # the shortest edge length in the mesh
    flattest_face: float  # the smallest area / perimeter^2 of any face (0 for no perimeter)
    bounds: np.ndarray  # (2, 3) min and max corner position: the used vertices' bounding box


def measure_faces(
    vertices: np.ndarray,
    face_offsets: np.ndarray,
    corner_vertex: np.ndarray,
    block_corners: int = MEASURE_BLOCK_CORNERS,
) -> FaceMeasures:
    """Centroids, Newell vectors and perimeters of every face, block by block of faces.

    The whole-mesh per-corner arrays (positions and edge vectors: 48 bytes a corner each)
    would be allocated, touched once and dropped; in blocks they stay small and are reused,
    which on millions of faces saves more time than the arithmetic takes. Each block is its
    own small CSR mesh measured by the functions above, so every face gets the same values,
    bit for bit, as from whole-mesh arrays."""
    n_faces = len(face_offsets) - 1
    centroids = np.empty((n_faces, 3))
    newell = np.empty((n_faces, 3))
    perimeters = np.empty(n_faces)
    for f0, f1, block in measured_blocks(vertices, face_offsets, corner_vertex, block_corners):
        perimeters[f0:f1] = block.perimeters()
        centroids[f0:f1] = block.centroids()
        newell[f0:f1] = block.newell()
    return FaceMeasures(centroids, newell, perimeters)


def measure_solid(
    vertices: np.ndarray,
    face_offsets: np.ndarray,
    corner_vertex: np.ndarray,
    origin: np.ndarray,
    block_corners: int = MEASURE_BLOCK_CORNERS,
) -> SolidMeasures:
    """Signed volume (about `origin`; a point on the mesh keeps it precise), shortest edge,
    flattest face and bounding box, block by block: per face the same values as
    `measure_faces`, reduced in the block, so nothing of face size is written.

    The volume sums the blocks' partial sums in block order, so it is reproducible bit for
    bit, and within rounding of `signed_volume` over the whole arrays."""
    volume, shortest, flattest = 0.0, np.inf, np.inf
    low, high = np.full(3, np.inf), np.full(3, -np.inf)
    for _, _, block in measured_blocks(vertices, face_offsets, corner_vertex, block_corners):
        np.minimum(low, block.xyz.min(axis=1), out=low)
        np.maximum(high, block.xyz.max(axis=1), out=high)
        newell = block.newell()
        degree = block.degree
        if degree == 3:  # planar: any corner is as good as the centroid, and corner 0 is at hand
            points = block.xyz[:, 0::3].T
        elif degree == 4:
            # A quad's N is the cross product of its diagonals, so p0.N = p2.N, p1.N = p3.N
            # and the centroid's c.N = (p0 + p1).N / 2, without the centroid's sums.
            points = (0.5 * (block.xyz[:, 0::4] + block.xyz[:, 1::4])).T
        else:
            points = block.centroids()
        volume += signed_volume(points, newell, origin)
        shortest = min(shortest, float(block.lengths.min(initial=np.inf)))
        ratios = flatness(newell, block.perimeters())
        flattest = min(flattest, float(ratios.min(initial=np.inf)))
    bounds = np.array([low, high]) if len(corner_vertex) else np.zeros((2, 3))
    return SolidMeasures(volume, shortest, flattest, bounds)


class MeasuredBlock:
    """The corners of consecutive faces as a small CSR mesh, measured lazily part by part
    with the whole-mesh formulas (the whole mesh's `degree` picks the same shortcuts):
    (3, c) positions `xyz` and edge vectors `edges`, CSR `offsets` rebased to 0."""

    def __init__(self, xyz: np.ndarray, offsets: np.ndarray, degree: int | None):
        self.xyz = xyz
        self.offsets = offsets
        self.degree = degree
        self.edges = _block_edge_vectors(xyz, offsets, degree)
        self._lengths: np.ndarray | None = None
        self._centroids: np.ndarray | None = None

    @property
    def lengths(self) -> np.ndarray:
        if self._lengths is None:
            self._lengths = edge_lengths(self.edges)
        return self._lengths

    def perimeters(self) -> np.ndarray:
        return face_sums(self.lengths, self.offsets, self.degree)

    def centroids(self) -> np.ndarray:
        if self._centroids is None:
            self._centroids = face_centroids(self.xyz, self.offsets, self.degree)
        return self._centroids

    def newell(self) -> np.ndarray:
        if self.degree in (3, 4):  # from the edges alone: no centroid, no corner faces
            return newell_vectors(self.xyz, self.edges, None, self.offsets, None, self.degree)
        corner_face = np.repeat(np.arange(len(self.offsets) - 1), np.diff(self.offsets))
        return newell_vectors(
            self.xyz, self.edges, corner_face, self.offsets, self.centroids(), self.degree
        )


def measured_blocks(
    vertices: np.ndarray,
    face_offsets: np.ndarray,
    corner_vertex: np.ndarray,
    block_corners: int = MEASURE_BLOCK_CORNERS,
) -> Iterator[tuple[int, int, MeasuredBlock]]:
    """(f0, f1, block) for consecutive face ranges of about `block_corners` corners."""
    # Blocks take the shortcuts of the whole mesh's degree, so values never depend on blocking.
    degree = uniform_degree(face_offsets)
    for f0, f1, offsets in face_blocks(face_offsets, block_corners):
        xyz = block_positions(vertices, corner_vertex[face_offsets[f0] : face_offsets[f1]])
        yield f0, f1, MeasuredBlock(xyz, offsets, degree)


def _block_edge_vectors(xyz: np.ndarray, offsets: np.ndarray, degree: int | None) -> np.ndarray:
    """`edge_vectors` of a block: for a uniform degree, the differences of neighbouring
    corners with each face's last corner mended (the same values, without a next-corner
    index array or a gather); a gather otherwise."""
    if degree is None:
        return edge_vectors(xyz, next_in_faces(offsets))
    out = np.empty_like(xyz)
    np.subtract(xyz[:, 1:], xyz[:, :-1], out=out[:, :-1])
    np.subtract(xyz[:, 0::degree], xyz[:, degree - 1 :: degree], out=out[:, degree - 1 :: degree])
    return out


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


def block_positions(vertices: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(3, c) positions of a block's `corners` from (V, 3) `vertices`: one gather of whole
    rows, transposed while the block is in cache. (Gathering from a (3, V) copy of the
    vertices is a little faster, but the copy is 24 bytes a vertex at the validator's memory
    peak, and take() copies a strided column whole on every call.)"""
    return np.ascontiguousarray(np.take(vertices, corners, axis=0).T)
