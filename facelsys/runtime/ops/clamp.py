"""Collision-aware extrusion: `clamp: true` shortens each face's height until its new faces
clear the rest of the mesh.

What "height" means is the same for every operator of the family: how far the new vertices
stand off the parent face's plane. A face's clamped patch keeps its shape in the plane (scale,
twist, profile) and has every new vertex's offset along the parent's normal multiplied by a
fraction t of the face's own, t in {1, 1/2, 1/4, ...}.

The check is the self-intersection detector on the rewritten mesh, asked only about the new
faces of clamped parents (their pairs with every other face, including each other's and other
groups' new faces, and their own patch's faces among themselves). Every face whose new faces
take part in a finding has its fraction halved, and the pass is rebuilt and checked again, all
faces at once, until nothing is found.

Guarantee: on return, the detector finds no intersection or contact (within its tolerance,
1e-10 of the bounding-box diagonal) between a new face of a clamped parent and any other face
of the result. Heights are only ever shortened, never lengthened or flipped; a clamped face's
new faces stand at least half as far off its plane as the tallest height that was checked and
found colliding (the halving is the safety margin). A face whose new faces still collide at
1/4096 of its height — its new faces meet the mesh however short they are: a neighbour folding
over it, or a cap scale or twist that collides in the face's own plane — stops the pass with
an `OperatorError` naming it, rather than leaving a collision in place.

Not promised: anything about faces that are not clamped (intersections among them, or the
input's own, are neither fixed nor reported here — the printability report does that), wall
thickness (clear is not thick: use `--min-feature`), or that the result is the tallest clear
height.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from facelsys.errors import FacelsysError
from facelsys.runtime.mesh import PolyMesh
from facelsys.runtime.ops.patch import Rewrite, RewriteResult

ROUNDS = 12  # halvings before giving up: 1/4096 of the height
SHRINK = 0.5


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
    from facelsys.runtime.intersect import self_intersections

    fractions = [np.ones(len(rw.selection)) for rw in groups]
    offsets = [_normal_offsets(rw) for rw in groups]
    for _ in range(ROUNDS + 1):
        planned = [
            _shortened(rw, off, t) for rw, off, t in zip(groups, offsets, fractions, strict=True)
        ]
        result = rewrite(mesh, planned)
        made_by = _clamped_parent_positions(result, groups)  # (F_out,) position or -1
        hits = self_intersections(result.mesh, made_by[1] >= 0)
        faces = hits.faces
        culprits = faces[made_by[1][faces] >= 0]
        if len(culprits) == 0:
            return result
        for g in range(len(groups)):
            mine = culprits[made_by[0][culprits] == g]
            fractions[g][np.unique(made_by[1][mine])] *= SHRINK
    stuck = np.unique(result.parent[culprits])
    raise ClampError(
        f"clamp: {len(stuck)} faces (e.g. face {stuck[0]}) collide at every height down to "
        f"1/{2**ROUNDS} of theirs (a neighbour folds over them, or their scale or twist alone "
        "collides); give them a smaller scale or leave clamp off",
        stuck,
    )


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
