"""An independent, slow self-intersection reference for small meshes: every triangle pair
(no spatial index), tested by edge crossings — each edge of one triangle against the other
triangle (Möller-Trumbore), and in a common plane each edge against each edge and each
corner against the other triangle. Points at shared vertices and the shared edge itself do not
count. A different algorithm from facelsys.core.intersect, so agreement means something."""

from __future__ import annotations

import numpy as np

EDGES = ((0, 1), (1, 2), (2, 0))


def reference_pairs(vertices: np.ndarray, triangles: np.ndarray, eps: float) -> set:
    """{(i, j)} i < j of intersecting triangles."""
    t = len(triangles)
    i, j = np.triu_indices(t, 1)
    hit = _one_way(vertices, triangles, i, j, eps) | _one_way(vertices, triangles, j, i, eps)
    return {
        (int(a), int(b))
        for a, b in zip(i[hit], j[hit], strict=True)
        if not _apart_but_one_vertex(vertices, triangles[a], triangles[b], eps)
    }


def _apart_but_one_vertex(vertices, a, b, eps) -> bool:
    """Triangles sharing one vertex where one's two other corners lie more than eps on one
    side of the other's plane: a triangle is the hull of its corners, so it meets that plane
    only at the shared vertex and the pair cannot touch elsewhere. Decided before the edge
    tests' intersection points, which are ill-conditioned for an edge near the other plane."""
    shared = set(a.tolist()) & set(b.tolist())
    if len(shared) != 1:
        return False
    for own, other in ((a, b), (b, a)):
        p, q, r = vertices[other]
        normal = np.cross(q - p, r - p)
        normal /= np.linalg.norm(normal)
        rest = [k for k in own.tolist() if k not in shared]
        distance = (vertices[rest] - p) @ normal
        if np.all(distance > eps) or np.all(distance < -eps):
            return True
    return False


def _one_way(v, tris, i, j, eps) -> np.ndarray:
    """Edges of triangle i against triangle j."""
    a, b = v[tris[i]], v[tris[j]]
    ids_a, ids_b = tris[i], tris[j]
    n = np.cross(b[:, 1] - b[:, 0], b[:, 2] - b[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    dist = np.einsum("pkx,px->pk", a - b[:, :1], n)
    m = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
    m /= np.linalg.norm(m, axis=1)[:, None]
    back = np.einsum("pkx,px->pk", b - a[:, :1], m)
    # In one plane only when each is within eps of the other's plane (a tiny triangle can
    # be within eps of a large one's plane while the large one is not of the tiny one's).
    coplanar = np.all(np.abs(dist) <= eps, axis=1) & np.all(np.abs(back) <= eps, axis=1)
    shared = (ids_a[:, :, None] == ids_b[:, None, :]).any(axis=2)  # a's corner k shared
    out = np.zeros(len(i), dtype=bool)
    for k, kk in EDGES:
        p, q = a[:, k], a[:, kk]
        point, inside = _segment_triangle(p, q, b, eps)
        far = _away_from_shared(point, a, shared, eps)
        out |= ~coplanar & inside & far
    if np.any(coplanar):
        out[coplanar] = _coplanar(a[coplanar], b[coplanar], ids_a[coplanar], ids_b[coplanar], eps)
    return out


def _away_from_shared(point, a, shared, eps) -> np.ndarray:
    far = np.ones(len(point), dtype=bool)
    for k in range(3):
        at = np.linalg.norm(point - a[:, k], axis=1) <= 1e3 * eps
        far &= ~(shared[:, k] & at)
    return far


def _segment_triangle(p, q, tri, eps):
    """Where segment p-q meets the triangle's plane inside the (closed) triangle."""
    d = q - p
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    h = np.cross(d, e2)
    det = np.einsum("px,px->p", e1, h)
    ok = np.abs(det) > 1e-14 * np.linalg.norm(d, axis=1) * np.linalg.norm(e1, axis=1) * (
        np.linalg.norm(e2, axis=1)
    )
    det = np.where(ok, det, 1.0)
    s = p - tri[:, 0]
    u = np.einsum("px,px->p", s, h) / det
    qv = np.cross(s, e1)
    w = np.einsum("px,px->p", d, qv) / det
    t = np.einsum("px,px->p", e2, qv) / det
    tol = 1e-9
    inside = ok & (u >= -tol) & (w >= -tol) & (u + w <= 1 + tol) & (t >= -tol) & (t <= 1 + tol)
    return p + t[:, None] * d, inside


def _coplanar(a, b, ids_a, ids_b, eps) -> np.ndarray:
    """Both in one plane: in 2D, crossing or overlapping edges and corners inside."""
    n = np.cross(b[:, 1] - b[:, 0], b[:, 2] - b[:, 0])
    keep = np.array([[1, 2], [0, 2], [0, 1]])[np.argmax(np.abs(n), axis=1)]
    rows = np.arange(len(a))

    def flat(t: np.ndarray) -> np.ndarray:
        return np.stack([t[rows, :, keep[:, 0]], t[rows, :, keep[:, 1]]], axis=2)

    a2, b2 = flat(a), flat(b)
    out = np.zeros(len(a), dtype=bool)
    for k, kk in EDGES:
        for m, mm in EDGES:
            same_edge = ((ids_a[:, k] == ids_b[:, m]) & (ids_a[:, kk] == ids_b[:, mm])) | (
                (ids_a[:, k] == ids_b[:, mm]) & (ids_a[:, kk] == ids_b[:, m])
            )
            shared_ends = [ids_a[:, x] == ids_b[:, y] for x in (k, kk) for y in (m, mm)]
            out |= ~same_edge & _segments_meet_beyond(
                a2[:, k], a2[:, kk], b2[:, m], b2[:, mm], shared_ends, eps
            )
    for own, other, own_ids, other_ids in ((a2, b2, ids_a, ids_b), (b2, a2, ids_b, ids_a)):
        for k in range(3):
            not_shared = ~(own_ids[:, k : k + 1] == other_ids).any(axis=1)
            out |= not_shared & _inside(own[:, k], other, eps)
    return out


def _cross2(u, w):
    return u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]


def _segments_meet_beyond(p, q, r, s, shared_ends, eps) -> np.ndarray:
    """Segments p-q and r-s meet at a point that is not a shared endpoint (collinear overlaps
    longer than eps included)."""
    d, e = q - p, s - r
    den = _cross2(d, e)
    proper = np.abs(den) > 1e-12 * np.linalg.norm(d, axis=1) * np.linalg.norm(e, axis=1)
    den_safe = np.where(proper, den, 1.0)
    t = _cross2(r - p, e) / den_safe
    u = _cross2(r - p, d) / den_safe
    tol = 1e-9
    meet = proper & (t >= -tol) & (t <= 1 + tol) & (u >= -tol) & (u <= 1 + tol)
    point = p + t[:, None] * d
    pq_rs = shared_ends  # p=r, p=s, q=r, q=s
    at_shared = ((pq_rs[0] | pq_rs[1]) & (np.linalg.norm(point - p, axis=1) <= 1e3 * eps)) | (
        (pq_rs[2] | pq_rs[3]) & (np.linalg.norm(point - q, axis=1) <= 1e3 * eps)
    )
    out = meet & ~at_shared
    # Collinear: overlap of the parameter ranges along d longer than eps.
    length = np.linalg.norm(d, axis=1)
    collinear = ~proper & (np.abs(_cross2(r - p, d)) <= eps * length)
    along_r = np.einsum("px,px->p", r - p, d) / length
    along_s = np.einsum("px,px->p", s - p, d) / length
    overlap = np.minimum(length, np.maximum(along_r, along_s)) - np.maximum(
        0.0, np.minimum(along_r, along_s)
    )
    return out | (collinear & (overlap > eps))


def _inside(point, tri, eps) -> np.ndarray:
    """The point lies in the closed triangle, or within eps of it (2D, either orientation)."""
    sides, near = [], np.zeros(len(point), dtype=bool)
    for k, kk in EDGES:
        edge = tri[:, kk] - tri[:, k]
        rel = point - tri[:, k]
        sides.append(_cross2(edge, rel))
        t = np.clip(np.einsum("px,px->p", rel, edge) / np.einsum("px,px->p", edge, edge), 0, 1)
        near |= np.linalg.norm(rel - t[:, None] * edge, axis=1) <= eps
    sides = np.stack(sides, axis=1)
    return np.all(sides >= 0, axis=1) | np.all(sides <= 0, axis=1) | near
