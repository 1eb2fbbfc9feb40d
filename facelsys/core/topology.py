"""Corner topology of a polygon mesh, derived from its CSR face arrays in whole-array passes.

Vocabulary (as in the corner-table and half-edge literature):
- corner `c` is the `i`-th corner of its face; it sits at vertex `corner_vertex[c]` and owns the
  directed edge from its vertex to the vertex of `next_corner[c]`;
- `opposite_corner[c]` is the corner owning the reverse directed edge in the neighbouring face,
  or -1 where the edge is not shared by exactly two faces in opposite directions;
- `edge_of_corner[c]` numbers undirected edges; `edge_vertices[e]` is (low, high) vertex id;
- `swing[c] = opposite_corner[prev_corner[c]]` is the next corner counter-clockwise around the
  same vertex (seen from outside); its cycles are the vertex fans ("orbits").

Every array is computed once, by sorting, counting or gathering, never by a Python loop over
elements; big meshes answer the validator's pairing and fan questions in compiled passes
(`fan_check`, facelsys.core.validate_kernels).
"""

from __future__ import annotations

import itertools
import sys
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from facelsys.base.errors import TopologyError

# Most walking steps (the sum of the distinct vertex valences) for which `pinched_vertices`
# walks fans step by step: each step is a few whole-array calls on the vertices of one valence.
_MAX_WALK = 4096
# Meshes of this many corners or more pair their edges and walk their fans compiled
# (`fan_check`, facelsys.core.validate_kernels), and the validator finds their pieces so,
# in a process that has numba already (a warm-up, the printability search); without it, from
# COLD_CORNERS on, where the compiled passes save about what numba's start costs (0.4-0.5 s
# in a new process: bench_run's 20M corners validate in 0.3 s instead of 0.7 s).
COMPILED_CORNERS = 1 << 18
COLD_CORNERS = 1 << 24
# Meshes of fewer corners than this pair their edges by sorting the directed edge keys, in
# numpy alone: a seed's pairing (which a run's prediction reads) then imports no scipy.
SORTED_CORNERS = 1 << 16


def _pointer_rounds(max_cycle: int) -> int:
    """Pointer-jumping rounds that cover a cycle of `max_cycle` elements."""
    return max(1, int(max_cycle - 1).bit_length())


@dataclass(frozen=True, eq=False)
class VertexAdjacency:
    """The directed edges of a closed oriented mesh grouped by tail vertex (CSR, heads
    ascending within a row): entry k runs from its row's vertex to `heads[k]` in corner
    `corner[k]` and back in corner `reverse_corner[k]`. Every edge is listed from both ends,
    so `offsets` and `heads` are also the vertex graph."""

    offsets: np.ndarray
    heads: np.ndarray
    corner: np.ndarray
    reverse_corner: np.ndarray

    @cached_property
    def tails(self) -> np.ndarray:
        """The row (tail vertex) of each entry."""
        n_vertices = len(self.offsets) - 1
        return np.repeat(np.arange(n_vertices, dtype=self.heads.dtype), np.diff(self.offsets))

    @cached_property
    def upper(self) -> np.ndarray:
        """The entries running up (tail < head): each undirected edge once, in key order."""
        return self.tails < self.heads

    @cached_property
    def edge_corners(self) -> tuple[np.ndarray, np.ndarray]:
        """The corners running up and down each undirected edge, edges in key order."""
        return self.corner[self.upper], self.reverse_corner[self.upper]


@dataclass(frozen=True, eq=False)
class FanCheck:
    """The compiled edge pairing and fan walk of a big mesh (`Topology.fan_check`):
    whether every directed edge is used once and reversed once (no loop), the CSR offsets of
    the corners by vertex (None after a loop edge stopped the grouping) and, when paired, the
    pinched vertices."""

    paired: bool
    offsets: np.ndarray | None
    pinched: np.ndarray | None


class Topology:
    """Derived, read-only connectivity of one mesh; built lazily, each part on first use."""

    def __init__(self, face_offsets: np.ndarray, corner_vertex: np.ndarray, n_vertices: int):
        self.face_offsets = face_offsets
        self.corner_vertex = corner_vertex
        self.n_vertices = int(n_vertices)
        self.n_faces = len(face_offsets) - 1
        self.n_corners = len(corner_vertex)
        # Big enough for the compiled passes (`fan_check`, the validator's components).
        self.compiled = self.n_corners >= max(COMPILED_CORNERS, 1) and (
            "numba" in sys.modules or self.n_corners >= COLD_CORNERS
        )

    # -- per face / per corner -----------------------------------------------------------
    @cached_property
    def face_degree(self) -> np.ndarray:
        """(F,) number of corners of each face."""
        return _frozen(np.diff(self.face_offsets))

    @cached_property
    def uniform_degree(self) -> int | None:
        """The common face degree of an all-triangle, all-quad, ... mesh, else None: such
        meshes step between corners by reshaping, with no next/prev index arrays."""
        return uniform_degree(self.face_offsets)

    def step_within_faces(self, values: np.ndarray, step: int) -> np.ndarray:
        """(C,) `values` of the corner `step` places ahead in the same face (1 = next,
        -1 = previous): a column roll on uniform meshes, a gather otherwise."""
        if step not in (1, -1):
            raise ValueError(f"step must be 1 or -1, not {step}")
        degree = self.uniform_degree
        if degree is None:
            return values[self.next_corner if step == 1 else self.prev_corner]
        shift = step % degree
        table = values.reshape(-1, degree)
        out = np.empty_like(values)
        out_table = out.reshape(-1, degree)
        out_table[:, : degree - shift] = table[:, shift:]
        out_table[:, degree - shift :] = table[:, :shift]
        return out

    @cached_property
    def corner_face(self) -> np.ndarray:
        """(C,) the face each corner belongs to."""
        starts = np.zeros(self.n_corners, dtype=np.int64)
        starts[self.face_offsets[1:-1]] = 1
        return _frozen(np.cumsum(starts, out=starts))

    @cached_property
    def corner_index(self) -> np.ndarray:
        """(C,) position `i` of each corner within its face (corner 0 is the face's anchor)."""
        index = np.arange(self.n_corners, dtype=np.int64)
        index -= self.face_offsets[self.corner_face]
        return _frozen(index)

    @cached_property
    def next_corner(self) -> np.ndarray:
        """(C,) the following corner of the same face (counter-clockwise)."""
        return _frozen(next_in_faces(self.face_offsets))

    @cached_property
    def prev_corner(self) -> np.ndarray:
        """(C,) the preceding corner of the same face."""
        return _frozen(prev_in_faces(self.face_offsets))

    @cached_property
    def corner_head(self) -> np.ndarray:
        """(C,) the vertex each corner's directed edge points to."""
        return _frozen(self.step_within_faces(self.corner_vertex, 1))

    # -- edges ---------------------------------------------------------------------------
    @cached_property
    def _out_edges(self):  # -> scipy.sparse.csr_array | None (scipy is imported lazily)
        """The directed edges in a sparse matrix, row tail and column head, valued by corner,
        rows sorted by head; None when no pairing can exist: an odd number of corners, a loop
        edge, or a directed edge used twice (merged as a duplicate).

        scipy converts the entries to CSR by a counting sort (linear, where sorting the edge
        keys is C log C and took two threads), sorting only within rows of a few entries."""
        from scipy.sparse import csr_array  # lazy: start-up (0.1 s `check` does not need)

        if self.n_corners == 0 or self.n_corners % 2:
            return None
        # Ids in int32 where they fit: half the memory and bandwidth of every pass.
        tail = self.corner_vertex.astype(index_type(self.n_vertices), copy=False)
        head = self.step_within_faces(tail, 1)
        if np.any(tail == head):
            return None
        shape = (self.n_vertices, self.n_vertices)
        corners = np.arange(self.n_corners, dtype=index_type(self.n_corners))
        out_edges = csr_array((corners, (tail, head)), shape=shape)  # duplicates are summed
        del tail, head, corners
        return out_edges if out_edges.nnz == self.n_corners else None

    @property
    def directed_edge_graph(self) -> tuple[np.ndarray, np.ndarray] | None:
        """CSR (offsets, heads) of every directed edge grouped by tail, heads ascending, or
        None where `_out_edges` is. On a closed oriented mesh each edge is listed from both
        ends, so this is `vertex_graph`, had before the edges are paired (the validator's
        components start from it while the pairing runs)."""
        out_edges = self._out_edges
        return None if out_edges is None else (out_edges.indptr, out_edges.indices)

    @cached_property
    def fan_check(self) -> FanCheck | None:
        """The edge pairing and fan walk in two compiled passes over the corners grouped by
        vertex, for `compiled` meshes (None for the others): the validator's questions
        answered without `_adjacency`'s sparse matrices, which stay for the edge numbering.
        Once computed (the validator asks first), `is_closed_manifold_edges`, `n_edges`,
        `vertex_valence` and `pinched_vertices` answer from it; the operators, which want the
        edge numbering anyway, never start it. Its temporaries (8 bytes a corner) are dropped
        on return."""
        if not self.compiled:
            return None
        from facelsys.core import validate_kernels as kernels  # lazy: numba, for big meshes

        offsets = np.empty(self.n_vertices + 1, dtype=index_type(self.n_corners))
        heads = np.empty(self.n_corners, dtype=index_type(self.n_vertices))
        tails_in = np.empty_like(heads)
        if not kernels.group_edges(self.corner_vertex, self.face_offsets, offsets, heads, tails_in):
            return FanCheck(False, None, None)
        pinched = np.empty(self.n_vertices, dtype=np.int64)  # written only where pinched
        paired, count = kernels.check_fans(offsets, heads, tails_in, pinched)
        return FanCheck(
            bool(paired), _frozen(offsets), _frozen(pinched[:count].copy()) if paired else None
        )

    @property
    def _paired(self) -> bool:
        """Every directed edge used once and reversed once, no loop edge (what
        `is_closed_manifold_edges` says), from the compiled check where it has run."""
        check = self.__dict__.get("fan_check")
        return check.paired if check is not None else self._adjacency is not None

    @cached_property
    def _adjacency(self) -> VertexAdjacency | None:
        """The vertex adjacency of a mesh whose every directed edge is used once and reversed
        once (any valid closed oriented mesh), or None otherwise (the general search in
        `_edge_sort` then applies): so it is built exactly when `is_closed_manifold_edges`.

        The edges pair up exactly when `_out_edges` has every corner (no loop, no duplicate)
        and equals its transpose in pattern; the transpose, at the same position, holds the
        reverse corner of every entry."""
        check = self.__dict__.get("fan_check")
        if check is not None and not check.paired:
            return None
        if self.n_corners < SORTED_CORNERS:
            return self._sorted_adjacency()
        out_edges = self._out_edges
        if out_edges is None:
            return None
        in_edges = out_edges.T.tocsr()  # sorted rows, as the CSC conversion writes them
        if not (
            np.array_equal(out_edges.indptr, in_edges.indptr)
            and np.array_equal(out_edges.indices, in_edges.indices)
        ):
            return None
        return VertexAdjacency(
            _frozen(out_edges.indptr),
            _frozen(out_edges.indices),
            _frozen(out_edges.data),
            _frozen(in_edges.data),
        )

    def _sorted_adjacency(self) -> VertexAdjacency | None:
        """`_adjacency` of a small mesh by one sort of the directed edge keys tail * V + head
        (rows by tail, heads ascending: scipy's layout), a search for each key's reverse, and
        the same index types."""
        if self.n_corners == 0 or self.n_corners % 2:
            return None
        tail, head = self.corner_vertex, self.corner_head
        if np.any(tail == head):
            return None
        corner, keys = sort_edge_keys(tail, head, self.n_vertices)
        if np.any(keys[1:] == keys[:-1]):
            return None  # a directed edge used twice
        n = np.int64(max(self.n_vertices, 1))
        heads = keys % n
        reverse = heads * n + keys // n
        at = np.searchsorted(keys, reverse)
        at[at == len(keys)] = 0
        if not np.array_equal(keys[at], reverse):
            return None  # an edge never run the other way
        offsets = np.zeros(self.n_vertices + 1, dtype=index_type(self.n_corners))
        np.cumsum(np.bincount(tail, minlength=self.n_vertices), out=offsets[1:])
        corner_type = index_type(self.n_corners)
        return VertexAdjacency(
            _frozen(offsets),
            _frozen(heads.astype(index_type(self.n_vertices))),
            _frozen(corner.astype(corner_type)),
            _frozen(corner[at].astype(corner_type)),
        )

    @cached_property
    def _edge_sort(self) -> tuple[np.ndarray, np.ndarray]:
        """Corners sorted by undirected edge key, and where each key's run starts."""
        tail = self.corner_vertex
        head = self.corner_head
        sorted_corner, sorted_key = sort_edge_keys(
            np.minimum(tail, head), np.maximum(tail, head), self.n_vertices
        )
        is_start = np.empty(self.n_corners, dtype=bool)
        if self.n_corners:
            is_start[0] = True
            np.not_equal(sorted_key[1:], sorted_key[:-1], out=is_start[1:])
        return sorted_corner, is_start

    @cached_property
    def _edge_starts(self) -> np.ndarray:
        """Sorted-order position where each edge's run of corners starts (general meshes)."""
        return np.flatnonzero(self._edge_sort[1])

    @cached_property
    def edge_of_corner(self) -> np.ndarray:
        """(C,) undirected edge id of each corner's edge."""
        edge_of_corner = np.empty(self.n_corners, dtype=np.int64)
        adjacency = self._adjacency
        if adjacency is not None:
            up, down = adjacency.edge_corners
            edge_ids = np.arange(len(up), dtype=np.int64)
            edge_of_corner[up] = edge_ids
            edge_of_corner[down] = edge_ids
        else:
            sorted_corner, is_start = self._edge_sort
            edge_of_corner[sorted_corner] = np.cumsum(is_start) - 1
        return _frozen(edge_of_corner)

    @cached_property
    def edge_use_count(self) -> np.ndarray:
        """(E,) how many corners use each undirected edge (2 on a closed manifold)."""
        if self._paired:
            return _frozen(np.full(self.n_corners // 2, 2, dtype=np.int64))
        return _frozen(np.diff(np.append(self._edge_starts, self.n_corners)))

    @property
    def n_edges(self) -> int:
        if self._paired:
            return self.n_corners // 2
        return len(self._edge_starts)

    @cached_property
    def edge_corner(self) -> np.ndarray:
        """(E,) one corner of each edge: the smaller corner id of its corners."""
        adjacency = self._adjacency
        if adjacency is not None:
            return _frozen(np.minimum(*adjacency.edge_corners).astype(np.int64))
        return _frozen(self._edge_sort[0][self._edge_starts])

    @cached_property
    def edge_vertices(self) -> np.ndarray:
        """(E, 2) vertex ids (low, high) of each undirected edge, edges in key order."""
        adjacency = self._adjacency
        out = np.empty((self.n_edges, 2), dtype=np.int64)
        if adjacency is not None:
            upper = adjacency.upper
            out[:, 0] = adjacency.tails[upper]
            out[:, 1] = adjacency.heads[upper]
        else:
            c = self.edge_corner
            a, b = self.corner_vertex[c], self.corner_head[c]
            np.minimum(a, b, out=out[:, 0])
            np.maximum(a, b, out=out[:, 1])
        return _frozen(out)

    @property
    def vertex_graph(self) -> tuple[np.ndarray, np.ndarray]:
        """CSR (offsets, neighbours) of the vertex graph, each edge listed from both ends;
        needs closed edges."""
        adjacency = self._adjacency
        if adjacency is None:
            raise TopologyError(
                "vertex_graph needs every edge shared by exactly two consistently oriented faces"
            )
        return adjacency.offsets, adjacency.heads

    @cached_property
    def opposite_corner(self) -> np.ndarray:
        """(C,) the corner of the reverse directed edge, -1 where the edge is not shared by
        exactly two corners running in opposite directions. int32 while corner ids fit: the
        fan walk gathers from it at random, and half the bytes are ~30 % faster to scatter."""
        corner_type = index_type(self.n_corners)
        adjacency = self._adjacency
        if adjacency is not None:  # every corner has one: no -1 to fill in first
            opposite = np.empty(self.n_corners, dtype=corner_type)
            opposite[adjacency.corner] = adjacency.reverse_corner
            return _frozen(opposite)
        opposite = np.full(self.n_corners, -1, dtype=corner_type)
        sorted_corner, _ = self._edge_sort
        pair_start = self._edge_starts[self.edge_use_count == 2]
        first, second = sorted_corner[pair_start], sorted_corner[pair_start + 1]
        reversed_pair = (self.corner_vertex[first] == self.corner_head[second]) & (
            self.corner_vertex[first] != self.corner_vertex[second]
        )
        first, second = first[reversed_pair], second[reversed_pair]
        opposite[first] = second
        opposite[second] = first
        return _frozen(opposite)

    @cached_property
    def is_closed_manifold_edges(self) -> bool:
        """True when every edge is shared by exactly two faces with opposite directions."""
        if self._paired:
            return True
        return bool(self.n_corners) and bool(np.all(self.opposite_corner >= 0))

    # -- vertices ------------------------------------------------------------------------
    @cached_property
    def vertex_valence(self) -> np.ndarray:
        """(V,) corners (= faces, = edges on a closed manifold) at each vertex: the row
        lengths of the vertex adjacency where it is built (each corner owns one edge out of
        its vertex), else a count."""
        check = self.__dict__.get("fan_check")
        if check is not None and check.offsets is not None:
            return _frozen(np.diff(check.offsets).astype(np.int64))
        adjacency = self.__dict__.get("_adjacency")
        if adjacency is not None:
            return _frozen(np.diff(adjacency.offsets).astype(np.int64))
        return _frozen(np.bincount(self.corner_vertex, minlength=self.n_vertices))

    @cached_property
    def swing(self) -> np.ndarray:
        """(C,) next corner counter-clockwise around the same vertex; needs closed edges."""
        self._require_closed_edges("swing")
        return _frozen(self.step_within_faces(self.opposite_corner, -1))

    @cached_property
    def fan_root(self) -> np.ndarray:
        """(C,) the smallest corner id in each corner's swing cycle: one value per vertex fan."""
        succ = self.swing.copy()
        root = np.arange(self.n_corners, dtype=np.int64)
        for _ in range(_pointer_rounds(int(self.vertex_valence.max(initial=1)))):
            np.minimum(root, root[succ], out=root)
            succ = succ[succ]
        return _frozen(root)

    @cached_property
    def vertex_fan_count(self) -> np.ndarray:
        """(V,) number of separate corner fans at each vertex (1 on a manifold vertex)."""
        roots = np.flatnonzero(self.fan_root == np.arange(self.n_corners))
        return _frozen(np.bincount(self.corner_vertex[roots], minlength=self.n_vertices))

    @cached_property
    def pinched_vertices(self) -> np.ndarray:
        """Vertices whose corners form more than one fan ("bowtie" vertices); needs closed
        edges and faces of 3 or more corners that visit no vertex twice (the validator checks
        all three first).

        Walks the swing cycle from one corner of every vertex at once, vertices of one
        valence k together for k - 1 steps (no compaction between steps), so each corner is
        visited once (pointer jumping visits every corner log2(valence) times, twice): a vertex
        is pinched when its walk comes back before it has seen all its corners.
        Meshes with many distinct high valences fall back to pointer jumping.

        A fan of one corner c would have swing(c) = c: the corners before and after c in its
        face would sit at one vertex, so the face would be a 2-gon or visit that vertex twice.
        So fans have two corners or more, and vertices of valence 2 and 3 are not walked.
        Where the compiled walk has run, its answer: the same test (`fan_check`)."""
        check = self.__dict__.get("fan_check")
        if check is not None and check.paired:
            return check.pinched
        valence = self.vertex_valence
        vertices_of_valence = np.bincount(valence)
        valences = np.flatnonzero(vertices_of_valence)
        if int(valences.sum()) > _MAX_WALK:
            return _frozen(np.flatnonzero(self.vertex_fan_count > 1))
        self._require_closed_edges("pinched_vertices")
        swing = self.__dict__.get("swing")
        swing_of = swing.__getitem__ if swing is not None else self._swing_of
        adjacency = self._adjacency
        if adjacency is None:  # the general edge search paired them: any corner of each vertex
            corner_type = index_type(self.n_corners)
            any_corner = np.empty(self.n_vertices, dtype=corner_type)
            any_corner[self.corner_vertex] = np.arange(self.n_corners, dtype=corner_type)
        else:  # the first entry of each vertex's row
            any_corner = adjacency.corner[np.minimum(adjacency.offsets[:-1], self.n_corners - 1)]
        key_type = np.uint8 if len(vertices_of_valence) <= 256 else np.uint16
        by_valence = np.argsort(valence.astype(key_type), kind="stable")  # a radix sort
        group_end = np.cumsum(vertices_of_valence)
        pinched = []
        for k in valences.tolist():
            if k < 4:
                continue  # a fan has >= 2 corners: below 4 corners there is only one fan
            vertices = by_valence[group_end[k] - vertices_of_valence[k] : group_end[k]]
            start = any_corner[vertices]
            current = swing_of(start)
            early = np.zeros(len(vertices), dtype=bool)
            for _ in range(k - 2):
                early |= current == start
                current = swing_of(current)
            early |= current == start
            pinched.append(vertices[early])
        return _frozen(np.sort(np.concatenate(pinched)) if pinched else np.zeros(0, np.int64))

    def _swing_of(self, corners: np.ndarray) -> np.ndarray:
        """`swing[corners]` without the (C,) swing array: a few corners at a time."""
        degree = self.uniform_degree
        if degree is None:
            return self.opposite_corner[self.prev_corner[corners]]
        if degree & (degree - 1) == 0:  # triangles are not, quads are: bit masks, no modulo
            low = degree - 1
            return self.opposite_corner[(corners & ~low) | ((corners - 1) & low)]
        prev = corners - 1
        prev[corners % degree == 0] += degree
        return self.opposite_corner[prev]

    @cached_property
    def _vertex_orbits(self) -> tuple[np.ndarray, np.ndarray]:
        """CSR of corners ordered counter-clockwise around each vertex, starting at the fan root."""
        if np.any(self.vertex_fan_count > 1):
            bad = np.flatnonzero(self.vertex_fan_count > 1)
            raise TopologyError(
                f"vertices {bad[:8].tolist()} have more than one fan: orbits are undefined"
            )
        # List ranking: cut every cycle before its root, then count steps to the cut.
        root = self.fan_root
        succ = self.swing.copy()
        is_tail = root[succ] == succ
        succ[is_tail] = np.flatnonzero(is_tail)
        steps = (~is_tail).astype(np.int64)
        for _ in range(_pointer_rounds(int(self.vertex_valence.max(initial=1)))):
            steps += steps[succ]
            succ = succ[succ]
        valence = self.vertex_valence
        offsets = np.zeros(self.n_vertices + 1, dtype=np.int64)
        np.cumsum(valence, out=offsets[1:])
        vertex = self.corner_vertex
        rank = valence[vertex] - 1 - steps
        ordered = np.empty(self.n_corners, dtype=np.int64)
        ordered[offsets[vertex] + rank] = np.arange(self.n_corners, dtype=np.int64)
        return _frozen(offsets), _frozen(ordered)

    @property
    def vertex_corner_offsets(self) -> np.ndarray:
        """(V+1,) CSR offsets into `vertex_corners`."""
        return self._vertex_orbits[0]

    @property
    def vertex_corners(self) -> np.ndarray:
        """(C,) corners grouped by vertex, each group counter-clockwise seen from outside."""
        return self._vertex_orbits[1]

    # -- faces ---------------------------------------------------------------------------
    @cached_property
    def face_neighbours(self) -> np.ndarray:
        """(C,) the face across each corner's edge, -1 where there is no unique neighbour."""
        opp = self.opposite_corner
        out = np.where(opp >= 0, self.corner_face[np.maximum(opp, 0)], -1)
        return _frozen(out)

    def _require_closed_edges(self, what: str) -> None:
        if not self.is_closed_manifold_edges:
            raise TopologyError(
                f"{what} needs every edge shared by exactly two consistently oriented faces"
            )


def index_type(count: int) -> type:
    """int32 for ids below `count` where they fit (half the memory and bandwidth of int64
    in gathers and scatters), else int64."""
    return np.int32 if count < 2**31 else np.int64


def uniform_degree(face_offsets: np.ndarray) -> int | None:
    """The common degree when every face has the same number of corners (all-triangle and
    all-quad meshes are the usual case), else None: such meshes reshape instead of gather."""
    n_faces = len(face_offsets) - 1
    if n_faces == 0:
        return None
    degree = int(face_offsets[1] - face_offsets[0])
    if face_offsets[-1] != degree * n_faces or np.any(np.diff(face_offsets) != degree):
        return None
    return degree


def next_in_faces(face_offsets: np.ndarray) -> np.ndarray:
    """(C,) the next corner of each corner's face, for CSR `face_offsets` (a whole mesh's or a
    block's, rebased to 0)."""
    nxt = np.arange(1, face_offsets[-1] + 1, dtype=np.int64)
    nxt[face_offsets[1:] - 1] = face_offsets[:-1]
    return nxt


def prev_in_faces(face_offsets: np.ndarray) -> np.ndarray:
    """(C,) the previous corner of each corner's face, for CSR `face_offsets`."""
    prv = np.arange(-1, face_offsets[-1] - 1, dtype=np.int64)
    prv[face_offsets[:-1]] = face_offsets[1:] - 1
    return prv


def sort_edge_keys(
    low: np.ndarray, high: np.ndarray, n_vertices: int, max_bits: int = 64
) -> tuple[np.ndarray, np.ndarray]:
    """Corner ids ordered by the edge key low * V + high, and the keys in that order.

    The corner id is packed under the key so a plain SIMD `np.sort` does the work (an argsort
    is 6-9x slower). When key and id need more than `max_bits`, corners are first bucketed by
    the top bits of `low` (see `_bucket_order`), which frees those bits, and each bucket is
    sorted the same way.
    """
    n = len(low)
    v = np.int64(max(n_vertices, 1))
    low_bits = max(int(n_vertices - 1).bit_length(), 1)
    high_bits = low_bits
    corner_bits = max(int(n).bit_length(), 1)
    corner_mask = np.uint64((1 << corner_bits) - 1)
    spare = low_bits + high_bits + corner_bits - max_bits
    if spare <= 0:
        packed = low * v
        packed += high
        packed = packed.view(np.uint64)
        packed <<= np.uint64(corner_bits)
        packed |= np.arange(n, dtype=np.uint64)
        packed.sort()
        sorted_corner = (packed & corner_mask).view(np.int64)
        packed >>= np.uint64(corner_bits)
        return sorted_corner, packed.view(np.int64)
    if spare > 16 or spare >= low_bits:
        order = np.argsort(low * v + high)
        return order, (low * v + high)[order]
    shift = low_bits - spare
    order, bounds = _bucket_order(low >> shift, spare, corner_bits)
    packed = low[order].astype(np.int64, copy=False)
    packed &= (1 << shift) - 1
    packed *= v
    packed += high[order]
    packed = packed.view(np.uint64)
    packed <<= np.uint64(corner_bits)
    packed |= order.view(np.uint64)
    for start, stop in itertools.pairwise(bounds):  # over buckets, not faces
        if stop - start > 1:
            packed[start:stop].sort()
    sorted_corner = np.bitwise_and(packed, corner_mask, out=order.view(np.uint64)).view(np.int64)
    packed >>= np.uint64(corner_bits)
    keys = packed.view(np.int64)
    for bucket_id, (start, stop) in enumerate(itertools.pairwise(bounds)):
        keys[start:stop] += (bucket_id << shift) * v  # the bits the bucket stood for
    return sorted_corner, keys


def _bucket_order(
    bucket: np.ndarray, bucket_bits: int, index_bits: int
) -> tuple[np.ndarray, np.ndarray]:
    """The stable order of `bucket` values (< 2**bucket_bits) and where each bucket starts
    in it (2**bucket_bits + 1 bounds): bucket and index packed into one unsigned word and
    sorted by SIMD `np.sort`, about twice as fast as numpy's 16-bit radix argsort."""
    # Strictly below 32 bits: the bound after the last bucket, 2**(bucket + index bits), must fit.
    word = np.uint32 if bucket_bits + index_bits < 32 else np.uint64
    packed = bucket.astype(word)
    packed <<= word(index_bits)
    packed |= np.arange(len(bucket), dtype=word)
    packed.sort()
    starts = np.arange((1 << bucket_bits) + 1, dtype=word) << word(index_bits)
    bounds = np.searchsorted(packed, starts)
    packed &= word((1 << index_bits) - 1)
    return packed.astype(np.int64), bounds


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array
