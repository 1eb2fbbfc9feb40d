"""What a face-local operator produces, as data: a `Recipe` of new vertex rings, apexes and face
templates (the same for every parent degree), a `Rewrite` group (a recipe applied to a selection
with its positions and labels) and the `RewriteResult` of a pass. patch.py applies them;
clamp.py plans shortened ones. See patch.py for the layout they describe.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from facelsys.base.hashing import seed_lineage
from facelsys.core.mesh import PolyMesh
from facelsys.ops.selection import Selection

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
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "key", zlib.crc32(self.name.encode()))
        # Recipes key caches once per rewrite block: a repeated extrusion has thousands of
        # templates, whose tuple would be hashed afresh each time.
        object.__setattr__(self, "_hash", hash((self.name, self.rings, self.apexes, self.faces)))
        for template in self.faces:
            refs = template.corners
            if template.per_corner and len(refs) < 3:
                raise ValueError(f"{self.name}: template {template} has fewer than 3 corners")
            for ref in refs:
                if ref.ring > self.rings or (ref.ring < 0 and ref.apex >= self.apexes):
                    raise ValueError(f"{self.name}: {ref} refers to a missing vertex")

    def __hash__(self) -> int:
        return self._hash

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
