"""Small vectorized geometry helpers shared by the operators' placement functions."""

from __future__ import annotations

import math

import numpy as np

from facelsys.ops.selection import Selection


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rowwise cross product of (N, 3) arrays (np.cross is several times slower)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rowwise dot product of (N, 3) arrays."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def rotate_about(vectors: np.ndarray, axes: np.ndarray, degrees: np.ndarray) -> np.ndarray:
    """Rotate rows of `vectors` about unit `axes` by `degrees` (Rodrigues), rowwise."""
    if not np.any(degrees):
        return vectors
    theta = np.radians(degrees)[:, None]
    cos, sin = np.cos(theta), np.sin(theta)
    along = dot(axes, vectors)[:, None] * axes
    return vectors * cos + cross(axes, vectors) * sin + along * (1.0 - cos)


def unit(vectors: np.ndarray) -> np.ndarray:
    """Rows scaled to length 1 (zero rows stay zero)."""
    length = np.linalg.norm(vectors, axis=1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)


def corner_radial(sel: Selection) -> np.ndarray:
    """(Cs, 3) p_i - c: from the centroid to each corner."""
    return sel.radial


def edge_radial(sel: Selection) -> np.ndarray:
    """(Cs, 3) (mid(e_i) - c) / cos(pi/n): towards each edge midpoint, scaled so that on a
    regular polygon it has the length of the circumradius (the half-step rotated polygon)."""
    to_mid = sel.add_per_face(sel.midpoints.copy(), -sel.centroid)
    return sel.scale_per_face(to_mid, 1.0 / np.cos(np.pi / sel.degree))


def lifted(
    sel: Selection, radial: np.ndarray, factor: np.ndarray, height: np.ndarray
) -> np.ndarray:
    """(Cs, 3) c + factor * radial + height * N, with per-face `factor` and `height`."""
    out = sel.scale_per_face(radial, np.broadcast_to(factor, (len(sel),)))
    return sel.add_per_face(out, sel.centroid + sel.normal * height[:, None])


def uniform_antiprism_height(n: np.ndarray) -> np.ndarray:
    """Height of the uniform n-antiprism with unit edge (n = 3: the octahedron, sqrt(2/3))."""
    return np.sqrt(1.0 - 1.0 / (4.0 * np.cos(np.pi / (2.0 * n)) ** 2))


def doo_sabin_weights(n: int) -> np.ndarray:
    """(n, n) Doo-Sabin mask: w_ii = 1/4 + 5/(4n), w_ij = (3 + 2 cos(2 pi (i-j)/n)) / (4n)."""
    i = np.arange(n)
    d = (i[:, None] - i[None, :]) % n
    w = (3.0 + 2.0 * np.cos(2.0 * math.pi * d / n)) / (4.0 * n)
    w[i, i] = 0.25 + 5.0 / (4.0 * n)
    return w


def per_degree_mix(sel: Selection, points: np.ndarray, weights) -> np.ndarray:
    """(Cs, 3) for every face, `weights(n) @ its corner points`; one matrix product per
    distinct degree (degrees are few; faces are many)."""
    out = np.empty_like(points)
    for n in np.unique(sel.degree).tolist():
        faces = np.flatnonzero(sel.degree == n)
        corners = (sel.corner_start[faces][:, None] + np.arange(n)[None, :]).reshape(-1)
        block = points[corners].reshape(len(faces), n, 3)
        out[corners] = np.einsum("ij,fjk->fik", weights(n), block).reshape(-1, 3)
    return out
