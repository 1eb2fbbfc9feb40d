"""Compiled kernels of the self-intersection detector (numba): triangle frames, flat stars, and
the broad and narrow phases in one pass, so no candidate pair is ever stored.

Why compiled: the detector's work is per candidate pair — tens per triangle, 500M on a 10M
triangle result whose walls meet flat —, and in numpy every pair costs a dozen gathers and
temporaries (the numpy detector took 667 s and 9.5 GB there). Here the walk of the hierarchy
tests each pair of boxes as it meets them, in registers.

Arithmetic is the numpy detector's, operation for operation (no fused multiply-add, no fast
math), so the same pairs are found; `tests/test_intersect_kernels.py` checks that against the
numpy detector kept in tests/ as an oracle.

Broad phase — a bounding-volume hierarchy over the Morton order of the box centres: leaves
of LEAF boxes, each level's nodes the boxes of two nodes below. The search walks two subtrees
at once from their lowest common ancestor and drops node pairs whose boxes are apart, so each
pair of overlapping boxes is met exactly once. Most candidates of a clean mesh are neighbours
sharing a vertex whose star is flat (see `flat_stars`): they end at a test of vertex ids.

Parallel: the walk is cut into tasks (subtree pairs), runs of tasks into chunks processed in
any order, each writing its own slice; the answer is the chunks' slices in chunk order, so it
does not depend on the thread count or on the schedule.

Importing this module imports numba (about 0.3 s): facelsys.core.intersect imports it lazily,
on the first search. `@njit(cache=True)` keeps the compiled code (beside this file, or in
numba's user-wide cache, or NUMBA_CACHE_DIR); where no cache can be written (a read-only
install without a writable home) the kernels are compiled in memory on each first call.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from facelsys.core.compiled import jit

# -- frames --------------------------------------------------------------------------------


@jit(parallel=True)
def frames(vertices, triangles, tol, normal, offset, raw, solid, lo, hi):  # pragma: no cover
    """Per triangle (T, 3) of vertices (V, 3): unnormalised normal `raw` (T, 3), unit
    `normal` (T, 3) and its `offset` (T,), `solid` (T,) (has area), and its box grown by
    `tol`, `lo` and `hi` (T, 3). The numpy detector's formulas, in its order."""
    for t in prange(triangles.shape[0]):
        i0, i1, i2 = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e0x = vertices[i1, 0] - vertices[i0, 0]
        e0y = vertices[i1, 1] - vertices[i0, 1]
        e0z = vertices[i1, 2] - vertices[i0, 2]
        e1x = vertices[i2, 0] - vertices[i1, 0]
        e1y = vertices[i2, 1] - vertices[i1, 1]
        e1z = vertices[i2, 2] - vertices[i1, 2]
        e2x = vertices[i0, 0] - vertices[i2, 0]
        e2y = vertices[i0, 1] - vertices[i2, 1]
        e2z = vertices[i0, 2] - vertices[i2, 2]
        bx, by, bz = -e2x, -e2y, -e2z
        rx = e0y * bz - e0z * by
        ry = e0z * bx - e0x * bz
        rz = e0x * by - e0y * bx
        length = math.sqrt(rx * rx + ry * ry + rz * rz)
        s0 = e0x * e0x + e0y * e0y + e0z * e0z
        s1 = e1x * e1x + e1y * e1y + e1z * e1z
        s2 = e2x * e2x + e2y * e2y + e2z * e2z
        longest = math.sqrt(max(max(s0, s1), s2))
        ok = length > 1e-14 * (longest * longest)
        scale = 1.0 / (length if ok else 1.0)
        nx, ny, nz = rx * scale, ry * scale, rz * scale
        raw[t, 0], raw[t, 1], raw[t, 2] = rx, ry, rz
        normal[t, 0], normal[t, 1], normal[t, 2] = nx, ny, nz
        offset[t] = nx * vertices[i0, 0] + ny * vertices[i0, 1] + nz * vertices[i0, 2]
        solid[t] = ok
        for a in range(3):
            p0, p1, p2 = vertices[i0, a], vertices[i1, a], vertices[i2, a]
            lo[t, a] = min(min(p0, p1), p2) - tol
            hi[t, a] = max(max(p0, p1), p2) + tol


@jit()
def _vertex_axes(triangles, raw, n_vertices):  # pragma: no cover
    """(V, 3) unit mean normals: the sums of the raw normals of each vertex's triangles,
    corner-major (as np.bincount over the corners adds them), normalized (a floor of 1e-300
    on the length)."""
    sums = np.zeros((n_vertices, 3))
    for k in range(3):
        for t in range(triangles.shape[0]):
            v = triangles[t, k]
            for a in range(3):
                sums[v, a] += raw[t, a]
    for v in range(n_vertices):
        x, y, z = sums[v, 0], sums[v, 1], sums[v, 2]
        size = 1.0 / max(math.sqrt((x * x + y * y) + z * z), 1e-300)
        sums[v, 0], sums[v, 1], sums[v, 2] = x * size, y * size, z * size
    return sums


@jit(parallel=True)
def _corner_angles(vertices, triangles, normal, solid, axis, angle, good):  # pragma: no cover
    """Per corner (3, T): its angle seen along its vertex's mean normal `axis` (V, 3) and
    whether it is good (faces the axis, turns positively, has area)."""
    for t in prange(triangles.shape[0]):
        for k in range(3):
            v, nxt, prv = triangles[t, k], triangles[t, (k + 1) % 3], triangles[t, (k + 2) % 3]
            ax, ay, az = axis[v, 0], axis[v, 1], axis[v, 2]
            # out edge k = p[k+1] - p[k]; in edge = -(edge k+2) = -(p[k] - p[k+2])
            ox = vertices[nxt, 0] - vertices[v, 0]
            oy = vertices[nxt, 1] - vertices[v, 1]
            oz = vertices[nxt, 2] - vertices[v, 2]
            ix = -(vertices[v, 0] - vertices[prv, 0])
            iy = -(vertices[v, 1] - vertices[prv, 1])
            iz = -(vertices[v, 2] - vertices[prv, 2])
            d = ox * ax + oy * ay + oz * az
            ux, uy, uz = ox - d * ax, oy - d * ay, oz - d * az
            d = ix * ax + iy * ay + iz * az
            wx, wy, wz = ix - d * ax, iy - d * ay, iz - d * az
            cx = uy * wz - uz * wy
            cy = uz * wx - ux * wz
            cz = ux * wy - uy * wx
            a = math.atan2(cx * ax + cy * ay + cz * az, ux * wx + uy * wy + uz * wz)
            facing = ax * normal[t, 0] + ay * normal[t, 1] + az * normal[t, 2]
            angle[k, t] = a
            good[k, t] = (facing > 0.1) and (a > 0) and solid[t]


@jit()
def _star_flags(triangles, angle, good, n_vertices):  # pragma: no cover
    """(V,) flat-star flags from the corner angles, summed corner-major."""
    bad = np.zeros(n_vertices, dtype=np.bool_)
    turn = np.zeros(n_vertices)
    for k in range(3):
        for t in range(triangles.shape[0]):
            v = triangles[t, k]
            if not good[k, t]:
                bad[v] = True
            turn[v] += angle[k, t]
    star = np.zeros(n_vertices, dtype=np.bool_)
    for v in range(n_vertices):
        star[v] = (not bad[v]) and abs(turn[v] - 2.0 * np.pi) < 1e-9
    return star


def flat_stars(vertices: np.ndarray, triangles: np.ndarray, raw, normal, solid) -> np.ndarray:
    """(V,) True where the vertex's triangles, seen along their mean normal, each face it
    (normal within 84 degrees) and wind once around it (corner angles positive, adding up to
    one turn). Then two of them meet only at the vertex or a shared edge: their projections
    lie in disjoint sectors and each projects one to one. That settles most neighbour pairs
    before any narrow-phase test."""
    n = len(vertices)
    axis = _vertex_axes(triangles, raw, n)
    angle = np.empty((3, len(triangles)))
    good = np.empty((3, len(triangles)), dtype=np.bool_)
    _corner_angles(vertices, triangles, normal, solid, axis, angle, good)
    return _star_flags(triangles, angle, good, n)


# -- broad phase: a bounding-volume hierarchy over the Morton order ------------------------


@jit()
def _spread(v):  # pragma: no cover
    """The low 16 bits of v, two zero bits after each (one coordinate of a Morton code)."""
    x = np.uint64(v) & np.uint64(0xFFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x0C30C30C30C3)
    x = (x | (x << np.uint64(2))) & np.uint64(0x249249249249)
    return x


@jit()
def _radix_order(codes):  # pragma: no cover
    """Stable order of 48-bit `codes`: least significant digit first, a byte a pass, codes
    carried with their positions (sequential reads, 256 write streams: cache-friendly), and
    a pass skipped where every code has the same byte."""
    n = len(codes)
    count = np.zeros((6, 257), dtype=np.int64)
    for k in range(n):
        c = codes[k]
        for d in range(6):
            count[d, ((c >> np.uint64(8 * d)) & np.uint64(0xFF)) + 1] += 1
    keys, order = codes.copy(), np.arange(n)
    spare_keys, spare = np.empty_like(keys), np.empty_like(order)
    for d in range(6):
        if count[d].max() == n:
            continue  # one byte value for all: the pass would not move anything
        for b in range(256):
            count[d, b + 1] += count[d, b]
        shift = np.uint64(8 * d)
        for k in range(n):
            b = (keys[k] >> shift) & np.uint64(0xFF)
            at = count[d, b]
            spare_keys[at] = keys[k]
            spare[at] = order[k]
            count[d, b] = at + 1
        keys, spare_keys = spare_keys, keys
        order, spare = spare, order
    return order


@jit(parallel=True)
def _morton_codes(lo, hi, ids, cmin, cmax):  # pragma: no cover
    """Morton codes (16 bits an axis) of the box centres of triangles `ids`."""
    codes = np.empty(len(ids), dtype=np.uint64)
    for k in prange(len(ids)):
        t = ids[k]
        code = np.uint64(0)
        for a in range(3):
            span = cmax[a] - cmin[a]
            c = 0.5 * (lo[t, a] + hi[t, a])
            q = 0 if not span > 0 else min(int((c - cmin[a]) / span * 65535.0), 65535)
            code |= _spread(max(q, 0)) << np.uint64(a)
        codes[k] = code
    return codes


@jit(parallel=True)
def build_tree(lo, hi, solid, leaf):  # pragma: no cover
    """The hierarchy of the solid boxes (lo, hi (T, 3)): `order` (N,) the solid triangles
    along a Morton curve of their box centres; their boxes in that order (N, 6) (lo xyz, hi
    xyz); and the node boxes (M, 6), level by level from the leaves (`leaf` boxes each, level
    0) up to the root, level l's nodes at first[l]:first[l + 1], node k of level l holding
    order positions [k leaf 2^l, (k + 1) leaf 2^l)."""
    n = lo.shape[0]
    active = 0
    cmin = np.full(3, np.inf)
    cmax = np.full(3, -np.inf)
    for t in range(n):
        if solid[t]:
            active += 1
            for a in range(3):
                c = 0.5 * (lo[t, a] + hi[t, a])
                cmin[a] = min(cmin[a], c)
                cmax[a] = max(cmax[a], c)
    ids = np.empty(active, dtype=np.int64)
    k = 0
    for t in range(n):
        if solid[t]:
            ids[k] = t
            k += 1
    codes = _morton_codes(lo, hi, ids, cmin, cmax)
    order = ids[_radix_order(codes)]
    boxes = np.empty((active, 6))
    for p in prange(active):
        for a in range(3):
            boxes[p, a] = lo[order[p], a]
            boxes[p, a + 3] = hi[order[p], a]
    counts = [max(1, (active + leaf - 1) // leaf)]
    while counts[-1] > 1:
        counts.append((counts[-1] + 1) // 2)
    first = np.zeros(len(counts) + 1, dtype=np.int64)
    for level in range(len(counts)):
        first[level + 1] = first[level] + counts[level]
    nodes = np.empty((first[-1], 6))
    nodes[:, :3] = np.inf
    nodes[:, 3:] = -np.inf
    for node in prange(counts[0]):
        for p in range(node * leaf, min((node + 1) * leaf, active)):
            for a in range(3):
                nodes[node, a] = min(nodes[node, a], boxes[p, a])
                nodes[node, a + 3] = max(nodes[node, a + 3], boxes[p, a + 3])
    for level in range(1, len(counts)):
        for node in range(counts[level]):
            here = first[level] + node
            for child in (2 * node, 2 * node + 1):
                if child < counts[level - 1]:
                    below = first[level - 1] + child
                    for a in range(3):
                        nodes[here, a] = min(nodes[here, a], nodes[below, a])
                        nodes[here, a + 3] = max(nodes[here, a + 3], nodes[below, a + 3])
    return order, boxes, nodes, first


# -- narrow phase: the numpy detector's tests, one pair at a time --------------------------


@jit()
def _corner(vertices, triangles, t, k, out):  # pragma: no cover
    v = triangles[t, k]
    out[k, 0], out[k, 1], out[k, 2] = vertices[v, 0], vertices[v, 1], vertices[v, 2]


@jit()
def _edge_lines(verts, corners, nx, ny, nz, line):  # pragma: no cover
    """Inward unit in-plane normals of a triangle's edges k = (k, k+1) and their offsets,
    line[4 k: 4 k + 4], from its corners (vertex ids into `verts`) and unit normal."""
    for k in range(3):
        v, w = corners[k], corners[(k + 1) % 3]
        ex = verts[w, 0] - verts[v, 0]
        ey = verts[w, 1] - verts[v, 1]
        ez = verts[w, 2] - verts[v, 2]
        cx = ny * ez - nz * ey
        cy = nz * ex - nx * ez
        cz = nx * ey - ny * ex
        size = 1.0 / max(math.sqrt(cx * cx + cy * cy + cz * cz), 1e-300)
        cx, cy, cz = cx * size, cy * size, cz * size
        line[4 * k], line[4 * k + 1], line[4 * k + 2] = cx, cy, cz
        line[4 * k + 3] = cx * verts[v, 0] + cy * verts[v, 1] + cz * verts[v, 2]


@jit()
def _near_zero(d, tol):  # pragma: no cover
    return 0.0 if abs(d) <= tol else d


@jit()
def _straddles3(d0, d1, d2, shared):  # pragma: no cover
    """False where a triangle's corners (distances d0..d2 to the other's plane) lie on one
    side of it, touching it at most at the shared vertex."""
    one_side = (d0 >= 0 and d1 >= 0 and d2 >= 0) or (d0 <= 0 and d1 <= 0 and d2 <= 0)
    zeros = (d0 == 0) + (d1 == 0) + (d2 == 0)
    return not (one_side and zeros <= shared)


@jit()
def _crossing(lo, hi, p0, p1, d0, d1):  # pragma: no cover
    """The interval (lo, hi) grown by where edge p0-p1 (distances d0, d1) crosses the plane."""
    if d0 * d1 < 0:
        t = d0 / (d0 - d1)
        v = p0 + (p1 - p0) * t
        return min(lo, v), max(hi, v)
    return lo, hi


@jit()
def _interval3(p0, p1, p2, d0, d1, d2):  # pragma: no cover
    """Where a triangle meets the other's plane, along the planes' common line: its corners
    along the line p0..p2 and their distances to the plane d0..d2."""
    lo, hi = np.inf, -np.inf
    if d0 == 0:
        lo, hi = min(lo, p0), max(hi, p0)
    if d1 == 0:
        lo, hi = min(lo, p1), max(hi, p1)
    if d2 == 0:
        lo, hi = min(lo, p2), max(hi, p2)
    lo, hi = _crossing(lo, hi, p0, p1, d0, d1)
    lo, hi = _crossing(lo, hi, p1, p2, d1, d2)
    return _crossing(lo, hi, p2, p0, d2, d0)


@jit()
def _distances(line, pts, out):  # pragma: no cover
    """out[k, j]: in-plane distance of pts[j] inside edge line k of `line` (a triangle's
    `_edge_lines`; negative: outside)."""
    for k in range(3):
        for j in range(3):
            m = 4 * k
            out[k, j] = (
                line[m] * pts[j, 0] + line[m + 1] * pts[j, 1] + line[m + 2] * pts[j, 2]
            ) - line[m + 3]


@jit()
def _cone_separated(dist, own, other, own_apex, other_apex, tol):  # pragma: no cover
    """Does a line along one of own's two edges at the shared vertex separate the triangles?"""
    for k in range(3):
        starts, ends = k == own_apex, (k + 1) % 3 == own_apex
        if not (starts or ends):
            continue
        sign = 1.0 if starts else -1.0
        ex = (own[(k + 1) % 3, 0] - own[k, 0]) * sign
        ey = (own[(k + 1) % 3, 1] - own[k, 1]) * sign
        ez = (own[(k + 1) % 3, 2] - own[k, 2]) * sign
        every = True
        for j in range(3):
            if j == other_apex:
                continue
            d = dist[k, j]
            clear = d < -tol
            if not clear and abs(d) <= tol:
                rx = other[j, 0] - own[own_apex, 0]
                ry = other[j, 1] - own[own_apex, 1]
                rz = other[j, 2] - own[own_apex, 2]
                clear = (ex * rx + ey * ry + ez * rz) < 0
            if not clear:
                every = False
                break
        if every:
            return True
    return False


@jit()
def narrow(vertices, triangles, planes, i, j, tol, a, b, work, lines):  # pragma: no cover
    """0: triangles i and j (planes (T, 4): unit normal, offset) do not intersect beyond
    shared vertices; 1: they cross or touch; 2: they lie flat on each other (coplanar).
    Pairs at a flat star are settled before (`_star_neighbours`).
    `a`, `b` (3, 3), `work` (16, 3) and `lines` (2, 12) are scratch: the edge lines of a
    coplanar pair are computed when one is met (few are; stored per triangle they were a
    third of the search's memory)."""
    shared = 0
    a_hit = 0  # bit r: a's corner r is one of b's
    b_hit = 0
    for r in range(3):
        for c in range(3):
            if triangles[i, r] == triangles[j, c]:
                shared += 1
                a_hit |= 1 << r
                b_hit |= 1 << c
    if shared >= 3:
        return 1 if shared == 3 else 0
    if shared == 2:
        for k in range(3):
            _corner(vertices, triangles, i, k, a)
            _corner(vertices, triangles, j, k, b)
        a_own = 0
        while (a_hit >> a_own) & 1:
            a_own += 1
        b_own = 0
        while (b_hit >> b_own) & 1:
            b_own += 1
        da = (
            planes[i, 0] * b[b_own, 0] + planes[i, 1] * b[b_own, 1] + planes[i, 2] * b[b_own, 2]
        ) - planes[i, 3]
        db = (
            planes[j, 0] * a[a_own, 0] + planes[j, 1] * a[a_own, 1] + planes[j, 2] * a[a_own, 2]
        ) - planes[j, 3]
        if not (abs(da) <= tol and abs(db) <= tol):
            return 0
        p, q = (a_own + 1) % 3, (a_own + 2) % 3
        ex, ey, ez = a[q, 0] - a[p, 0], a[q, 1] - a[p, 1], a[q, 2] - a[p, 2]
        fx, fy, fz = a[a_own, 0] - a[p, 0], a[a_own, 1] - a[p, 1], a[a_own, 2] - a[p, 2]
        gx, gy, gz = b[b_own, 0] - a[p, 0], b[b_own, 1] - a[p, 1], b[b_own, 2] - a[p, 2]
        c1x, c1y, c1z = ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx
        c2x, c2y, c2z = ey * gz - ez * gy, ez * gx - ex * gz, ex * gy - ey * gx
        return 2 if (c1x * c2x + c1y * c2y + c1z * c2z) > 0 else 0
    # Scalars from here (registers, not scratch arrays): b's corners against a's plane first,
    # the test that rejects most pairs.
    n1x, n1y, n1z, o1 = planes[i, 0], planes[i, 1], planes[i, 2], planes[i, 3]
    v = triangles[j, 0]
    bx0, by0, bz0 = vertices[v, 0], vertices[v, 1], vertices[v, 2]
    v = triangles[j, 1]
    bx1, by1, bz1 = vertices[v, 0], vertices[v, 1], vertices[v, 2]
    v = triangles[j, 2]
    bx2, by2, bz2 = vertices[v, 0], vertices[v, 1], vertices[v, 2]
    e0 = _near_zero(((n1x * bx0 + n1y * by0) + n1z * bz0) - o1, tol)
    e1 = _near_zero(((n1x * bx1 + n1y * by1) + n1z * bz1) - o1, tol)
    e2 = _near_zero(((n1x * bx2 + n1y * by2) + n1z * bz2) - o1, tol)
    if not _straddles3(e0, e1, e2, shared):
        return 0
    n2x, n2y, n2z, o2 = planes[j, 0], planes[j, 1], planes[j, 2], planes[j, 3]
    v = triangles[i, 0]
    ax0, ay0, az0 = vertices[v, 0], vertices[v, 1], vertices[v, 2]
    v = triangles[i, 1]
    ax1, ay1, az1 = vertices[v, 0], vertices[v, 1], vertices[v, 2]
    v = triangles[i, 2]
    ax2, ay2, az2 = vertices[v, 0], vertices[v, 1], vertices[v, 2]
    f0 = _near_zero(((n2x * ax0 + n2y * ay0) + n2z * az0) - o2, tol)
    f1 = _near_zero(((n2x * ax1 + n2y * ay1) + n2z * az1) - o2, tol)
    f2 = _near_zero(((n2x * ax2 + n2y * ay2) + n2z * az2) - o2, tol)
    if not _straddles3(f0, f1, f2, shared):
        return 0
    coplanar = f0 == 0 and f1 == 0 and f2 == 0 and e0 == 0 and e1 == 0 and e2 == 0
    if not coplanar:
        dx = n1y * n2z - n1z * n2y
        dy = n1z * n2x - n1x * n2z
        dz = n1x * n2y - n1y * n2x
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / length, dy / length, dz / length
        lo1, hi1 = _interval3(
            (ax0 * dx + ay0 * dy) + az0 * dz,
            (ax1 * dx + ay1 * dy) + az1 * dz,
            (ax2 * dx + ay2 * dy) + az2 * dz,
            f0,
            f1,
            f2,
        )
        lo2, hi2 = _interval3(
            (bx0 * dx + by0 * dy) + bz0 * dz,
            (bx1 * dx + by1 * dy) + bz1 * dz,
            (bx2 * dx + by2 * dy) + bz2 * dz,
            e0,
            e1,
            e2,
        )
        overlap = min(hi1, hi2) - max(lo1, lo2)
        hit = overlap > tol if shared == 1 else overlap >= -tol
        return 1 if hit else 0
    for k in range(3):
        _corner(vertices, triangles, i, k, a)
        _corner(vertices, triangles, j, k, b)
    da, db = work[10:13], work[13:16]
    _edge_lines(vertices, triangles[i], planes[i, 0], planes[i, 1], planes[i, 2], lines[0])
    _edge_lines(vertices, triangles[j], planes[j, 0], planes[j, 1], planes[j, 2], lines[1])
    _distances(lines[0], b, da)  # b's corners against a's edges
    _distances(lines[1], a, db)
    if shared == 0:
        for k in range(3):
            if da[k, 0] < -tol and da[k, 1] < -tol and da[k, 2] < -tol:
                return 0
            if db[k, 0] < -tol and db[k, 1] < -tol and db[k, 2] < -tol:
                return 0
        return 2
    ia = 0
    while not (a_hit >> ia) & 1:
        ia += 1
    ib = 0
    while not (b_hit >> ib) & 1:
        ib += 1
    if _cone_separated(da, a, b, ia, ib, tol) or _cone_separated(db, b, a, ib, ia, tol):
        return 0
    return 2


# -- both phases ---------------------------------------------------------------------------


@jit(parallel=True)
def reorder(order, triangles, vertices, star, normal, offset):  # pragma: no cover
    """The triangles in search order (N, 3), their vertices renumbered by first use and
    copied in that order (with their star flags), and their planes (N, 4): normal, offset.
    Neighbours in space then sit near each other in memory."""
    n = len(order)
    new = np.full(len(vertices), -1, dtype=np.int64)
    tris = np.empty((n, 3), dtype=np.int64)
    count = 0
    for p in range(n):  # numbering by first use: one pass in order
        t = order[p]
        for k in range(3):
            v = triangles[t, k]
            if new[v] < 0:
                new[v] = count
                count += 1
            tris[p, k] = new[v]
    verts = np.empty((count, 3))
    stars = np.empty(count, dtype=np.bool_)
    for v in prange(len(vertices)):
        if new[v] >= 0:
            for a in range(3):
                verts[new[v], a] = vertices[v, a]
            stars[new[v]] = star[v]
    planes = np.empty((n, 4))
    for p in prange(n):
        t = order[p]
        for a in range(3):
            planes[p, a] = normal[t, a]
        planes[p, 3] = offset[t]
    return tris, verts, stars, planes


@jit()
def _apart(a, p, b, q):  # pragma: no cover
    """Boxes a[p] and b[q] (lo xyz, hi xyz) do not overlap."""
    return (
        a[p, 0] > b[q, 3]
        or b[q, 0] > a[p, 3]
        or a[p, 1] > b[q, 4]
        or b[q, 1] > a[p, 4]
        or a[p, 2] > b[q, 5]
        or b[q, 2] > a[p, 5]
    )


@jit()
def _off_plane(planes, p, boxes, q, tol):  # pragma: no cover
    """Box q lies wholly on one side of triangle p's plane, clear of it by more than twice
    `tol` (and rounding): then so do its triangle's corners, and the pair test would reject
    it. Decided from the box alone, without reading the triangle's corners."""
    dist, reach = -planes[p, 3], 0.0
    for a in range(3):
        half = 0.5 * (boxes[q, a + 3] - boxes[q, a])
        dist += planes[p, a] * (boxes[q, a] + half)
        reach += abs(planes[p, a]) * half
    margin = 2.0 * tol + 1e-12 * (abs(planes[p, 3]) + reach + abs(dist))
    return abs(dist) - reach > margin


@jit()
def _star_neighbours(triangles, star, i, j):  # pragma: no cover
    """Triangles i and j share one or two vertices, one of them a flat star's: then they
    meet only there (see `flat_stars`), as `narrow` would find; decided from the vertex ids
    alone, the test most candidate pairs of a clean mesh end at."""
    shared = 0
    starred = False
    for r in range(3):
        v = triangles[i, r]
        if v == triangles[j, 0] or v == triangles[j, 1] or v == triangles[j, 2]:
            shared += 1
            starred = starred or star[v]
    return starred and shared < 3


@jit()
def _children(first_node, level, node):  # pragma: no cover
    """The first child of node (level > 0) and whether it has a second."""
    return 2 * node, 2 * node + 1 < first_node[level] - first_node[level - 1]


@jit()
def _push_own(stack, depth, first_node, level, node):  # pragma: no cover
    """Push a node's boxes among themselves as its children's pairs (c0-c1, c1-c1, c0-c0);
    the new depth."""
    c0, two = _children(first_node, level, node)
    if two:
        stack[depth] = (level - 1, c0, level - 1, c0 + 1)
        stack[depth + 1] = (level - 1, c0 + 1, level - 1, c0 + 1)
        depth += 2
    stack[depth] = (level - 1, c0, level - 1, c0)
    return depth + 1


@jit()
def _push_across(stack, depth, first_node, la, ka, lb, kb):  # pragma: no cover
    """Push two nodes' boxes against each other as the higher node's children against the
    other; the new depth."""
    if la >= lb:
        c0, two = _children(first_node, la, ka)
        if two:
            stack[depth] = (la - 1, c0 + 1, lb, kb)
            depth += 1
        stack[depth] = (la - 1, c0, lb, kb)
    else:
        c0, two = _children(first_node, lb, kb)
        if two:
            stack[depth] = (la, ka, lb - 1, c0 + 1)
            depth += 1
        stack[depth] = (la, ka, lb - 1, c0)
    return depth + 1


@jit()
def plan(nodes, first_node, grain):  # pragma: no cover
    """The search cut into tasks (K, 4) (level a, node a, level b, node b: node a's boxes
    among themselves when it is b, else against b's) no higher than level `grain`, in a fixed
    order: the walk of the hierarchy from the root down to them, node pairs apart dropped."""
    top = len(first_node) - 2
    stack = np.empty((4 * top + 16, 4), dtype=np.int64)
    tasks = []
    stack[0] = (top, 0, top, 0)
    depth = 1
    while depth > 0:
        depth -= 1
        la, ka, lb, kb = stack[depth, 0], stack[depth, 1], stack[depth, 2], stack[depth, 3]
        if la == lb and ka == kb:
            if la <= grain:
                tasks.append((la, ka, lb, kb))
                continue
            depth = _push_own(stack, depth, first_node, la, ka)
            continue
        if _apart(nodes, first_node[la] + ka, nodes, first_node[lb] + kb):
            continue
        if max(la, lb) <= grain:
            tasks.append((la, ka, lb, kb))
            continue
        depth = _push_across(stack, depth, first_node, la, ka, lb, kb)
    out = np.empty((len(tasks), 4), dtype=np.int64)
    for t in range(len(tasks)):
        out[t, 0], out[t, 1], out[t, 2], out[t, 3] = tasks[t]
    return out


@jit(parallel=True)
def run_search(
    vertices,
    triangles,
    planes,
    star,
    order,
    boxes,
    nodes,
    first_node,
    leaf,
    query,
    tol,
    tasks,
    bounds,
    chunks,
    capacity,
    out,
    kind,
    found,
    examined,
    limit,
    first,
    resume,
):  # pragma: no cover
    """Every intersecting pair, task by task (see `plan`): chunk c (of `chunks`) runs tasks
    resume[c]:bounds[c+1], each a walk down two subtrees of the hierarchy at once that drops
    node pairs whose boxes are apart, down to pairs of leaves, whose boxes it pairs (each pair
    of boxes is met once: in the walk of its lowest common ancestor). It writes up to
    `capacity` pairs (i < j) to out[slot] (len(chunks), cap, 2) and their kinds (1 crossing
    or touching, 2 coplanar) to kind[slot]; found[c] counts them. A task that finds no room
    is left: resume[c] says where to go on (bounds[c+1]: done), with room elsewhere.
    examined[c] counts the candidate pairs (boxes overlapping). A chunk stops once it examined
    `limit` (>= 0) candidates (examined[c] is then -1 - that), or, with `first`, at its first
    pair or once a chunk before it found one (the lowest chunk with a pair is never stopped
    early, so the pair reported does not depend on the schedule). With `query` (T,) not
    empty (in search order), only pairs with a query triangle count. Triangles, planes, stars
    and vertices are `reorder`'s: indexed by search position; pairs are written as triangle ids."""
    use_query = len(query) > 0
    total = len(order)
    for slot in prange(len(chunks)):
        c = chunks[slot]
        a = np.empty((3, 3))
        b = np.empty((3, 3))
        work = np.empty((16, 3))
        lines = np.empty((2, 12))
        stack = np.empty((4 * len(first_node) + 16, 4), dtype=np.int64)
        n_found = 0
        n_seen = 0
        stop = False
        full = False
        done = bounds[c + 1]
        for task in range(resume[c], bounds[c + 1]):
            if full:
                break
            at_start = n_found
            if first:
                for e in range(c):
                    if found[e] > 0:
                        stop = True
            if stop:
                break
            stack[0] = tasks[task]
            depth = 1
            while depth > 0 and not stop:
                depth -= 1
                la, ka, lb, kb = stack[depth, 0], stack[depth, 1], stack[depth, 2], stack[depth, 3]
                same = la == lb and ka == kb
                if same and la > 0:
                    depth = _push_own(stack, depth, first_node, la, ka)
                    continue
                if not same:
                    if _apart(nodes, first_node[la] + ka, nodes, first_node[lb] + kb):
                        continue
                    if la > 0 or lb > 0:
                        depth = _push_across(stack, depth, first_node, la, ka, lb, kb)
                        continue
                # two leaves (or one leaf with itself): their boxes
                a1 = min((ka + 1) * leaf, total)
                b1 = min((kb + 1) * leaf, total)
                for p in range(ka * leaf, a1):
                    if stop:
                        break
                    for q in range(p + 1 if same else kb * leaf, b1):
                        if _apart(boxes, p, boxes, q):
                            continue
                        if use_query and not (query[p] or query[q]):
                            continue
                        if limit >= 0 and n_seen >= limit:
                            stop = True
                            break
                        n_seen += 1
                        if _star_neighbours(triangles, star, p, q):
                            continue
                        if _off_plane(planes, p, boxes, q, tol) or _off_plane(
                            planes, q, boxes, p, tol
                        ):
                            continue
                        k = narrow(vertices, triangles, planes, p, q, tol, a, b, work, lines)
                        if k:
                            if n_found == capacity:  # no room: this task again, with room
                                full, stop, done, n_found = True, True, task, at_start
                                break
                            i, j = order[p], order[q]
                            out[slot, n_found, 0] = min(i, j)
                            out[slot, n_found, 1] = max(i, j)
                            kind[slot, n_found] = k
                            n_found += 1
                            if first:
                                found[c] = n_found  # seen by the chunks after it
                                stop = True
                                break
        found[c] = n_found
        resume[c] = done
        examined[c] = -n_seen - 1 if stop and limit >= 0 and n_seen >= limit else n_seen


def threads() -> int:
    """Threads the parallel kernels use."""
    return numba.get_num_threads()


# -- regions -------------------------------------------------------------------------------


@jit()
def _root(parent, f):  # pragma: no cover
    while parent[f] != f:
        parent[f] = parent[parent[f]]  # path halving
        f = parent[f]
    return f


@jit()
def contact_regions(n_faces, pairs, kinds, tri_face, triangles, vertices):  # pragma: no cover
    """Faces in contact grouped: union-find over the faces of the triangle `pairs` (P, 2).
    Per face its region (F,) (-1: in none), regions numbered by their smallest face; per
    region its face count, pair count, whether some pair of it lies flat on each other (kind
    2), its box (R, 6) and its smallest face."""
    parent = np.arange(n_faces)
    involved = np.zeros(n_faces, dtype=np.bool_)
    for k in range(len(pairs)):
        fa, fb = tri_face[pairs[k, 0]], tri_face[pairs[k, 1]]
        involved[fa] = True
        involved[fb] = True
        ra, rb = _root(parent, fa), _root(parent, fb)
        if ra < rb:
            parent[rb] = ra
        elif rb < ra:
            parent[ra] = rb
    label = np.full(n_faces, -1, dtype=np.int64)
    region_of = np.full(n_faces, -1, dtype=np.int64)
    smallest = np.empty(n_faces, dtype=np.int64)
    count = 0
    for f in range(n_faces):
        if involved[f]:
            r = _root(parent, f)
            if region_of[r] < 0:
                region_of[r] = count
                smallest[count] = f
                count += 1
            label[f] = region_of[r]
    faces = np.zeros(count, dtype=np.int64)
    n_pairs = np.zeros(count, dtype=np.int64)
    flat = np.zeros(count, dtype=np.bool_)
    box = np.empty((count, 6))
    box[:, :3] = np.inf
    box[:, 3:] = -np.inf
    for f in range(n_faces):
        if label[f] >= 0:
            faces[label[f]] += 1
    for k in range(len(pairs)):
        r = label[tri_face[pairs[k, 0]]]
        n_pairs[r] += 1
        if kinds[k] == 2:
            flat[r] = True
    for t in range(len(triangles)):
        r = label[tri_face[t]]
        if r >= 0:
            for c in range(3):
                v = triangles[t, c]
                for a in range(3):
                    box[r, a] = min(box[r, a], vertices[v, a])
                    box[r, a + 3] = max(box[r, a + 3], vertices[v, a])
    return label, faces, n_pairs, flat, box, smallest[:count].copy()
