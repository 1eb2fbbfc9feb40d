"""Random vertex displacement: the paper's terrain step (section 3.4, "Loop style remeshing with
random vertex displacements is widely used for terrain generation").

`displace(amount: A)` moves every vertex along its normal by a length drawn uniformly in
[-A, A]; `displace(amount: A, free: true)` moves it to a point drawn uniformly in the ball of
radius A around it. A is an expression read at every vertex (`VertexView`: there `center` is
the vertex's position, `normal` its normal, `size` the mean length of its edges, `area` the
mean area of the faces around it, `degree` its valence, `rand()` a draw of its own).

It is a global step like the schemes (`each`, `at N`, `finally`), but not a rewrite: faces,
labels, lineage, paths and provenance stay as they are, so it adds no path segment and the
face counts do not change. Only the vertex positions do; a large amount can make the surface
cut itself, which the printability report says as for every other step.

Reproducible: a vertex's draws hash the program's random seed, the generation, the repetition
(`times`) and the vertex's identity (`VertexView.identity`): the lineages of the faces around
it and its place in each, refined by its neighbours' where those do not tell it apart,
combined so that neither vertex nor face order matters. The sums over a vertex's corners
(its normal, size and area) are taken in an order read off those identities too, so a seed
mesh whose vertices or faces another tool renumbered is displaced to the same positions, bit
for bit.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from facelsys.base.hashing import hash_parts, splitmix64
from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, SafeRange
from facelsys.ops.recipe import lineage_of
from facelsys.schemes.census import Census, Elements, Hist, Layout, Made, Run
from facelsys.schemes.common import ranges, require_closed, scheme_key
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.specs import SchemeSpec, register_scheme

KEY = scheme_key("displace")
_UNIT = 1.0 / (1 << 53)
_ODD = np.uint64(0x9E3779B97F4A7C15)
# Refinement rounds at most (each tells apart vertices one edge further from what differs).
MAX_ROUNDS = 32


class VertexView:
    """A mesh's vertices, seen as the per-face queries see faces: the queries' array forms
    (`facelsys.lang.semantics.QUERIES`) read `face_*` arrays of the mesh in their context, so
    an expression evaluated over this view with one entry per vertex reads, at each vertex,
    its position (`face_centroids`), unit normal (`face_normals`: the normalized sum of the
    Newell vectors of the faces around it, so area-weighted; zero where they cancel), the mean
    length of its edges (`face_sizes`), the mean area of its faces (`face_areas`) and its
    valence (`face_degree`). `identity` is what its random draws hash. Needs a closed
    manifold (every edge between two faces)."""

    def __init__(self, mesh: PolyMesh) -> None:
        require_closed(mesh, "displace")
        self.mesh = mesh

    @cached_property
    def corner_identity(self) -> np.ndarray:
        """(C,) per corner: its face's lineage and its index in the face, mixed: the same
        corner whatever the vertex and face order."""
        topo = self.mesh.topology
        with np.errstate(over="ignore"):
            key = lineage_of(self.mesh)[topo.corner_face] * _ODD
            key += topo.corner_index.astype(np.uint64)
        return splitmix64(key)

    @cached_property
    def identity(self) -> np.ndarray:
        """(V,) uint64 per vertex, distinct where the structure around the vertices differs.

        First its corners' identities summed (wrapping, so in any order) and mixed. Faces a
        scheme makes at old vertices and edges share their parent's lineage, so vertices can
        share this: those are refined, round by round, by their neighbours' identities (a
        Weisfeiler-Lehman refinement over the edges, each neighbour keyed by the corner
        leading to it), while a round tells more of them apart. Vertices no lineage tells
        apart (a symmetry of the lineages) take their position in too. A vertex told apart
        at first keeps its identity whatever is done elsewhere in the mesh."""
        mesh = self.mesh
        total = np.zeros(mesh.n_vertices, dtype=np.uint64)
        np.add.at(total, mesh.corner_vertex, self.corner_identity)
        identity = splitmix64(total)
        shared = _shared(identity)
        head = mesh.topology.corner_head
        for _ in range(MAX_ROUNDS):
            if not shared.any():
                return identity
            total[:] = 0
            with np.errstate(over="ignore"):
                np.add.at(
                    total, mesh.corner_vertex, splitmix64(identity[head] ^ self.corner_identity)
                )
                refined = np.where(shared, splitmix64(identity * _ODD + total), identity)
            still = _shared(refined)
            if np.count_nonzero(still) == np.count_nonzero(shared):
                break  # no vertex told apart this round: the lineages are symmetric here
            identity, shared = refined, still
        if shared.any():
            positions = np.ascontiguousarray(mesh.vertices[shared], dtype=np.float64) + 0.0
            bits = positions.view(np.uint64).reshape(-1, 3)
            identity = identity.copy()
            identity[shared] = hash_parts(identity[shared], bits[:, 0], bits[:, 1], bits[:, 2])
        return identity

    @cached_property
    def _corners(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The faces in the order of a key of their own (the identities of their first two
        vertices: a directed edge, which one face alone has), and their corners in that order,
        face by face, with each of those corners' face and vertex. Per-vertex sums added in
        this order are the same, bit for bit, whatever order the mesh lists its vertices and
        faces in."""
        mesh = self.mesh
        topo = mesh.topology
        degree = topo.uniform_degree
        first = mesh.face_offsets[:-1]
        tail = self.identity[mesh.corner_vertex[first]]
        head = self.identity[mesh.corner_vertex[first + 1]]
        with np.errstate(over="ignore"):
            order = np.argsort(splitmix64(tail * _ODD + head))  # distinct keys: no ties
        if degree is not None:
            faces = np.broadcast_to(order[:, None], (len(order), degree)).reshape(-1)
            corners = (order[:, None] * degree + np.arange(degree)).reshape(-1)
        else:
            corners = ranges(mesh.face_offsets[order], topo.face_degree[order])
            faces = topo.corner_face[corners]
        return faces, corners, mesh.corner_vertex[corners]

    def _sum(self, per_corner: np.ndarray) -> np.ndarray:
        """(V,) sums over each vertex's corners of (C,) values, in the faces' own order."""
        _, corners, vertex = self._corners
        return np.bincount(vertex, per_corner[corners], minlength=self.mesh.n_vertices)

    def _sum_faces(self, per_face: np.ndarray) -> np.ndarray:
        """(V,) sums over the faces around each vertex of (F,) values, in their own order."""
        faces, _, vertex = self._corners
        return np.bincount(vertex, per_face[faces], minlength=self.mesh.n_vertices)

    @cached_property
    def face_degree(self) -> np.ndarray:
        return self.mesh.topology.vertex_valence

    @cached_property
    def face_centroids(self) -> np.ndarray:
        return self.mesh.vertices

    @cached_property
    def face_normals(self) -> np.ndarray:
        newell = self.mesh.face_newell
        total = np.stack([self._sum_faces(newell[:, k]) for k in range(3)], axis=1)
        length = np.sqrt(np.einsum("ij,ij->i", total, total))
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            unit = total / length[:, None]
        unit[~(length > 0) | ~np.isfinite(length)] = 0.0
        return unit

    @cached_property
    def face_sizes(self) -> np.ndarray:
        # On a closed manifold each edge at a vertex leaves it from exactly one of its corners.
        topo = self.mesh.topology
        ends = topo.edge_vertices
        with np.errstate(over="ignore", invalid="ignore"):
            step = self.mesh.vertices[ends[:, 1]] - self.mesh.vertices[ends[:, 0]]
            lengths = np.sqrt(np.einsum("ij,ij->i", step, step))
        return self._sum(lengths[topo.edge_of_corner]) / self.face_degree

    @cached_property
    def face_areas(self) -> np.ndarray:
        return self._sum_faces(self.mesh.face_areas) / self.face_degree


def _shared(identity: np.ndarray) -> np.ndarray:
    """(V,) whether another vertex has the same identity."""
    order = np.argsort(identity)
    ordered = identity[order]
    same = ordered[1:] == ordered[:-1]
    shared = np.zeros(len(identity), dtype=bool)
    shared[order[1:]] = same
    shared[order[:-1]] |= same
    return shared


def step_key(seed: int, generation: int, repetition: int) -> np.uint64:
    """What one application's draws hash besides each vertex's identity."""
    return np.uint64(hash_parts(seed, generation, repetition, KEY))


def _draws(view: VertexView, key: np.uint64, count: int) -> list[np.ndarray]:
    """`count` (V,) arrays of uniform numbers in [0, 1), one per vertex each."""
    with np.errstate(over="ignore"):
        base = splitmix64(view.identity ^ key)
        return [
            (splitmix64(base + np.uint64(k)) >> np.uint64(11)).astype(np.float64) * _UNIT
            for k in range(count)
        ]


def displaced(
    view: VertexView, key: np.uint64, amount: np.ndarray | float, free: float
) -> np.ndarray:
    """(V, 3) new vertex positions: each vertex moved along its normal by amount times a
    number uniform in [-1, 1), or (`free`) by amount times a point uniform in the unit ball
    (a uniform direction, the cube root of a uniform length). Positions beyond the largest
    number come out infinite: the caller refuses them."""
    vertices = view.mesh.vertices
    amount = np.broadcast_to(np.asarray(amount, dtype=np.float64), (len(vertices),))
    if free:
        z, turn, reach = _draws(view, key, 3)
        z = 2.0 * z - 1.0
        angle = 2.0 * np.pi * turn
        ring = np.sqrt(1.0 - z * z)
        direction = np.stack([ring * np.cos(angle), ring * np.sin(angle), z], axis=1)
        length = amount * np.cbrt(reach)
    else:
        (along,) = _draws(view, key, 1)
        direction = view.face_normals
        length = amount * (2.0 * along - 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        return vertices + length[:, None] * direction


def _tenth_of_size(view: VertexView) -> np.ndarray:
    """`amount`'s default: a tenth of the mean length of each vertex's edges."""
    return 0.1 * view.face_sizes


Move = Callable[..., np.ndarray]


@dataclass(frozen=True)
class VertexStep(SchemeSpec):
    """A global step that moves vertices and rewrites no face: the interpreter keeps faces,
    labels, lineage and paths and takes only the positions `move(view, key, **args)` gives
    (`view` a `VertexView` of the mesh, `key` from `step_key`, parameters with `per_vertex`
    one value per vertex). Its `kernel` is the same step as a scheme result (every face kept,
    role `face`) for code that treats all schemes alike."""

    move: Move | None = None

    def __post_init__(self) -> None:
        if self.move is None:
            raise ValueError(f"{self.name}: a vertex step needs its move")


def displace(mesh: PolyMesh, amount=_tenth_of_size, free: float = 0.0) -> SchemeResult:
    """`displace` as a scheme result, with draws keyed as for random seed 0 in generation 0:
    the same faces (role `face`, each its own parent), the vertices moved."""
    view = VertexView(mesh)
    values = amount(view) if callable(amount) else amount
    vertices = displaced(view, step_key(0, 0, 0), values, free)
    faces = np.arange(mesh.n_faces)
    kept = ("face", mesh.face_degree, mesh.corner_vertex, faces, np.zeros(mesh.n_faces))
    return assemble(mesh, vertices, [kept], KEY)


@dataclass(frozen=True)
class Kept(Census):
    """The census of a vertex step: every face and vertex stays as it is. The faces' run is
    named `face` in the layout (a scheme result's role) but no role can be labelled."""

    @property
    def roles(self) -> tuple[str, ...]:
        return ()

    @property
    def vertex_kinds(self) -> tuple[str, ...]:
        return ("vertex",)

    def made(
        self, args: Mapping[str, float], faces: Hist, valence: Hist | None, vertices: float
    ) -> Made:
        per_face = defaultdict(list, {n: [("face", n, 1.0, 0)] for n in faces})
        kinds: list[tuple[str, int | None, float]] = (
            [("vertex", k, c) for k, c in valence.items()]
            if valence is not None
            else [("vertex", None, vertices)]
        )
        return Made(per_face, [], kinds)

    def layout(self, elements: Elements, args: Mapping[str, float]) -> Layout:
        return Layout((Run("face", elements.face_degree),), (Run("vertex", elements.valence),))


register_scheme(
    VertexStep(
        "displace",
        "random vertex displacement (the paper's terrain step): every vertex moved by a "
        "reproducible random offset, faces and labels kept",
        (
            ParamSpec(
                "amount",
                "how far a vertex may move, read at every vertex (there center is its "
                "position, normal its normal, size the mean length of its edges, area the "
                "mean area of its faces, degree its valence, rand() its own draw)",
                _tenth_of_size,
                "size / 10 (per vertex)",
                safe=SafeRange(0.0, 0.05),
                per_vertex=True,
            ),
            ParamSpec(
                "free",
                "move in any direction (uniformly in the ball of radius amount), not along "
                "the vertex normal",
                0.0,
                "false",
                kind="bool",
            ),
        ),
        (),
        displace,
        Kept(),
        dualize=False,
        move=displaced,
    )
)
