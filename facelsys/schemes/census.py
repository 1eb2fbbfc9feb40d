"""What a global scheme makes, in closed form: its census. Face-count prediction reads the
counts (`Census.made`: faces by degree, vertices by valence, from the old mesh's; edges follow
from Euler's formula), `dual_X` kernels read the layout (`Census.layout`: which new vertex was
made at which kind of old element, in the kernel's order).

A scheme's new faces and vertices come in *parts*, each made at one kind of old element:
`face` (one per old face, size from its degree n), `corner` (one per corner of each old face,
index i = the corner), `side` (one per edge side, in the face on that side), `vertex` (one per
old vertex, size from its valence k), `vcorner` (one per corner around each old vertex, size
from k) or `edge` (`count` per old edge, index 0..count-1). The parent face of a part made at a
face, corner or side is known; one made at a vertex, vcorner or edge takes the label of one
of the faces around it, so its label is known only when the program maps the role to a label
that does not read its parent, or when every face carries the same label. `dual_X` is d X d,
read off X's parts on the dual census (`Dual`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from facelsys.core.mesh import PolyMesh

Hist = dict[int, float]
AT = ("face", "corner", "side", "vertex", "vcorner", "edge")
# In the dual, old faces are vertices and the other way round; corners stay corners but are
# counted around the vertex instead of the face.
DUAL_AT = {
    "face": "vertex",
    "vertex": "face",
    "corner": "vcorner",
    "vcorner": "corner",
    "edge": "edge",
    "side": "side",
}
# What a vertex kind of X is in the mesh d X d is made from: its faces' roles.
SWAPPED = {"vertex": "face", "face": "vertex", "edge": "edge", "corner": "corner"}


@dataclass(frozen=True)
class Part:
    """Faces (role) or vertices (kind) a scheme makes at one kind of old element (`at`, one of
    `AT`). `size` gives a face's degree or a vertex's valence from the old element's degree n
    or valence k; it takes numbers and numpy arrays alike (`same`, `twice`, `fixed`)."""

    role: str
    at: str
    size: Callable[[Any], Any]
    count: int = 1  # per edge, for parts made at edges


def same(n: Any) -> Any:
    """The old element's own degree or valence."""
    return n


def twice(n: Any) -> Any:
    """Twice the old element's degree or valence."""
    return 2 * n


def fixed(size: int) -> Callable[[Any], int]:
    """One size, whatever the old element."""
    return lambda _: size


@dataclass
class Made:
    """One scheme step's new faces and vertices, before labelling.

    `per_face[n]`: (role, degree, count, index) for each old face of degree n (parent known);
    `shared`: (role, degree, count, index) faces whose parent is one of the faces around an
    old vertex or edge; `kinds`: new vertices as (kind, valence or None if unknown, count);
    `exact_degrees` / `exact_valence`: False when face degrees / valences are estimates
    (the counts stay exact).
    """

    per_face: dict[int, list[tuple[str, int, float, int]]]
    shared: list[tuple[str, int, float, int]]
    kinds: list[tuple[str, int | None, float]]
    exact_degrees: bool = True
    exact_valence: bool = True

    @property
    def vertices(self) -> float:
        return sum(count for _, _, count in self.kinds)

    @property
    def valence(self) -> Hist | None:
        hist: Hist = defaultdict(float)
        for _, k, count in self.kinds:
            if k is None or not self.exact_valence:
                return None
            hist[k] += count
        return dict(hist)


@dataclass(frozen=True)
class Elements:
    """An old mesh as a layout reads it: face degrees (by face), vertex valences (by vertex),
    each corner's face and vertex, the edge count. `dual()` is the dual mesh's, without
    building it: faces and vertices swap, corners go round vertices instead of faces."""

    face_degree: np.ndarray
    valence: np.ndarray
    corner_face: np.ndarray
    corner_vertex: np.ndarray
    n_edges: int

    @classmethod
    def of(cls, mesh: PolyMesh) -> Elements:
        topo = mesh.topology
        return cls(
            mesh.face_degree,
            topo.vertex_valence,
            topo.corner_face,
            mesh.corner_vertex,
            topo.n_edges,
        )

    def dual(self) -> Elements:
        return Elements(
            self.valence, self.face_degree, self.corner_vertex, self.corner_face, self.n_edges
        )

    def faces_around(self, chosen: np.ndarray) -> np.ndarray:
        """Per vertex, how many of the `chosen` faces (a mask) are around it."""
        return np.bincount(
            self.corner_vertex, chosen[self.corner_face], minlength=len(self.valence)
        ).astype(np.int64)

    def sizes(self, part: Part) -> np.ndarray:
        """The sizes of `part`'s faces or vertices on this mesh, in layout order."""
        if part.at in ("edge", "side"):
            per = 2 if part.at == "side" else part.count
            return np.full(per * self.n_edges, part.size(0), dtype=np.int64)
        base = self.face_degree if part.at in ("face", "corner") else self.valence
        if part.at in ("corner", "vcorner"):  # one per corner, the size of its face or vertex
            base = np.repeat(base, base)
        return np.broadcast_to(np.asarray(part.size(base), dtype=np.int64), base.shape)


@dataclass(frozen=True)
class Run:
    """Consecutive new faces (of one role) or vertices (of one kind) of a kernel's output:
    their degrees or valences, in the kernel's order."""

    kind: str
    sizes: np.ndarray


@dataclass(frozen=True)
class Layout:
    """A kernel's output in order: its faces and its vertices as runs."""

    faces: tuple[Run, ...]
    vertices: tuple[Run, ...]


class Census(ABC):
    """What a scheme makes of a mesh: counts from histograms (`made`) and, on a real mesh,
    the order its kernel lays its output out in (`layout`).

    The layout contract, which every kernel keeps and tests/test_census_layout.py checks on
    several meshes for every registered scheme: the kernel's new faces come run by run in the
    order `layout(...).faces` gives, each face of a run with the run's role and its degree;
    its new vertices likewise, run by run, each with its run's kind and valence. Within a
    part's run the faces or vertices follow the old elements they are made at: faces and
    vertices by index, corners face by face, vcorners vertex by vertex; parts made at edges or
    edge sides all have one size, so their order within the run is free. `dual_X` names its
    faces by the kinds of X's vertex runs, so a scheme whose kernel broke the contract would
    give its dual wrong roles.
    """

    @property
    @abstractmethod
    def roles(self) -> tuple[str, ...]:
        """Every role of the faces the scheme can make, in order."""

    @property
    @abstractmethod
    def vertex_kinds(self) -> tuple[str, ...]:
        """Every kind of vertex the layout can give, in order (they name `dual_X`'s roles)."""

    @abstractmethod
    def made(
        self, args: Mapping[str, float], faces: Hist, valence: Hist | None, vertices: float
    ) -> Made | None:
        """What the scheme makes of a mesh with `faces` (degree -> count), `vertices`
        vertices and `valence` (valence -> count, None if unknown), with the step's constant
        arguments; None when it needs the valences and they are not known."""

    @abstractmethod
    def layout(self, elements: Elements, args: Mapping[str, float]) -> Layout:
        """The kernel's output on the mesh of `elements`, in the kernel's order."""


@dataclass(frozen=True)
class Selective:
    """A scheme's form with a nonzero `degree` argument (the k-gons or k-valent vertices
    only): its counts and layout for that degree, the roles of the faces it makes and the
    vertex kinds its layout gives."""

    made: Callable[[int, Hist, Hist | None, float], Made | None]
    layout: Callable[[Elements, int], Layout]
    roles: tuple[str, ...]
    vertex_kinds: tuple[str, ...]


@dataclass(frozen=True)
class Parts(Census):
    """A census told as parts: `faces` and `vertices` in the kernel's layout order (see
    `Census`), and the `selective` form when the scheme takes a `degree`."""

    faces: tuple[Part, ...]
    vertices: tuple[Part, ...]
    selective: Selective | None = None

    def __post_init__(self) -> None:
        for part in (*self.faces, *self.vertices):
            if part.at not in AT:
                raise ValueError(f"part {part.role}: made at {part.at!r}, not one of {AT}")
            if part.count != 1 and part.at != "edge":
                raise ValueError(f"part {part.role}: only parts made at edges have a count")

    @property
    def roles(self) -> tuple[str, ...]:
        extra = self.selective.roles if self.selective else ()
        return tuple(dict.fromkeys((*(p.role for p in self.faces), *extra)))

    @property
    def vertex_kinds(self) -> tuple[str, ...]:
        extra = self.selective.vertex_kinds if self.selective else ()
        return tuple(dict.fromkeys((*(p.role for p in self.vertices), *extra)))

    def _degree(self, args: Mapping[str, float]) -> int:
        return int(args.get("degree", 0.0)) if self.selective else 0

    def made(
        self, args: Mapping[str, float], faces: Hist, valence: Hist | None, vertices: float
    ) -> Made | None:
        degree = self._degree(args)
        if degree:
            assert self.selective is not None
            return self.selective.made(degree, faces, valence, vertices)
        if valence is None and any(p.at in ("vertex", "vcorner") for p in self.faces):
            return None
        out = Made(defaultdict(list), [], [])
        edges = sum(n * c for n, c in faces.items()) / 2.0
        for part in self.faces:
            for n in faces:
                if part.at == "face":
                    out.per_face[n].append((part.role, part.size(n), 1.0, 0))
                elif part.at == "corner":
                    out.per_face[n] += [(part.role, part.size(n), 1.0, i) for i in range(n)]
                elif (
                    part.at == "side"
                ):  # one face per edge side: index 0 on one side, 1 on the other
                    out.per_face[n] += [(part.role, part.size(n), n / 2.0, i) for i in (0, 1)]
            if part.at == "edge":
                out.shared += [(part.role, part.size(0), edges, i) for i in range(part.count)]
            elif part.at in ("vertex", "vcorner"):
                for k, c in (valence or {}).items():
                    count = c if part.at == "vertex" else k * c
                    out.shared.append((part.role, part.size(k), count, 0))
        for part in self.vertices:
            if part.at in ("face", "corner"):
                for n, c in faces.items():
                    out.kinds.append((part.role, part.size(n), c if part.at == "face" else n * c))
            elif part.at in ("edge", "side"):
                per = 2 if part.at == "side" else part.count
                out.kinds.append((part.role, part.size(0), per * edges))
            elif valence is None:  # their number is known, their valences not
                corners = sum(n * c for n, c in faces.items())
                out.kinds.append((part.role, None, corners if part.at == "vcorner" else vertices))
            else:
                for k, c in valence.items():
                    out.kinds.append((part.role, part.size(k), c if part.at == "vertex" else k * c))
        return out

    def layout(self, elements: Elements, args: Mapping[str, float]) -> Layout:
        degree = self._degree(args)
        if degree:
            assert self.selective is not None
            return self.selective.layout(elements, degree)
        return Layout(
            tuple(Run(p.role, elements.sizes(p)) for p in self.faces),
            tuple(Run(p.role, elements.sizes(p)) for p in self.vertices),
        )


@dataclass(frozen=True)
class Dual(Census):
    """The census of d X d from X's (`inner`): X on the dual mesh, read back. X's vertices
    become the faces (role: what each vertex kind is made from, `SWAPPED`), in runs grouped
    by role in the order they first occur; X's faces become the vertices (kind: the face's
    role in X)."""

    inner: Census

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(SWAPPED[kind] for kind in self.inner.vertex_kinds))

    @property
    def vertex_kinds(self) -> tuple[str, ...]:
        return self.inner.roles

    def made(
        self, args: Mapping[str, float], faces: Hist, valence: Hist | None, vertices: float
    ) -> Made | None:
        if valence is None:
            return None
        inner = self.inner.made(args, valence, faces, sum(faces.values()))
        assert inner is not None
        shared = [(SWAPPED[kind], k, count, 0) for kind, k, count in inner.kinds]
        kinds = [
            ("face", degree, count * valence[k])
            for k, items in inner.per_face.items()
            for _, degree, count, _ in items
        ]
        kinds += [("face", degree, count) for _, degree, count, _ in inner.shared]
        return Made({}, shared, kinds, inner.exact_valence, inner.exact_degrees)

    def layout(self, elements: Elements, args: Mapping[str, float]) -> Layout:
        inner = self.inner.layout(elements.dual(), args)
        by_role: dict[str, list[np.ndarray]] = {}
        for run in inner.vertices:
            if len(run.sizes):
                by_role.setdefault(SWAPPED[run.kind], []).append(run.sizes)
        faces = tuple(Run(role, np.concatenate(sizes)) for role, sizes in by_role.items())
        return Layout(faces, inner.faces)


def selected_faces_vertices(
    degree: int, selected: float, faces: Hist, valence: Hist | None, vertices: float, out: Made
) -> list[tuple[str, int | None, float]]:
    """The old vertices after a scheme on the `degree`-gons only (`selected` of them, kis or
    loft with `degree`): each gains an edge per selected face around it, which histograms
    tell only when all faces or none are selected (else `out.exact_valence` turns False)."""
    corners = sum(n * c for n, c in faces.items())
    gain = degree * selected / corners if corners else 0.0  # of the corners, the selected
    out.exact_valence = gain in (0.0, 1.0)
    if valence is None:
        return [("vertex", None, vertices)]
    return [("vertex", k + round(k * gain), c) for k, c in valence.items()]
