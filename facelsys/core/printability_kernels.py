"""Compiled kernels of the printability report's per-triangle and per-face checks (numba).

Why compiled: each check is a few dozen flops per triangle, but in numpy it is a dozen
passes over (T, 3, 3) temporaries — the float32 check took 8-14 s and 2 GB on 10M triangles,
more than the self-intersection search. One pass per triangle, in registers, is 0.1 s.

Arithmetic is the numpy formulation's (np.cross's order, norms summed left to right, no
fused multiply-add); dot products are summed left to right where numpy's einsum may pair
them otherwise, so a non-planarity can differ in its last bit (1e-16 of it).
tests/test_printability_kernels.py checks the kernels against the numpy versions kept there.
Imported lazily, with the self-intersection kernels, by the report only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from facelsys.core.compiled import jit


@jit()
def _normal_flat(px, py, pz, qx, qy, qz, rx, ry, rz, zero_area):  # pragma: no cover
    """Triangle pqr's raw normal (np.cross(q - p, r - p)) and whether it has no area (area
    <= zero_area x perimeter squared)."""
    ax, ay, az = qx - px, qy - py, qz - pz
    bx, by, bz = rx - px, ry - py, rz - pz
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    perimeter = 0.0 + math.sqrt((ax * ax + ay * ay) + az * az)
    dx, dy, dz = rx - qx, ry - qy, rz - qz
    perimeter += math.sqrt((dx * dx + dy * dy) + dz * dz)
    dx, dy, dz = px - rx, py - ry, pz - rz
    perimeter += math.sqrt((dx * dx + dy * dy) + dz * dz)
    area = 0.5 * math.sqrt((nx * nx + ny * ny) + nz * nz)
    return nx, ny, nz, area <= zero_area * (perimeter * perimeter)


@jit()
def _f32(x):  # pragma: no cover
    return np.float64(np.float32(x))


@jit(parallel=True)
def float32_flags(vertices, triangles, zero_area):  # pragma: no cover
    """(T,) True where the triangle, coordinates rounded to float32, loses an edge (two
    corners on one point), gets no area where it had some, turns over, or leaves float32's
    range (a coordinate beyond 3.4e38 becomes infinite)."""
    n = triangles.shape[0]
    bad = np.empty(n, dtype=np.bool_)
    for t in prange(n):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        px, py, pz = vertices[i, 0], vertices[i, 1], vertices[i, 2]
        qx, qy, qz = vertices[j, 0], vertices[j, 1], vertices[j, 2]
        rx, ry, rz = vertices[k, 0], vertices[k, 1], vertices[k, 2]
        mx, my, mz, flat64 = _normal_flat(px, py, pz, qx, qy, qz, rx, ry, rz, zero_area)
        px, py, pz, qx, qy, qz = _f32(px), _f32(py), _f32(pz), _f32(qx), _f32(qy), _f32(qz)
        rx, ry, rz = _f32(rx), _f32(ry), _f32(rz)
        kx, ky, kz, flat32 = _normal_flat(px, py, pz, qx, qy, qz, rx, ry, rz, zero_area)
        merged = (
            (px == qx and py == qy and pz == qz)
            or (qx == rx and qy == ry and qz == rz)
            or (rx == px and ry == py and rz == pz)
        )
        finite = (
            math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)
            and math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz)
            and math.isfinite(rx) and math.isfinite(ry) and math.isfinite(rz)
        )  # fmt: skip
        turned = ((mx * kx + my * ky) + mz * kz) < 0
        bad[t] = not finite or merged or (flat32 and not flat64) or turned
    return bad


@jit(parallel=True)
def plane_deviation(
    vertices, face_offsets, corner_vertex, centroids, normals, sizes
):  # pragma: no cover
    """(F,) largest distance of a face's corners from the plane through its centroid along
    its unit normal, over its size (0 where the size is 0)."""
    n = len(face_offsets) - 1
    out = np.empty(n)
    for f in prange(n):
        cx, cy, cz = centroids[f, 0], centroids[f, 1], centroids[f, 2]
        nx, ny, nz = normals[f, 0], normals[f, 1], normals[f, 2]
        worst = 0.0
        for c in range(face_offsets[f], face_offsets[f + 1]):
            v = corner_vertex[c]
            d = abs(
                ((vertices[v, 0] - cx) * nx + (vertices[v, 1] - cy) * ny)
                + (vertices[v, 2] - cz) * nz
            )
            worst = max(worst, d)
        out[f] = worst / sizes[f] if sizes[f] > 0 else 0.0
    return out
