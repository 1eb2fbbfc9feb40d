"""Platonic and Archimedean extrusions: the parent face becomes one face of a polyhedron whose
other faces replace it (Landreneau et al.'s Platonic extrusions, the paper's Figure 2).

With default parameters on a regular parent each is exact: a triangle's octahedral extrusion is
a regular octahedron, a pentagon's dodecahedral one a regular dodecahedron, a triangle's
icosahedral one a regular icosahedron, a square's cuboctahedral one a cuboctahedron, and its
rhombicuboctahedral one a small rhombicuboctahedron. The dodecahedral and rhombicuboctahedral
ones follow TopMod's constructions (planes tilted and folded by an angle, three lengths); every
one takes `repeat` (see repeat.py). Rings of new vertices sit either over the parent's corners
or over its edge midpoints (half-step rotated);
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
from facelsys.ops.repeat import REPEAT, place_repeated, repeated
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


def _octahedral_step(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    radial = rotate_about(edge_radial(sel), sel.per_corner(sel.normal), sel.per_corner(p["twist"]))
    m = lifted(sel, radial, p["scale"], p["height"])
    return m[None], np.zeros((0, len(sel), 3))


def _place_octahedral(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return place_repeated(sel, p, _octahedral_step, 1)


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
            REPEAT,
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "triangle i at parent corner i, between sides i-1 and i"),
            TOP_HALF_STEP,
        ),
        recipe=lambda c: repeated(_octahedral_recipe(), int(c["repeat"])),
        place=_place_octahedral,
    )
)

# -- dodecahedral ------------------------------------------------------------------------

REGULAR_DODECAHEDRAL_TILT = math.degrees(math.atan(0.5))  # 26.565: dihedral angle 116.565
COS54 = math.cos(math.radians(54.0))  # a regular pentagon's apex over its diagonal, unit side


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


@cache
def _hexagonalized_recipe(count: int) -> Recipe:
    """`count` dodecahedral extrusions, each on the cap of the one before, with the caps'
    edges taken out (TopMod's hexagonalize): where one extrusion's upper pentagon at corner i
    met the next one's lower pentagon on cap edge i-1, one hexagon (b_{i-1}, a_i, b_i, a'_i,
    b'_{i-1}, a'_{i-1}); the caps between are not vertices of the patch (TopMod leaves them as
    corners where two edges meet, an 8-gon in all). Rings: a and b of each extrusion, then
    the last cap."""
    faces = [FaceTemplate("sides", (parent(0), parent(1), ring(1, 1), ring(2, 0), ring(1, 0)))]
    for step in range(1, count):
        a, b, a2, b2 = 2 * step - 1, 2 * step, 2 * step + 1, 2 * step + 2
        hexagon = (ring(b, -1), ring(a, 0), ring(b, 0), ring(a2, 0), ring(b2, -1), ring(a2, -1))
        faces.append(FaceTemplate("corners", hexagon))
    a, b, t = 2 * count - 1, 2 * count, 2 * count + 1
    pentagon = (ring(b, -1), ring(a, 0), ring(b, 0), ring(t, 0), ring(t, -1))
    faces.append(FaceTemplate("corners", pentagon))
    faces.append(FaceTemplate("top", ring_face=t))
    return Recipe("dodecahedral", 2 * count + 1, 0, tuple(faces))


def _dodecahedral_recipe_for(c: Mapping[str, float]) -> Recipe:
    count = int(c["repeat"])
    if c["hexagonalize"] and count > 1:
        return _hexagonalized_recipe(count)
    return repeated(_dodecahedral_recipe(), count)


def _meeting(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Unit direction of the line where planes with normals `first` and `second` meet, the
    way up when the second plane follows the first counter-clockwise about the normal."""
    return unit(cross(first, second))


def _dodecahedral_step(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """TopMod's construction (`extrudeFaceDodeca` with an angle and three lengths): each lower
    pentagon's plane holds its parent edge, tilted `angle` outward; a_i is length 1 times the
    mean edge up the line where the planes of pentagons i-1 and i meet; b_i, pentagon i's apex,
    length 2 times cos 54 deg times the mean edge over the midpoint of a_i a_{i+1}, up its
    plane; t_i is length 3 times the mean of the two parent edges at corner i (TopMod squares
    length 3 there) up the line where the upper pentagons at corners i and i+1 meet, each plane
    through (b_{i-1}, a_i, b_i). Every pentagon is planar, and a regular pentagon at the
    default angle and lengths makes a regular dodecahedron. `length` multiplies all three
    lengths; `scale` sizes the cap about its centroid."""
    normal = sel.per_corner(sel.normal)
    p0, p1 = sel.points, sel.points[sel.shifted(1)]
    edge = p1 - p0
    along = unit(edge)
    outward = unit(cross(along, normal))
    tilt = np.radians(sel.per_corner(p["angle"]))[:, None]
    side_normal = np.cos(tilt) * outward - np.sin(tilt) * normal
    up = np.cos(tilt) * normal + np.sin(tilt) * outward  # up pentagon i's plane, across edge i
    mean_edge = sel.per_corner(sel.size * p["length"])
    before, after = sel.shifted(-1), sel.shifted(1)
    a = p0 + (mean_edge * sel.per_corner(p["length1"]))[:, None] * _meeting(
        side_normal[before], side_normal
    )
    apex = mean_edge * sel.per_corner(p["length2"]) * COS54
    b = 0.5 * (a + a[after]) + apex[:, None] * up
    upper = unit(cross(b - a, b[before] - a))  # the upper pentagon's normal at corner i
    edges = np.linalg.norm(edge, axis=1)
    adjacent = 0.5 * (edges + edges[before]) * sel.per_corner(p["length"] * p["length3"])
    t = b + adjacent[:, None] * _meeting(upper, upper[after])
    scale = p["scale"]
    if np.any(scale != 1.0):
        centre = sel.per_corner(np.add.reduceat(t, sel.corner_start) / sel.degree[:, None])
        factor = sel.per_corner(scale)[:, None]
        t = np.where(factor == 1.0, t, centre + factor * (t - centre))
    return np.stack([a, b, t]), np.zeros((0, len(sel), 3))


def _place_dodecahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    hexagonalize = len(p["hexagonalize"]) and bool(p["hexagonalize"][0])
    return place_repeated(sel, p, _dodecahedral_step, 3, kept=2 if hexagonalize else None)


def _relative_length(name: str, doc: str) -> ParamSpec:
    return ParamSpec(name, doc, 1.0, "1 (regular)", 0.0, low_open=True, safe=SafeRange(0.6, 1.4))


dodecahedral = register_operator(
    OperatorSpec(
        name="dodecahedral",
        summary="dodecahedral extrusion: pentagons on edges and corners and a half-step cap",
        params=(
            ParamSpec(
                "angle",
                "outward tilt of the edge pentagons from the normal, degrees (TopMod's angle)",
                REGULAR_DODECAHEDRAL_TILT,
                f"{REGULAR_DODECAHEDRAL_TILT:.4f} (regular dodecahedron)",
                -80.0,
                80.0,
                safe=SafeRange(0.0, 60.0),
            ),
            ParamSpec(
                "length",
                "all three lengths at once: the pentagons' sides relative to the parent's edges",
                1.0,
                "1",
                0.0,
                low_open=True,
                safe=SafeRange(0.5, 1.5),
            ),
            ParamSpec(
                "scale",
                "cap size about its centroid",
                1.0,
                "1",
                0.0,
                low_open=True,
                safe=SafeRange(0.3, 1.5),
            ),
            _relative_length(
                "length1",
                "the edge rising from each parent corner, in mean parent edges (TopMod's length 1)",
            ),
            _relative_length(
                "length2",
                "each edge pentagon's apex over its upper diagonal, relative to a regular "
                "pentagon's (TopMod's length 2)",
            ),
            _relative_length(
                "length3",
                "the edge from each apex up to the cap, in parent edges at that corner (TopMod's "
                "length 3)",
            ),
            ParamSpec(
                "hexagonalize",
                "with repeat: take out the caps between the extrusions, so an upper pentagon and "
                "the next lower one make a hexagon (TopMod's hexagonalize)",
                0.0,
                "false",
                kind="bool",
                per_face=False,
            ),
            REPEAT,
        ),
        roles=(
            RoleSpec(
                "sides", "pentagon i on parent edge i (with repeat, on the first extrusion's)"
            ),
            RoleSpec(
                "corners",
                "pentagon i over parent corner i; with hexagonalize, hexagon i where one "
                "extrusion's meets the next one's pentagon on its cap edge i-1",
            ),
            TOP_HALF_STEP,
        ),
        recipe=_dodecahedral_recipe_for,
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


def _icosahedral_profile_rings(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    directions = (edge_radial(sel), corner_radial(sel), edge_radial(sel))
    return _place_profile(sel, p, directions, _icosahedron_profile())


def _default_side_tilt(sel: Selection) -> np.ndarray:
    """(S,) outward tilt from the normal, degrees, of each face's side triangle 0 where the
    regular profile puts it at the default height and scale (a regular face's side triangles
    all have the same): of u_0's offset from the midpoint of edge 0, in the plane across it.
    Read off corner 0 alone, so a placement pays little for it."""
    rho, eta = _icosahedron_profile()[0]  # u's radial factor and height / edge
    first = sel.corner_start
    p0, p1 = sel.points[first], sel.points[sel.shifted(1)[first]]
    mid = 0.5 * (p0 + p1)
    to_mid = mid - sel.centroid
    radial = to_mid / np.cos(np.pi / sel.degree)[:, None]
    rise = rho * radial + sel.normal * (eta * sel.size)[:, None] - to_mid
    outward = unit(cross(p1 - p0, sel.normal))
    return np.degrees(np.arctan2(dot(rise, outward), dot(rise, sel.normal)))


def _icosahedral_step(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The regular profile's rings; with an `angle` other than the default, each side
    triangle's apex u_i turned about its parent edge by the difference (TopMod's first ring,
    u_i on the plane through edge i tilted `angle` outward)."""
    rings, apexes = _icosahedral_profile_rings(sel, p)
    turn = sel.per_corner(p["angle"] - _default_side_tilt(sel))
    if np.any(turn):
        mid = sel.midpoints
        along = unit(sel.points[sel.shifted(1)] - sel.points)
        turned = mid + rotate_about(rings[0] - mid, along, turn)
        rings = rings.copy()
        rings[0] = np.where((turn == 0.0)[:, None], rings[0], turned)
    return rings, apexes


def _place_icosahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    return place_repeated(sel, p, _icosahedral_step, 3)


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
            ParamSpec(
                "angle",
                "outward tilt of the side triangles from the normal, degrees (TopMod's "
                "angle): at the default height and scale; otherwise they turn as much from "
                "where those put them",
                _default_side_tilt,
                "the regular icosahedron's (48.19 on a triangle)",
                -80.0,
                80.0,
                safe=SafeRange(30.0, 60.0),
            ),
            REPEAT,
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "the five triangles around the new apex over corner i"),
            TOP_HALF_STEP,
        ),
        recipe=lambda c: repeated(_icosahedral_recipe(), int(c["repeat"])),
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


def _cuboctahedral_step(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    directions = (edge_radial(sel), corner_radial(sel))
    return _place_profile(sel, p, directions, CUBOCTAHEDRON_PROFILE)


def _place_cuboctahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    return place_repeated(sel, p, _cuboctahedral_step, 2)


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
            REPEAT,
        ),
        roles=(
            RoleSpec("sides", "triangle i on parent edge i"),
            RoleSpec("corners", "quad i over parent corner i"),
            RoleSpec("upper", "triangle i under cap edge i, above side i"),
            TOP_ALIGNED,
        ),
        recipe=lambda c: repeated(_cuboctahedral_recipe(), int(c["repeat"])),
        place=_place_cuboctahedral,
    )
)

# -- small rhombicuboctahedral -----------------------------------------------------------


@cache
def _rhombicuboctahedral_recipe() -> Recipe:
    # Rings (TopMod's order of repositioning): r1_i over corner i, the top of the lower
    # square on edge i-1; m1_i over corner i, the top of the lower square on edge i; r2 and
    # m2 the same a band higher; r3 the cap, over the corners.
    r1, m1, r2, m2, r3 = 1, 2, 3, 4, 5
    return Recipe(
        "rhombicuboctahedral",
        5,
        0,
        (
            FaceTemplate("sides", (parent(0), parent(1), ring(r1, 1), ring(m1, 0))),
            FaceTemplate("corners", (parent(0), ring(m1, 0), ring(r1, 0))),
            FaceTemplate("band", (ring(r1, 0), ring(m1, 0), ring(m2, 0), ring(r2, 0))),
            FaceTemplate("band", (ring(m1, 0), ring(r1, 1), ring(r2, 1), ring(m2, 0))),
            FaceTemplate("upper_corners", (ring(r2, 0), ring(m2, 0), ring(r3, 0))),
            FaceTemplate("upper", (ring(m2, 0), ring(r2, 1), ring(r3, 1), ring(r3, 0))),
            FaceTemplate("top", ring_face=r3),
        ),
    )


def _folded(edge: np.ndarray, normal: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """TopMod's fold (the `cos(alpha) ... + sin(alpha) ...` lines of its Archimedean
    extrusions): the unit direction, across `edge` (unit), up a plane that leaves the plane of
    `normal` along that edge turned `tilt` (radians, (N, 1)) towards `normal`'s back."""
    across = unit(cross(edge, normal))
    turned = unit(np.cos(tilt) * across - np.sin(tilt) * normal)
    return unit(cross(turned, edge))


def _rhombicuboctahedral_step(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """TopMod's construction (`extrudeFaceSmallRhombiCubOcta`): the square on edge i rises
    `length1` mean edges up the plane through the edge tilted `angle` outward (m1_i over p_i,
    r1_{i+1} over p_{i+1}); the band square over it rises `length2` mean edges from its top
    edge, folded `angle` about it; r3_i, over corner i, is the mean of where the upper squares
    on the two band squares at corner i put it, `length3` mean edges up each, folded `angle`
    again. A square at 45 degrees and unit lengths makes a small rhombicuboctahedron."""
    normal = sel.per_corner(sel.normal)
    tilt = np.radians(sel.per_corner(p["angle"]))[:, None]
    step = sel.per_corner(sel.size)[:, None]
    after, before = sel.shifted(1), sel.shifted(-1)
    p0 = sel.points
    up = _folded(unit(p0[after] - p0), normal, tilt)
    rise1 = step * sel.per_corner(p["length1"])[:, None] * up
    m1 = p0 + rise1
    r1 = p0 + rise1[before]  # r1_{i+1} = p_{i+1} + the rise of square i
    top1 = unit(r1[after] - m1)
    square = unit(cross(top1, unit(p0 - m1)))  # the lower square's normal, outward
    rise2 = step * sel.per_corner(p["length2"])[:, None] * _folded(top1, square, tilt)
    m2 = m1 + rise2
    r2 = r1 + rise2[before]
    top2 = unit(r2[after] - m2)
    band = unit(cross(top2, unit(r1[after] - r2[after])))  # the band square's normal over edge i
    rise3 = step * sel.per_corner(p["length3"])[:, None] * _folded(top2, band, tilt)
    r3 = 0.5 * ((m2 + rise3) + (r2 + rise3[before]))
    return np.stack([r1, m1, r2, m2, r3]), np.zeros((0, len(sel), 3))


def _place_rhombicuboctahedral(
    sel: Selection, p: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    return place_repeated(sel, p, _rhombicuboctahedral_step, 5)


rhombicuboctahedral = register_operator(
    OperatorSpec(
        name="rhombicuboctahedral",
        summary="small rhombicuboctahedral (Archimedean) extrusion: squares and triangles "
        "in three bands and a cap",
        aliases=("small_rhombicuboctahedral",),  # TopMod's name
        params=(
            ParamSpec(
                "angle",
                "fold between one band of squares and the next, and of the first from the "
                "face's plane, degrees (TopMod's angle)",
                45.0,
                "45 (regular on a square)",
                -80.0,
                80.0,
                safe=SafeRange(20.0, 60.0),
            ),
            _relative_length("length1", "the lower squares' height, in mean parent edges"),
            _relative_length("length2", "the middle band's height, in mean parent edges"),
            _relative_length("length3", "the upper squares' height, in mean parent edges"),
            REPEAT,
        ),
        roles=(
            RoleSpec("sides", "square i on parent edge i"),
            RoleSpec("corners", "triangle i at parent corner i, between squares i-1 and i"),
            RoleSpec("band", "the middle band: square i over corner i, then over edge i"),
            RoleSpec("upper_corners", "triangle i over corner i, under the cap's corner i"),
            RoleSpec("upper", "square i under cap edge i"),
            TOP_ALIGNED,
        ),
        recipe=lambda c: repeated(_rhombicuboctahedral_recipe(), int(c["repeat"])),
        place=_place_rhombicuboctahedral,
    )
)
