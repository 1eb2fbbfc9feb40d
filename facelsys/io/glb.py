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

from facelsys.io._common import PathLike, format_error, srgb_to_linear
from facelsys.io.atomic import atomic_write
from facelsys.io.triangulate import triangulate
from facelsys.runtime.mesh import PolyMesh

_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_FLOAT, _UNSIGNED_INT = 5126, 5125
_TRIANGLES = 4
ROUGHNESS = 0.8


def save_glb(mesh: PolyMesh, path: PathLike) -> None:
    """Write the triangulated `mesh` as GLB with one material per label."""
    tris, tri_face = triangulate(mesh)
    if len(tris) == 0:
        raise format_error(path, "a GLB needs at least one triangle")
    v = mesh.vertices
    positions = np.ascontiguousarray(
        np.stack([v[:, 0], v[:, 2], -v[:, 1]], axis=1) + 0.0, dtype="<f4"
    )
    tri_label = mesh.face_label[tri_face]
    order = np.argsort(tri_label, kind="stable")
    indices = np.ascontiguousarray(tris[order], dtype="<u4")
    bounds = np.searchsorted(tri_label[order], np.arange(len(mesh.labels) + 1))

    index_base = positions.nbytes  # a multiple of 4: the indices start aligned
    accessors = [
        {
            "bufferView": 0,
            "componentType": _FLOAT,
            "count": len(positions),
            "type": "VEC3",
            "min": positions.min(axis=0).tolist(),
            "max": positions.max(axis=0).tolist(),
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
        out.write(positions.tobytes())
        out.write(indices.tobytes())
