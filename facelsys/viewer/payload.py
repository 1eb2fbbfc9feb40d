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
from facelsys.core.triangulate import triangle_corners

MAGIC = b"FLSV"
SEED_FACE = "seed_face"  # face attribute: the seed (generation 0) face each face grew from


def polygon_edge_mask(mesh: PolyMesh, corners: np.ndarray, tri_face: np.ndarray) -> np.ndarray:
    """(T,) uint8: bit k set when triangle edge (corner k, corner k+1) is an edge of its face,
    for triangles given as corner ids (`triangle_corners`).

    A triangle keeps its face's winding, so its edge from corner a to corner b is a polygon
    edge exactly when b is the corner after a in the face: one subtraction per edge, for
    faces of every degree alike."""
    first = mesh.face_offsets[tri_face]
    local = (corners - first[:, None]).astype(np.int32)
    degree = (mesh.face_offsets[tri_face + 1] - first).astype(np.int32)[:, None]
    step = np.empty_like(local)  # corner k + 1 less corner k, in 1 - degree .. degree - 1
    np.subtract(local[:, [1, 2, 0]], local, out=step)
    follows = ((step == 1) | (step == 1 - degree)).view(np.uint8)
    return follows[:, 0] | (follows[:, 1] << 1) | (follows[:, 2] << 2)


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
    corners, tri_face = triangle_corners(mesh, for_display=True)
    triangles = mesh.corner_vertex[corners]
    lo, hi = mesh.bounds if mesh.n_vertices else (np.zeros(3), np.zeros(3))
    centre = (lo + hi) / 2
    arrays: list[tuple[str, np.ndarray]] = [
        ("positions", (mesh.vertices - centre).astype("<f4")),
        ("triangles", triangles.astype("<u4")),
        ("tri_face", tri_face.astype("<u4")),
        ("face_label", mesh.face_label.astype("<u4")),
        ("tri_edges", polygon_edge_mask(mesh, corners, tri_face)),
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
