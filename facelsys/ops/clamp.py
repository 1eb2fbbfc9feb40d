"""Collision-aware extrusion: `clamp: true` shortens each face's height until its new faces
clear the rest of the mesh.

What "height" means is the same for every operator of the family: how far the new vertices
stand off the parent face's plane. A face's clamped patch keeps its shape in the plane (scale,
twist, profile) and has every new vertex's offset along the parent's normal multiplied by a
fraction t of the face's own, t in {1, 1/2, 1/4, ...}.

The check is the self-intersection detector on the rewritten mesh, asked only about the new
faces of clamped parents (their pairs with every other face, including each other's and other
groups' new faces, and their own patch's faces among themselves), plus one more that crossing
alone misses: at each of the parent's edges, the new face there must not swing past the face
across the edge (a dent whose wall leaves outside a neighbour leaning over the dented face turns
the surface inside out without touching anything). Every face with a finding has its fraction
halved, and the pass is rebuilt and checked again, all faces at once, until nothing is found.

Guarantee: on return, the detector finds no intersection or contact (within its tolerance,
1e-10 of the bounding-box diagonal) between a new face of a clamped parent and any other face
of the result, and no edge of a clamped parent has its new interior angle outside (0, 2 pi)
(followed continuously from the old one). Heights are only ever shortened, never lengthened
or flipped; a clamped face's new faces stand at least half as far off its plane as the
shortest height that was checked and found colliding (the halving is the safety margin). A
face whose new faces still collide or turn inside out at 1/4096 of its height — however short
they are: a neighbour folding over it, or a cap scale or twist that collides in the face's own
plane — stops the pass with a `ClampError` naming it, rather than leaving a collision in
place.

Not promised: anything about faces that are not clamped (intersections among them, or the
input's own, are neither fixed nor reported here — the printability report does that), wall
thickness (clear is not thick: use `--min-feature`), or that the result is the tallest clear
height.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from facelsys.base.arrays import distinct
from facelsys.base.errors import FacelsysError
from facelsys.core.intersect import self_intersections
from facelsys.core.mesh import PolyMesh
from facelsys.ops.recipe import Rewrite, RewriteResult

ROUNDS = 12  # halvings before giving up: 1/4096 of the height
SHRINK = 0.5
FLIP_MARGIN = 1e-6  # radians: a new interior angle this close to 0 or 2 pi is a fold


class ClampError(FacelsysError, ValueError):
    """No clamped height clears these faces' new faces (parent face ids of the input)."""

    def __init__(self, message: str, faces: np.ndarray) -> None:
        super().__init__(message)
        self.faces = faces


def clamped(groups: Sequence[Rewrite]) -> bool:
    """Does any group ask for clamping?"""
    return any(rw.clamp is not None and np.any(rw.clamp) for rw in groups)


def clamp_groups(mesh: PolyMesh, groups: Sequence[Rewrite], rewrite) -> RewriteResult:
    """Rewrite `mesh` by `groups` with every clamped face's height shortened until its new
    faces are clear (see the module docstring); `rewrite` is the engine's unclamped pass."""

    fractions = [np.ones(len(rw.selection)) for rw in groups]
    offsets = [_normal_offsets(rw) for rw in groups]
    for _ in range(ROUNDS + 1):
        planned = [
            _shortened(rw, off, t) for rw, off, t in zip(groups, offsets, fractions, strict=True)
        ]
        result = rewrite(mesh, planned)
        group, position = _clamped_parent_positions(result, groups)
        hits = self_intersections(result.mesh, position >= 0).faces
        hits = hits[position[hits] >= 0]
        flipped = _flipped_rims(mesh, result, groups, position)
        if len(hits) == 0 and not any(len(f) for f in flipped):
            return result
        stuck = []
        for g in range(len(groups)):
            culprits = np.union1d(position[hits[group[hits] == g]], flipped[g]).astype(np.int64)
            fractions[g][culprits] *= SHRINK
            stuck.append(groups[g].selection.faces[culprits])
    stuck_faces = distinct(np.concatenate(stuck))
    raise ClampError(
        f"clamp: {len(stuck_faces)} faces (e.g. face {stuck_faces[0]}) collide or turn "
        f"inside out at every height down to 1/{2**ROUNDS} of theirs (a neighbour folds over "
        "them, or their scale or twist alone collides); give them a smaller scale or leave "
        "clamp off",
        stuck_faces,
    )


def _flipped_rims(
    mesh: PolyMesh, result: RewriteResult, groups: Sequence[Rewrite], position: np.ndarray
) -> list[np.ndarray]:
    """Per group, positions of clamped faces whose new faces turn the surface inside out at
    one of the parent's edges without crossing anything: the new face on the edge swings past
    the face across it (a dent's wall outside a neighbour that leans over the dented face).

    About the edge, angles are measured from the parent's own half-plane towards the inside:
    the face across the edge sits at the old interior angle; the new face on the edge at the
    angle its wall leaves at. The new interior angle, their difference, must stay in
    (0, 2 pi) — with the across face's angle followed continuously from the old one.
    """
    new, topo = result.mesh, result.mesh.topology
    patch_faces = np.flatnonzero(position >= 0)
    degree = topo.face_degree[patch_faces]
    corners = np.repeat(new.face_offsets[patch_faces] - np.cumsum(degree) + degree, degree)
    corners += np.arange(len(corners))
    n_vertices = np.int64(new.n_vertices)
    keys = new.corner_vertex[corners] * n_vertices + topo.corner_head[corners]
    order = np.argsort(keys)
    keys, corners = keys[order], corners[order]
    out = []
    for rw in groups:
        sel = rw.selection
        if rw.clamp is None or len(keys) == 0:
            out.append(np.zeros(0, dtype=np.int64))
            continue
        rim = np.flatnonzero(rw.clamp[sel.owner])
        old = sel.corner[rim]
        tail, head = mesh.corner_vertex[old], mesh.topology.corner_head[old]
        at = np.minimum(np.searchsorted(keys, tail * n_vertices + head), len(keys) - 1)
        found = keys[at] == tail * n_vertices + head
        rim, old, at = rim[found], old[found], at[found]
        b_corner = corners[at]
        c_corner = topo.opposite_corner[b_corner]
        axis = (
            mesh.vertices[mesh.topology.corner_head[old]] - mesh.vertices[mesh.corner_vertex[old]]
        )
        axis /= np.linalg.norm(axis, axis=1)[:, None]
        n_p = sel.normal[sel.owner[rim]]
        inward = np.cross(n_p, axis)

        across_old = mesh.face_normals[
            mesh.topology.corner_face[mesh.topology.opposite_corner[old]]
        ]
        before = np.mod(_angle(across_old, -axis, n_p, inward), 2 * np.pi)
        wall = _angle(new.face_normals[topo.corner_face[b_corner]], axis, n_p, inward)
        across = _angle(new.face_normals[topo.corner_face[c_corner]], -axis, n_p, inward)
        across = before + (np.mod(across - before + np.pi, 2 * np.pi) - np.pi)
        interior = across - wall
        bad = (interior <= FLIP_MARGIN) | (interior >= 2 * np.pi - FLIP_MARGIN)
        out.append(distinct(sel.owner[rim[bad]]))
    return out


def _angle(normal: np.ndarray, along: np.ndarray, n_p: np.ndarray, inward: np.ndarray):
    """Angle about the edge of a face with `normal` that runs `along` it: of its direction
    away from the edge, from the parent's inward direction towards the parent's inside."""
    d = np.cross(normal, along)
    return np.arctan2(-np.einsum("ix,ix->i", d, n_p), np.einsum("ix,ix->i", d, inward))


def _normal_offsets(rw: Rewrite) -> tuple[np.ndarray, np.ndarray]:
    """How far each new vertex stands off its parent's plane: rings (rings, Cs), apexes
    (apexes, S)."""
    sel = rw.selection
    corner_normal = sel.per_corner(sel.normal)
    corner_centre = sel.per_corner(sel.centroid)
    rings = np.einsum("rcx,cx->rc", rw.ring_positions - corner_centre, corner_normal)
    apexes = np.einsum("asx,sx->as", rw.apex_positions - sel.centroid, sel.normal)
    return rings, apexes


def _shortened(rw: Rewrite, offsets, fraction: np.ndarray) -> Rewrite:
    """The group with each clamped face's new vertices moved to `fraction` of their offset."""
    sel = rw.selection
    cut = np.where(rw.clamp, 1.0 - fraction, 0.0) if rw.clamp is not None else None
    if cut is None or not np.any(cut):
        return replace(rw, clamp=None)
    rings, apexes = offsets
    corner_cut = sel.per_corner(cut)
    ring = rw.ring_positions - (rings * corner_cut)[:, :, None] * sel.per_corner(sel.normal)
    apex = rw.apex_positions - (apexes * cut)[:, :, None] * sel.normal
    return replace(rw, ring_positions=ring, apex_positions=apex, clamp=None)


def _clamped_parent_positions(
    result: RewriteResult, groups: Sequence[Rewrite]
) -> tuple[np.ndarray, np.ndarray]:
    """Per output face: its rewrite group and, for new faces of clamped parents, the parent's
    position in that group's selection (-1 for every other face)."""
    group = result.group.astype(np.int64)
    position = np.full(len(group), -1, dtype=np.int64)
    for g, rw in enumerate(groups):
        if rw.clamp is None:
            continue
        faces = np.flatnonzero(group == g)
        at = np.searchsorted(rw.selection.faces, result.parent[faces])
        position[faces] = np.where(rw.clamp[at], at, -1)
    return group, position
