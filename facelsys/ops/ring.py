"""The `ring` role: every face an operator makes around its cap, as one role counted once
around the parent, so that one modulus runs over sides and corners alike.

Section 3.3 of the paper regroups the new faces of a Platonic extrusion by a modulus "starting
from a randomly chosen side face"; on an octahedral extrusion the faces around the cap are
corner, side, corner, side, ... and `ring: [A, B]` makes them alternate. The ring holds the
faces of every per-corner template but the `top` role's (the cap, which stands over all of
them), and counts them around the parent: for corner i = 0, 1, ..., n - 1 in turn, the faces
made at corner i in the order they stand around it, so the face of template slot s at corner
i has ring index i * m + s (m templates in the ring, n * m faces in all).

Where a template stands is read off the recipe alone, so the order is the same for every
parent and known before any geometry (the prediction counts by it): parent vertex p_{i+d}
stands at d, the ring-k vertex at corner i + d at d + phi_k, where the phi_k are the offsets
that put every edge of every template as short as they can be (least squares over the
templates' edges; an apex, over the middle, is left out). The octahedral extrusion's
mid-edge ring gets phi = 1/2, the dodecahedral's lower ring 0. A template stands at the mean
of its corners; the templates of a corner are in the order of where they stand, lower first
where two stand at one place (a band below a band, in recipe order).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from facelsys.lang.specs import RoleSpec
from facelsys.ops.recipe import Recipe

RING = "ring"
RING_ROLE = RoleSpec(
    RING,
    "every face but the top's as one role, counted around the parent (one modulus)",
    gathers=True,
)
_TOP = "top"
_EPSILON = 1e-9  # holds the offset of a ring no template edge reaches at 0
_DIGITS = 6  # where templates stand, rounded: equal places keep the recipe's order


@dataclass(frozen=True)
class RingOrder:
    """The ring of one recipe: its templates in order around one corner (`templates`), and
    each template's slot in it (`slot`, -1 for templates outside the ring)."""

    templates: tuple[int, ...]
    slot: np.ndarray

    @property
    def per_corner(self) -> int:
        """m: ring faces made at each parent corner."""
        return len(self.templates)

    def segments(self, recipe: Recipe) -> tuple[str, ...]:
        """The faces of one corner i in ring order, as a path spells them: `corners.i`, and
        `sides.i.2` for the third of a role's templates at corner i (a band, a fan)."""
        ranks = recipe.role_layers()
        return tuple(
            f"{recipe.faces[k].role}.i" + (f".{ranks[k]}" if ranks[k] else "")
            for k in self.templates
        )


def in_ring(recipe: Recipe) -> list[int]:
    """The templates of the ring: made at every corner, of a role other than `top`."""
    return [k for k, t in enumerate(recipe.faces) if t.per_corner and t.role != _TOP]


def has_ring(recipe: Recipe) -> bool:
    """Whether the operator makes faces around its cap (so it has a `ring` role)."""
    return bool(in_ring(recipe))


@cache
def ring_order(recipe: Recipe) -> RingOrder:
    """The ring of `recipe`, in order around the parent (see the module's docstring)."""
    members = in_ring(recipe)
    places = _template_places(recipe)
    order = sorted(members, key=lambda k: (round(places[k], _DIGITS), k))
    slot = np.full(len(recipe.faces), -1, dtype=np.int64)
    slot[order] = np.arange(len(order))
    return RingOrder(tuple(order), slot)


def _template_places(recipe: Recipe) -> np.ndarray:
    """(templates,) where each per-corner template stands around its corner, in units of
    one corner (parent vertex p_i at 0, p_{i+1} at 1); ring templates are left at 0."""
    phi = _ring_offsets(recipe)
    places = np.zeros(len(recipe.faces))
    for k, template in enumerate(recipe.faces):
        spots = [ref.offset + phi[ref.ring] for ref in template.corners if ref.ring >= 0]
        if spots:
            places[k] = float(np.mean(spots))
    return places


def _ring_offsets(recipe: Recipe) -> np.ndarray:
    """(rings + 1,) phi_k of each ring (phi_0 = 0: the parent): least squares over the
    templates' edges between vertices that are not apexes, a tiny weight holding each
    offset near 0 where no edge decides it. A sparse solve: a repeated extrusion has
    thousands of rings."""
    rings = recipe.rings
    phi = np.zeros(rings + 1)
    if rings == 0:
        return phi
    a, b, shift = [], [], []  # edge from ring a to ring b, b's index past a's by `shift`
    for template in recipe.faces:
        corners = template.corners
        for p, q in zip(corners, corners[1:] + corners[:1], strict=True):
            if p.ring >= 0 and q.ring >= 0:  # an edge to the apex tells nothing
                a.append(p.ring)
                b.append(q.ring)
                shift.append(q.offset - p.offset)
    from scipy.sparse import coo_matrix  # lazy: start-up (only a program using ring needs it)
    from scipy.sparse.linalg import spsolve  # lazy: as above

    # Residual of an edge: (offset_q + phi_b) - (offset_p + phi_a); unknowns phi_1..phi_R.
    rows = np.arange(len(a))
    ia, ib, d = np.asarray(a), np.asarray(b), np.asarray(shift, dtype=np.float64)
    entries = [(rows[ib > 0], ib[ib > 0] - 1, 1.0), (rows[ia > 0], ia[ia > 0] - 1, -1.0)]
    data = np.concatenate([np.full(len(r), v) for r, _, v in entries])
    i = np.concatenate([r for r, _, _ in entries])
    j = np.concatenate([c for _, c, _ in entries])
    edges = coo_matrix((data, (i, j)), shape=(len(a), rings)).tocsr()
    normal = (edges.T @ edges).tocsc()
    normal = (
        normal
        + _EPSILON * coo_matrix((np.ones(rings), (np.arange(rings), np.arange(rings)))).tocsc()
    )
    phi[1:] = spsolve(normal, -(edges.T @ d))
    return phi
