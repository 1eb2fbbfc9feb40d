"""A labelled mesh as one binary blob the browser viewer reads without parsing numbers.

Layout (little-endian): the magic `FLSV`, a uint32 header length, a UTF-8 JSON header (padded
with spaces so the arrays start 4-byte aligned), then the arrays the header lists by name,
dtype, count and byte offset. Typed arrays in JavaScript view those bytes directly, so a
million-face mesh loads in well under a second where a JSON list of numbers would take many.

Polygons are triangulated for display only: `tri_face` maps every triangle back to its face
(picking needs it) and `tri_edges` marks which of a triangle's edges are polygon edges
(bit k: edge from corner k to corner k + 1), so the edge overlay never shows diagonals.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate

MAGIC = b"FLSV"
SEED_FACE = "seed_face"  # face attribute: the seed (generation 0) face each face grew from


# Faces of up to this many corners find their triangles' corners by comparing with each corner
# (T x 3 x degree comparisons); larger ones look the directed edges up in sorted keys.
COMPARED_DEGREE = 16
BITS = np.array([1, 2, 4], dtype=np.uint8)


def polygon_edge_mask(mesh: PolyMesh, triangles: np.ndarray, tri_face: np.ndarray) -> np.ndarray:
    """(T,) uint8: bit k set when triangle edge (corner k, corner k+1) is an edge of its face.

    A triangle keeps its face's winding, and a face of a valid mesh repeats no vertex, so edge
    a -> b is a polygon edge exactly when b follows a in the face. Triangles of triangles are
    their face (all three bits, no lookup); in an n-gon the triangle's corners are found among
    the face's n corners, degree by degree; faces beyond `COMPARED_DEGREE` corners look their
    directed edges up in sorted keys."""
    degree = mesh.face_degree[tri_face]
    mask = np.full(len(triangles), 7, dtype=np.uint8)
    polygons = np.flatnonzero(degree > 3)
    for d in np.unique(degree[polygons]).tolist():
        rows = polygons[degree[polygons] == d]
        if d > COMPARED_DEGREE:
            mask[rows] = _looked_up(mesh, triangles[rows], tri_face[rows])
            continue
        first = mesh.face_offsets[tri_face[rows]]
        corners = mesh.corner_vertex[first[:, None] + np.arange(d)]  # (R, d)
        where = (triangles[rows][:, :, None] == corners[:, None, :]).argmax(axis=2)  # (R, 3)
        follows = (np.roll(where, -1, axis=1) - where) % d == 1
        mask[rows] = follows.astype(np.uint8) @ BITS
    return mask


def _looked_up(mesh: PolyMesh, triangles: np.ndarray, tri_face: np.ndarray) -> np.ndarray:
    """`polygon_edge_mask` for triangles of large faces: the faces' directed edges as sorted
    int64 keys, each triangle edge looked up among its own face's."""
    faces = np.unique(tri_face)
    degree = mesh.face_degree[faces]
    starts = mesh.face_offsets[faces]
    owner = np.repeat(faces, degree)
    local = np.arange(len(owner)) - np.repeat(np.cumsum(degree) - degree, degree)
    tails = mesh.corner_vertex[np.repeat(starts, degree) + local].astype(np.int64)
    heads = mesh.corner_vertex[np.repeat(starts, degree) + (local + 1) % np.repeat(degree, degree)]
    n_vertices = np.int64(max(mesh.n_vertices, 1))
    keys = tails * n_vertices + heads
    order = np.argsort(keys, kind="stable")
    sorted_keys, owners = keys[order], owner[order]
    mask = np.zeros(len(triangles), dtype=np.uint8)
    tri = triangles.astype(np.int64)
    for k in range(3):
        wanted = tri[:, k] * n_vertices + tri[:, (k + 1) % 3]
        at = np.minimum(np.searchsorted(sorted_keys, wanted), len(sorted_keys) - 1)
        found = (sorted_keys[at] == wanted) & (owners[at] == tri_face)
        mask |= found.astype(np.uint8) << np.uint8(k)
    return mask


def label_legend(mesh: PolyMesh) -> list[dict[str, Any]]:
    """Every label of the mesh's table: name, `#rrggbb` colour, face count."""
    counts = np.bincount(mesh.face_label, minlength=len(mesh.labels))
    return [
        {"name": name, "color": "#{:02x}{:02x}{:02x}".format(*color), "faces": int(count)}
        for name, color, count in zip(mesh.labels.names, mesh.labels.colors, counts, strict=True)
    ]


def mesh_payload(mesh: PolyMesh, meta: dict[str, Any] | None = None) -> bytes:
    """The viewer blob for `mesh` (positions centred on its bounding box); `meta` adds fields
    to the header. The `seed_face` attribute, when present, is sent so the page can paint."""
    triangles, tri_face = triangulate(mesh)
    lo, hi = mesh.bounds if mesh.n_vertices else (np.zeros(3), np.zeros(3))
    centre = (lo + hi) / 2
    arrays: list[tuple[str, np.ndarray]] = [
        ("positions", (mesh.vertices - centre).astype("<f4")),
        ("triangles", triangles.astype("<u4")),
        ("tri_face", tri_face.astype("<u4")),
        ("face_label", mesh.face_label.astype("<u4")),
        ("tri_edges", polygon_edge_mask(mesh, triangles, tri_face)),
    ]
    if SEED_FACE in mesh.face_attrs:
        arrays.append(("face_seed", np.asarray(mesh.face_attrs[SEED_FACE]).astype("<u4")))
    listing, offset = [], 0
    for name, values in arrays:
        listing.append(
            {"name": name, "dtype": values.dtype.name, "count": int(values.size), "offset": offset}
        )
        offset += -(-values.nbytes // 4) * 4
    header: dict[str, Any] = {
        "faces": mesh.n_faces,
        "vertices": mesh.n_vertices,
        "triangles": len(triangles),
        "extent": float(np.linalg.norm(hi - lo)) or 1.0,
        "labels": label_legend(mesh),
        **(meta or {}),
        "arrays": listing,
    }
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-(len(text) + 8) % 4)
    parts = [MAGIC, struct.pack("<I", len(text)), text]
    for _, values in arrays:
        data = values.tobytes()
        parts.append(data + b"\0" * (-len(data) % 4))
    return b"".join(parts)
