"""Polygon faces to triangles for the triangle-only formats (STL, GLB, 3MF).

A face of degree k becomes exactly k - 2 triangles, oriented like the face, so a closed
oriented polygon mesh stays a closed oriented triangle mesh with the same vertices.

Why a fan is enough for most faces: in a strictly convex polygon every diagonal from one corner
lies inside the polygon, so the fan (c0, ci, ci+1) covers it exactly once, keeps its winding and
adds no vertex. Convexity is judged in the face's own plane (its Newell normal): every turn
between consecutive edges, measured about that normal, must be a left turn clearly away from
zero, and the turns must add up to one full revolution (ruling out star polygons, whose turns
are all left but wind twice). That is one numpy pass over all corners.

A fan of a face with many corners is a spray of long slivers from one corner, each with a
bounding box over much of the face: the self-intersection detector would test every sliver
against most of the rim's faces (quadratic in the degree: 65 s for a 5000-sided prism). Convex
faces of more than FAN_DEGREE corners are cut by halving instead: the triangles (c0, c1, c2),
(c2, c3, c4), ... clip every other corner, and the same again on the corners left, until three
remain. Level l's triangles span about 2^l edges and there are k / 2^(l+1) of them, so their
boxes meet O(k log k) rim faces in all. Also k - 2 triangles of the same winding (any
non-crossing diagonals triangulate a convex polygon), and one index pattern per degree.

Every other face with area - concave, with (nearly) collinear corners where a fan would make
slivers, or so far from planar that its projection folds over - is projected onto its plane
and handed to `manifold3d.triangulate`, which returns k - 2 triangles following the input's
edge directions even for self-overlapping input. Only those faces are looped over. Faces
without area (zero Newell vector) have no plane to project to and keep the fan.
"""

from __future__ import annotations

import manifold3d
import numpy as np

from facelsys.base.arrays import ranges
from facelsys.core.geometry import (
    face_sums,
    measured_blocks,
    row_norms,
    uniform_degree,
    unit_normals,
)
from facelsys.core.mesh import PolyMesh
from facelsys.core.topology import prev_in_faces

# A corner turning by less than this (radians) counts as straight: a fan through it could
# produce a zero-area triangle.
STRAIGHT_TURN = 1e-6
# Convex faces with more corners than this are cut by halving, not fanned (see above). Every
# example's faces have at most 6, so their files are the fan's.
FAN_DEGREE = 12
# Meshes of this many quads or more are first tested by the compiled quad test (below it,
# numba's import costs more than the test saves).
QUAD_KERNEL_FACES = 1 << 16


def triangulate(mesh: PolyMesh) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (T, 3) int64 vertex ids and their source faces (T,) int64, ordered by face.

    Faces of degree below 3 yield no triangle (the validator rejects such meshes).
    """
    corners, tri_face = triangle_corners(mesh)
    return mesh.corner_vertex[corners], tri_face


def triangle_corners(mesh: PolyMesh, for_display: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """`triangulate`'s triangles as corner ids (indices into `mesh.corner_vertex`), with their
    faces: which corners of its face a triangle joins is what the viewer's edge overlay
    needs (a triangle edge is a polygon edge when its second corner follows the first).

    `for_display`: the faces that need projecting are triangulated together, in one call
    (each moved to a cell of its own), which is twice as fast for thousands of them but may
    cut a face along other diagonals than alone; files keep the one-face-at-a-time cut."""
    n_tris = np.maximum(mesh.face_degree - 2, 0)
    tri_offsets = np.zeros(mesh.n_faces + 1, dtype=np.int64)
    np.cumsum(n_tris, out=tri_offsets[1:])
    degree = uniform_degree(mesh.face_offsets)

    # Fan for every face first: triangle j of face f is corners (0, j + 1, j + 2).
    if degree is not None and degree >= 3:  # all alike: column copies of the (F, degree) table
        table = np.arange(mesh.n_faces * degree, dtype=np.int64).reshape(-1, degree)
        fans = np.empty((mesh.n_faces, degree - 2, 3), dtype=np.int64)
        fans[:, :, 0] = table[:, :1]
        fans[:, :, 1] = table[:, 1:-1]
        fans[:, :, 2] = table[:, 2:]
        tris = fans.reshape(-1, 3)
        tri_face = np.repeat(np.arange(mesh.n_faces, dtype=np.int64), degree - 2)
        if degree == 3:
            return tris, tri_face  # triangles are their own fan
    else:
        tri_face = np.repeat(np.arange(mesh.n_faces, dtype=np.int64), n_tris)
        first = mesh.face_offsets[tri_face]
        step = np.arange(len(tri_face), dtype=np.int64) - tri_offsets[tri_face]
        tris = np.stack([first, first + step + 1, first + step + 2], axis=1)

    safe = _fan_safe(mesh)
    robust = np.flatnonzero(~safe & (n_tris > 1))
    many = np.flatnonzero(safe & (mesh.face_degree > FAN_DEGREE))
    if len(many):
        _halve(mesh, many, tris, tri_offsets)
    if len(robust):
        project = _triangulate_together if for_display else _triangulate_projected
        tris[ranges(tri_offsets[robust], n_tris[robust])] = project(mesh, robust)
    return tris, tri_face


def halving_pattern(degree: int) -> np.ndarray:
    """(degree - 2, 3) corner positions triangulating a convex polygon by halving: clip every
    other corner, (0, 1, 2), (2, 3, 4), ..., then the same on the corners left."""
    left = list(range(degree))
    triangles = []
    while len(left) > 3:
        clipped = (len(left) - 1) // 2  # corners 1, 3, ..., 2 * clipped - 1 of `left`
        triangles += [(left[2 * j], left[2 * j + 1], left[2 * j + 2]) for j in range(clipped)]
        left = left[: 2 * clipped + 1 : 2] + left[2 * clipped + 1 :]
    triangles.append(tuple(left))
    return np.array(triangles, dtype=np.int64)


def _halve(mesh: PolyMesh, faces: np.ndarray, tris: np.ndarray, tri_offsets: np.ndarray) -> None:
    """Write the halving triangulation of `faces` (convex) into `tris` (corner ids), degree by
    degree."""
    degree = mesh.face_degree[faces]
    for k in np.unique(degree).tolist():
        mine = faces[degree == k]
        corners = mesh.face_offsets[mine][:, None, None] + halving_pattern(k)[None]
        rows = tri_offsets[mine][:, None] + np.arange(k - 2)[None]
        tris[rows.reshape(-1)] = corners.reshape(-1, 3)


def _fan_safe(mesh: PolyMesh) -> np.ndarray:
    """(F,) True where the fan is the triangulation: the face, projected onto its Newell
    plane, is strictly convex, or it has no area (no plane to project to).

    A mesh of QUAD_KERNEL_FACES quads or more first takes the compiled test of quads convex
    by a clear margin (`facelsys.core.triangulate_kernels`, which says True only where this
    does); only the others are judged here."""
    if mesh.n_faces >= QUAD_KERNEL_FACES and uniform_degree(mesh.face_offsets) == 4:
        from facelsys.core.triangulate_kernels import (  # lazy: numba, for big quad meshes
            clearly_convex_quads,
        )

        quads = mesh.corner_vertex.reshape(-1, 4)
        safe = clearly_convex_quads(np.ascontiguousarray(mesh.vertices, dtype=np.float64), quads)
        doubt = np.flatnonzero(~safe)
        if len(doubt):
            offsets = np.arange(0, 4 * len(doubt) + 1, 4, dtype=np.int64)
            safe[doubt] = _fan_safe_of(mesh.vertices, offsets, quads[doubt].reshape(-1))
        return safe
    return _fan_safe_of(mesh.vertices, mesh.face_offsets, mesh.corner_vertex)


def _fan_safe_of(
    vertices: np.ndarray, face_offsets: np.ndarray, corner_vertex: np.ndarray
) -> np.ndarray:
    """`_fan_safe` of the faces given by `face_offsets` and `corner_vertex`, in numpy.

    Block by block of faces: the dozen per-corner temporaries stay cache-sized instead of
    taking 100 bytes a corner of fresh memory. The normals are the blocks' own (the same
    values as `mesh.face_normals`, which a whole-mesh pass would cost as much again). On a
    mesh of one degree, corners are laid out (3, degree, faces): a face's next or previous
    corner is a row shift and its normal broadcasts along the rows (no index arrays,
    gathers or repeats; a (faces, degree) table broadcasting over its short rows measured
    1.5x slower)."""
    safe = np.empty(len(face_offsets) - 1, dtype=bool)
    for f0, f1, block in measured_blocks(vertices, face_offsets, corner_vertex):
        degree = block.degree
        newell = block.newell()
        normals = unit_normals(newell)
        if degree is None:
            out = block.edges
            into = out[:, prev_in_faces(block.offsets)]
            counts = np.diff(block.offsets)
            nx, ny, nz = (np.repeat(normals[:, k], counts) for k in range(3))
        else:  # tables (3, degree, faces): each corner slot a contiguous row
            out = block.edges.reshape(3, -1, degree).transpose(0, 2, 1).copy()
            into = np.empty_like(out)
            into[:, 1:] = out[:, :-1]
            into[:, 0] = out[:, -1]
            nx, ny, nz = np.ascontiguousarray(normals.T)
        ox, oy, oz = out
        ix, iy, iz = into
        # Turn from the incoming to the outgoing edge about the normal, both projected onto
        # the face plane: sine from the cross product's normal part, cosine from the in-plane
        # dot.
        sine = nx * (iy * oz - iz * oy) + ny * (iz * ox - ix * oz) + nz * (ix * oy - iy * ox)
        cosine = (ix * ox + iy * oy + iz * oz) - (ix * nx + iy * ny + iz * nz) * (
            ox * nx + oy * ny + oz * nz
        )
        turn = np.arctan2(sine, cosine)
        if degree is not None:  # back to corners in face order
            turn = turn.T.reshape(-1)
        all_left = face_sums((turn < STRAIGHT_TURN).astype(np.int64), block.offsets, degree) == 0
        one_revolution = face_sums(turn, block.offsets, degree) < 3.0 * np.pi
        flat = ~(0.5 * row_norms(newell) > 0)  # as `mesh.face_areas`: NaN counts as no area
        safe[f0:f1] = (all_left & one_revolution) | flat
    return safe


def _projected(mesh: PolyMesh, faces: np.ndarray) -> np.ndarray:
    """(sum of degree over `faces`, 2): each face's corners in its plane, about its centroid."""
    degree = mesh.face_degree[faces]
    corners = ranges(mesh.face_offsets[faces], degree)
    u, w = _plane_basis(mesh.face_normals[faces])
    centre = np.repeat(mesh.face_centroids[faces], degree, axis=0)
    relative = mesh.vertices[mesh.corner_vertex[corners]] - centre
    return np.stack(
        [
            np.einsum("ij,ij->i", relative, np.repeat(u, degree, axis=0)),
            np.einsum("ij,ij->i", relative, np.repeat(w, degree, axis=0)),
        ],
        axis=1,
    )


def _triangulate_together(mesh: PolyMesh, faces: np.ndarray) -> np.ndarray:
    """`_triangulate_projected`'s contract in one manifold3d call: each face's projection is
    moved to a cell of a square grid (cells twice the largest face, so none touch and the
    whole stays small enough for manifold3d's tolerance), and the triangles come back
    grouped by face. Any triangle across two faces, or a face with a wrong count, and the
    faces are cut one at a time instead."""
    degree = mesh.face_degree[faces]
    planar = _projected(mesh, faces)
    owner = np.repeat(np.arange(len(faces)), degree)
    cell = 4.0 * float(np.abs(planar).max(initial=0.0)) or 1.0
    side = int(np.ceil(np.sqrt(len(faces))))
    planar[:, 0] += (owner % side) * cell
    planar[:, 1] += (owner // side) * cell
    together = np.asarray(manifold3d.triangulate(np.split(planar, np.cumsum(degree)[:-1])))
    together = together.astype(np.int64).reshape(-1, 3)
    face_of = owner[together]
    counts = np.bincount(face_of[:, 0], minlength=len(faces))
    if not (np.all(face_of == face_of[:, :1]) and np.array_equal(counts, degree - 2)):
        return _triangulate_projected(mesh, faces)
    grouped = together[np.argsort(face_of[:, 0], kind="stable")]
    first_corner = np.repeat(np.cumsum(degree) - degree, degree)  # of each planar row
    local = grouped - first_corner[grouped]
    return local + np.repeat(mesh.face_offsets[faces], degree - 2)[:, None]


def _triangulate_projected(mesh: PolyMesh, faces: np.ndarray) -> np.ndarray:
    """Corner ids (sum of degree - 2 over `faces`, 3) triangulating `faces` in their planes."""
    degree = mesh.face_degree[faces]
    starts = mesh.face_offsets[faces]
    planar = _projected(mesh, faces)
    polygons = np.split(planar, np.cumsum(degree)[:-1])
    local = [manifold3d.triangulate([polygon]) for polygon in polygons]
    counts = np.array([len(t) for t in local], dtype=np.int64)
    if not np.array_equal(counts, degree - 2):
        bad = faces[counts != degree - 2]
        raise RuntimeError(f"manifold3d.triangulate returned a wrong triangle count for {bad}")
    return np.concatenate(local).astype(np.int64) + np.repeat(starts, degree - 2)[:, None]


def _plane_basis(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit in-plane axes (u, w) with u x w = normal, so counter-clockwise stays so in 2D."""
    helper = np.zeros_like(normals)
    helper[np.arange(len(normals)), np.argmin(np.abs(normals), axis=1)] = 1.0
    u = np.cross(helper, normals)
    u /= np.linalg.norm(u, axis=1)[:, None]
    return u, np.cross(normals, u)
