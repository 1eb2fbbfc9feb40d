"""Tetrahedral extrusion (stellation) and double stellation: no cap, faces meet at apexes.

stellate (TopMod `stellateFace`): one apex a over the centroid; side triangles
(p_i, p_{i+1}, a). double_stellate: the stellation's side triangles stellated again, each at a
point b_i raised off side i; side i becomes (p_i, p_{i+1}, b_i) and the kite around the spoke
a-p_i, triangles (a, p_i, b_i) and (p_i, a, b_{i-1}), is corner i. With `star`, TopMod's double
stellation (`doubleStellateFace`: a zero-length stellation, zero-length stellations of its
triangles, then the first apex raised): b_i stays in the face's plane at the centroid of
(p_i, p_{i+1}, c), so the patch is a star-shaped pyramid on a flat star.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cache

import numpy as np

from facelsys.ops.placement import cross, unit
from facelsys.ops.recipe import FaceTemplate, Recipe, apex, parent, ring
from facelsys.ops.registry import (
    SAFE_LENGTH,
    OperatorSpec,
    ParamSpec,
    RoleSpec,
    register_operator,
)
from facelsys.ops.selection import Selection

REGULAR_TETRAHEDRON = math.sqrt(2.0 / 3.0)  # apex height over a unit equilateral triangle


def _apex_points(sel: Selection, height: np.ndarray) -> np.ndarray:
    return sel.centroid + sel.normal * height[:, None]


@cache
def _stellate_recipe() -> Recipe:
    return Recipe("stellate", 0, 1, (FaceTemplate("sides", (parent(0), parent(1), apex(0))),))


def _place_stellate(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((0, sel.n_corners, 3)), _apex_points(sel, p["height"])[None]


HEIGHT = ParamSpec(
    "height",
    "apex distance along the face normal (negative: a pit)",
    lambda sel: REGULAR_TETRAHEDRON * sel.size,
    "sqrt(2/3) * size (a regular tetrahedron on an equilateral triangle)",
    safe=SAFE_LENGTH,
)

stellate = register_operator(
    OperatorSpec(
        name="stellate",
        summary="tetrahedral extrusion: a pyramid of triangles over the face, no cap",
        aliases=("tetrahedral",),  # the paper's name
        params=(HEIGHT,),
        roles=(RoleSpec("sides", "triangle i stands on parent edge i"),),
        recipe=lambda c: _stellate_recipe(),
        place=_place_stellate,
    )
)


@cache
def _double_recipe() -> Recipe:
    return Recipe(
        "double_stellate",
        1,
        1,
        (
            FaceTemplate("sides", (parent(0), parent(1), ring(1, 0))),
            FaceTemplate("corners", (apex(0), parent(0), ring(1, 0))),
            FaceTemplate("corners", (parent(0), apex(0), ring(1, -1))),
        ),
    )


def _place_double(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    a = _apex_points(sel, p["height"])
    a_c = sel.per_corner(a)
    q0, q1 = sel.points, sel.points[sel.shifted(1)]
    centre = (q0 + q1 + a_c) / 3.0
    outward = unit(cross(q1 - q0, a_c - q0))
    b = centre + outward * sel.per_corner(p["spike"])[:, None]
    star = sel.per_corner(p["star"] > 0.5)
    if np.any(star):
        flat = (q0 + q1 + sel.per_corner(sel.centroid)) / 3.0
        b = np.where(star[:, None], flat, b)
    return b[None], a[None]


double_stellate = register_operator(
    OperatorSpec(
        name="double_stellate",
        summary="double stellation: the stellation's triangles stellated again (3n triangles)",
        params=(
            HEIGHT,
            ParamSpec(
                "spike",
                "lift of each side triangle's new point off that triangle (not used with star)",
                lambda sel: 0.25 * sel.size,
                "0.25 * size",
                safe=SAFE_LENGTH,
            ),
            ParamSpec(
                "star",
                "TopMod's double stellation: each side's new point in the face's plane, at the "
                "centroid of (p_i, p_{i+1}, centroid), a star pyramid",
                0.0,
                "false",
                kind="bool",
            ),
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "two triangles around the spoke from the apex to corner i"),
        ),
        recipe=lambda c: _double_recipe(),
        place=_place_double,
    )
)
