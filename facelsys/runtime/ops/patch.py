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

Output order keeps locality: each old face is replaced in place by its patch (kept faces stay
where they were, relative to the others), new vertices follow the old ones parent by parent.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from facelsys.runtime.hashing import child_lineage, seed_lineage
from facelsys.runtime.mesh import PolyMesh
from facelsys.runtime.ops.selection import Selection, exclusive_cumsum

LINEAGE = "lineage"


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

    @cached_property
    def _template_layout(self) -> tuple[np.ndarray, np.ndarray]:
        """Per template: faces before it as (per-corner count, fixed count)."""
        per_corner = np.array([t.per_corner for t in self.faces], dtype=np.int64)
        fixed = 1 - per_corner
        return exclusive_cumsum(per_corner), exclusive_cumsum(fixed)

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
    vertex positions `ring_positions` (rings, Cs, 3) and `apex_positions` (apexes, S, 3)."""

    recipe: Recipe
    selection: Selection
    ring_positions: np.ndarray
    apex_positions: np.ndarray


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

    def role_mask(self, group: int, role: str) -> np.ndarray:
        """(F_out,) True for faces of role `role` made by rewrite group `group`."""
        recipe = self.recipes[group]
        codes = [k for k, t in enumerate(recipe.faces) if t.role == role]
        return (self.group == group) & np.isin(self.template, codes)


def lineage_of(mesh: PolyMesh) -> np.ndarray:
    """The mesh's face lineage ids (seeded from face indices when it has none yet)."""
    if LINEAGE in mesh.face_attrs:
        return mesh.face_attrs[LINEAGE]
    return seed_lineage(mesh.n_faces)


class _GroupLayout:
    """Where one rewrite group's new vertices go: each parent owns a block of
    `rings * n + apexes` ids, ring k's vertex at corner i at `block + (k-1) n + i`."""

    def __init__(self, mesh: PolyMesh, group: Rewrite, first_vertex: int):
        sel, recipe = group.selection, group.recipe
        self.selection, self.recipe = sel, recipe
        self.block = first_vertex + exclusive_cumsum(recipe.rings * sel.degree + recipe.apexes)
        self.corner_block = self.block[sel.owner]
        self.parent_vertex = mesh.corner_vertex[sel.corner]

    def vertex_ids(self, ref: Ref) -> np.ndarray:
        """(Cs,) vertex ids of `ref` taken at every selected corner."""
        sel = self.selection
        n = sel.corner_degree
        if ref.ring < 0:
            return self.corner_block + self.recipe.rings * n + ref.apex
        shifted = sel.shifted(ref.offset) if ref.offset else np.arange(sel.n_corners)
        if ref.ring == 0:
            return self.parent_vertex[shifted]
        return self.corner_block + (ref.ring - 1) * n + sel.index[shifted]


def rewrite(mesh: PolyMesh, groups: Sequence[Rewrite]) -> RewriteResult:
    """Replace the selected faces of every group by their patches, in one pass.

    Selections must be disjoint. Faces in no selection are copied unchanged, as are all old
    vertices (with the same ids), so the unselected part of the mesh is untouched.
    """
    topo = mesh.topology
    n_faces = mesh.n_faces
    face_group = np.full(n_faces, -1, dtype=np.int64)
    out_count = np.ones(n_faces, dtype=np.int64)
    vertex_base = []
    n_vertices = mesh.n_vertices
    for g, rw in enumerate(groups):
        sel = rw.selection
        if np.any(face_group[sel.faces] >= 0):
            raise ValueError("rewrite groups must select disjoint faces")
        face_group[sel.faces] = g
        recipe = rw.recipe
        out_count[sel.faces] = recipe.face_count(sel.degree)
        vertex_base.append(n_vertices)
        n_vertices += int(recipe.rings * sel.degree.sum() + recipe.apexes * len(sel))

    out_start = exclusive_cumsum(out_count)
    n_out = int(out_count.sum())
    out_degree = np.empty(n_out, dtype=np.int64)
    out_parent = np.repeat(np.arange(n_faces, dtype=np.int64), out_count)
    out_group = np.full(n_out, -1, dtype=np.int16)
    out_template = np.full(n_out, -1, dtype=np.int16)
    out_index = np.zeros(n_out, dtype=np.int32)

    kept = face_group < 0
    kept_out = out_start[kept]
    out_degree[kept_out] = topo.face_degree[kept]

    # Per group and template: output face ids, corner positions in them, vertex ids.
    pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    vertices = np.empty((n_vertices, 3))
    vertices[: mesh.n_vertices] = mesh.vertices
    for g, rw in enumerate(groups):
        sel, recipe = rw.selection, rw.recipe
        owner = sel.owner
        layout = _GroupLayout(mesh, rw, vertex_base[g])
        before_corner, before_fixed = recipe._template_layout
        patch_start = out_start[sel.faces]
        for t, template in enumerate(recipe.faces):
            first = patch_start + before_corner[t] * sel.degree + before_fixed[t]
            if template.per_corner:
                face_ids = first[owner] + sel.index
                out_degree[face_ids] = len(template.corners)
                out_index[face_ids] = sel.index
                out_group[face_ids] = g
                out_template[face_ids] = t
                for j, ref in enumerate(template.corners):
                    pending.append((face_ids, np.full(1, j), layout.vertex_ids(ref)))
            else:
                # One n-gon per parent; its corner i follows the parent's corner i.
                out_degree[first] = sel.degree
                out_group[first] = g
                out_template[first] = t
                ids = layout.vertex_ids(Ref(template.ring_face or 0))
                pending.append((first[owner], sel.index, ids))

        # New vertex positions.
        for k in range(recipe.rings):
            vertices[layout.vertex_ids(ring(k + 1))] = rw.ring_positions[k]
        for k in range(recipe.apexes):
            vertices[layout.block + recipe.rings * sel.degree + k] = rw.apex_positions[k]

    out_offsets = np.zeros(n_out + 1, dtype=np.int64)
    np.cumsum(out_degree, out=out_offsets[1:])
    corner_vertex = np.empty(int(out_offsets[-1]), dtype=np.int64)
    kept_corners = np.flatnonzero(kept[topo.corner_face])
    corner_vertex[
        out_offsets[out_start[topo.corner_face[kept_corners]]] + topo.corner_index[kept_corners]
    ] = mesh.corner_vertex[kept_corners]
    for face_ids, position, ids in pending:
        corner_vertex[out_offsets[face_ids] + position] = ids

    lineage = lineage_of(mesh)
    out_lineage = lineage[out_parent].copy()
    made = out_group >= 0
    if np.any(made):
        keys = np.array([rw.recipe.key for rw in groups], dtype=np.int64)
        code = keys[out_group[made]] * 4096 + out_template[made]
        out_lineage[made] = child_lineage(lineage[out_parent[made]], code, out_index[made])
    attrs = {name: values[out_parent] for name, values in mesh.face_attrs.items()}
    attrs[LINEAGE] = out_lineage
    new_mesh = PolyMesh(
        vertices,
        out_offsets,
        corner_vertex,
        mesh.face_label[out_parent],
        mesh.labels,
        attrs,
    )
    return RewriteResult(
        new_mesh,
        out_parent,
        out_group,
        out_template,
        out_index,
        tuple(rw.recipe for rw in groups),
    )
