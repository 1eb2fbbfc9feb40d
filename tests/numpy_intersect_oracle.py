"""The numpy self-intersection detector that facelsys.core.intersect ran before its search was
compiled (facelsys.core.intersect_kernels), kept whole as a test oracle: the compiled search
must find exactly its pairs (tests/test_intersect_kernels.py). Not used by the package. Its
grid broad phase stays in core (`candidate_pairs`: the thin-wall check uses it) and is
imported from there; the narrow phase below is the old one.

What follows is its module docstring as it was.

Self-intersection detection: which faces of a mesh cross, touch or lie flat on each other.

Topology guarantees a closed manifold, not an embedded one: a negative extrusion can poke
through the shape, two caps can land flat on each other. This module finds every such pair,
vectorized over whole arrays (no Python loop over faces or pairs; loops run over grid levels
and memory chunks only).

Broad phase — a hierarchical uniform grid written in numpy (no extra dependency, permissive):
levels a factor 4 apart in cell size; every triangle goes to the level whose largest box
extent it does not exceed, where cells are half that extent, so it covers at most 3 x 3 x 3
cells; each level's cells are joined, by sort and `searchsorted`, with the cells of every
triangle of that level or a finer one, and within a cell only boxes whose starts along a
generic direction come before the probe's end are paired (sort and sweep). A pair is kept in
exactly one cell (the one holding the lowest corner of the two boxes' overlap), so no
de-duplication sort is needed. Fractal meshes mix face sizes over many octaves; a level per
factor 4 keeps cells from filling up with tiny triangles or large ones spanning thousands of
cells — why a single grid, or a k-d tree over centroids with one radius, does not fit (the
README has the measurements).

Narrow phase — Möller's interval test ("A fast triangle-triangle intersection test", 1997) with
Guigue–Devillers style handling of coplanar pairs (separating axes in the common plane), every
comparison with a tolerance `tol` in model units (1e-10 of the bounding-box diagonal by
default, below the validator's shortest allowed edge). Contact within `tol` counts: a cap
landing exactly on another face is a finding (flat contact), as is a vertex touching a face.

Faces that share mesh vertices are neighbours, not collisions; only what goes beyond the shared
element counts:
- sharing an edge: only a fold-over (coplanar, the two on the same side of the edge);
- sharing one vertex: the planes cut each triangle in a segment from that vertex; they intersect
  iff the two segments overlap by more than `tol` (in a common plane: iff no line through the
  vertex separates them).
Triangles without area (no plane) are left out: the validator's `zero_area` check names them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facelsys.core.intersect import candidate_pairs  # the grid broad phase, kept in core
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate

RELATIVE_TOLERANCE = 1e-10  # of the bounding-box diagonal


@dataclass
class PairBudget:
    """A cap on the candidate pairs a search enumerates, beyond which it stops early: the
    grid costs O(T log T), but where thousands of boxes pile up the pairs grow as their
    square. `left` pairs may still be enumerated; `cut` is set once the search skipped some
    (or a join it had nothing left for): then the answer holds only the pairs found so far.
    Probes are enumerated whole: one with more candidates than are left is skipped."""

    left: int
    cut: bool = False


@dataclass(frozen=True)
class Intersections:
    """Intersecting face pairs of a mesh (`pairs` (K, 2), a < b, sorted; a == b for a face
    whose own triangles overlap) and the triangle pairs behind them."""

    pairs: np.ndarray
    triangle_pairs: np.ndarray
    tolerance: float

    @property
    def faces(self) -> np.ndarray:
        """Sorted ids of every face in some intersecting pair."""
        return np.unique(self.pairs)

    def __len__(self) -> int:
        return len(self.pairs)


def self_intersections(
    mesh: PolyMesh,
    query: np.ndarray | None = None,
    tol: float | None = None,
    budget: PairBudget | None = None,
) -> Intersections:
    """Face pairs of `mesh` that intersect (polygons triangulated internally).

    `query` (F,) bool restricts the answer to pairs with at least one face in it (what the
    clamped extrusion asks about its new faces); `tol` defaults to 1e-10 of the diagonal; a
    `budget` caps the candidate pairs examined (see `PairBudget`).
    """

    triangles, tri_face = triangulate(mesh)
    if tol is None:
        tol = default_tolerance(mesh.vertices)
    tri_query = None if query is None else np.asarray(query, dtype=bool)[tri_face]
    hits = triangle_intersections(mesh.vertices, triangles, tri_query, tol, budget)
    faces = np.sort(tri_face[hits], axis=1) if len(hits) else np.zeros((0, 2), np.int64)
    if len(faces):
        key = faces[:, 0] * np.int64(mesh.n_faces) + faces[:, 1]
        order = np.argsort(key)
        keep = np.ones(len(order), dtype=bool)
        keep[1:] = key[order][1:] != key[order][:-1]
        faces = faces[order[keep]]
    return Intersections(faces, hits, tol)


def exact_self_intersections(mesh: PolyMesh) -> Intersections:
    """The same question answered in exact arithmetic by libigl's CGAL module
    (`igl.copyleft.cgal.remesh_self_intersections`, detect only), when it is installed: a
    second opinion, slower and GPL, so not a dependency (`pip install libigl`). Exact means no
    tolerance: contact closer than 1e-10 of the diagonal but not exact is not reported."""
    try:
        from igl.copyleft import cgal
    except ImportError as error:
        raise ImportError(
            "the exact check needs libigl with its CGAL module: pip install libigl"
        ) from error

    triangles, tri_face = triangulate(mesh)
    found = cgal.remesh_self_intersections(
        np.ascontiguousarray(mesh.vertices), triangles, detect_only=True
    )[2]
    hits = np.sort(np.asarray(found, dtype=np.int64).reshape(-1, 2), axis=1)
    faces = np.unique(np.sort(tri_face[hits], axis=1), axis=0) if len(hits) else hits
    return Intersections(faces, hits, 0.0)


def default_tolerance(vertices: np.ndarray) -> float:
    """1e-10 of the bounding-box diagonal (a floor of the smallest normal double)."""
    if len(vertices) == 0:
        return 0.0
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    return max(RELATIVE_TOLERANCE * diagonal, 1e-300)


def triangle_intersections(
    vertices: np.ndarray,
    triangles: np.ndarray,
    query: np.ndarray | None = None,
    tol: float = 0.0,
    budget: PairBudget | None = None,
) -> np.ndarray:
    """(K, 2) index pairs (i < j) of triangles (T, 3) that intersect beyond shared vertices
    (with a `budget`, those among the candidate pairs it allowed)."""
    frame = _Frame.of(vertices, np.asarray(triangles, dtype=np.int64))
    boxes = np.concatenate([frame.lo - tol, frame.hi + tol], axis=1)
    found = []
    for first, second in candidate_pairs(boxes, frame.solid, query, budget=budget):
        hit = _narrow(frame, first, second, tol)
        if np.any(hit):
            found.append(np.stack([first[hit], second[hit]], axis=1))
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    return np.sort(np.concatenate(found), axis=1)


# -- broad phase ---------------------------------------------------------------------------


# -- narrow phase --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Frame:
    """Per triangle: corners (T, 9) as x0 y0 z0 x1 ..., unit normal (T, 3) and its offset
    (T,), inward unit in-plane normals of edges k = (k, k+1) (T, 9) and their offsets (T, 3)."""

    ids: np.ndarray
    corners: np.ndarray
    normal: np.ndarray
    offset: np.ndarray
    edge_normal: np.ndarray
    edge_offset: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    solid: np.ndarray
    star: np.ndarray  # (V,) True where the vertex's triangles project to a flat disk

    @staticmethod
    def of(vertices: np.ndarray, triangles: np.ndarray) -> _Frame:
        # One contiguous array per corner and coordinate: strided (T, 3, 3) arithmetic is
        # several times slower.
        coords = np.ascontiguousarray(vertices.T)
        ids = np.ascontiguousarray(triangles.T)
        p = [[np.take(coords[a], ids[k]) for a in range(3)] for k in range(3)]
        edges = [[p[(k + 1) % 3][a] - p[k][a] for a in range(3)] for k in range(3)]
        raw = _vcross(edges[0], [-x for x in edges[2]])
        length = np.sqrt(_vdot(raw, raw))
        squared = [_vdot(e, e) for e in edges]
        longest = np.sqrt(np.maximum(np.maximum(squared[0], squared[1]), squared[2]))
        solid = length > 1e-14 * longest**2
        scale = 1.0 / np.where(solid, length, 1.0)
        normal = [x * scale for x in raw]
        inward = []
        for k in range(3):
            n_k = _vcross(normal, edges[k])
            size = 1.0 / np.maximum(np.sqrt(_vdot(n_k, n_k)), 1e-300)
            inward.append([x * size for x in n_k])
        return _Frame(
            triangles,
            np.stack([x for corner in p for x in corner], axis=1),
            np.stack(normal, axis=1),
            _vdot(normal, p[0]),
            np.stack([x for n_k in inward for x in n_k], axis=1),
            np.stack([_vdot(inward[k], p[k]) for k in range(3)], axis=1),
            np.stack([np.minimum(np.minimum(p[0][a], p[1][a]), p[2][a]) for a in range(3)], 1),
            np.stack([np.maximum(np.maximum(p[0][a], p[1][a]), p[2][a]) for a in range(3)], 1),
            solid,
            _flat_stars(len(vertices), ids, edges, raw, normal, solid),
        )


def _vdot(a: list[np.ndarray], b: list[np.ndarray]) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _vcross(a: list[np.ndarray], b: list[np.ndarray]) -> list[np.ndarray]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _flat_stars(n_vertices: int, ids, edges, raw, normal, solid) -> np.ndarray:
    """(V,) True where the vertex's triangles, seen along their mean normal, each face it
    (normal within 84 degrees) and wind once around the vertex (corner angles positive,
    adding up to one turn). Then two of them meet only at the vertex or a shared edge: their
    projections lie in disjoint sectors and each projects one to one. That settles most
    neighbour pairs without a narrow-phase test. Per corner k: `ids[k]`, edges k (out) and
    k - 1 (in) as lists of coordinate arrays."""
    vertex = ids.reshape(-1)  # corner-major: every triangle's corner 0, then corner 1, ...
    sums = [np.bincount(vertex, np.tile(x, 3), minlength=n_vertices) for x in raw]
    size = 1.0 / np.maximum(np.sqrt(_vdot(sums, sums)), 1e-300)
    axis = [x * size for x in sums]
    good, angles = [], []
    for k in range(3):
        at = [np.take(x, ids[k]) for x in axis]
        out_edge, in_edge = edges[k], [-x for x in edges[(k + 2) % 3]]
        u = [x - _vdot(out_edge, at) * y for x, y in zip(out_edge, at, strict=True)]
        w = [x - _vdot(in_edge, at) * y for x, y in zip(in_edge, at, strict=True)]
        angle = np.arctan2(_vdot(_vcross(u, w), at), _vdot(u, w))
        good.append((_vdot(at, normal) > 0.1) & (angle > 0) & solid)
        angles.append(angle)
    bad = np.bincount(vertex, ~np.concatenate(good), minlength=n_vertices) > 0
    turn = np.bincount(vertex, np.concatenate(angles), minlength=n_vertices)
    return ~bad & (np.abs(turn - 2.0 * np.pi) < 1e-9)


def _dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _rows_dot(points: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(P, k) dot products of points (P, k, 3) with one vector (P, 3) per row."""
    return np.einsum("pjx,px->pj", points, vectors)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _narrow(frame: _Frame, first: np.ndarray, second: np.ndarray, tol: float) -> np.ndarray:
    """(P,) True where triangle first[k] and second[k] intersect beyond shared vertices."""
    a_ids, b_ids = np.take(frame.ids, first, axis=0), np.take(frame.ids, second, axis=0)
    equal = a_ids[:, :, None] == b_ids[:, None, :]  # (P, 3, 3): a corner i is b corner j
    flags = equal.reshape(-1, 9).view(np.uint8)
    shared = flags[:, 0].astype(np.int8)
    for k in range(1, 9):
        shared += flags[:, k]
    # Neighbours at a flat-star vertex cannot meet beyond what they share.
    star = np.take(frame.star, a_ids)
    settled = np.zeros(len(first), dtype=bool)
    for i in range(3):
        settled |= (flags[:, 3 * i] | flags[:, 3 * i + 1] | flags[:, 3 * i + 2]).view(bool) & (
            star[:, i]
        )
    shared[settled & (shared < 3)] = -1
    out = shared == 3  # the same triangle twice
    edge = np.flatnonzero(shared == 2)
    if len(edge):
        out[edge] = _fold_over(frame, first[edge], second[edge], equal[edge], tol)
    rest = np.flatnonzero((shared == 0) | (shared == 1))
    if len(rest):
        out[rest] = _crossing(frame, first[rest], second[rest], equal[rest], shared[rest], tol)
    return out


def _fold_over(frame: _Frame, first, second, equal, tol) -> np.ndarray:
    """Edge-sharing pairs: do they lie in one plane on the same side of the shared edge?"""
    a = frame.corners[first].reshape(-1, 3, 3)
    b = frame.corners[second].reshape(-1, 3, 3)
    rows = np.arange(len(first))
    a_own = np.argmin(equal.any(axis=2), axis=1)  # a's corner not shared
    b_own = np.argmin(equal.any(axis=1), axis=1)
    a_far, b_far = a[rows, a_own], b[rows, b_own]
    coplanar = (np.abs(_dot3(frame.normal[first], b_far) - frame.offset[first]) <= tol) & (
        np.abs(_dot3(frame.normal[second], a_far) - frame.offset[second]) <= tol
    )
    # The shared edge: a's corners after its own one.
    p = a[rows, (a_own + 1) % 3]
    q = a[rows, (a_own + 2) % 3]
    e = q - p
    side = _dot3(_cross3(e, a_far - p), _cross3(e, b_far - p))
    return coplanar & (side > 0)


def _crossing(frame: _Frame, first, second, equal, shared, tol) -> np.ndarray:
    """Pairs sharing at most one vertex: Möller's plane and interval tests, and separating
    edge lines for coplanar pairs."""
    total = len(first)
    b = np.take(frame.corners, second, axis=0).reshape(-1, 3, 3)
    d2 = _rows_dot(b, np.take(frame.normal, first, axis=0)) - frame.offset[first][:, None]
    d2[np.abs(d2) <= tol] = 0.0  # b's corners to a's plane
    keep = np.flatnonzero(_straddles(d2, shared))
    first, second, b, d2, equal, shared = (x[keep] for x in (first, second, b, d2, equal, shared))
    a = np.take(frame.corners, first, axis=0).reshape(-1, 3, 3)
    d1 = _rows_dot(a, np.take(frame.normal, second, axis=0)) - frame.offset[second][:, None]
    d1[np.abs(d1) <= tol] = 0.0
    split = _straddles(d1, shared)
    out = np.zeros(len(split), dtype=bool)
    coplanar = split & _all3(d1 == 0) & _all3(d2 == 0)
    g = np.flatnonzero(split & ~coplanar)
    if len(g):
        direction = _cross3(frame.normal[first[g]], frame.normal[second[g]])
        direction /= np.sqrt(_dot3(direction, direction))[:, None]
        lo1, hi1 = _interval(_rows_dot(a[g], direction), d1[g])
        lo2, hi2 = _interval(_rows_dot(b[g], direction), d2[g])
        overlap = np.minimum(hi1, hi2) - np.maximum(lo1, lo2)
        # A shared vertex lies in both segments: they must overlap beyond it.
        out[g] = np.where(shared[g] == 1, overlap > tol, overlap >= -tol)
    f = np.flatnonzero(coplanar)
    if len(f):
        out[f] = _coplanar(frame, first[f], second[f], a[f], b[f], equal[f], shared[f], tol)
    answer = np.zeros(total, dtype=bool)
    answer[keep] = out
    return answer


def _line_distances(frame: _Frame, own: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(P, 3, 3) in-plane distance of points[:, j] inside own's edge line k (negative:
    outside)."""
    m = np.take(frame.edge_normal, own, axis=0).reshape(-1, 3, 3)
    return np.matmul(m, points.transpose(0, 2, 1)) - frame.edge_offset[own][:, :, None]


def _coplanar(frame: _Frame, first, second, a, b, equal, shared, tol) -> np.ndarray:
    """Coplanar pairs: they meet unless an edge line of one has the other wholly outside (for
    a shared vertex: outside, or on the line beyond the vertex's opposite ray)."""
    da = _line_distances(frame, first, b)  # b's corners against a's edges
    db = _line_distances(frame, second, a)
    free = shared == 0
    out = np.zeros(len(first), dtype=bool)
    if np.any(free):
        outside_a, outside_b = _all3(da[free] < -tol), _all3(db[free] < -tol)
        out[free] = ~(_any3(outside_a) | _any3(outside_b))
    t = np.flatnonzero(~free)
    if len(t):
        ia = np.argmax(equal[t].any(axis=2), axis=1)  # a's shared corner
        ib = np.argmax(equal[t].any(axis=1), axis=1)
        separated = _cone_separated(da[t], a[t], b[t], ia, ib, tol) | _cone_separated(
            db[t], b[t], a[t], ib, ia, tol
        )
        out[t] = ~separated
    return out


def _cone_separated(dist, own, other, own_apex, other_apex, tol) -> np.ndarray:
    """Does a line along one of own's two edges at the shared vertex separate the triangles?
    Two convex cones with a common apex meet only there iff one such line does."""
    rows = np.arange(len(own))
    k = np.arange(3)[None, :]
    starts, ends = k == own_apex[:, None], (k + 1) % 3 == own_apex[:, None]
    clear = dist < -tol
    near = ~clear & (np.abs(dist) <= tol)
    if np.any(near):
        # On the line: clear only on the ray pointing away from own's edge.
        edge = (np.roll(own, -1, axis=1) - own) * np.where(starts, 1.0, -1.0)[:, :, None]
        rel = other - own[rows, own_apex][:, None, :]
        along = np.matmul(edge, rel.transpose(0, 2, 1))
        clear |= near & (along < 0)
    clear[rows, :, other_apex] = True
    return np.any(np.all(clear, axis=2) & (starts | ends), axis=1)


def _all3(mask: np.ndarray) -> np.ndarray:
    """Over the last axis (of length 3), as column operations (axis reductions over 3 are
    several times slower)."""
    return mask[..., 0] & mask[..., 1] & mask[..., 2]


def _any3(mask: np.ndarray) -> np.ndarray:
    return mask[..., 0] | mask[..., 1] | mask[..., 2]


def _straddles(dist: np.ndarray, shared: np.ndarray) -> np.ndarray:
    """(P,) False where a triangle's corners lie on one side of the other's plane, touching it
    at most at the shared vertex (the common case: rejected before any other work)."""
    d0, d1, d2 = dist[:, 0], dist[:, 1], dist[:, 2]
    one_side = ((d0 >= 0) & (d1 >= 0) & (d2 >= 0)) | ((d0 <= 0) & (d1 <= 0) & (d2 <= 0))
    zeros = (d0 == 0).view(np.int8) + (d1 == 0).view(np.int8) + (d2 == 0).view(np.int8)
    return ~(one_side & (zeros <= shared))


def _interval(proj: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where a triangle meets the other's plane, as an interval along the planes' common line:
    `proj` (P, 3) its corners along the line, `dist` (P, 3) their distances to the plane."""
    values = np.where(dist == 0, proj, np.nan)
    parts = [values]
    for i, j in ((0, 1), (1, 2), (2, 0)):
        di, dj = dist[:, i], dist[:, j]
        cross = di * dj < 0
        t = np.divide(di, di - dj, out=np.zeros_like(di), where=cross)
        parts.append(np.where(cross, proj[:, i] + (proj[:, j] - proj[:, i]) * t, np.nan)[:, None])
    stacked = np.concatenate(parts, axis=1)
    return np.nanmin(stacked, axis=1), np.nanmax(stacked, axis=1)
