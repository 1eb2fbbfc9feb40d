"""Binary STL: float32 triangles with unit normals; geometry only (no labels).

The body is written a block of structured numpy records (50 bytes each) at a time.
"""

from __future__ import annotations

import numpy as np

from facelsys.base.atomic import atomic_write
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.io._common import PathLike

_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
# Readers sniff "solid" at the start to detect ascii STL; a binary header must not begin so.
_HEADER = b"facelsys binary STL".ljust(80, b" ")
# Triangles per block: its dozen (block,) float64 temporaries stay in L2.
BLOCK_TRIANGLES = 1 << 14


def save_stl(mesh: PolyMesh, path: PathLike) -> None:
    """Write the triangulated `mesh` as binary STL, a block of triangles at a time.

    Coordinates are gathered one contiguous row per axis (from a (3, V) copy of the
    vertices) and the normal is the cross product of two edges written out on those rows:
    a (T, 3, 3) fancy gather and `np.cross` on its strided columns took twice as long. The
    arithmetic is `np.cross` and `unit_normals`' own, operation for operation, so the
    float32 normals come out the same to the last bit."""
    tris, _ = triangulate(mesh)
    columns = np.ascontiguousarray(mesh.vertices.T)
    records = np.empty(min(len(tris), BLOCK_TRIANGLES), dtype=_RECORD)
    records["attribute"] = 0
    with atomic_write(path, "wb") as out:
        out.write(_HEADER + np.uint32(len(tris)).astype("<u4").tobytes())
        for start in range(0, len(tris), BLOCK_TRIANGLES):
            block = tris[start : start + BLOCK_TRIANGLES]
            chunk = records[: len(block)]
            # p[j][k]: coordinate k of corner j of each triangle.
            p = [[columns[k].take(block[:, j]) for k in range(3)] for j in range(3)]
            for j in range(3):
                for k in range(3):
                    chunk["corners"][:, j, k] = p[j][k]
            a = [p[1][k] - p[0][k] for k in range(3)]
            b = [p[2][k] - p[0][k] for k in range(3)]
            cross = [
                a[(k + 1) % 3] * b[(k + 2) % 3] - a[(k + 2) % 3] * b[(k + 1) % 3] for k in range(3)
            ]
            length = np.sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2])
            empty = length == 0
            with np.errstate(invalid="ignore", divide="ignore"):
                for k in range(3):
                    unit = cross[k] / length
                    unit[empty] = 0.0
                    chunk["normal"][:, k] = unit
            out.write(memoryview(chunk).cast("B"))
