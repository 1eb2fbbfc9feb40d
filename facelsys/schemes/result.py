"""What a scheme returns, and how its faces inherit attributes from their parents."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facelsys.base.hashing import child_lineage
from facelsys.core.mesh import PolyMesh, frozen
from facelsys.ops.recipe import LINEAGE, lineage_of


@dataclass(frozen=True)
class SchemeResult:
    """The remeshed mesh; per new face its parent old face, role name and role index."""

    mesh: PolyMesh
    parent: np.ndarray
    role: np.ndarray  # (F_out,) indices into `roles`
    roles: tuple[str, ...]
    index: np.ndarray

    def role_mask(self, role: str) -> np.ndarray:
        if role not in self.roles:
            return np.zeros(len(self.parent), dtype=bool)
        return self.role == self.roles.index(role)


def assemble(
    old: PolyMesh,
    vertices: np.ndarray,
    blocks: list[tuple[str, int | np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    scheme_key: int,
) -> SchemeResult:
    """Build the result from blocks (role, face degree(s), corner vertex ids, parent, index):
    faces inherit label and attributes from their parent, lineage from parent, role, index.
    A block's degree may be one number for all its faces."""
    roles = tuple(dict.fromkeys(block[0] for block in blocks))
    if len(blocks) == 1:  # no concatenation copies
        _, degree, corners, parent, index = blocks[0]
        index = index.astype(np.int32)
    else:
        degree = np.concatenate([np.broadcast_to(b[1], len(b[3])) for b in blocks])
        corners = np.concatenate([b[2] for b in blocks])
        parent = np.concatenate([b[3] for b in blocks])
        index = np.concatenate([b[4] for b in blocks]).astype(np.int32)
    role = np.concatenate([np.full(len(b[3]), roles.index(b[0]), dtype=np.int16) for b in blocks])
    if np.ndim(degree) == 0:
        offsets = np.arange(0, len(corners) + 1, int(degree), dtype=np.int64)
    else:
        offsets = np.zeros(len(degree) + 1, dtype=np.int64)
        np.cumsum(degree, out=offsets[1:])
    attrs = {name: frozen(values[parent]) for name, values in old.face_attrs.items()}
    base = np.uint64(scheme_key) * np.uint64(64)
    # One role: one template code for every face, not an array of it.
    code = base if len(roles) == 1 else base + role.astype(np.uint64)
    attrs[LINEAGE] = frozen(child_lineage(lineage_of(old)[parent], code, index))
    mesh = PolyMesh(
        frozen(vertices),
        frozen(offsets),
        frozen(corners),
        frozen(old.face_label[parent]),
        old.labels,
        attrs,
    )
    return SchemeResult(mesh, parent, role, roles, index)
