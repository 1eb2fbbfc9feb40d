"""The validator's checks as a table (`CHECKS`), in the order `validate` runs and reports them.

Each entry names a check, says what must hold before it can run (`needs`: what earlier checks
found; when one does not hold the check is reported as not run, with the reason, never as
passed) and gives the check: a small function of the `Findings` so far that returns the
message of a pass or a `Failure` (its text and where it is). A check records on the findings
what later ones read (the faces of fewer than 3 corners, the used vertices, the components).

All work is whole-array passes. Two worker threads run beside the main thread's edge pairing
and fan walk (numpy releases the GIL): the repeated-vertex search, the geometry and the
components all start with the findings (the components once the directed edges are grouped).
Big meshes, whose pairing, walk and components are compiled (`Topology.compiled`), give the
geometry a worker to itself and run the rest on the main thread, one after the other.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from facelsys.base.errors import TopologyError
from facelsys.base.wording import plural
from facelsys.core.geometry import SolidMeasures, flatness
from facelsys.core.mesh import PolyMesh
from facelsys.core.topology import index_type

EXAMPLES_SHOWN = 8

# Faces of up to this degree compare corners pairwise (d^2 / 2 column compares, fast for the
# small faces of real meshes); larger ones sort their corners, which is linear in the degree
# (a 30,000-sided prism cap took 12 s pairwise).
PAIRWISE_DEGREE = 16


def _first(values: np.ndarray) -> str:
    shown = ", ".join(str(v) for v in values[:EXAMPLES_SHOWN].tolist())
    more = len(values) - EXAMPLES_SHOWN
    return shown + (f" and {more} more" if more > 0 else "")


def _edge_text(edges: np.ndarray) -> str:
    shown = ", ".join(f"{a}-{b}" for a, b in edges[:EXAMPLES_SHOWN].tolist())
    more = len(edges) - EXAMPLES_SHOWN
    return shown + (f" and {more} more" if more > 0 else "")


def faces_with_repeated_vertex(mesh: PolyMesh) -> np.ndarray:
    """Faces that visit some vertex twice, adjacent or not."""
    topo = mesh.topology
    cv = mesh.corner_vertex
    degree = topo.uniform_degree
    if degree is not None and degree <= PAIRWISE_DEGREE:
        # Compare columns of the (F, d) corner table: corner i with corner i + k.
        table = cv.reshape(-1, degree)
        hit = np.zeros(mesh.n_faces, dtype=bool)
        for k in range(1, degree // 2 + 1):
            # Corners k apart, each pair once: k = d/2 pairs i with i + d/2 from both ends.
            for i in range(degree // 2 if 2 * k == degree else degree):
                hit |= table[:, i] == table[:, (i + k) % degree]
        return np.flatnonzero(hit)
    hit = np.zeros(mesh.n_faces, dtype=bool)
    hit[topo.corner_face[cv == topo.corner_head]] = True
    degree_of_corner = topo.face_degree[topo.corner_face]
    # Large faces: sort (face, vertex) keys of their corners; a repeat is two equal neighbours.
    large = np.flatnonzero(degree_of_corner > PAIRWISE_DEGREE)
    if len(large):
        keys = topo.corner_face[large].astype(np.int64) * np.int64(max(mesh.n_vertices, 1))
        keys += cv[large]
        keys.sort()
        same = keys[1:] == keys[:-1]
        hit[keys[1:][same] // max(mesh.n_vertices, 1)] = True
    # Non-adjacent repeats: compare each corner with the one k steps ahead, 2 <= k <= d/2.
    candidates = np.flatnonzero((degree_of_corner >= 4) & (degree_of_corner <= PAIRWISE_DEGREE))
    k = 2
    while len(candidates):
        face = topo.corner_face[candidates]
        degree_here = degree_of_corner[candidates]
        ahead = mesh.face_offsets[face] + (topo.corner_index[candidates] + k) % degree_here
        hit[face[cv[candidates] == cv[ahead]]] = True
        k += 1
        candidates = candidates[degree_here >= 2 * k]
    return np.flatnonzero(hit)


def _duplicate_faces(mesh: PolyMesh, faces: np.ndarray) -> list[tuple[int, int]]:
    """Pairs among `faces` (a small set near a defect) that use the same vertex set."""
    seen: dict[tuple[int, ...], int] = {}
    pairs: list[tuple[int, int]] = []
    for f in faces[:10_000].tolist():  # diagnostic on the failure path only, bounded
        key = tuple(sorted(mesh.face(f).tolist()))
        if key in seen:
            pairs.append((seen[key], f))
        else:
            seen[key] = f
    return pairs


def component_labels(mesh: PolyMesh, manifold: bool) -> tuple[int, np.ndarray]:
    """Connected components of faces linked through shared edges, as (count, label per face).

    On a manifold (closed edges, one fan per vertex) the pieces are those of the vertex-edge
    graph, the smallest graph to search; otherwise faces are linked through shared edges only,
    so pieces touching at a pinched vertex or a crowded edge still count apart. Big meshes
    find the manifold's pieces compiled, by union-find (numbered alike: by smallest vertex)."""
    topo = mesh.topology
    if manifold and topo.compiled:
        from facelsys.core import validate_kernels as kernels  # lazy: numba, for big meshes

        labels = np.empty(mesh.n_vertices, dtype=index_type(mesh.n_vertices))
        face_labels = np.empty(mesh.n_faces, dtype=labels.dtype)
        count = kernels.vertex_components(
            mesh.corner_vertex, mesh.face_offsets, labels, face_labels
        )
        return int(count), face_labels
    from scipy.sparse import csr_array, csr_matrix  # lazy: scipy takes 0.2 s to import
    from scipy.sparse.csgraph import connected_components  # lazy: as above

    if manifold:
        graph_arrays = topo.directed_edge_graph  # = vertex_graph on a closed manifold
        if graph_arrays is None:
            raise TopologyError("the vertex graph needs every directed edge used once")
        offsets, neighbours = graph_arrays
        # The edge weights do not matter: one broadcast 1.0 stands for all of them, where scipy
        # would copy any other array to float64 (C x 8 bytes at the validator's memory peak).
        weights = np.broadcast_to(np.float64(1.0), neighbours.shape)
        graph = csr_array((weights, neighbours, offsets), shape=(mesh.n_vertices,) * 2, copy=False)
        # The graph lists each edge from both ends, so its strong components are its connected
        # ones, found without the transpose that scipy builds for an undirected search.
        count, vertex_labels = connected_components(graph, directed=True, connection="strong")
        face_labels = vertex_labels[mesh.corner_vertex[mesh.face_offsets[:-1]]]
        if count > 1:  # unused vertices form pieces of their own: renumber the used ones
            _, face_labels = np.unique(face_labels, return_inverse=True)
            count = int(face_labels.max()) + 1
        return count, face_labels
    # General case: a face-edge incidence graph, so any shared edge links its faces.
    n = mesh.n_faces + topo.n_edges
    graph = csr_matrix(
        (np.ones(mesh.n_corners, np.int8), (topo.corner_face, mesh.n_faces + topo.edge_of_corner)),
        shape=(n, n),
    )
    _, labels = connected_components(graph, directed=False)
    face_labels = labels[: mesh.n_faces]
    _, face_labels = np.unique(face_labels, return_inverse=True)
    return int(face_labels.max()) + 1 if mesh.n_faces else 0, face_labels


@dataclass(frozen=True)
class Failure:
    """A failed check: what is wrong, and where (the report's index arrays)."""

    message: str
    faces: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    vertices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


class Findings:
    """What the checks of one mesh (with at least one face) found so far, and the work started
    for later ones. The attributes below without a value are set by the check named beside
    them, which runs before any check that reads them."""

    small: np.ndarray  # face_degree: faces of fewer than 3 corners
    edges_ok: bool  # repeated_vertex (the edge pairing runs there): every corner paired
    repeated: np.ndarray  # repeated_vertex: faces that visit a vertex twice
    used: np.ndarray  # unused_vertex: per vertex, whether a face uses it
    n_used: int  # unused_vertex
    n_components: int  # connected
    face_component: np.ndarray  # connected: the piece of each face

    def __init__(
        self,
        mesh: PolyMesh,
        workers: ThreadPoolExecutor,
        edge_tolerance: float,
        area_tolerance: float,
    ) -> None:
        self.mesh = mesh
        self.topo = mesh.topology
        self.workers = workers
        self.edge_tolerance = edge_tolerance
        self.area_tolerance = area_tolerance
        if np.isfinite(mesh.vertices).all():  # one flat pass; rows only when something is off
            self.bad_vertices = np.zeros(0, dtype=np.int64)
        else:
            used = self.topo.vertex_valence > 0
            self.bad_vertices = np.flatnonzero(used & ~np.isfinite(mesh.vertices).all(axis=1))
        self.finite = len(self.bad_vertices) == 0
        # Compiled meshes leave the geometry, their longest part (0.29 s of 0.35 at 5M quads),
        # a core to itself: the main thread runs the other passes (None: not submitted).
        on_main = self.topo.compiled
        self.repeating: Future[np.ndarray] | None = (
            None if on_main else workers.submit(faces_with_repeated_vertex, mesh)
        )
        # The geometry writes nothing of face size: little on top of the pairing.
        self.measuring: Future[SolidMeasures] | None = (
            workers.submit(lambda: mesh.solid_measures) if self.finite else None
        )
        # The components of the vertex graph, right on a manifold (which later checks find
        # out), as soon as the directed edges are grouped: beside the pairing and fan walk.
        self.manifold_components: Future[tuple[int, np.ndarray]] | None = (
            None if on_main else workers.submit(component_labels, mesh, True)
        )
        self.vertex_ok = False  # vertex_manifold, when it runs and passes
        self.genus: int | None = None  # euler, when it runs and passes
        self.volume: float | None = None  # volume, when it runs

    @property
    def euler(self) -> int:
        """V - E + F over the used vertices."""
        return self.n_used - self.topo.n_edges + self.mesh.n_faces

    @cached_property
    def solid(self) -> SolidMeasures:
        """The geometry's measures (finite coordinates only)."""
        assert self.measuring is not None
        return self.measuring.result()

    @cached_property
    def diagonal(self) -> float:
        low, high = self.solid.bounds
        return float(np.linalg.norm(high - low))


Verdict = str | Failure  # the message of a pass, or the failure


def _finite(found: Findings) -> Verdict:
    bad = found.bad_vertices
    if len(bad) == 0:
        return "all coordinates finite"
    return Failure(
        f"{plural(len(bad), 'vertex', 'vertices')} with NaN or infinite coordinates: {_first(bad)}",
        vertices=bad,
    )


def _face_degree(found: Findings) -> Verdict:
    topo = found.topo
    if (topo.uniform_degree or 0) >= 3:  # all triangles, all quads, ...: no degree array
        found.small = np.zeros(0, dtype=np.int64)
    else:
        found.small = np.flatnonzero(topo.face_degree < 3)
    small = found.small
    if len(small) == 0:
        return "every face has >= 3 corners"
    return Failure(f"{plural(len(small), 'face')} with < 3 corners: {_first(small)}", small)


def _repeated_vertex(found: Findings) -> Verdict:
    # The edge pairing (compiled with the fan walk on big meshes), on this thread while the
    # worker looks for repeats.
    found.topo.fan_check  # noqa: B018  (computed here, read by the topology's answers)
    found.edges_ok = found.topo.is_closed_manifold_edges
    repeating = found.repeating
    repeated = found.repeated = (
        faces_with_repeated_vertex(found.mesh) if repeating is None else repeating.result()
    )
    if len(repeated) == 0:
        return "no face visits a vertex twice"
    return Failure(
        f"{plural(len(repeated), 'face')} visiting a vertex twice: {_first(repeated)}", repeated
    )


def _unused_vertex(found: Findings) -> Verdict:
    found.used = found.topo.vertex_valence > 0  # the pairing's vertex adjacency counts them
    found.n_used = int(found.used.sum())
    unused = np.flatnonzero(~found.used)
    if len(unused) == 0:
        return "every vertex is used"
    return Failure(
        f"{plural(len(unused), 'vertex', 'vertices')} used by no face: {_first(unused)}",
        vertices=unused,
    )


# closed, edge_manifold and oriented all pass at once when every corner has an opposite corner
# (`edges_ok`); otherwise each failure is located.


def _closed(found: Findings) -> Verdict:
    topo = found.topo
    if not found.edges_ok:
        open_edges = np.flatnonzero(topo.edge_use_count == 1)
        if len(open_edges):
            return Failure(
                f"{plural(len(open_edges), 'boundary edge')} (belonging to one face): "
                f"{_edge_text(topo.edge_vertices[open_edges])}",
                faces=np.unique(topo.corner_face[np.isin(topo.edge_of_corner, open_edges)]),
                edges=topo.edge_vertices[open_edges],
            )
    return "every edge has two faces"


def _edge_manifold(found: Findings) -> Verdict:
    topo = found.topo
    if not found.edges_ok:
        crowded = np.flatnonzero(topo.edge_use_count > 2)
        if len(crowded):
            crowded_faces = np.unique(topo.corner_face[np.isin(topo.edge_of_corner, crowded)])
            duplicates = _duplicate_faces(found.mesh, crowded_faces)
            note = (
                "; duplicated faces: " + ", ".join(f"{a} = {b}" for a, b in duplicates[:8])
                if duplicates
                else ""
            )
            return Failure(
                f"{plural(len(crowded), 'edge')} shared by more than two faces: "
                f"{_edge_text(topo.edge_vertices[crowded])}{note}",
                faces=crowded_faces,
                edges=topo.edge_vertices[crowded],
            )
    return "no edge has more than two faces"


def _oriented(found: Findings) -> Verdict:
    topo = found.topo
    if not found.edges_ok:
        corner_edge = topo.edge_of_corner
        consistent = np.zeros(topo.n_edges, dtype=bool)
        consistent[corner_edge[topo.opposite_corner >= 0]] = True
        misoriented = np.flatnonzero((topo.edge_use_count == 2) & ~consistent)
        if len(misoriented):
            bad_corner = np.isin(corner_edge, misoriented)
            per_face = np.bincount(topo.corner_face[bad_corner], minlength=found.mesh.n_faces)
            flipped = np.flatnonzero(per_face * 2 > topo.face_degree)
            faces = flipped if len(flipped) else np.flatnonzero(per_face)
            return Failure(
                f"{plural(len(misoriented), 'edge')} running the same way in both faces: "
                f"{_edge_text(topo.edge_vertices[misoriented])}; "
                + (
                    f"faces flipped against most neighbours: {_first(flipped)}"
                    if len(flipped)
                    else f"faces involved: {_first(faces)}"
                ),
                faces=faces,
                edges=topo.edge_vertices[misoriented],
            )
    return "neighbouring faces agree in orientation"


def _vertex_manifold(found: Findings) -> Verdict:
    pinched = found.topo.pinched_vertices
    found.vertex_ok = len(pinched) == 0
    if found.vertex_ok:
        return "one fan of faces around every vertex"
    return Failure(
        f"{plural(len(pinched), 'vertex', 'vertices')} where separate fans of faces touch: "
        f"{_first(pinched)}",
        vertices=pinched,
    )


def _connected(found: Findings) -> Verdict:
    if found.vertex_ok:
        components = found.manifold_components
        count, face_component = (
            component_labels(found.mesh, True) if components is None else components.result()
        )
    else:
        # Wrong (or refused) off a manifold: let it end first, whatever it found.
        if found.manifold_components is not None:
            wait([found.manifold_components])
        count, face_component = component_labels(found.mesh, False)
    found.n_components, found.face_component = count, face_component
    if count == 1:
        return "one connected surface"
    sizes = np.bincount(face_component)
    smallest = np.argsort(sizes, kind="stable")[: count - 1]
    return Failure(
        f"{count} separate pieces (face counts {sorted(sizes.tolist())[::-1][:8]})",
        faces=np.flatnonzero(np.isin(face_component, smallest)),
    )


def _euler(found: Findings) -> Verdict:
    # Per piece: chi = V - E + F must be 2 - 2g with g >= 0.
    euler, count, face_component = found.euler, found.n_components, found.face_component
    if count == 1:
        chi_c = np.array([euler])
    else:
        mesh = found.mesh
        corner_component = face_component[found.topo.corner_face]
        vertex_component = np.zeros(mesh.n_vertices, dtype=np.int64)
        vertex_component[mesh.corner_vertex] = corner_component  # one piece per vertex
        v_c = np.bincount(vertex_component[found.used], minlength=count)
        e_c = np.bincount(corner_component, minlength=count) // 2
        f_c = np.bincount(face_component, minlength=count)
        chi_c = v_c - e_c + f_c
    bad = np.flatnonzero((chi_c > 2) | (chi_c % 2 != 0))
    if len(bad) == 0:
        found.genus = int((2 * count - euler) // 2)
        return f"V - E + F = {euler}, genus {found.genus}"
    return Failure(
        f"Euler characteristic {chi_c[bad].tolist()} of pieces {bad.tolist()} is not 2 - 2g",
        faces=np.flatnonzero(np.isin(face_component, bad)),
    )


def _short_edge(found: Findings) -> Verdict:
    min_length = found.edge_tolerance * found.diagonal
    if not found.solid.shortest_edge < min_length:
        return f"no edge shorter than {found.edge_tolerance:g} x diagonal"
    topo = found.topo
    short = found.mesh.corner_edge_lengths < min_length
    short_edges = np.unique(topo.edge_of_corner[short])
    return Failure(
        f"{plural(len(short_edges), 'edge')} shorter than {found.edge_tolerance:g} x the "
        f"bounding-box diagonal: {_edge_text(topo.edge_vertices[short_edges])}",
        faces=np.unique(topo.corner_face[short]),
        edges=topo.edge_vertices[short_edges],
    )


def _zero_area(found: Findings) -> Verdict:
    if found.solid.flattest_face > found.area_tolerance:
        return "no face without area"
    mesh = found.mesh
    ratios = flatness(mesh.face_newell, mesh.face_measures.perimeters)
    flat = np.flatnonzero(ratios <= found.area_tolerance)
    return Failure(f"{plural(len(flat), 'face')} with (nearly) zero area: {_first(flat)}", flat)


def _volume(found: Findings) -> Verdict:
    side = max(found.diagonal, 1e-300)
    tiny = side * side * side * 1e-15  # inf, not OverflowError, past 5e102
    volume = found.volume = found.solid.volume
    if volume > tiny:
        return f"signed volume {volume:.6g} > 0"
    return Failure(
        f"signed volume {volume:.6g} is not positive"
        + (": the faces point inward (inside-out)" if volume < 0 else "")
    )


@dataclass(frozen=True)
class Need:
    """What must hold of the findings before a check can run, and the reason it did not."""

    holds: Callable[[Findings], bool]
    reason: str


FINITE = Need(lambda found: found.finite, "coordinates are not finite")
EDGES = Need(lambda found: found.edges_ok, "needs closed, manifold, oriented edges")
FANS = Need(  # the fan walk needs paired corners around vertices it can tell apart
    lambda found: found.edges_ok and len(found.repeated) == 0 and len(found.small) == 0,
    "needs closed, manifold, oriented edges and faces of 3 or more distinct corners",
)
MANIFOLD = Need(lambda found: found.edges_ok and found.vertex_ok, "needs a closed manifold")


@dataclass(frozen=True)
class CheckSpec:
    """One check: its name in the report, what it needs, the check, and whether it measures
    the geometry (the others are `finite` and checks of connectivity alone)."""

    name: str
    check: Callable[[Findings], Verdict]
    needs: tuple[Need, ...] = ()
    geometric: bool = False


CHECKS: tuple[CheckSpec, ...] = (
    CheckSpec("finite", _finite),
    CheckSpec("face_degree", _face_degree),
    CheckSpec("repeated_vertex", _repeated_vertex),
    CheckSpec("unused_vertex", _unused_vertex),
    CheckSpec("closed", _closed),
    CheckSpec("edge_manifold", _edge_manifold),
    CheckSpec("oriented", _oriented),
    CheckSpec("vertex_manifold", _vertex_manifold, (FANS,)),
    CheckSpec("connected", _connected),
    CheckSpec("euler", _euler, (MANIFOLD,)),
    CheckSpec("short_edge", _short_edge, (FINITE,), geometric=True),
    CheckSpec("zero_area", _zero_area, (FINITE,), geometric=True),
    CheckSpec("volume", _volume, (FINITE, EDGES), geometric=True),
)
