"""Patch recipes and the one engine that applies them to many faces at once.

A face-local operator replaces a parent n-gon p_0..p_{n-1} by a disk of faces whose boundary is
the parent's boundary, so the mesh stays a closed manifold with the same Euler characteristic.
Every such operator is described here by a `Recipe`, the same for every parent degree n:

- `rings` rows of new vertices, one per parent corner (ring k, corner i), and `apexes` single
  new vertices per parent;
- face templates: a *corner template* is instantiated at every corner i (its corners name the
  parent vertex or a ring vertex at corner i + offset, or an apex); a *ring template* is one
  n-gon through all corners of a ring (ring 0 is the parent itself, which is how `keep` works).

Recipes make counts exact and known before any geometry (face-count prediction reads them), and
let one vectorized engine build the connectivity of every operator: per template it gathers
vertex ids for all selected corners at once; a Python loop runs over templates, never faces.

Output order: kept faces first, in their old order; then one block per template, its faces in
parent order; new vertices after the old ones, ring by ring in parent order. So every block is
one contiguous copy, and gathers over a block stay local.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property, partial
from typing import Any

import numpy as np

from facelsys.runtime.hashing import child_lineage, seed_lineage
from facelsys.runtime.mesh import PolyMesh, frozen
from facelsys.runtime.ops.selection import Selection

LINEAGE = "lineage"

# Output faces from which a rewrite pass writes its blocks on two threads.
PARALLEL_REWRITE_FACES = 100_000


@dataclass(frozen=True)
class Ref:
    """One corner of a template: the parent vertex (ring 0) or ring-k vertex at corner
    i + offset, or (ring -1) new apex number `apex`."""

    ring: int
    offset: int = 0
    apex: int = 0


def parent(offset: int = 0) -> Ref:
    """The parent's vertex p_{i+offset}."""
    return Ref(0, offset)


def ring(k: int, offset: int = 0) -> Ref:
    """New vertex of ring k (k >= 1) at corner i+offset."""
    return Ref(k, offset)


def apex(k: int = 0) -> Ref:
    """New single vertex number k of the patch."""
    return Ref(-1, 0, k)


@dataclass(frozen=True)
class FaceTemplate:
    """A face of the patch: a corner template (`corners` given, one face per parent corner)
    or a ring template (`ring_face` given, one n-gon through that ring)."""

    role: str
    corners: tuple[Ref, ...] = ()
    ring_face: int | None = None

    @property
    def per_corner(self) -> bool:
        return self.ring_face is None


@dataclass(frozen=True)
class Recipe:
    """The combinatorial pattern of one operator (for one setting of its constant params)."""

    name: str
    rings: int
    apexes: int
    faces: tuple[FaceTemplate, ...]
    key: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "key", zlib.crc32(self.name.encode()))
        for template in self.faces:
            refs = template.corners
            if template.per_corner and len(refs) < 3:
                raise ValueError(f"{self.name}: template {template} has fewer than 3 corners")
            for ref in refs:
                if ref.ring > self.rings or (ref.ring < 0 and ref.apex >= self.apexes):
                    raise ValueError(f"{self.name}: {ref} refers to a missing vertex")

    @cached_property
    def roles(self) -> tuple[str, ...]:
        """Role names in first-appearance order."""
        return tuple(dict.fromkeys(t.role for t in self.faces))

    @property
    def corner_templates(self) -> int:
        return sum(t.per_corner for t in self.faces)

    def new_vertices(self, n: int) -> int:
        """New vertices for a parent of degree n."""
        return self.rings * n + self.apexes

    def face_count(self, n: Any) -> Any:
        """Faces replacing a parent of degree n (an int or an array of degrees)."""
        return self.corner_templates * n + (len(self.faces) - self.corner_templates)

    def faces_by_role(self, n: int) -> dict[str, dict[int, int]]:
        """{role: {degree: count}} of the faces replacing a parent of degree n."""
        out: dict[str, dict[int, int]] = {}
        for t in self.faces:
            degree, count = (len(t.corners), n) if t.per_corner else (n, 1)
            by_degree = out.setdefault(t.role, {})
            by_degree[degree] = by_degree.get(degree, 0) + count
        return out

    def role_layers(self) -> np.ndarray:
        """(templates,) the rank of each template among the templates of its role."""
        seen: dict[str, int] = {}
        layers = []
        for t in self.faces:
            layers.append(seen.get(t.role, 0))
            seen[t.role] = layers[-1] + 1
        return np.array(layers, dtype=np.int32)


@dataclass(frozen=True)
class Rewrite:
    """One group of a rewrite pass: `recipe` applied to the faces of `selection`, with new
    vertex positions `ring_positions` (rings, Cs, 3) and `apex_positions` (apexes, S, 3);
    `clamp` (S,) marks faces whose height the pass shortens until clear (see clamp.py)."""

    recipe: Recipe
    selection: Selection
    ring_positions: np.ndarray
    apex_positions: np.ndarray
    clamp: np.ndarray | None = None


@dataclass(frozen=True)
class RewriteResult:
    """The rewritten mesh and, for every output face, where it came from.

    `group[f]` is the rewrite group that made face f (-1 for faces kept untouched),
    `template[f]` its template within that group's recipe, `index[f]` the parent corner i it
    was instantiated at (0 for ring templates), and `parent[f]` the old face it replaces.
    """

    mesh: PolyMesh
    parent: np.ndarray
    group: np.ndarray
    template: np.ndarray
    index: np.ndarray
    recipes: tuple[Recipe, ...]
    blocks: tuple[FaceBlock, ...] = ()

    def role_mask(self, group: int, role: str) -> np.ndarray:
        """(F_out,) True for faces of role `role` made by rewrite group `group`."""
        recipe = self.recipes[group]
        codes = [k for k, t in enumerate(recipe.faces) if t.role == role]
        return (self.group == group) & np.isin(self.template, codes)

    def group_blocks(self, group: int, role: str | None = None) -> list[FaceBlock]:
        """The output blocks `group` made (of one `role`, if given), in face order."""
        recipe = self.recipes[group]
        return [
            b
            for b in self.blocks
            if b.group == group and (role is None or recipe.faces[b.template].role == role)
        ]

    def role_faces(self, group: int, role: str) -> tuple[np.ndarray, np.ndarray]:
        """Faces of `role` made by `group`, ascending (as `flatnonzero(role_mask(...))`), and
        each one's position in the group's selection: read off the blocks, no scan."""
        blocks = self.group_blocks(group, role)
        if not blocks:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty
        faces = np.concatenate([np.arange(b.start, b.stop, dtype=np.int64) for b in blocks])
        positions = np.concatenate([b.position for b in blocks])
        return faces, positions


@dataclass(frozen=True)
class FaceBlock:
    """A contiguous run `start:stop` of output faces made by one template of one group; face
    `start + k` belongs to the selected face at `position[k]` of the group's selection."""

    group: int
    template: int
    start: int
    stop: int
    position: np.ndarray


def lineage_of(mesh: PolyMesh) -> np.ndarray:
    """The mesh's face lineage ids (seeded from face indices when it has none yet)."""
    if LINEAGE in mesh.face_attrs:
        return mesh.face_attrs[LINEAGE]
    return seed_lineage(mesh.n_faces)


class _GroupLayout:
    """Where one rewrite group's new vertices go: ring k's vertex at selected corner j is
    `first + (k-1) Cs + j`, apex m of selected face s is `first + rings Cs + m S + s`."""

    def __init__(self, mesh: PolyMesh, group: Rewrite, first_vertex: int):
        sel, recipe = group.selection, group.recipe
        self.selection, self.recipe = sel, recipe
        self.first = first_vertex
        self.parent_vertex = mesh.corner_vertex[sel.corner]
        self.count = recipe.rings * sel.n_corners + recipe.apexes * len(sel)

    def vertex_ids(self, ref: Ref) -> np.ndarray:
        """(Cs,) vertex ids of `ref` taken at every selected corner."""
        sel = self.selection
        if ref.ring < 0:
            base = self.first + self.recipe.rings * sel.n_corners + ref.apex * len(sel)
            return base + sel.owner
        if ref.ring == 0:
            return self.parent_vertex[sel.shifted(ref.offset)] if ref.offset else self.parent_vertex
        base = self.first + (ref.ring - 1) * sel.n_corners
        if ref.offset:
            return base + sel.shifted(ref.offset)
        return base + np.arange(sel.n_corners, dtype=np.int64)


def rewrite(mesh: PolyMesh, groups: Sequence[Rewrite]) -> RewriteResult:
    """Replace the selected faces of every group by their patches, in one pass.

    Selections must be disjoint. Faces in no selection are copied unchanged, as are all old
    vertices (with the same ids), so the unselected part of the mesh is untouched.

    Output layout: the kept faces first, in their old order, then for each group and each
    template of its recipe one contiguous block of faces in parent order. Every block is
    written with contiguous array copies; new vertices likewise (ring by ring, then apexes).
    """
    from facelsys.runtime.ops.clamp import clamp_groups, clamped  # clamp.py builds on this

    if clamped(groups):
        return clamp_groups(mesh, groups, rewrite)
    topo = mesh.topology
    selected = np.zeros(mesh.n_faces, dtype=bool)
    for rw in groups:
        if np.any(selected[rw.selection.faces]):
            raise ValueError("rewrite groups must select disjoint faces")
        selected[rw.selection.faces] = True
    kept_faces = np.flatnonzero(~selected)
    # Per face, not per corner: no corner-to-face array (and none at all when all change).
    kept_corners = (
        mesh.corner_vertex[np.repeat(~selected, topo.face_degree)]
        if len(kept_faces)
        else mesh.corner_vertex[:0]
    )

    # Sizes first, so every block is written straight into its slice of the output.
    n_faces, n_corners, n_vertices = len(kept_faces), len(kept_corners), mesh.n_vertices
    for rw in groups:
        sel = rw.selection
        for template in rw.recipe.faces:
            n_faces += sel.n_corners if template.per_corner else len(sel)
            n_corners += sel.n_corners * (len(template.corners) if template.per_corner else 1)
        n_vertices += rw.recipe.rings * sel.n_corners + rw.recipe.apexes * len(sel)

    # Face degrees go where the offsets will be, summed in place once all are written.
    out_offsets = np.zeros(n_faces + 1, dtype=np.int64)
    out = _Outputs(
        out_offsets[1:],
        np.empty(n_corners, dtype=np.int64),
        np.empty(n_faces, dtype=np.int64),
        np.full(n_faces, -1, dtype=np.int16),
        np.full(n_faces, -1, dtype=np.int16),
        np.zeros(n_faces, dtype=np.int32),
        np.empty(n_faces, dtype=np.uint64),
        np.empty((n_vertices, 3)),
    )
    lineage = lineage_of(mesh)

    f, c = len(kept_faces), len(kept_corners)
    out.degree[:f] = topo.face_degree[kept_faces]
    out.corner_vertex[:c] = kept_corners
    out.parent[:f] = kept_faces
    out.lineage[:f] = lineage[kept_faces]
    out.vertices[: mesh.n_vertices] = mesh.vertices
    # Every group's vertices and every template's faces have slices of their own, fixed
    # here, so they are written as independent tasks: on two threads for a big pass.
    tasks: list[Callable[[], None]] = []
    blocks: list[FaceBlock] = []
    v = mesh.n_vertices
    for g, rw in enumerate(groups):
        sel, recipe = rw.selection, rw.recipe
        layout = _GroupLayout(mesh, rw, v)
        tasks.append(partial(_write_vertices, out.vertices, v, rw))
        v += layout.count
        for t, template in enumerate(recipe.faces):
            n = sel.n_corners if template.per_corner else len(sel)
            corners = sel.n_corners * (len(template.corners) if template.per_corner else 1)
            faces = slice(f, f + n)
            tasks.append(
                partial(_write_template, out, layout, lineage, g, t, faces, slice(c, c + corners))
            )
            position = sel.owner if template.per_corner else np.arange(len(sel), dtype=np.int64)
            blocks.append(FaceBlock(g, t, f, f + n, position))
            f, c = f + n, c + corners
    if n_faces >= PARALLEL_REWRITE_FACES and len(tasks) > 1:
        with ThreadPoolExecutor(max_workers=2) as pool:  # numpy releases the GIL
            for task in [pool.submit(task) for task in tasks]:
                task.result()
    else:
        for task in tasks:
            task()
    np.cumsum(out_offsets, out=out_offsets)

    attrs = {  # the lineage is made anew above, not gathered from the parents
        name: frozen(out.lineage) if name == LINEAGE else frozen(values[out.parent])
        for name, values in mesh.face_attrs.items()
    }
    attrs.setdefault(LINEAGE, frozen(out.lineage))
    new_mesh = PolyMesh(
        frozen(out.vertices),
        frozen(out_offsets),
        frozen(out.corner_vertex),
        frozen(mesh.face_label[out.parent]),
        mesh.labels,
        attrs,
    )
    return RewriteResult(
        new_mesh,
        out.parent,
        out.group,
        out.template,
        out.index,
        tuple(rw.recipe for rw in groups),
        tuple(blocks),
    )


@dataclass(frozen=True)
class _Outputs:
    """The arrays a rewrite pass writes, each task into slices of its own."""

    degree: np.ndarray  # (F,) written where the offsets go, summed in place at the end
    corner_vertex: np.ndarray
    parent: np.ndarray
    group: np.ndarray
    template: np.ndarray
    index: np.ndarray
    lineage: np.ndarray
    vertices: np.ndarray


def _write_vertices(vertices: np.ndarray, first: int, rw: Rewrite) -> None:
    """A group's new vertices: ring by ring, then its apexes."""
    n_ring = rw.recipe.rings * rw.selection.n_corners
    vertices[first : first + n_ring] = rw.ring_positions.reshape(-1, 3)
    n_apex = rw.recipe.apexes * len(rw.selection)
    vertices[first + n_ring : first + n_ring + n_apex] = rw.apex_positions.reshape(-1, 3)


def _write_template(
    out: _Outputs,
    layout: _GroupLayout,
    lineage: np.ndarray,
    group: int,
    t: int,
    faces: slice,
    corners: slice,
) -> None:
    """The faces template `t` of a group makes: one per selected corner, or one n-gon per
    selected face whose corner i follows the parent's corner i."""
    sel, recipe = layout.selection, layout.recipe
    template = recipe.faces[t]
    code = np.uint64(recipe.key * 4096 + t)
    if template.per_corner:
        degree = len(template.corners)
        ids = out.corner_vertex[corners].reshape(-1, degree)
        for j, ref in enumerate(template.corners):
            ids[:, j] = layout.vertex_ids(ref)
        corner_parent = sel.faces[sel.owner]
        out.degree[faces] = degree
        out.parent[faces] = corner_parent
        out.index[faces] = sel.index
        out.lineage[faces] = child_lineage(lineage[corner_parent], code, sel.index)
    else:
        out.corner_vertex[corners] = layout.vertex_ids(Ref(template.ring_face or 0))
        out.degree[faces] = sel.degree
        out.parent[faces] = sel.faces
        out.lineage[faces] = child_lineage(lineage[sel.faces], code, 0)
    out.group[faces] = group
    out.template[faces] = t
