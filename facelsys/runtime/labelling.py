"""Labels for the faces an operator made: roles mapped to labels, with the paper's modulus.

Section 3.3 of the paper regroups side faces "according to a modulus scheme ... starting from a
randomly chosen side face". Here a role given labels [L_0 .. L_{m-1}] gives its face with role
index i the label L[(i + start) mod m]; `start` is a number, or random: a hash of the program
seed, the parent face's lineage, the generation and the role, so the choice is reproducible
and independent of face order. Faces of roles without a mapping keep their parent's label.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from facelsys.base.hashing import hash_parts
from facelsys.ops.recipe import RewriteResult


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
        roles = set(result.recipes[group].roles)
        for role, spec in mapping.items():
            if role not in roles:
                known = ", ".join(sorted(roles))
                raise ValueError(
                    f"{result.recipes[group].name} has no role '{role}' (roles: {known})"
                )
            faces = np.flatnonzero(result.role_mask(group, role))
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
            labels[faces] = modulus_labels(result.index[faces], spec.labels, start)
    return labels
