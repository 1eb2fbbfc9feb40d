"""Compiled passes of the validator's topology (numba): the edge pairing and the fan walk in
one sweep of the vertices, and the connected pieces by union-find, for big meshes.

Why compiled: in numpy the pairing is a counting sort of the directed edges into a sparse
matrix, its transpose and a comparison (scipy), the fan walk a dozen gathers per step, the
pieces scipy's graph search; on bench_run's 5M quads that was 0.7 s of the validator's 1 s
of work and several times the mesh's size in temporaries. Here:

- `group_edges` lists each vertex's corners (CSR by vertex, in corner order): per corner the
  vertex its edge runs to (`heads`) and the vertex of the corner before it (`tails_in`: the
  tail of the edge that runs into the vertex);
- `check_fans` then reads each vertex's row alone. The mesh's edges pair up (every directed
  edge used once and reversed once, no loop: what `Topology._adjacency` tests with scipy)
  exactly when at every vertex the heads are distinct and the tails coming in are the same
  set: the edges out of v and into v pair one to one. And the corner after corner c around
  v (`Topology.swing`) is the one whose head is c's incoming tail, so the fan walk stays in
  the row: a vertex is pinched when the walk from its first corner comes back before it has
  seen them all (`Topology.pinched_vertices`' test, vertices of valence 4 or more);
- `vertex_components` unites the two ends of every edge (Rem's union-find with splicing:
  a vertex's parent is never above it, so each root is its piece's smallest vertex) and
  numbers the pieces by their smallest used vertex, the order of scipy's search that it
  replaces.

Integer arithmetic only, so the answers are the numpy path's exactly: tests/test_validate_
kernels.py checks that on random, hypothesis and broken meshes. Rows are short; a row of more
than SHORT_ROW corners (a cone's apex) is sorted by head and searched by bisection, so a
million-corner fan costs n log n, not n^2.

Importing this module imports numba (about 0.3 s) and the first call loads the compiled code
(numba's own start, about 0.3 s more in a new process): `facelsys.core.topology` imports it
only for meshes of COMPILED_CORNERS corners or more. `@njit(cache=True)` keeps the compiled
code (beside this file, in numba's user-wide cache, or NUMBA_CACHE_DIR); where no cache can be
written the kernels are compiled in memory on each first call.
"""

from __future__ import annotations

import numpy as np

from facelsys.core.compiled import jit

# Rows up to this many corners compare pairwise (in cache, no sort); longer ones sort.
SHORT_ROW = 16


@jit()
def group_edges(corner_vertex, face_offsets, offsets, heads, tails_in):  # pragma: no cover
    """Fill CSR `offsets` (V+1,) and, per corner of each vertex's row, `heads` and
    `tails_in` (C,); False (the rows unfinished) at the first loop edge (a corner whose
    edge runs to its own vertex: a face of one corner, or a vertex twice in a row)."""
    n_vertices = offsets.shape[0] - 1
    offsets[:] = 0
    for c in range(corner_vertex.shape[0]):
        offsets[corner_vertex[c] + 1] += 1
    # offsets[v + 1] becomes row v's start, and the fill moves it on to row v's end.
    start = 0
    for v in range(n_vertices):
        count = offsets[v + 1]
        offsets[v + 1] = start
        start += count
    for f in range(face_offsets.shape[0] - 1):
        first, stop = face_offsets[f], face_offsets[f + 1]
        for c in range(first, stop):
            tail = corner_vertex[c]
            head = corner_vertex[c + 1] if c + 1 < stop else corner_vertex[first]
            if head == tail:
                return False
            at = offsets[tail + 1]
            offsets[tail + 1] = at + 1
            heads[at] = head
            tails_in[at] = corner_vertex[c - 1] if c > first else corner_vertex[stop - 1]
    return True


@jit()
def _bisect(heads, start, stop, vertex):  # pragma: no cover
    """Where `vertex` is among the sorted heads of a long row start..stop (0 for the first),
    or -1."""
    low, high = start, stop
    while low < high:
        middle = (low + high) >> 1
        if heads[middle] < vertex:
            low = middle + 1
        else:
            high = middle
    return low - start if low < stop and heads[low] == vertex else -1


@jit()
def _sort_row(heads, tails_in, start, stop):  # pragma: no cover
    """Sort the row start..stop by head (long rows only: a call and three small arrays)."""
    order = np.argsort(heads[start:stop], kind="mergesort")
    row_heads = heads[start:stop][order]
    row_tails = tails_in[start:stop][order]
    heads[start:stop] = row_heads
    tails_in[start:stop] = row_tails


@jit()
def check_fans(offsets, heads, tails_in, pinched):  # pragma: no cover
    """Whether the edges pair up, and then how many vertices are pinched, their ids written
    to the front of `pinched` (V,) in ascending order. Sorts long rows in place."""
    n_vertices = offsets.shape[0] - 1
    longest = 0
    for v in range(n_vertices):
        longest = max(longest, offsets[v + 1] - offsets[v])
    taken = np.zeros(longest, dtype=np.bool_)
    count = 0
    for v in range(n_vertices):
        start, stop = offsets[v], offsets[v + 1]
        k = stop - start
        if k == 0:
            continue  # an unused vertex
        if k == 3:  # the commonest row of extruded meshes, branch-free: 3 distinct heads,
            # and 3 distinct incoming tails each among them
            h0, h1, h2 = heads[start], heads[start + 1], heads[start + 2]
            t0, t1, t2 = tails_in[start], tails_in[start + 1], tails_in[start + 2]
            distinct = (h0 != h1) & (h0 != h2) & (h1 != h2) & (t0 != t1) & (t0 != t2) & (t1 != t2)
            found = (
                ((t0 == h0) | (t0 == h1) | (t0 == h2))
                & ((t1 == h0) | (t1 == h1) | (t1 == h2))
                & ((t2 == h0) | (t2 == h1) | (t2 == h2))
            )
            if not (distinct & found):
                return False, 0
            continue
        if k > SHORT_ROW:
            _sort_row(heads, tails_in, start, stop)
        # Each search below answers a head's first position, so no walk or matching can take
        # in a repeated head's later places: a repeat fails them without a test of its own.
        # The walk: from the first corner to the one whose head is its incoming tail. (The
        # short rows' search is written out twice: as a call it took twice as long.)
        at, steps = 0, 0
        while True:
            tail = tails_in[start + at]
            at = -1
            if k <= SHORT_ROW:
                for i in range(k):
                    if heads[start + i] == tail:
                        at = i
                        break
            else:
                at = _bisect(heads, start, stop, tail)
            if at < 0:
                return False, 0  # an edge into v with no edge back out
            steps += 1
            if at == 0 or steps == k:
                break
        if at == 0 and steps == k:
            continue  # one fan through every corner: paired and not pinched here
        # Back early (or not back): the incoming tails must still match the heads one to one.
        for i in range(k):
            tail = tails_in[start + i]
            j = -1
            if k <= SHORT_ROW:
                for m in range(k):
                    if heads[start + m] == tail:
                        j = m
                        break
            else:
                j = _bisect(heads, start, stop, tail)
            if j < 0 or taken[j]:
                return False, 0
            taken[j] = True
        taken[:k] = False
        if k >= 4:  # below 4 corners a mesh of the walk's contract has one fan
            pinched[count] = v
            count += 1
    return True, count


@jit()
def vertex_components(corner_vertex, face_offsets, labels, face_labels):  # pragma: no cover
    """The pieces of the vertex-edge graph: the number of pieces; `labels` (V,) of the used
    vertices (-1 for unused ones) and `face_labels` (F,) of each face's first corner, pieces
    numbered by their smallest vertex."""
    n_vertices = labels.shape[0]
    parent = labels  # the union-find's parents, then the labels in place
    parent[:] = -1
    for c in range(corner_vertex.shape[0]):
        parent[corner_vertex[c]] = corner_vertex[c]
    for f in range(face_offsets.shape[0] - 1):
        first, stop = face_offsets[f], face_offsets[f + 1]
        for c in range(first, stop):
            x = corner_vertex[c]
            y = corner_vertex[c + 1] if c + 1 < stop else corner_vertex[first]
            # Rem's splicing: walk both up, hanging the higher parent under the lower one.
            while parent[x] != parent[y]:
                if parent[x] > parent[y]:
                    if parent[x] == x:
                        parent[x] = parent[y]
                        break
                    up = parent[x]
                    parent[x] = parent[y]
                    x = up
                else:
                    if parent[y] == y:
                        parent[y] = parent[x]
                        break
                    up = parent[y]
                    parent[y] = parent[x]
                    y = up
    count = 0
    for v in range(n_vertices):
        above = parent[v]
        if above == v:
            parent[v] = count
            count += 1
        elif above >= 0:
            parent[v] = parent[above]  # a smaller vertex: already its piece's label
    for f in range(face_offsets.shape[0] - 1):
        face_labels[f] = labels[corner_vertex[face_offsets[f]]]
    return count


def load() -> None:
    """Load (or compile) every pass for the index types of meshes below 2**31 corners, on a
    tetrahedron: what a first call on a big mesh would otherwise wait for."""
    corner_vertex = np.array([0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2], dtype=np.int64)
    face_offsets = np.arange(0, 13, 3, dtype=np.int64)
    offsets = np.empty(5, dtype=np.int32)
    heads, tails_in = np.empty(12, dtype=np.int32), np.empty(12, dtype=np.int32)
    group_edges(corner_vertex, face_offsets, offsets, heads, tails_in)
    check_fans(offsets, heads, tails_in, np.empty(4, dtype=np.int64))
    labels = np.empty(4, dtype=np.int32)
    vertex_components(corner_vertex, face_offsets, labels, np.empty(4, dtype=np.int32))
