"""Self-intersection detection: which faces of a mesh cross, touch or lie flat on each other.

Topology guarantees a closed manifold, not an embedded one: a negative extrusion can poke
through the shape, two caps can land flat on each other. This module finds every such pair.

The search runs compiled (facelsys.core.intersect_kernels, numba): per triangle a frame (unit
normal, box), then a bounding-volume hierarchy over the Morton order of the boxes, walked two
subtrees at once, testing each overlapping pair of boxes as it is met. No candidate pair is
stored: memory is linear in the triangles and the pairs found, whatever the contacts. The
numpy grid below (levels a factor 4 apart in cell size, every box stored once at the level
its size fits) serves the thin-wall check, which joins boxes of two kinds.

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
  vertex separates them);
- at a vertex whose triangles, seen along their mean normal, wind once around it facing it
  (a flat star), neighbours cannot meet beyond what they share: settled without a test.
Triangles without area (no plane) are left out: the validator's `zero_area` check names them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from facelsys.base.arrays import distinct
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate

RELATIVE_TOLERANCE = 1e-10  # of the bounding-box diagonal
LEVEL_RATIO = 4.0  # cell sizes of consecutive grid levels
CELL_FACTOR = 0.5  # cell size over the largest box extent of its level (measured best)
FINEST_CELL = 2.0**-36  # of the diagonal: smaller triangles share the finest level
PAIR_CHUNK = 1 << 21  # candidate pairs held in memory at once
LEAF = 8  # boxes per leaf of the compiled search's hierarchy (4 and 16: 15-25 % slower)
TASK_LEVELS = 11  # the search cut into tasks of subtrees this many levels below the root
MAX_CHUNKS = 1024  # parallel work items (runs of tasks), each writing its own pairs
PAIRS_PER_PROBE = 2  # room per triangle for pairs found; a chunk that finds more runs again
CROSSING, FLAT = 1, 2  # kinds of a triangle pair: crossing or touching, coplanar contact


@dataclass
class PairBudget:
    """A cap on the candidate pairs (boxes overlapping) a search examines, beyond which it
    stops early: the grid costs O(T), but where thousands of boxes pile up the pairs grow as
    their square. `left` pairs may still be examined; `cut` is set once the search stopped
    for the cap: then the answer holds only the pairs found so far. A search with a budget
    runs on one thread, probes in a fixed order, so where it stops does not vary."""

    left: int
    cut: bool = False


@dataclass
class FoundCap:
    """A cap on the triangle pairs a search collects, for a report that must stay bounded
    where millions of faces touch: each of the search's chunks first stops at its share of
    `most`; while fewer than `most` are found in all, those that stopped go on with twice the
    room (so what is kept depends on the chunks alone, not on the thread count). A chunk
    keeps whole tasks only, so where one task holds more pairs than a chunk's room the
    search keeps a few times `most` (6.6x at most measured). `cut` is set when the search
    ended so, and the answer then holds only the pairs found until then."""

    most: int
    cut: bool = False


@dataclass(frozen=True)
class Intersections:
    """Intersecting face pairs of a mesh (`pairs` (K, 2), a < b, sorted; a == b for a face
    whose own triangles overlap), the triangle pairs behind them (`triangle_pairs` (P, 2),
    i < j, in the search's deterministic order), each one's kind (`kinds` (P,): CROSSING or
    FLAT), the face of each triangle (`triangle_face` (T,)) and the triangles searched
    (`triangles` (T, 3) vertex ids: the mesh's triangulation)."""

    pairs: np.ndarray
    triangle_pairs: np.ndarray
    tolerance: float
    n_faces: int = 0
    kinds: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    triangle_face: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))

    @cached_property
    def faces(self) -> np.ndarray:
        """Sorted ids of every face in some intersecting pair (computed once: a mask, not a
        sort, over the pairs)."""
        if len(self.pairs) == 0:
            return np.zeros(0, np.int64)
        if self.n_faces <= 0:
            return distinct(self.pairs)
        mask = np.zeros(self.n_faces, dtype=bool)
        mask[self.pairs.reshape(-1)] = True
        return np.flatnonzero(mask)

    def __len__(self) -> int:
        return len(self.pairs)


def self_intersections(
    mesh: PolyMesh,
    query: np.ndarray | None = None,
    tol: float | None = None,
    budget: PairBudget | None = None,
    first: bool = False,
    cap: FoundCap | None = None,
    triangulated: tuple[np.ndarray, np.ndarray] | None = None,
) -> Intersections:
    """Face pairs of `mesh` that intersect (polygons triangulated internally, or as
    `triangulated` gives them: `triangulate(mesh)`'s answer, when the caller has it).

    `query` (F,) bool restricts the answer to pairs with at least one face in it (what the
    clamped extrusion asks about its new faces); `tol` defaults to 1e-10 of the diagonal; a
    `budget` caps the candidate pairs examined (see `PairBudget`); `first` stops at the first
    pair found (a verdict: empty or not), the same pair on every run; a `cap` bounds the
    triangle pairs collected (see `FoundCap`).
    """

    triangles, tri_face = triangulate(mesh) if triangulated is None else triangulated
    if tol is None:
        tol = default_tolerance(mesh.vertices)
    tri_query = None if query is None else np.asarray(query, dtype=bool)[tri_face]
    hits, kinds = search_triangles(mesh.vertices, triangles, tri_query, tol, budget, first, cap)
    n_faces = mesh.n_faces
    faces = np.zeros((0, 2), np.int64)
    if len(hits):
        a, b = tri_face[hits[:, 0]], tri_face[hits[:, 1]]
        key = distinct(np.minimum(a, b) * np.int64(n_faces) + np.maximum(a, b))
        faces = np.stack([key // n_faces, key % n_faces], axis=1)
    return Intersections(faces, hits, tol, n_faces, kinds, tri_face, triangles)


def exact_self_intersections(mesh: PolyMesh) -> Intersections:
    """The same question answered in exact arithmetic by libigl's CGAL module
    (`igl.copyleft.cgal.remesh_self_intersections`, detect only), when it is installed: a
    second opinion, slower and GPL, so not a dependency (`pip install libigl`). Exact means no
    tolerance: contact closer than 1e-10 of the diagonal but not exact is not reported."""
    try:
        from igl.copyleft import cgal  # lazy: optional, GPL, only for this second opinion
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
    return Intersections(faces, hits, 0.0, mesh.n_faces)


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
    return search_triangles(vertices, triangles, query, tol, budget)[0]


def search_triangles(
    vertices: np.ndarray,
    triangles: np.ndarray,
    query: np.ndarray | None = None,
    tol: float = 0.0,
    budget: PairBudget | None = None,
    first: bool = False,
    cap: FoundCap | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The intersecting triangle pairs (K, 2) (i < j, in probe order: the same on every run
    and thread count) and their kinds (K,) (CROSSING or FLAT); with `first`, at most one;
    with a `cap`, at least `cap.most` if there are as many (see `FoundCap`)."""
    from facelsys.core import intersect_kernels as kernels  # lazy: numba, ~0.3 s to import

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    triangles = np.ascontiguousarray(triangles, dtype=np.int64).reshape(-1, 3)
    none = np.zeros((0, 2), np.int64), np.zeros(0, np.int8)
    n = len(triangles)
    if budget is not None and budget.left <= 0:
        budget.cut = True
        return none
    if n < 2:
        return none
    if len(vertices) == 0 or triangles.min() < 0 or triangles.max() >= len(vertices):
        raise ValueError(f"triangle corners must index the {len(vertices):,} vertices")
    normal, raw, lo, hi = (np.empty((n, 3)) for _ in range(4))
    offset, solid = np.empty(n), np.empty(n, dtype=np.bool_)
    kernels.frames(vertices, triangles, float(tol), normal, offset, raw, solid, lo, hi)
    star = kernels.flat_stars(vertices, triangles, raw, normal, solid)
    del raw
    order, boxes, nodes, first_node = kernels.build_tree(lo, hi, solid, LEAF)
    del lo, hi
    if len(order) < 2:
        return none
    tasks = kernels.plan(nodes, first_node, max(0, len(first_node) - 2 - TASK_LEVELS))
    if budget is not None:
        n_chunks, limit = 1, int(budget.left)
    else:
        n_chunks, limit = max(1, min(MAX_CHUNKS, len(tasks))), -1
    bounds = (np.arange(n_chunks + 1, dtype=np.int64) * len(tasks)) // n_chunks
    capacity = 1 if first else PAIRS_PER_PROBE * (len(order) // n_chunks) + 16
    if cap is not None and not first:
        capacity = max(1, -(-cap.most // n_chunks))  # each chunk its share, then it stops
    tri_query = np.zeros(0, np.bool_) if query is None else np.asarray(query, np.bool_)[order]
    found = np.zeros(n_chunks, np.int64)
    examined = np.zeros(n_chunks, np.int64)
    tris, verts, stars, planes = kernels.reorder(order, triangles, vertices, star, normal, offset)
    del normal, offset, star
    args = (verts, tris, planes, stars, order, boxes, nodes, first_node, LEAF)
    args += (tri_query, float(tol), tasks, bounds)

    resume = bounds[:-1].copy()
    pieces: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(n_chunks)]
    chunks = np.arange(n_chunks, dtype=np.int64)
    room = capacity
    while len(chunks):  # chunks that ran out of room go on where they stopped, with more
        out = np.empty((len(chunks), room, 2), np.int64)
        kind = np.empty((len(chunks), room), np.int8)
        # Chunks handed to the threads one at a time, not in equal runs: contact is uneven.
        with kernels.numba.parallel_chunksize(1):
            kernels.run_search(
                *args, chunks, room, out, kind, found, examined, limit, first, resume
            )
        for slot, c in enumerate(chunks.tolist()):
            if found[c]:
                pieces[c].append((out[slot, : found[c]].copy(), kind[slot, : found[c]].copy()))
            if limit >= 0:
                used = int(examined[c])
                if used < 0:
                    budget.cut, used = True, -used - 1
                budget.left -= used
                limit -= used
        del out, kind
        chunks = chunks[resume[chunks] < bounds[chunks + 1]]
        if cap is not None and not first and len(chunks):
            kept = sum(len(p) for chunk in pieces for p, _ in chunk)
            if kept >= cap.most:  # enough: the chunks that ran out of room stop there
                cap.cut = True
                break
        room *= 2
    if first:
        hit = [c for c in range(n_chunks) if pieces[c]]
        return pieces[hit[0]][0] if hit else none
    parts = [piece for chunk in pieces for piece in chunk]
    if not parts:
        return none
    return np.concatenate([p for p, _ in parts]), np.concatenate([k for _, k in parts])


# -- broad phase ---------------------------------------------------------------------------


def candidate_pairs(
    boxes: np.ndarray,
    active: np.ndarray,
    query: np.ndarray | None = None,
    among_query: bool = True,
    budget: PairBudget | None = None,
):
    """Yield chunks (first, second) of overlapping pairs among the active `boxes` (B, 6)
    (lo xyz, hi xyz), each pair once; with `query` (B,) bool, only pairs touching it, and
    without `among_query` only pairs of a query box and another box; with a `budget`, no more
    candidates than it allows (coarser levels first)."""
    ids = np.flatnonzero(active)
    if len(ids) < 2:
        return
    extent = np.max(boxes[:, 3:] - boxes[:, :3], axis=1)
    top = float(extent[ids].max()) or 1.0
    diagonal = float(np.linalg.norm(boxes[ids, 3:].max(axis=0) - boxes[ids, :3].min(axis=0)))
    finest = max(0, int(math.log(top / max(diagonal * FINEST_CELL, 1e-300), LEVEL_RATIO)))
    # Level l holds extents in (top / R^(l+1), top / R^l]: at most 3 cells per axis there.
    ratio = np.maximum(top / np.maximum(extent, 1e-300), 1.0)
    level = np.minimum(np.floor(np.log(ratio) / math.log(LEVEL_RATIO)), finest).astype(np.int64)
    origin = boxes[ids, :3].min(axis=0)
    prepared = _Boxes.of(boxes, ids)
    in_query = np.ones(len(boxes), dtype=bool) if query is None else np.asarray(query, bool)
    for m in np.unique(level[ids]).tolist():
        size = CELL_FACTOR * top / LEVEL_RATIO**m
        here, finer = ids[level[ids] == m], ids[level[ids] > m]
        mine, others = here[in_query[here]], here[~in_query[here]]
        # Within the level: query boxes among themselves and against the others; finer
        # boxes against this level's boxes when one of the two is a query box.
        passes = [(mine, others), (finer[~in_query[finer]], mine)]
        if among_query:
            passes += [(mine, None), (finer[in_query[finer]], here)]
        else:
            passes.append((finer[in_query[finer]], others))
        for probe, stored in passes:
            if len(probe) and (stored is None or len(stored)):
                yield from _join(prepared, probe, stored, origin, size, budget)


def _step_table(most: int) -> np.ndarray:
    """(most^3, most^3, 4): for a box spanning (sx, sy, sz) cells (code ((sz-1) most + sy-1)
    most + sx-1), its k-th cell's offset from the first and that cell's first-along flags."""
    table = np.zeros((most**3, most**3, 4), dtype=np.int64)
    for code in range(most**3):
        sx, sy = code % most + 1, (code // most) % most + 1
        sz = code // (most * most) + 1
        k = np.arange(sx * sy * sz)
        step = np.stack([k % sx, (k // sx) % sy, k // (sx * sy)], axis=1)
        table[code, : len(k), :3] = step
        table[code, : len(k), 3] = ((step == 0) * np.array([1, 2, 4])).sum(axis=1)
    return table


MOST_CELLS = 4  # per axis: extent <= 2 cells spans 3, one more for rounding
STEPS = _step_table(MOST_CELLS)


def _cells(lo: np.ndarray, hi: np.ndarray, ids: np.ndarray, origin: np.ndarray, size: float):
    """Every (box, cell) pair of the grid of cell `size`: box ids (N,), cells (N, 3), and
    flags (N,) with bit k set where the cell is the box's first along axis k."""
    first = np.floor((lo[ids] - origin) / size).astype(np.int64)
    span = np.floor((hi[ids] - origin) / size).astype(np.int64) - first
    np.clip(span, 0, MOST_CELLS - 1, out=span)  # a box of its level spans at most 3
    count = (span[:, 0] + 1) * (span[:, 1] + 1) * (span[:, 2] + 1)
    code = (span[:, 2] * MOST_CELLS + span[:, 1]) * MOST_CELLS + span[:, 0]
    owner = np.repeat(np.arange(len(ids)), count)
    k = np.arange(len(owner), dtype=np.int64) - np.repeat(np.cumsum(count) - count, count)
    step = STEPS[np.repeat(code, count), k]
    return ids[owner], first[owner] + step[:, :3], step[:, 3].astype(np.int8)


SWEEP = np.array([1.0, 1.3, 1.7])  # a direction no mesh plane is likely to be normal to


@dataclass(frozen=True)
class _Boxes:
    """The boxes (B, 6) as the grid joins read them: lo, hi (B, 3), sides (6, B) one
    contiguous row each, the top corner of the active ones, and along `SWEEP` each box's
    start rank and how many starts lie at or before its end (its reach)."""

    lo: np.ndarray
    hi: np.ndarray
    sides: np.ndarray
    top: np.ndarray
    rank: np.ndarray
    reach: np.ndarray

    @staticmethod
    def of(boxes: np.ndarray, active: np.ndarray) -> _Boxes:
        start = boxes[:, :3] @ SWEEP
        order = np.argsort(start)
        rank = np.empty(len(start), dtype=np.int64)
        rank[order] = np.arange(len(start))
        reach = np.searchsorted(start[order], boxes[:, 3:] @ SWEEP, side="right")
        sides = np.ascontiguousarray(boxes.T)
        return _Boxes(sides[:3].T, sides[3:].T, sides, boxes[active, 3:].max(axis=0), rank, reach)


def _join(boxes: _Boxes, probe, stored, origin, size, budget: PairBudget | None = None):
    """Overlapping box pairs (probe, stored), or among `probe` when `stored` is None, each
    found in the one grid cell that holds the lowest corner of the two boxes' overlap: the
    cell that is, along every axis, the first of one of the two boxes.

    Within a cell, entries are sorted by the rank of their box's start along `SWEEP`, so a
    probe box pairs only with the run of entries starting before it ends (sort and sweep).
    """
    if budget is not None and budget.left <= 0:  # nothing left to spend: skip the join
        budget.cut = True
        return
    p_box, p_cell, p_flag = _cells(boxes.lo, boxes.hi, probe, origin, size)
    if stored is None:
        s_box, s_cell, s_flag = p_box, p_cell, p_flag
    else:
        s_box, s_cell, s_flag = _cells(boxes.lo, boxes.hi, stored, origin, size)
    dims = np.floor((boxes.top - origin) / size).astype(np.int64) + 1
    hashed = math.prod(int(d) for d in dims) * (len(boxes.rank) + 1) >= 2**62

    def keys(cells: np.ndarray) -> np.ndarray:
        if hashed:  # too many cells to number with the sweep rank: hash them, no sweep
            return (cells[:, 0] * 73856093) ^ (cells[:, 1] * 19349663) ^ (cells[:, 2] * 83492791)
        return (cells[:, 2] * dims[1] + cells[:, 1]) * dims[0] + cells[:, 0]

    s_key, p_key = keys(s_cell), keys(p_cell)
    if hashed:
        s_comp, p_first, p_last = s_key, p_key, p_key + 1
    else:  # composite key: the cell, then the rank of the box's start along the sweep
        scale = len(boxes.rank) + 1
        s_comp = s_key * scale + boxes.rank[s_box]
        p_first, p_last = p_key * scale, p_key * scale + boxes.reach[p_box]
        s_cell = p_cell = None  # numbered exactly: the keys say it all (and memory peaks here)
    del s_key, p_key
    order = np.argsort(s_comp)
    s_comp, s_box, s_flag = s_comp[order], s_box[order], s_flag[order]
    if hashed:
        s_cell = s_cell[order]
    if stored is None:  # each unordered pair once: an entry with the ones sorted after it
        p_box, p_cell, p_flag, p_last = s_box, s_cell, s_flag, p_last[order]
        begin = np.arange(1, len(order) + 1)
    else:
        begin = np.searchsorted(s_comp, p_first, side="left")
    count = np.maximum(np.searchsorted(s_comp, p_last, side="left") - begin, 0)
    del s_comp, p_first, p_last, order
    total = np.cumsum(count)
    if budget is not None and len(total) and total[-1] > budget.left:
        budget.cut = True
        total = total[: np.searchsorted(total, budget.left, side="right")]  # whole probes
    if budget is not None and len(total):
        budget.left -= int(total[-1])
    if len(total) == 0 or total[-1] == 0:
        return
    cuts = np.searchsorted(total, np.arange(0, int(total[-1]), PAIR_CHUNK), side="right")
    edges = np.unique(np.append(cuts, len(total)))
    for a, b in zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True):
        n = count[a:b]
        owner = np.repeat(np.arange(a, b), n)
        at = np.arange(len(owner)) + np.repeat(begin[a:b] - (np.cumsum(n) - n), n)
        sel = np.flatnonzero((np.take(p_flag, owner) | np.take(s_flag, at)) == 7)
        owner, at = owner[sel], at[sel]
        if hashed:
            same = np.flatnonzero(np.all(p_cell[owner] == s_cell[at], axis=1))
            owner, at = owner[same], at[same]
        first, second = np.take(p_box, owner), np.take(s_box, at)
        for k in range(3):
            lo, hi = boxes.sides[k], boxes.sides[k + 3]
            ok = np.flatnonzero(
                (np.take(lo, first) <= np.take(hi, second))
                & (np.take(lo, second) <= np.take(hi, first))
            )
            first, second = first[ok], second[ok]
        if len(first):
            yield first, second
