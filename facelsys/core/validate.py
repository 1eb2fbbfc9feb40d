"""The validator: is this mesh a closed, oriented, connected 2-manifold that bounds a solid?

Common checkers each miss some defect (a pinched vertex passes trimesh, an inside-out or
two-part mesh passes manifold3d), so facelsys checks everything itself, in whole-array passes:

- `finite`: every used coordinate is finite;
- `face_degree`: every face has at least 3 corners;
- `repeated_vertex`: no face visits a vertex twice;
- `unused_vertex`: every vertex is used by some face;
- `closed`: no edge belongs to only one face;
- `edge_manifold`: no edge belongs to more than two faces (duplicated faces are named);
- `oriented`: the two faces of every edge run through it in opposite directions;
- `vertex_manifold`: the faces around each vertex form one fan (no "bowtie" vertex);
- `connected`: one connected surface;
- `euler`: V - E + F = 2 - 2g with an integral genus g >= 0;
- `short_edge`: no edge shorter than `edge_tolerance` times the bounding-box diagonal;
- `zero_area`: no face whose area is below `area_tolerance` times its perimeter squared;
- `volume`: the signed volume is positive (normals point outward).

A check that depends on an earlier failed one is reported as not run, never as passed.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse import csr_array, csr_matrix
from scipy.sparse.csgraph import connected_components

from facelsys.base.errors import FacelsysError
from facelsys.base.wording import plural
from facelsys.core.geometry import flatness
from facelsys.core.mesh import PolyMesh

EXAMPLES_SHOWN = 8

# The checks about connectivity alone: an operator or scheme keeps all of these by construction,
# whatever its parameters (the geometric ones can fail for degenerate settings).
TOPOLOGY_CHECKS = (
    "finite",
    "face_degree",
    "repeated_vertex",
    "unused_vertex",
    "closed",
    "edge_manifold",
    "oriented",
    "vertex_manifold",
    "connected",
    "euler",
)


class MeshValidityError(FacelsysError):
    """A mesh is not a closed, oriented, connected 2-manifold; carries the full report."""

    def __init__(self, message: str, report: ValidationReport) -> None:
        super().__init__(message)
        self.report = report


@dataclass(frozen=True)
class Check:
    """One check's verdict. `ok` is None when the check could not run; the index arrays
    say where it failed."""

    name: str
    ok: bool | None
    message: str = ""
    faces: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    vertices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "ok": self.ok, "message": self.message}
        if self.ok is False:
            out["faces"] = self.faces[:100].tolist()
            out["edges"] = self.edges[:100].tolist()
            out["vertices"] = self.vertices[:100].tolist()
            out["counts"] = {
                "faces": len(self.faces),
                "edges": len(self.edges),
                "vertices": len(self.vertices),
            }
        return out


@dataclass(frozen=True)
class ValidationReport:
    """All checks of one mesh, and the numbers that describe it."""

    checks: tuple[Check, ...]
    n_vertices: int
    n_edges: int
    n_faces: int
    euler_characteristic: int
    components: int | None
    genus: int | None
    volume: float | None

    @property
    def ok(self) -> bool:
        return all(check.ok for check in self.checks)

    @property
    def failures(self) -> tuple[Check, ...]:
        return tuple(check for check in self.checks if check.ok is False)

    def check(self, name: str) -> Check:
        for check in self.checks:
            if check.name == name:
                return check
        raise KeyError(name)

    def summary(self) -> str:
        """One line: valid or the names of the failed checks."""
        if self.ok:
            return (
                f"valid closed 2-manifold: V={self.n_vertices} E={self.n_edges} "
                f"F={self.n_faces} genus={self.genus} volume={self.volume:.6g}"
            )
        return "invalid: " + ", ".join(f"{c.name} ({c.message})" for c in self.failures)

    def __str__(self) -> str:
        lines = [self.summary()]
        for check in self.checks:
            mark = {True: "ok  ", False: "FAIL", None: "skip"}[check.ok]
            lines.append(f"  {mark} {check.name:<16} {check.message}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "vertices": self.n_vertices,
            "edges": self.n_edges,
            "faces": self.n_faces,
            "euler_characteristic": self.euler_characteristic,
            "components": self.components,
            "genus": self.genus,
            "volume": self.volume,
            "checks": [check.to_dict() for check in self.checks],
        }


def _first(values: np.ndarray) -> str:
    shown = ", ".join(str(v) for v in values[:EXAMPLES_SHOWN].tolist())
    more = len(values) - EXAMPLES_SHOWN
    return shown + (f" and {more} more" if more > 0 else "")


def _edge_text(edges: np.ndarray) -> str:
    shown = ", ".join(f"{a}-{b}" for a, b in edges[:EXAMPLES_SHOWN].tolist())
    more = len(edges) - EXAMPLES_SHOWN
    return shown + (f" and {more} more" if more > 0 else "")


def _skipped(name: str, reason: str) -> Check:
    return Check(name, None, f"not run: {reason}")


# Faces of up to this degree compare corners pairwise (d^2 / 2 column compares, fast for the
# small faces of real meshes); larger ones sort their corners, which is linear in the degree
# (a 30,000-sided prism cap took 12 s pairwise).
PAIRWISE_DEGREE = 16


def _faces_with_repeated_vertex(mesh: PolyMesh) -> np.ndarray:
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


def _component_labels(mesh: PolyMesh, manifold: bool) -> tuple[int, np.ndarray]:
    """Connected components of faces linked through shared edges, as (count, label per face).

    On a manifold (closed edges, one fan per vertex) the pieces are those of the vertex-edge
    graph, the smallest graph to search; otherwise faces are linked through shared edges only,
    so pieces touching at a pinched vertex or a crowded edge still count apart."""
    topo = mesh.topology
    if manifold:
        offsets, neighbours = topo.vertex_graph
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


def _edge_checks(mesh: PolyMesh) -> list[Check]:
    """`closed`, `edge_manifold` and `oriented`: all pass at once when every corner has an
    opposite corner; otherwise each failure is located."""
    topo = mesh.topology
    if topo.is_closed_manifold_edges:
        return [
            Check("closed", True, "every edge has two faces"),
            Check("edge_manifold", True, "no edge has more than two faces"),
            Check("oriented", True, "neighbouring faces agree in orientation"),
        ]
    checks: list[Check] = []
    n_faces = mesh.n_faces
    counts = topo.edge_use_count
    edge_vertices = topo.edge_vertices
    corner_edge = topo.edge_of_corner
    open_edges = np.flatnonzero(counts == 1)
    open_faces = np.unique(topo.corner_face[np.isin(corner_edge, open_edges)])
    checks.append(
        Check("closed", True, "every edge has two faces")
        if len(open_edges) == 0
        else Check(
            "closed",
            False,
            f"{plural(len(open_edges), 'boundary edge')} (belonging to one face): "
            f"{_edge_text(edge_vertices[open_edges])}",
            faces=open_faces,
            edges=edge_vertices[open_edges],
        )
    )

    crowded = np.flatnonzero(counts > 2)
    if len(crowded) == 0:
        checks.append(Check("edge_manifold", True, "no edge has more than two faces"))
    else:
        crowded_faces = np.unique(topo.corner_face[np.isin(corner_edge, crowded)])
        duplicates = _duplicate_faces(mesh, crowded_faces)
        note = (
            "; duplicated faces: " + ", ".join(f"{a} = {b}" for a, b in duplicates[:8])
            if duplicates
            else ""
        )
        checks.append(
            Check(
                "edge_manifold",
                False,
                f"{plural(len(crowded), 'edge')} shared by more than two faces: "
                f"{_edge_text(edge_vertices[crowded])}{note}",
                faces=crowded_faces,
                edges=edge_vertices[crowded],
            )
        )

    paired = counts == 2
    has_partner = topo.opposite_corner >= 0
    consistent = np.zeros(topo.n_edges, dtype=bool)
    consistent[corner_edge[has_partner]] = True
    misoriented = np.flatnonzero(paired & ~consistent)
    if len(misoriented) == 0:
        checks.append(Check("oriented", True, "neighbouring faces agree in orientation"))
    else:
        bad_corner = np.isin(corner_edge, misoriented)
        per_face = np.bincount(topo.corner_face[bad_corner], minlength=n_faces)
        flipped = np.flatnonzero(per_face * 2 > topo.face_degree)
        faces = flipped if len(flipped) else np.flatnonzero(per_face)
        checks.append(
            Check(
                "oriented",
                False,
                f"{plural(len(misoriented), 'edge')} running the same way in both faces: "
                f"{_edge_text(edge_vertices[misoriented])}; "
                + (
                    f"faces flipped against most neighbours: {_first(flipped)}"
                    if len(flipped)
                    else f"faces involved: {_first(faces)}"
                ),
                faces=faces,
                edges=edge_vertices[misoriented],
            )
        )

    return checks


def validate(
    mesh: PolyMesh, *, edge_tolerance: float = 1e-9, area_tolerance: float = 1e-12
) -> ValidationReport:
    """Run every check on `mesh` and return the report (never raises on a bad mesh)."""
    # Two workers beside the main thread's edge pairing and fan walk (numpy releases the
    # GIL): the repeated-vertex check, the geometry, the components. None outlives the call.
    workers = ThreadPoolExecutor(max_workers=2)
    try:
        return _validate(mesh, workers, edge_tolerance, area_tolerance)
    finally:
        workers.shutdown(wait=True, cancel_futures=True)


def _validate(
    mesh: PolyMesh, workers: ThreadPoolExecutor, edge_tolerance: float, area_tolerance: float
) -> ValidationReport:
    topo = mesh.topology
    checks: list[Check] = []
    n_faces = mesh.n_faces

    if n_faces == 0:
        empty = Check("faces", False, "the mesh has no faces")
        return ValidationReport((empty,), mesh.n_vertices, 0, 0, mesh.n_vertices, 0, None, None)

    if np.isfinite(mesh.vertices).all():  # one flat pass; rows only when something is off
        bad_vertices = np.zeros(0, dtype=np.int64)
    else:
        used = topo.vertex_valence > 0
        bad_vertices = np.flatnonzero(used & ~np.isfinite(mesh.vertices).all(axis=1))
    finite_ok = len(bad_vertices) == 0
    repeated_vertex = workers.submit(_faces_with_repeated_vertex, mesh)
    if finite_ok:  # the geometry writes nothing of face size: little on top of the pairing
        geometry = workers.submit(lambda: mesh.solid_measures)
    checks.append(
        Check("finite", True, "all coordinates finite")
        if finite_ok
        else Check(
            "finite",
            False,
            f"{plural(len(bad_vertices), 'vertex', 'vertices')} with NaN or infinite coordinates: "
            f"{_first(bad_vertices)}",
            vertices=bad_vertices,
        )
    )

    if (topo.uniform_degree or 0) >= 3:  # all triangles, all quads, ...: no degree array
        small = np.zeros(0, dtype=np.int64)
    else:
        small = np.flatnonzero(topo.face_degree < 3)
    checks.append(
        Check("face_degree", True, "every face has >= 3 corners")
        if len(small) == 0
        else Check(
            "face_degree",
            False,
            f"{plural(len(small), 'face')} with < 3 corners: {_first(small)}",
            small,
        )
    )

    edge_checks = _edge_checks(mesh)  # the edge pairing, while the worker checks faces
    used = topo.vertex_valence > 0  # after the pairing, whose vertex adjacency counts them
    n_used = int(used.sum())
    repeated = repeated_vertex.result()
    checks.append(
        Check("repeated_vertex", True, "no face visits a vertex twice")
        if len(repeated) == 0
        else Check(
            "repeated_vertex",
            False,
            f"{plural(len(repeated), 'face')} visiting a vertex twice: {_first(repeated)}",
            repeated,
        )
    )

    unused = np.flatnonzero(~used)
    checks.append(
        Check("unused_vertex", True, "every vertex is used")
        if len(unused) == 0
        else Check(
            "unused_vertex",
            False,
            f"{plural(len(unused), 'vertex', 'vertices')} used by no face: {_first(unused)}",
            vertices=unused,
        )
    )

    checks.extend(edge_checks)
    edges_ok = topo.is_closed_manifold_edges
    fans_walkable = edges_ok and len(repeated) == 0 and len(small) == 0
    if fans_walkable:
        # The components of the vertex graph, right on a manifold, are found beside the fan
        # walk that decides whether it is one.
        manifold_components = workers.submit(_component_labels, mesh, True)
        pinched = topo.pinched_vertices
        checks.append(
            Check("vertex_manifold", True, "one fan of faces around every vertex")
            if len(pinched) == 0
            else Check(
                "vertex_manifold",
                False,
                f"{plural(len(pinched), 'vertex', 'vertices')} where separate fans of faces touch: "
                f"{_first(pinched)}",
                vertices=pinched,
            )
        )
        vertex_ok = len(pinched) == 0
    else:
        checks.append(
            _skipped(
                "vertex_manifold",
                "needs closed, manifold, oriented edges and faces of 3 or more distinct corners",
            )
        )
        vertex_ok = False

    if vertex_ok:
        n_components, face_component = manifold_components.result()
    else:
        if fans_walkable:
            manifold_components.result()  # wrong for a pinched mesh; let it end first
        n_components, face_component = _component_labels(mesh, False)
    if n_components == 1:
        checks.append(Check("connected", True, "one connected surface"))
    else:
        sizes = np.bincount(face_component)
        smallest = np.argsort(sizes, kind="stable")[: n_components - 1]
        stray = np.flatnonzero(np.isin(face_component, smallest))
        checks.append(
            Check(
                "connected",
                False,
                f"{n_components} separate pieces (face counts {sorted(sizes.tolist())[::-1][:8]})",
                faces=stray,
            )
        )

    euler = n_used - topo.n_edges + n_faces
    genus: int | None = None
    if edges_ok and vertex_ok:
        # Per piece: chi = V - E + F must be 2 - 2g with g >= 0.
        if n_components == 1:
            chi_c = np.array([euler])
        else:
            corner_component = face_component[topo.corner_face]
            vertex_component = np.zeros(mesh.n_vertices, dtype=np.int64)
            vertex_component[mesh.corner_vertex] = corner_component  # one piece per vertex
            v_c = np.bincount(vertex_component[used], minlength=n_components)
            e_c = np.bincount(corner_component, minlength=n_components) // 2
            f_c = np.bincount(face_component, minlength=n_components)
            chi_c = v_c - e_c + f_c
        bad = np.flatnonzero((chi_c > 2) | (chi_c % 2 != 0))
        if len(bad) == 0:
            genus = int((2 * n_components - euler) // 2)
            checks.append(Check("euler", True, f"V - E + F = {euler}, genus {genus}"))
        else:
            checks.append(
                Check(
                    "euler",
                    False,
                    f"Euler characteristic {chi_c[bad].tolist()} of pieces {bad.tolist()} "
                    "is not 2 - 2g",
                    faces=np.flatnonzero(np.isin(face_component, bad)),
                )
            )
    else:
        checks.append(_skipped("euler", "needs a closed manifold"))

    volume: float | None = None
    if finite_ok:
        solid = geometry.result()
        low, high = solid.bounds
        diagonal = float(np.linalg.norm(high - low))
        min_length = edge_tolerance * diagonal
        if not solid.shortest_edge < min_length:
            checks.append(
                Check("short_edge", True, f"no edge shorter than {edge_tolerance:g} x diagonal")
            )
        else:
            short = mesh.corner_edge_lengths < min_length
            short_edges = np.unique(topo.edge_of_corner[short])
            checks.append(
                Check(
                    "short_edge",
                    False,
                    f"{plural(len(short_edges), 'edge')} shorter than {edge_tolerance:g} x the "
                    f"bounding-box diagonal: {_edge_text(topo.edge_vertices[short_edges])}",
                    faces=np.unique(topo.corner_face[short]),
                    edges=topo.edge_vertices[short_edges],
                )
            )
        if solid.flattest_face > area_tolerance:
            checks.append(Check("zero_area", True, "no face without area"))
        else:
            ratios = flatness(mesh.face_newell, mesh.face_measures.perimeters)
            flat = np.flatnonzero(ratios <= area_tolerance)
            checks.append(
                Check(
                    "zero_area",
                    False,
                    f"{plural(len(flat), 'face')} with (nearly) zero area: {_first(flat)}",
                    faces=flat,
                )
            )
        side = max(diagonal, 1e-300)
        tiny = side * side * side * 1e-15  # inf, not OverflowError, past 5e102
        if not edges_ok:  # an open or crossed surface encloses nothing: its sum is arbitrary
            checks.append(_skipped("volume", "needs closed, manifold, oriented edges"))
        else:
            volume = solid.volume
            checks.append(
                Check("volume", True, f"signed volume {volume:.6g} > 0")
                if volume > tiny
                else Check(
                    "volume",
                    False,
                    f"signed volume {volume:.6g} is not positive"
                    + (": the faces point inward (inside-out)" if volume < 0 else ""),
                )
            )
    else:
        for name in ("short_edge", "zero_area", "volume"):
            checks.append(_skipped(name, "coordinates are not finite"))

    return ValidationReport(
        tuple(checks),
        n_used,
        topo.n_edges,
        n_faces,
        euler,
        n_components,
        genus,
        volume,
    )


def require_valid(mesh: PolyMesh, context: str) -> ValidationReport:
    """Validate `mesh`; raise `MeshValidityError` naming `context` and every failure."""
    report = validate(mesh)
    if not report.ok:
        raise MeshValidityError(
            f"{context}: not a closed 2-manifold mesh\n{failures_text(report)}", report
        )
    return report


def failures_text(report: ValidationReport) -> str:
    """One indented line per failed check: name and message."""
    return "\n".join(f"  {c.name}: {c.message}" for c in report.failures)
