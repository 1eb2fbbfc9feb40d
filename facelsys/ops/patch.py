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

import itertools
from collections.abc import Callable, Collection, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial

import numpy as np

from facelsys.base.hashing import child_lineage
from facelsys.core.mesh import PolyMesh, frozen
from facelsys.ops.clamp import clamp_groups, clamped
from facelsys.ops.recipe import LINEAGE, FaceBlock, Ref, Rewrite, RewriteResult, lineage_of

# Output faces from which a rewrite pass writes its blocks on two threads.
PARALLEL_REWRITE_FACES = 100_000
# Selected corners from which such a pass writes a corner template in two halves, so the
# largest block (an extrusion's sides: four faces in five) does not keep one thread alone.
SPLIT_TEMPLATE_CORNERS = 200_000
ALL = slice(None)


class _GroupLayout:
    """Where one rewrite group's new vertices go: ring k's vertex at selected corner j is
    `first + (k-1) Cs + j`, apex m of selected face s is `first + rings Cs + m S + s`."""

    def __init__(self, mesh: PolyMesh, group: Rewrite, first_vertex: int):
        sel, recipe = group.selection, group.recipe
        self.selection, self.recipe = sel, recipe
        self.first = first_vertex
        self.parent_vertex = sel.corner_vertices
        self.count = recipe.rings * sel.n_corners + recipe.apexes * len(sel)

    def write_vertex_ids(self, ref: Ref, out: np.ndarray, part: slice = ALL) -> None:
        """Write the vertex ids of `ref` taken at the selected corners `part` (all of them by
        default) into `out` (a column of the template's corner table: no temporary of that
        size)."""
        sel = self.selection
        if ref.ring < 0:
            base = self.first + self.recipe.rings * sel.n_corners + ref.apex * len(sel)
            np.add(sel.owner[part], np.int64(base), out=out)  # an int64 sum, owner int32 or not
        elif ref.ring == 0:
            if ref.offset:
                np.take(self.parent_vertex, sel.shifted(ref.offset)[part], out=out)
            else:
                out[...] = self.parent_vertex[part]
        elif ref.offset:
            base = self.first + (ref.ring - 1) * sel.n_corners
            np.add(sel.shifted(ref.offset)[part], np.int64(base), out=out)
        else:
            start, stop, _ = part.indices(sel.n_corners)
            first = self.first + (ref.ring - 1) * sel.n_corners
            out[...] = np.arange(first + start, first + stop, dtype=np.int64)


def rewrite(
    mesh: PolyMesh, groups: Sequence[Rewrite], fresh: Collection[str] = ()
) -> RewriteResult:
    """Replace the selected faces of every group by their patches, in one pass.

    Selections must be disjoint. Faces in no selection are copied unchanged, as are all old
    vertices (with the same ids), so the unselected part of the mesh is untouched. Face
    attributes travel with their faces (a new face takes its parent's), but those named in
    `fresh`, which the caller sets anew from `parent` itself: the result has none of them,
    and no gather of them is made only to be copied and overwritten.

    Output layout: the kept faces first, in their old order, then for each group and each
    template of its recipe one contiguous block of faces in parent order. Every block is
    written with contiguous array copies; new vertices likewise (ring by ring, then apexes).
    """
    if clamped(groups):
        return clamp_groups(mesh, groups, partial(rewrite, fresh=fresh))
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
    parallel = n_faces >= PARALLEL_REWRITE_FACES
    for g, rw in enumerate(groups):
        sel, recipe = rw.selection, rw.recipe
        layout = _GroupLayout(mesh, rw, v)
        tasks.append(partial(_write_vertices, out.vertices, v, rw))
        v += layout.count
        split = parallel and sel.n_corners >= SPLIT_TEMPLATE_CORNERS
        for t, template in enumerate(recipe.faces):
            n = sel.n_corners if template.per_corner else len(sel)
            degree = len(template.corners) if template.per_corner else 1
            if template.per_corner and split:
                sel.face_of_corner  # noqa: B018 (shared by both halves: made before either)
                for ref in template.corners:
                    if ref.offset:
                        sel.shifted(ref.offset)
                for a, b in itertools.pairwise((0, n // 2, n)):
                    tasks.append(
                        partial(
                            _write_corner_template,
                            out,
                            layout,
                            lineage,
                            g,
                            t,
                            slice(f + a, f + b),
                            slice(c + a * degree, c + b * degree),
                            slice(a, b),
                        )
                    )
            else:
                faces, corners = slice(f, f + n), slice(c, c + sel.n_corners * degree)
                tasks.append(partial(_write_template, out, layout, lineage, g, t, faces, corners))
            position = sel.owner if template.per_corner else np.arange(len(sel), dtype=np.int64)
            blocks.append(FaceBlock(g, t, f, f + n, position))
            f, c = f + n, c + sel.n_corners * degree  # a ring template: one n-gon a face
    if parallel and len(tasks) > 1:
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
        if name not in fresh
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
    if template.per_corner:
        _write_corner_template(out, layout, lineage, group, t, faces, corners, ALL)
        return
    code = np.uint64(recipe.key * 4096 + t)
    layout.write_vertex_ids(Ref(template.ring_face or 0), out.corner_vertex[corners])
    out.degree[faces] = sel.degree
    out.parent[faces] = sel.faces
    out.lineage[faces] = child_lineage(lineage[sel.faces], code, 0)
    out.group[faces] = group
    out.template[faces] = t


def _write_corner_template(
    out: _Outputs,
    layout: _GroupLayout,
    lineage: np.ndarray,
    group: int,
    t: int,
    faces: slice,
    corners: slice,
    part: slice,
) -> None:
    """The faces corner template `t` of a group makes at the selected corners `part` (one
    face each, in `faces`; their corners in `corners`)."""
    sel, recipe = layout.selection, layout.recipe
    template = recipe.faces[t]
    degree = len(template.corners)
    ids = out.corner_vertex[corners].reshape(-1, degree)
    for j, ref in enumerate(template.corners):
        layout.write_vertex_ids(ref, ids[:, j], part)
    corner_parent = sel.face_of_corner[part]
    index = sel.index[part]
    out.degree[faces] = degree
    out.parent[faces] = corner_parent
    out.index[faces] = index
    code = np.uint64(recipe.key * 4096 + t)
    out.lineage[faces] = child_lineage(lineage[corner_parent], code, index)
    out.group[faces] = group
    out.template[faces] = t
