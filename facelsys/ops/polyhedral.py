"""Platonic and Archimedean extrusions: the parent face becomes one face of a polyhedron whose
other faces replace it (Landreneau et al.'s Platonic extrusions, the paper's Figure 2).

With default parameters on a regular parent each is exact: a triangle's octahedral extrusion is
a regular octahedron, a pentagon's dodecahedral one a regular dodecahedron, a triangle's
icosahedral one a regular icosahedron, a square's cuboctahedral one a cuboctahedron. Rings of new
vertices sit either over the parent's corners or over its edge midpoints (half-step rotated);
`placement.edge_radial` scales the latter so a regular parent maps to circumradius length.
The cap's corner 0 is over parent corner 0 (corner-aligned caps) or over edge 0 (half-step).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cache

import numpy as np

from facelsys.core import seeds
from facelsys.ops.placement import (
    corner_radial,
    cross,
    dot,
    edge_radial,
    lifted,
    rotate_about,
    uniform_antiprism_height,
    unit,
)
from facelsys.ops.recipe import FaceTemplate, Recipe, parent, ring
from facelsys.ops.registry import (
    SAFE_LENGTH,
    OperatorSpec,
    ParamSpec,
    RoleSpec,
    SafeRange,
    register_operator,
)
from facelsys.ops.selection import Selection

TOP_HALF_STEP = RoleSpec("top", "the cap n-gon, its corner i over parent edge i (half step)")
TOP_ALIGNED = RoleSpec("top", "the cap n-gon, its corner i over parent corner i")

SCALE = ParamSpec(
    "scale",
    "radial size of the new rings relative to the regular solid",
    1.0,
    "1",
    0.0,
    low_open=True,
    safe=SafeRange(0.3, 1.5),
)

# -- octahedral --------------------------------------------------------------------------


@cache
def _octahedral_recipe() -> Recipe:
    return Recipe(
        "octahedral",
        1,
        0,
        (
            FaceTemplate("sides", (parent(0), parent(1), ring(1, 0))),
            FaceTemplate("corners", (ring(1, -1), parent(0), ring(1, 0))),
            FaceTemplate("top", ring_face=1),
        ),
    )


def _place_octahedral(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    radial = rotate_about(edge_radial(sel), sel.per_corner(sel.normal), sel.per_corner(p["twist"]))
    m = lifted(sel, radial, p["scale"], p["height"])
    return m[None], np.zeros((0, len(sel), 3))


octahedral = register_operator(
    OperatorSpec(
        name="octahedral",
        summary="octahedral extrusion: an antiprism band of triangles and a half-step cap",
        params=(
            ParamSpec(
                "height",
                "cap distance along the normal",
                lambda sel: uniform_antiprism_height(sel.degree) * sel.size,
                "uniform antiprism height (regular octahedron on a triangle)",
                safe=SAFE_LENGTH,
            ),
            SCALE,
            ParamSpec(
                "twist",
                "extra cap rotation about the normal, degrees",
                0.0,
                "0",
                safe=SafeRange(-60.0, 60.0),
            ),
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "triangle i at parent corner i, between sides i-1 and i"),
            TOP_HALF_STEP,
        ),
        recipe=lambda c: _octahedral_recipe(),
        place=_place_octahedral,
    )
)

# -- dodecahedral ------------------------------------------------------------------------

REGULAR_DODECAHEDRAL_TILT = math.degrees(math.atan(0.5))  # 26.565: dihedral angle 116.565
PENTAGON_HEIGHT = 0.5 * math.sqrt(5.0 + 2.0 * math.sqrt(5.0))  # apex over base, unit side
COS72, SIN72 = math.cos(math.radians(72.0)), math.sin(math.radians(72.0))


@cache
def _dodecahedral_recipe() -> Recipe:
    # Rings: a_i over corner i, b_i over edge i (apex of the lower pentagon), t_i the cap.
    return Recipe(
        "dodecahedral",
        3,
        0,
        (
            FaceTemplate("sides", (parent(0), parent(1), ring(1, 1), ring(2, 0), ring(1, 0))),
            FaceTemplate("corners", (ring(2, -1), ring(1, 0), ring(2, 0), ring(3, 0), ring(3, -1))),
            FaceTemplate("top", ring_face=3),
        ),
    )


def _place_dodecahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Each lower pentagon stands on its parent edge, tilted `angle` outward from the normal;
    a_i averages the two pentagons' proposals at corner i, b_i is pentagon i's apex, and the
    cap is the half-step rotated parent at the height of a regular dodecahedron's top."""
    normal = sel.per_corner(sel.normal)
    p0, p1 = sel.points, sel.points[sel.shifted(1)]
    edge = p1 - p0
    length = np.linalg.norm(edge, axis=1) * sel.per_corner(p["length"])
    along = unit(edge)
    outward = unit(cross(along, normal))
    tilt = np.radians(sel.per_corner(p["angle"]))[:, None]
    up = np.cos(tilt) * normal + np.sin(tilt) * outward
    side = length[:, None]
    at_start = p0 + side * (-COS72 * along + SIN72 * up)  # pentagon i's vertex over p_i
    at_end = p1 + side * (COS72 * along + SIN72 * up)  # pentagon i's vertex over p_{i+1}
    a = 0.5 * (at_start + at_end[sel.shifted(-1)])
    b = 0.5 * (p0 + p1) + side * PENTAGON_HEIGHT * up
    centre = sel.per_corner(sel.centroid)
    height_a = dot(a - centre, normal)
    height_b = dot(b - centre, normal)
    cap_height = np.add.reduceat(height_a + height_b, sel.corner_start) / sel.degree
    t = lifted(sel, edge_radial(sel), p["scale"], cap_height)
    return np.stack([a, b, t]), np.zeros((0, len(sel), 3))


dodecahedral = register_operator(
    OperatorSpec(
        name="dodecahedral",
        summary="dodecahedral extrusion: pentagons on edges and corners and a half-step cap",
        params=(
            ParamSpec(
                "angle",
                "outward tilt of the edge pentagons from the normal, degrees",
                REGULAR_DODECAHEDRAL_TILT,
                f"{REGULAR_DODECAHEDRAL_TILT:.4f} (regular dodecahedron)",
                -80.0,
                80.0,
                safe=SafeRange(0.0, 60.0),
            ),
            ParamSpec(
                "length",
                "pentagon side relative to its parent edge",
                1.0,
                "1",
                0.0,
                low_open=True,
                safe=SafeRange(0.5, 1.5),
            ),
            ParamSpec(
                "scale",
                "cap size relative to the parent",
                1.0,
                "1",
                0.0,
                low_open=True,
                safe=SafeRange(0.3, 1.5),
            ),
        ),
        roles=(
            RoleSpec("sides", "pentagon i on parent edge i"),
            RoleSpec("corners", "pentagon i over parent corner i"),
            TOP_HALF_STEP,
        ),
        recipe=lambda c: _dodecahedral_recipe(),
        place=_place_dodecahedral,
    )
)

# -- icosahedral -------------------------------------------------------------------------


@cache
def _icosahedral_recipe() -> Recipe:
    # Rings: u_i over edge i, w_i over corner i (an apex with five triangles), t_i the cap.
    u, w, t = 1, 2, 3
    return Recipe(
        "icosahedral",
        3,
        0,
        (
            FaceTemplate("sides", (parent(0), parent(1), ring(u, 0))),
            FaceTemplate("corners", (ring(u, -1), parent(0), ring(w, 0))),
            FaceTemplate("corners", (parent(0), ring(u, 0), ring(w, 0))),
            FaceTemplate("corners", (ring(u, 0), ring(t, 0), ring(w, 0))),
            FaceTemplate("corners", (ring(t, 0), ring(t, -1), ring(w, 0))),
            FaceTemplate("corners", (ring(t, -1), ring(u, -1), ring(w, 0))),
            FaceTemplate("top", ring_face=t),
        ),
    )


@cache
def _icosahedron_profile() -> tuple[tuple[float, float], ...]:
    """(radial factor / circumradius, height / edge) of the u, w, t rings, read off a regular
    icosahedron standing on one face."""
    solid = seeds.icosahedron()
    bottom = solid.face(0)
    c = solid.face_centroids[0]
    up = -solid.face_normals[0]
    edge = float(solid.face_sizes[0])
    radius = float(np.linalg.norm(solid.vertices[bottom[0]] - c))
    others = np.setdiff1d(np.arange(solid.n_vertices), bottom)
    rel = solid.vertices[others] - c
    height = rel @ up
    radial = np.linalg.norm(rel - height[:, None] * up, axis=1)
    levels = np.round(height / edge, 6)
    return tuple(
        (float(radial[levels == h].mean() / radius), float(height[levels == h].mean() / edge))
        for h in np.unique(levels)
    )


def _place_profile(
    sel: Selection,
    p: Mapping[str, np.ndarray],
    directions: tuple[np.ndarray, ...],
    profile: tuple[tuple[float, float], ...],
) -> tuple[np.ndarray, np.ndarray]:
    """Rings at a regular solid's (radial factor, height / edge) profile, scaled so the last
    ring (the cap) is at `height` and radially by `scale`."""
    cap_height = profile[-1][1]
    rings = [
        lifted(sel, direction, p["scale"] * rho, p["height"] * (eta / cap_height))
        for direction, (rho, eta) in zip(directions, profile, strict=True)
    ]
    return np.stack(rings), np.zeros((0, len(sel), 3))


def _place_icosahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    directions = (edge_radial(sel), corner_radial(sel), edge_radial(sel))
    return _place_profile(sel, p, directions, _icosahedron_profile())


icosahedral = register_operator(
    OperatorSpec(
        name="icosahedral",
        summary="icosahedral extrusion: edge triangles, five-triangle fans at corners, a cap",
        params=(
            ParamSpec(
                "height",
                "cap distance along the normal",
                lambda sel: _icosahedron_profile()[-1][1] * sel.size,
                "regular icosahedron's height (1.5115 * size)",
                safe=SAFE_LENGTH,
            ),
            SCALE,
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "the five triangles around the new apex over corner i"),
            TOP_HALF_STEP,
        ),
        recipe=lambda c: _icosahedral_recipe(),
        place=_place_icosahedral,
    )
)

# -- cuboctahedral -----------------------------------------------------------------------

# A cuboctahedron standing on a square of circumradius R and edge a: the equator ring over the
# edge midpoints at radius sqrt(2) R, height a / sqrt(2); the top square over the corners, at
# radius R, height sqrt(2) a.
CUBOCTAHEDRON_PROFILE = ((math.sqrt(2.0), 1.0 / math.sqrt(2.0)), (1.0, math.sqrt(2.0)))


@cache
def _cuboctahedral_recipe() -> Recipe:
    m, t = 1, 2
    return Recipe(
        "cuboctahedral",
        2,
        0,
        (
            FaceTemplate("sides", (parent(0), parent(1), ring(m, 0))),
            FaceTemplate("corners", (ring(m, -1), parent(0), ring(m, 0), ring(t, 0))),
            FaceTemplate("upper", (ring(m, 0), ring(t, 1), ring(t, 0))),
            FaceTemplate("top", ring_face=t),
        ),
    )


def _place_cuboctahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    directions = (edge_radial(sel), corner_radial(sel))
    return _place_profile(sel, p, directions, CUBOCTAHEDRON_PROFILE)


cuboctahedral = register_operator(
    OperatorSpec(
        name="cuboctahedral",
        summary="cuboctahedral (Archimedean) extrusion: triangles, corner quads, triangles, cap",
        params=(
            ParamSpec(
                "height",
                "cap distance along the normal",
                lambda sel: math.sqrt(2.0) * sel.size,
                "sqrt(2) * size (a cuboctahedron on a square)",
                safe=SAFE_LENGTH,
            ),
            SCALE,
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "quad i over parent corner i"),
            RoleSpec("upper", "triangle i under cap edge i, above side i"),
            TOP_ALIGNED,
        ),
        recipe=lambda c: _cuboctahedral_recipe(),
        place=_place_cuboctahedral,
    )
)
