"""Binary glTF 2.0 (GLB), written by hand: one mesh, one primitive per label.

Layout: a JSON chunk and a BIN chunk, each padded to 4 bytes. The BIN chunk holds one float32
POSITION array shared by every primitive (so the surface stays one connected vertex set) and,
after it, each label's uint32 triangle indices (glTF has one material per primitive, so the
triangles are grouped by label and their order is not the mesh's face order: `explain --face
K` numbers are read from a PLY, OBJ or OFF). Each label is a material named after it whose
`baseColorFactor` is the label colour decoded from sRGB to linear, as glTF requires of factors;
metallic 0 and roughness 0.8 read as matte paint. No normals are stored: glTF viewers must then
shade flat, which is what a faceted polyhedron wants. facelsys is Z-up and glTF Y-up: positions
are written turned -90 degrees about x, (x, y, z) -> (x, z, -y), so the model stands upright in
glTF viewers.
"""

from __future__ import annotations

import json
import struct

import numpy as np

from facelsys.base.arrays import ranges
from facelsys.base.atomic import atomic_write
from facelsys.core.mesh import PolyMesh
from facelsys.core.topology import uniform_degree
from facelsys.core.triangulate import triangulate
from facelsys.io._common import PathLike, format_error, srgb_to_linear

_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_FLOAT, _UNSIGNED_INT = 5126, 5125
_TRIANGLES = 4
ROUGHNESS = 0.8


def save_glb(mesh: PolyMesh, path: PathLike) -> None:
    """Write the triangulated `mesh` as GLB with one material per label."""
    tris, _ = triangulate(mesh)
    if len(tris) == 0:
        raise format_error(path, "a GLB needs at least one triangle")
    positions = _y_up_positions(mesh.vertices)
    # Triangles grouped by label, in face order within a label: the faces are sorted (half
    # as many keys as triangles, and 16-bit keys take numpy's radix sort) and each face
    # brings its consecutive triangles; on a mesh of one degree, as one row of a table.
    n_tris = np.maximum(mesh.face_degree - 2, 0)
    keys = mesh.face_label.astype(np.uint16) if len(mesh.labels) <= 1 << 16 else mesh.face_label
    face_order = np.argsort(keys, kind="stable")
    corners = tris.astype("<u4")  # cast first: the gather then moves 4-byte ids
    if uniform_degree(mesh.face_offsets) is not None:
        indices = np.take(corners.reshape(mesh.n_faces, -1), face_order, axis=0).reshape(-1, 3)
    else:
        order = ranges((np.cumsum(n_tris) - n_tris)[face_order], n_tris[face_order])
        indices = np.take(corners, order, axis=0)
    per_label = np.bincount(mesh.face_label, weights=n_tris, minlength=len(mesh.labels))
    bounds = np.concatenate([[0], np.cumsum(per_label.astype(np.int64))])

    index_base = positions.nbytes  # a multiple of 4: the indices start aligned
    accessors = [
        {
            "bufferView": 0,
            "componentType": _FLOAT,
            "count": len(positions),
            "type": "VEC3",
            "min": [float(positions[:, k].min()) for k in range(3)],
            "max": [float(positions[:, k].max()) for k in range(3)],
        }
    ]
    primitives = []
    for label in np.flatnonzero(np.diff(bounds)).tolist():
        primitives.append(
            {
                "attributes": {"POSITION": 0},
                "indices": len(accessors),
                "material": label,
                "mode": _TRIANGLES,
            }
        )
        accessors.append(
            {
                "bufferView": 1,
                "byteOffset": int(bounds[label]) * 12,
                "componentType": _UNSIGNED_INT,
                "count": int(bounds[label + 1] - bounds[label]) * 3,
                "type": "SCALAR",
            }
        )
    linear = srgb_to_linear(mesh.labels.color_array() / 255.0)
    document = {
        "asset": {"version": "2.0", "generator": "facelsys"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "facelsys"}],
        "meshes": [{"name": "facelsys", "primitives": primitives}],
        "materials": [
            {
                "name": name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [*color.tolist(), 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": ROUGHNESS,
                },
            }
            for name, color in zip(mesh.labels.names, linear, strict=True)
        ],
        "accessors": accessors,
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": positions.nbytes, "target": _ARRAY_BUFFER},
            {
                "buffer": 0,
                "byteOffset": index_base,
                "byteLength": indices.nbytes,
                "target": _ELEMENT_ARRAY_BUFFER,
            },
        ],
        "buffers": [{"byteLength": positions.nbytes + indices.nbytes}],
    }
    try:
        text = json.dumps(document, separators=(",", ":"), allow_nan=False).encode("utf-8")
    except ValueError:
        raise format_error(path, "non-finite coordinates cannot be written to GLB") from None
    text += b" " * (-len(text) % 4)
    body = positions.nbytes + indices.nbytes
    with atomic_write(path, "wb") as out:
        out.write(struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + body))
        out.write(struct.pack("<I4s", len(text), b"JSON"))
        out.write(text)
        out.write(struct.pack("<I4s", body, b"BIN\x00"))
        out.write(positions)
        out.write(indices)


def _y_up_positions(vertices: np.ndarray) -> np.ndarray:
    """(V, 3) float32 positions (x, z, -y), column by column from the float64 coordinates,
    where +0.0 turns each -0.0 into 0.0 before the float32 rounding (a float64 below the
    float32 range still rounds to -0.0, as it always has)."""
    positions = np.empty((len(vertices), 3), dtype="<f4")
    np.add(vertices[:, 0], 0.0, out=positions[:, 0], casting="same_kind")
    np.add(vertices[:, 2], 0.0, out=positions[:, 1], casting="same_kind")
    np.subtract(0.0, vertices[:, 1], out=positions[:, 2], casting="same_kind")
    return positions
