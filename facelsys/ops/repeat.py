"""Repeated extrusions: TopMod's "Segments" (the `num` argument of `extrudeFace`,
`extrudeFaceDS`, `extrudeDualFace`, `extrudeFaceDodeca`, ... in DLFLExtrude.cc) applies the
whole extrusion again to the cap it has just made, `num` times in all. Heights add up; scale
and twist compound, since each step scales and turns the cap before it; every step measures
the face it stands on (its normal, centroid, size) afresh.

Here that is one patch: `repeated(recipe, k)` is the recipe applied k times, each step's parent
the cap ring of the step before (whose cap face is not made), and `place_repeated` places the
steps one after another, each on a `cap_selection` of the previous cap. Parameter values are
read once, on the parent face: a length given as `0.3 * size` is the parent's, as TopMod keeps
one distance for all steps. Not the same as `extrude`'s `segments`, which splits the sides of
one extrusion into stacked rings and leaves its cap where one segment would.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import cache

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, SafeRange
from facelsys.ops.recipe import FaceTemplate, Recipe, Ref, ring
from facelsys.ops.selection import Selection

REPEAT = ParamSpec(
    "repeat",
    "the whole extrusion applied again to its own cap, this many times in all (TopMod's "
    "Segments): heights add up, scale and twist compound",
    1.0,
    "1",
    1.0,
    64.0,
    integer=True,
    per_face=False,
    safe=SafeRange(1.0, 3.0),
)

Placement = Callable[[Selection, Mapping[str, np.ndarray]], tuple[np.ndarray, np.ndarray]]


def times(p: Mapping[str, np.ndarray]) -> int:
    """The repeat count of one placement call (1 for an empty selection)."""
    values = p["repeat"]
    return int(values[0]) if len(values) else 1


def cap_ring(recipe: Recipe) -> int:
    """The ring the recipe's cap n-gon stands on: its one ring template past ring 0."""
    caps = [t.ring_face for t in recipe.faces if t.ring_face is not None and t.ring_face > 0]
    if len(caps) != 1 or recipe.apexes:
        raise ValueError(f"{recipe.name}: only a recipe with one cap and no apexes repeats")
    return caps[0]


def _moved(ref: Ref, step: int, rings: int, parent_ring: int) -> Ref:
    """`ref` of step `step`: its rings numbered after the earlier steps' rings, and its parent
    the cap ring of the step before."""
    if ref.ring == 0:
        return ref if step == 0 else ring((step - 1) * rings + parent_ring, ref.offset)
    return ring(step * rings + ref.ring, ref.offset)


@cache
def repeated(recipe: Recipe, count: int) -> Recipe:
    """`recipe` applied `count` times, each time to the cap of the one before: every step's
    templates but its cap, in order, then the last step's cap. Its name stays the recipe's
    (the lineage of its faces tells steps apart by template)."""
    if count == 1:
        return recipe
    top = cap_ring(recipe)
    faces = []
    for step in range(count):
        for template in recipe.faces:
            if template.ring_face is not None and template.ring_face > 0:
                if step == count - 1:
                    faces.append(FaceTemplate(template.role, ring_face=step * recipe.rings + top))
                continue
            refs = tuple(_moved(r, step, recipe.rings, top) for r in template.corners)
            faces.append(FaceTemplate(template.role, refs))
    return Recipe(recipe.name, recipe.rings * count, 0, tuple(faces))


def cap_selection(sel: Selection, points: np.ndarray) -> Selection:
    """The caps a placement made, (Cs, 3) in the selection's corner order, as a selection of
    their own: one face per selected face, corner i at its cap point i."""
    offsets = np.zeros(len(sel) + 1, dtype=np.int64)
    np.cumsum(sel.degree, out=offsets[1:])
    caps = PolyMesh(points, offsets, np.arange(sel.n_corners, dtype=np.int64))
    return Selection(caps, np.arange(len(sel), dtype=np.int64))


def place_repeated(
    sel: Selection,
    p: Mapping[str, np.ndarray],
    place: Placement,
    top: int,
    kept: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(rings, apexes) of `place` repeated `times(p)` times, each step on the previous step's
    ring `top` (its cap). `kept`: how many of an earlier step's rings are vertices of the
    patch (None: all; fewer when the earlier caps only guide the next step, as with the
    dodecahedral extrusion's hexagonalize)."""
    count = times(p)
    rings, apexes = place(sel, p)
    if count == 1:
        return rings, apexes
    out = []
    current = sel
    for step in range(count):
        if step:
            rings, apexes = place(current, p)
        last = step == count - 1
        out.append(rings if last or kept is None else rings[:kept])
        if not last:
            current = cap_selection(sel, rings[top - 1])
    return np.concatenate(out), apexes
