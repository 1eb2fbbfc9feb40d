"""A labelled mesh as one binary blob the browser viewer reads without parsing numbers.

Layout (little-endian): the magic `FLSV`, a uint32 header length, a UTF-8 JSON header (padded
with spaces so the arrays start 4-byte aligned), then the arrays the header lists by name,
dtype, count and byte offset. Typed arrays in JavaScript view those bytes directly, so a
million-face mesh loads in well under a second where a JSON list of numbers would take many.

A label with a palette or ramp (`label S(k) [#a, #b]`) colours each of its faces by its
first argument: the header's legend entry of such a label lists its `shades` (number,
colour, faces), and the array `face_color` (uint8, three per face: r, g, b) gives every
face's colour; a mesh without such labels sends neither, as before.

Polygons are triangulated for display only: `tri_face` maps every triangle back to its face
(picking needs it) and `tri_edges` marks which of a triangle's edges are polygon edges
(bit k: edge from corner k to corner k + 1), so the edge overlay never shows diagonals.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

from facelsys.core.labels import face_colors, first_argument, shade_colors, shade_indices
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


def _hex(color: Any) -> str:
    return "#{:02x}{:02x}{:02x}".format(*(int(c) for c in color))


def label_legend(
    mesh: PolyMesh, shade: np.ndarray | None = None, first: np.ndarray | None = None
) -> list[dict[str, Any]]:
    """Every label of the mesh's table: name, `#rrggbb` colour, face count; a label with a
    palette or ramp also says which (`ramp`; `size`: its colours) and lists `shades`, the
    colours its faces take (`shade`: each face's, `facelsys.core.labels.shade_indices`) with
    their numbers, face counts and the least and greatest first argument k (`first`) of those
    faces, so the page's legend can say which groups S(k) share a colour."""
    counts = np.bincount(mesh.face_label, minlength=len(mesh.labels))
    legend = [
        {"name": name, "color": _hex(color), "faces": int(count)}
        for name, color, count in zip(mesh.labels.names, mesh.labels.colors, counts, strict=True)
    ]
    if shade is None or first is None:
        return legend
    for label, shades in enumerate(mesh.labels.shades):
        if shades is None:
            continue
        table = shade_colors(shades)
        own = mesh.face_label == label
        used = np.bincount(shade[own], minlength=len(table))
        k_low = np.full(len(table), np.inf)
        k_high = np.full(len(table), -np.inf)
        np.minimum.at(k_low, shade[own], first[own])
        np.maximum.at(k_high, shade[own], first[own])
        legend[label]["ramp"] = shades.ramp
        legend[label]["size"] = len(table)
        legend[label]["shades"] = [
            {
                "shade": int(s),
                "color": _hex(table[s]),
                "faces": int(used[s]),
                "k": [float(k_low[s]), float(k_high[s])],
            }
            for s in np.flatnonzero(used).tolist()
        ]
    return legend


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
    shade = first = None
    if mesh.labels.shades:  # a label with a palette or ramp: each face's own colour
        first = first_argument(mesh.face_attrs, mesh.n_faces)
        shade = shade_indices(mesh.labels, mesh.face_label, first)
        colors = face_colors(mesh.labels, mesh.face_label, first)
        arrays.append(("face_color", np.ascontiguousarray(colors, dtype=np.uint8).reshape(-1)))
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
        "labels": label_legend(mesh, shade, first),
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
