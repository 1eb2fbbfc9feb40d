"""Binary STL: float32 triangles with unit normals; geometry only (no labels).

The whole body is one structured numpy array (50-byte records), written in one call.
"""

from __future__ import annotations

import numpy as np

from facelsys.io._common import PathLike
from facelsys.io.atomic import atomic_write
from facelsys.io.triangulate import triangulate
from facelsys.runtime.geometry import unit_normals
from facelsys.runtime.mesh import PolyMesh

_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
# Readers sniff "solid" at the start to detect ascii STL; a binary header must not begin so.
_HEADER = b"facelsys binary STL".ljust(80, b" ")
BLOCK_TRIANGLES = 1 << 18


def save_stl(mesh: PolyMesh, path: PathLike) -> None:
    """Write the triangulated `mesh` as binary STL, a block of triangles at a time (the
    float64 corners and cross products of all triangles at once would take ~300 bytes a
    triangle)."""
    tris, _ = triangulate(mesh)
    with atomic_write(path, "wb") as out:
        out.write(_HEADER)
        out.write(np.uint32(len(tris)).astype("<u4").tobytes())
        for start in range(0, len(tris), BLOCK_TRIANGLES):
            corners = mesh.vertices[tris[start : start + BLOCK_TRIANGLES]]
            records = np.zeros(len(corners), dtype=_RECORD)
            records["normal"] = unit_normals(
                np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
            )
            records["corners"] = corners
            out.write(memoryview(records).cast("B"))
