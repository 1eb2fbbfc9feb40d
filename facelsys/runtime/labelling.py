"""Labels for the faces an operator made: roles mapped to labels, with the paper's modulus.

Section 3.3 of the paper regroups side faces "according to a modulus scheme ... starting from a
randomly chosen side face". Here a role given labels [L_0 .. L_{m-1}] gives its face with role
index i the label L[(i + start) mod m]; `start` is a number, or random: a hash of the program
seed, the parent face's lineage, the generation and the role, so the choice is reproducible
and independent of face order. Faces of roles without a mapping keep their parent's label.

The role `ring` (`facelsys.ops.ring`) is every face but the cap's, counted once around the
parent: its faces' index is their place there, so one modulus runs over sides and corners
alike. A role given an output of its own beside `ring` takes that output instead.
"""

from __future__ import annotations

import difflib
import zlib
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from facelsys.base.hashing import hash_parts
from facelsys.ops.recipe import RewriteResult
from facelsys.ops.ring import RING, has_ring, ring_order


@dataclass(frozen=True)
class RoleLabels:
    """Labels for one role: ids into the mesh's label table, cycled with a start phase
    (`start=None` draws the phase at random per parent face)."""

    labels: tuple[int, ...]
    start: int | None = 0

    def __post_init__(self) -> None:
        if not self.labels:
            raise ValueError("a modulus list needs at least one label")


def random_phase(
    lineage: np.ndarray, modulus: int, *, seed: int, generation: int, role: str
) -> np.ndarray:
    """(N,) start phases in 0..modulus-1, one per parent lineage id."""
    key = zlib.crc32(role.encode())
    return (hash_parts(seed, lineage, generation, key) % np.uint64(modulus)).astype(np.int64)


def modulus_labels(index: np.ndarray, labels: Sequence[int], start: int | np.ndarray) -> np.ndarray:
    """L[(i + start) mod m] for role indices `index`."""
    table = np.asarray(labels, dtype=np.int32)
    return table[(np.asarray(index, dtype=np.int64) + start) % len(table)]


def role_faces(
    result: RewriteResult, group: int, role: str, taken: Collection[str] = ()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The faces of `role` that rewrite group `group` made, ascending; each one's position in
    the group's selection; and its role index i. For `ring`: the faces of the ring's
    templates whose role is not among `taken` (roles given outputs of their own), i being
    the place around the parent (corner i, slot s of m: i m + s)."""
    if role != RING:
        faces, position = result.role_faces(group, role)
        return faces, position, result.index[faces].astype(np.int64)
    recipe = result.recipes[group]
    order = ring_order(recipe)
    blocks = [
        b
        for b in result.group_blocks(group)
        if order.slot[b.template] >= 0 and recipe.faces[b.template].role not in taken
    ]
    if not blocks:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    faces = np.concatenate([np.arange(b.start, b.stop, dtype=np.int64) for b in blocks])
    position = np.concatenate([b.position for b in blocks])
    slot = np.concatenate([np.full(b.stop - b.start, order.slot[b.template]) for b in blocks])
    index = result.index[faces].astype(np.int64) * order.per_corner + slot
    return faces, position, index


def roles_of(result: RewriteResult, group: int) -> tuple[str, ...]:
    """The roles a mapping may name for rewrite group `group`: its recipe's, and `ring` when
    the recipe makes faces around its cap."""
    recipe = result.recipes[group]
    # `has_ring`, not the ring's order: its solve (and scipy's import) only where `ring` is used.
    return (*recipe.roles, RING) if has_ring(recipe) else recipe.roles


def label_roles(
    result: RewriteResult,
    mappings: Sequence[Mapping[str, RoleLabels]],
    parent_lineage: np.ndarray,
    *,
    seed: int = 0,
    generation: int = 0,
) -> np.ndarray:
    """(F_out,) face labels after applying each rewrite group's role mapping.

    `parent_lineage` is the lineage of the faces of the mesh before the rewrite.
    """
    labels = result.mesh.face_label.copy()
    for group, mapping in enumerate(mappings):
        roles = roles_of(result, group)
        for role in mapping:
            if role not in roles:
                close = difflib.get_close_matches(role, roles, n=1, cutoff=0.6)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise ValueError(
                    f"{result.recipes[group].name} has no role '{role}'{hint} "
                    f"(roles: {', '.join(roles)})"
                )
        for role, spec in mapping.items():  # `ring` leaves the roles mapped beside it
            faces, _, index = role_faces(result, group, role, taken=set(mapping))
            if spec.start is None:
                start: int | np.ndarray = random_phase(
                    parent_lineage[result.parent[faces]],
                    len(spec.labels),
                    seed=seed,
                    generation=generation,
                    role=role,
                )
            else:
                start = spec.start
            labels[faces] = modulus_labels(index, spec.labels, start)
    return labels
