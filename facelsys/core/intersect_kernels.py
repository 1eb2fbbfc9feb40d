"""Compiled kernels of the self-intersection detector (numba): triangle frames, flat stars, and
the broad and narrow phases in one pass, so no candidate pair is ever stored.

Why compiled: the detector's work is per candidate pair — tens per triangle, 500M on a 10M
triangle result whose walls meet flat —, and in numpy every pair costs a dozen gathers and
temporaries (the numpy detector took 667 s and 9.5 GB there). Here each probe triangle looks
up its neighbourhood in a hashed grid and tests each box it overlaps at once, in registers.

Arithmetic is the numpy detector's, operation for operation (no fused multiply-add, no fast
math), so the same pairs are found; `tests/test_intersect_kernels.py` checks that against the
numpy detector kept in tests/ as an oracle.

Broad phase — a loose hierarchical grid: levels a factor 4 apart; a triangle goes to the level
whose cell size s its largest box extent does not exceed and is stored once, in the cell of its
box's lowest corner. A probe looks, at its own level and every coarser one, in the cells from
one before its lowest corner's to its highest corner's (at most 3 x 3 x 3): a stored box of
extent <= s that overlaps it starts there. Same-level pairs are kept from the lower triangle
id, others from the finer triangle: each pair once. Cells are found by open-addressing hashing
and numbered by first appearance, so entries lie in the mesh's own (mostly spatial) order.

Parallel: probes are cut into chunks processed in any order, each writing its own slice; the
answer is the chunks' slices in chunk order, so it does not depend on the thread count or on
the schedule.

Importing this module imports numba (about 0.3 s): facelsys.core.intersect imports it lazily,
on the first search. `@njit(cache=True)` keeps the compiled code (beside this file, or in
numba's user-wide cache, or NUMBA_CACHE_DIR); where no cache can be written (a read-only
install without a writable home) the kernels are compiled in memory on each first call.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

LEVEL_RATIO = 4.0  # cell sizes of consecutive grid levels
FINEST_CELL = 2.0**-36  # of the diagonal: smaller triangles share the finest level
CELL_SLACK = 1.0 + 2.0**-10  # cells a little larger than their level's largest box: rounding
NO_CELL = -1


def _jit(parallel: bool = False):
    """njit with an on-disk cache where numba can write one, in memory where it cannot."""

    def wrap(function):
        try:
            return njit(cache=True, parallel=parallel, nogil=True)(function)
        except RuntimeError:  # numba: "cannot cache function ...: no locator available"
            return njit(cache=False, parallel=parallel, nogil=True)(function)

    return wrap


# -- frames --------------------------------------------------------------------------------


@_jit(parallel=True)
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


@_jit()
def _vertex_sums(triangles, raw, n_vertices):  # pragma: no cover
    """(V, 3) sums of the raw normals of each vertex's triangles, corner-major (as
    np.bincount over the corners adds them)."""
    sums = np.zeros((n_vertices, 3))
    for k in range(3):
        for t in range(triangles.shape[0]):
            v = triangles[t, k]
            for a in range(3):
                sums[v, a] += raw[t, a]
    return sums


@_jit(parallel=True)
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


@_jit()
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
    sums = _vertex_sums(triangles, raw, n)
    size = 1.0 / np.maximum(
        np.sqrt(sums[:, 0] * sums[:, 0] + sums[:, 1] * sums[:, 1] + sums[:, 2] * sums[:, 2]),
        1e-300,
    )
    axis = sums * size[:, None]
    angle = np.empty((3, len(triangles)))
    good = np.empty((3, len(triangles)), dtype=np.bool_)
    _corner_angles(vertices, triangles, normal, solid, axis, angle, good)
    return _star_flags(triangles, angle, good, n)


# -- broad phase: the loose grid -----------------------------------------------------------


@_jit()
def _hash(m, x, y, z, mask):  # pragma: no cover
    h = (
        np.uint64(x) * np.uint64(0x9E3779B97F4A7C15)
        + np.uint64(y) * np.uint64(0xC2B2AE3D27D4EB4F)
        + np.uint64(z) * np.uint64(0x165667B19E3779F9)
        + np.uint64(m) * np.uint64(0x27D4EB2F165667C5)
    )
    h ^= h >> np.uint64(31)
    return np.int64(h & np.uint64(mask))


@_jit()
def build_grid(lo, hi, solid):  # pragma: no cover
    """The loose grid of the solid boxes (lo, hi (T, 3)): per triangle its level (-1: not
    solid); the cells' hash table (keys (M, 4): level and cell, ids (M,)); the
    entries grouped by cell (`order`, cells numbered by first appearance, cell c holding
    order[start[c]:start[c+1]]); the level's cell sizes and the origin."""
    n = lo.shape[0]
    origin = np.full(3, np.inf)
    far = np.full(3, -np.inf)
    top = 0.0
    count = 0
    for t in range(n):
        if solid[t]:
            count += 1
            e = 0.0
            for a in range(3):
                origin[a] = min(origin[a], lo[t, a])
                far[a] = max(far[a], hi[t, a])
                e = max(e, hi[t, a] - lo[t, a])
            top = max(top, e)
    level = np.full(n, -1, dtype=np.int64)
    if count == 0:
        top = 1.0
        origin[:] = 0.0
        far[:] = 0.0
    if top <= 0.0:
        top = 1.0
    diagonal = math.sqrt(
        (far[0] - origin[0]) ** 2 + (far[1] - origin[1]) ** 2 + (far[2] - origin[2]) ** 2
    )
    finest = max(0, int(math.log(top / max(diagonal * FINEST_CELL, 1e-300)) / math.log(4.0)))
    sizes = np.empty(finest + 1)
    for m in range(finest + 1):
        sizes[m] = top / LEVEL_RATIO**m * CELL_SLACK
    size = 1
    while size < 2 * count + 2:
        size *= 2
    mask = size - 1
    keys = np.zeros((size, 4), dtype=np.int64)
    ids = np.full(size, NO_CELL, dtype=np.int64)
    cell_of = np.full(n, NO_CELL, dtype=np.int64)
    n_cells = 0
    for t in range(n):
        if not solid[t]:
            continue
        e = max(max(hi[t, 0] - lo[t, 0], hi[t, 1] - lo[t, 1]), hi[t, 2] - lo[t, 2])
        ratio = max(top / max(e, 1e-300), 1.0)
        m = min(math.floor(math.log(ratio) / math.log(LEVEL_RATIO)), finest)
        level[t] = m
        s = sizes[m]
        x = np.int64(math.floor((lo[t, 0] - origin[0]) / s)) + 1
        y = np.int64(math.floor((lo[t, 1] - origin[1]) / s)) + 1
        z = np.int64(math.floor((lo[t, 2] - origin[2]) / s)) + 1
        h = _hash(m, x, y, z, mask)
        while True:
            c = ids[h]
            if c == NO_CELL:
                ids[h] = n_cells
                keys[h, 0], keys[h, 1], keys[h, 2], keys[h, 3] = m, x, y, z
                cell_of[t] = n_cells
                n_cells += 1
                break
            if keys[h, 0] == m and keys[h, 1] == x and keys[h, 2] == y and keys[h, 3] == z:
                cell_of[t] = c
                break
            h = (h + 1) & mask
    start = np.zeros(n_cells + 1, dtype=np.int64)
    for t in range(n):
        if cell_of[t] != NO_CELL:
            start[cell_of[t] + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(count, dtype=np.int64)
    for t in range(n):
        c = cell_of[t]
        if c != NO_CELL:
            order[fill[c]] = t
            fill[c] += 1
    present = np.zeros(finest + 1, dtype=np.bool_)
    for t in range(n):
        if level[t] >= 0:
            present[level[t]] = True
    return level, keys, ids, order, start, sizes, origin, present


@_jit()
def _lookup(keys, ids, m, x, y, z):  # pragma: no cover
    mask = len(ids) - 1
    h = _hash(m, x, y, z, mask)
    while True:
        c = ids[h]
        if c == NO_CELL:
            return NO_CELL
        if keys[h, 0] == m and keys[h, 1] == x and keys[h, 2] == y and keys[h, 3] == z:
            return c
        h = (h + 1) & mask


# -- narrow phase: the numpy detector's tests, one pair at a time --------------------------


@_jit()
def _corner(vertices, triangles, t, k, out):  # pragma: no cover
    v = triangles[t, k]
    out[k, 0], out[k, 1], out[k, 2] = vertices[v, 0], vertices[v, 1], vertices[v, 2]


@_jit()
def _edge_lines(tri, nx, ny, nz, m, mo):  # pragma: no cover
    """Inward unit in-plane normals m (3, 3) of a triangle's edges k = (k, k+1) and their
    offsets mo (3,), from its corners `tri` (3, 3) and unit normal."""
    for k in range(3):
        ex = tri[(k + 1) % 3, 0] - tri[k, 0]
        ey = tri[(k + 1) % 3, 1] - tri[k, 1]
        ez = tri[(k + 1) % 3, 2] - tri[k, 2]
        cx = ny * ez - nz * ey
        cy = nz * ex - nx * ez
        cz = nx * ey - ny * ex
        size = 1.0 / max(math.sqrt(cx * cx + cy * cy + cz * cz), 1e-300)
        cx, cy, cz = cx * size, cy * size, cz * size
        m[k, 0], m[k, 1], m[k, 2] = cx, cy, cz
        mo[k] = cx * tri[k, 0] + cy * tri[k, 1] + cz * tri[k, 2]


@_jit()
def _straddles(d, shared):  # pragma: no cover
    one_side = (d[0] >= 0 and d[1] >= 0 and d[2] >= 0) or (d[0] <= 0 and d[1] <= 0 and d[2] <= 0)
    zeros = (d[0] == 0) + (d[1] == 0) + (d[2] == 0)
    return not (one_side and zeros <= shared)


@_jit()
def _interval(proj, dist):  # pragma: no cover
    lo, hi = np.inf, -np.inf
    for k in range(3):
        if dist[k] == 0:
            lo, hi = min(lo, proj[k]), max(hi, proj[k])
    for i in range(3):
        j = (i + 1) % 3
        di, dj = dist[i], dist[j]
        if di * dj < 0:
            t = di / (di - dj)
            v = proj[i] + (proj[j] - proj[i]) * t
            lo, hi = min(lo, v), max(hi, v)
    return lo, hi


@_jit()
def _distances(m, mo, pts, out):  # pragma: no cover
    """out[k, j]: in-plane distance of pts[j] inside edge line k (negative: outside)."""
    for k in range(3):
        for j in range(3):
            out[k, j] = (m[k, 0] * pts[j, 0] + m[k, 1] * pts[j, 1] + m[k, 2] * pts[j, 2]) - mo[k]


@_jit()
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


@_jit()
def narrow(vertices, triangles, normal, offset, star, i, j, tol, a, b, work):  # pragma: no cover
    """0: triangles i and j do not intersect beyond shared vertices; 1: they cross or touch;
    2: they lie flat on each other (coplanar). `a`, `b` (3, 3) and `work` (16, 3) are
    scratch."""
    shared = 0
    a_hit = 0  # bit r: a's corner r is one of b's
    b_hit = 0
    for r in range(3):
        for c in range(3):
            if triangles[i, r] == triangles[j, c]:
                shared += 1
                a_hit |= 1 << r
                b_hit |= 1 << c
    if shared < 3:
        for r in range(3):
            if (a_hit >> r) & 1 and star[triangles[i, r]]:
                return 0
    if shared >= 3:
        return 1 if shared == 3 else 0
    for k in range(3):
        _corner(vertices, triangles, i, k, a)
        _corner(vertices, triangles, j, k, b)
    if shared == 2:
        a_own = 0
        while (a_hit >> a_own) & 1:
            a_own += 1
        b_own = 0
        while (b_hit >> b_own) & 1:
            b_own += 1
        da = (
            normal[i, 0] * b[b_own, 0] + normal[i, 1] * b[b_own, 1] + normal[i, 2] * b[b_own, 2]
        ) - offset[i]
        db = (
            normal[j, 0] * a[a_own, 0] + normal[j, 1] * a[a_own, 1] + normal[j, 2] * a[a_own, 2]
        ) - offset[j]
        if not (abs(da) <= tol and abs(db) <= tol):
            return 0
        p, q = (a_own + 1) % 3, (a_own + 2) % 3
        ex, ey, ez = a[q, 0] - a[p, 0], a[q, 1] - a[p, 1], a[q, 2] - a[p, 2]
        fx, fy, fz = a[a_own, 0] - a[p, 0], a[a_own, 1] - a[p, 1], a[a_own, 2] - a[p, 2]
        gx, gy, gz = b[b_own, 0] - a[p, 0], b[b_own, 1] - a[p, 1], b[b_own, 2] - a[p, 2]
        c1x, c1y, c1z = ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx
        c2x, c2y, c2z = ey * gz - ez * gy, ez * gx - ex * gz, ex * gy - ey * gx
        return 2 if (c1x * c2x + c1y * c2y + c1z * c2z) > 0 else 0
    d2 = work[0]
    d1 = work[1]
    for k in range(3):
        v = (normal[i, 0] * b[k, 0] + normal[i, 1] * b[k, 1]) + normal[i, 2] * b[k, 2]
        v -= offset[i]
        d2[k] = 0.0 if abs(v) <= tol else v
    if not _straddles(d2, shared):
        return 0
    for k in range(3):
        v = (normal[j, 0] * a[k, 0] + normal[j, 1] * a[k, 1]) + normal[j, 2] * a[k, 2]
        v -= offset[j]
        d1[k] = 0.0 if abs(v) <= tol else v
    if not _straddles(d1, shared):
        return 0
    coplanar = d1[0] == 0 and d1[1] == 0 and d1[2] == 0 and d2[0] == 0 and d2[1] == 0
    coplanar = coplanar and d2[2] == 0
    if not coplanar:
        n1x, n1y, n1z = normal[i, 0], normal[i, 1], normal[i, 2]
        n2x, n2y, n2z = normal[j, 0], normal[j, 1], normal[j, 2]
        dx = n1y * n2z - n1z * n2y
        dy = n1z * n2x - n1x * n2z
        dz = n1x * n2y - n1y * n2x
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / length, dy / length, dz / length
        pa = work[2]
        pb = work[3]
        for k in range(3):
            pa[k] = (a[k, 0] * dx + a[k, 1] * dy) + a[k, 2] * dz
            pb[k] = (b[k, 0] * dx + b[k, 1] * dy) + b[k, 2] * dz
        lo1, hi1 = _interval(pa, d1)
        lo2, hi2 = _interval(pb, d2)
        overlap = min(hi1, hi2) - max(lo1, lo2)
        hit = overlap > tol if shared == 1 else overlap >= -tol
        return 1 if hit else 0
    ma, mb, mao, mbo = work[2:5], work[5:8], work[8], work[9]
    _edge_lines(a, normal[i, 0], normal[i, 1], normal[i, 2], ma, mao)
    _edge_lines(b, normal[j, 0], normal[j, 1], normal[j, 2], mb, mbo)
    da, db = work[10:13], work[13:16]
    _distances(ma, mao, b, da)  # b's corners against a's edges
    _distances(mb, mbo, a, db)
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


@_jit(parallel=True)
def run_search(
    vertices,
    triangles,
    normal,
    offset,
    star,
    lo,
    hi,
    level,
    keys,
    ids,
    order,
    start,
    sizes,
    origin,
    present,
    query,
    tol,
    bounds,
    chunks,
    capacity,
    out,
    kind,
    found,
    examined,
    limit,
    first,
):  # pragma: no cover
    """Every intersecting pair, probe by probe: chunk c (of `chunks`) takes the probes
    order[bounds[c]:bounds[c+1]] and writes up to `capacity` pairs (i < j) to out[c] (C, cap,
    2) and their kinds (1 crossing or touching, 2 coplanar) to kind[c]; found[c] counts its
    pairs (beyond `capacity`: run it again with room), examined[c] its candidate pairs
    (boxes overlapping). A chunk stops once it examined `limit` (>= 0) candidates, or, with
    `first`, at its first pair or once a chunk before it found one (the lowest chunk with a
    pair is never stopped early, so the first pair reported does not depend on the
    schedule). With `query` (T,) not empty, only pairs with a query triangle count."""
    use_query = len(query) > 0
    for slot in prange(len(chunks)):
        c = chunks[slot]
        a = np.empty((3, 3))
        b = np.empty((3, 3))
        work = np.empty((16, 3))
        n_found = 0
        n_seen = 0
        stop = False
        for p in range(bounds[c], bounds[c + 1]):
            if stop:
                break
            if first and (p - bounds[c]) % 64 == 0:
                for e in range(c):
                    if found[e] > 0:
                        stop = True
                if stop:
                    break
            i = order[p]
            mi = level[i]
            for m in range(mi + 1):
                if stop:
                    break
                if not present[m]:
                    continue
                s = sizes[m]
                x0 = np.int64(math.floor((lo[i, 0] - origin[0]) / s))
                y0 = np.int64(math.floor((lo[i, 1] - origin[1]) / s))
                z0 = np.int64(math.floor((lo[i, 2] - origin[2]) / s))
                x1 = np.int64(math.floor((hi[i, 0] - origin[0]) / s)) + 1
                y1 = np.int64(math.floor((hi[i, 1] - origin[1]) / s)) + 1
                z1 = np.int64(math.floor((hi[i, 2] - origin[2]) / s)) + 1
                for z in range(z0, z1 + 1):
                    for y in range(y0, y1 + 1):
                        for x in range(x0, x1 + 1):
                            cell = _lookup(keys, ids, m, x, y, z)
                            if cell == NO_CELL:
                                continue
                            for q in range(start[cell], start[cell + 1]):
                                j = order[q]
                                if m == mi and j <= i:
                                    continue
                                if not (
                                    lo[i, 0] <= hi[j, 0]
                                    and lo[j, 0] <= hi[i, 0]
                                    and lo[i, 1] <= hi[j, 1]
                                    and lo[j, 1] <= hi[i, 1]
                                    and lo[i, 2] <= hi[j, 2]
                                    and lo[j, 2] <= hi[i, 2]
                                ):
                                    continue
                                if use_query and not (query[i] or query[j]):
                                    continue
                                if limit >= 0 and n_seen >= limit:
                                    stop = True
                                    break
                                n_seen += 1
                                k = narrow(
                                    vertices, triangles, normal, offset, star, i, j, tol, a, b, work
                                )
                                if k:
                                    if n_found < capacity:
                                        out[c, n_found, 0] = min(i, j)
                                        out[c, n_found, 1] = max(i, j)
                                        kind[c, n_found] = k
                                    n_found += 1
                                    if first:
                                        found[c] = n_found  # seen by the chunks after it
                                        stop = True
                                        break
                            if stop:
                                break
                        if stop:
                            break
                    if stop:
                        break
        found[c] = n_found
        examined[c] = n_seen
        if stop and limit >= 0 and n_seen >= limit:
            examined[c] = -n_seen - 1  # stopped by the limit: say so


def threads() -> int:
    """Threads the parallel kernels use."""
    return numba.get_num_threads()
