"""The cubical extrusion family: extrude, inset, Doo-Sabin extrusion, dome.

Cubical extrusion (TopMod `extrudeFace`, the paper's Figure 2): over each parent corner p_i a
new vertex t_i; side quads (p_i, p_{i+1}, t_{i+1}, t_i) on the parent edges and a cap n-gon
t_0..t_{n-1} whose corner 0 sits over the parent's corner 0. With `segments` k the sides are
k stacked rings of quads; the cap is where one segment would put it. With `repeat` k (TopMod's
Segments, see repeat.py) the whole extrusion is applied again to its own cap, k times.

The Doo-Sabin extrusion (TopMod `extrudeFaceDS`): cap point i is the Doo-Sabin mask applied to
the points slid `tau` along each edge, (1 - tau) p_i + tau p_{i+1}, lifted `height` along the
normal and scaled `scale` about the cap's centroid; `repeat` applies it again to its cap. The
dome (TopMod `extrudeFaceDome`, five Doo-Sabin steps and a small stellation) puts its five
smoothed rings on a spherical profile; `scale` sizes every ring and `twist` slides each ring's
points `twist / 5` of an edge before smoothing it, as TopMod's dome hands each of its Doo-Sabin
steps `rot / 5` as its slide.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cache

import numpy as np

from facelsys.ops.placement import (
    corner_radial,
    doo_sabin_weights,
    lifted,
    per_degree_mix,
    rotate_about,
)
from facelsys.ops.recipe import FaceTemplate, Recipe, Ref, apex, parent, ring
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

TOP = RoleSpec("top", "the cap n-gon, a copy of the parent moved along its normal")
SIDES = RoleSpec("sides", "side i stands on parent edge i (from corner i to i+1)")


def _layer(k: int, role: str = "sides") -> FaceTemplate:
    """The quad band between ring k and ring k+1 (ring 0 is the parent)."""

    def lower(offset: int) -> Ref:
        return parent(offset) if k == 0 else ring(k, offset)

    return FaceTemplate(role, (lower(0), lower(1), ring(k + 1, 1), ring(k + 1, 0)))


@cache
def stacked_recipe(name: str, segments: int) -> Recipe:
    """k bands of side quads and a cap over ring k."""
    faces = [_layer(k) for k in range(segments)]
    return Recipe(name, segments, 0, (*faces, FaceTemplate("top", ring_face=segments)))


def _cap_rings(sel: Selection, p: Mapping[str, np.ndarray], segments: int) -> np.ndarray:
    """(segments, Cs, 3): ring j at fraction j/k of the height, scale and twist."""
    if np.all(p["scale"] == 1.0) and not np.any(p["twist"]):
        # A straight prism (the common case): each ring is the face moved along its normal,
        # written straight into its row of the result.
        rings = np.empty((segments, sel.n_corners, 3))
        if segments == 1 and "points" not in sel.__dict__:  # the corners gathered in place
            np.take(sel.mesh.vertices, sel.corner_vertices, axis=0, out=rings[0])
            sel.offset_per_face(rings[0], sel.normal * p["height"][:, None], rings[0])
            return rings
        for j in range(1, segments + 1):
            sel.offset_per_face(
                sel.points, sel.normal * (p["height"] * (j / segments))[:, None], rings[j - 1]
            )
        return rings
    radial = corner_radial(sel)
    twist = p["twist"]
    normal = sel.per_corner(sel.normal) if np.any(twist) else None
    rings = []
    for j in range(1, segments + 1):
        f = j / segments
        twisted = (
            radial if normal is None else rotate_about(radial, normal, sel.per_corner(twist) * f)
        )
        factor = 1.0 + (p["scale"] - 1.0) * f
        rings.append(lifted(sel, twisted, factor, p["height"] * f))
    return rings[0][None] if segments == 1 else np.stack(rings)  # one ring: no copy


def _no_apex(sel: Selection) -> np.ndarray:
    return np.zeros((0, len(sel), 3))


def _place_extrude(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    segments = int(p["segments"][0]) if len(p["segments"]) else 1

    def step(at: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        return _cap_rings(at, p, segments), _no_apex(at)

    return place_repeated(sel, p, step, segments)


SCALE = ParamSpec(
    "scale",
    "cap size relative to the parent, about its centroid",
    1.0,
    "1",
    0.0,
    low_open=True,
    safe=SafeRange(0.3, 1.5),
)
TWIST = ParamSpec(
    "twist", "cap rotation about the normal, degrees", 0.0, "0", safe=SafeRange(-60.0, 60.0)
)

extrude = register_operator(
    OperatorSpec(
        name="extrude",
        summary="cubical extrusion: side quads on every edge and a moved copy of the face",
        aliases=("cubical",),  # the paper's and TopMod's name
        params=(
            ParamSpec(
                "height",
                "distance of the cap along the face normal (negative: inward)",
                lambda sel: sel.size,
                "size",
                safe=SAFE_LENGTH,
            ),
            SCALE,
            TWIST,
            ParamSpec(
                "segments",
                "stacked rings of side quads; the cap stays where one segment puts it",
                1.0,
                "1",
                1.0,
                64.0,
                integer=True,
                per_face=False,
                safe=SafeRange(1.0, 3.0),
            ),
            REPEAT,
        ),
        roles=(TOP, SIDES),
        recipe=lambda c: repeated(stacked_recipe("extrude", int(c["segments"])), int(c["repeat"])),
        place=_place_extrude,
    )
)


def _place_inset(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return _cap_rings(sel, p, 1), _no_apex(sel)


inset = register_operator(
    OperatorSpec(
        name="inset",
        summary="inset: a smaller copy of the face inside it, framed by side quads",
        params=(
            ParamSpec(
                "scale",
                "inset face size relative to the parent",
                0.5,
                "0.5",
                0.0,
                1.0,
                low_open=True,
                high_open=True,
                safe=SafeRange(0.3, 1.0),
            ),
            ParamSpec(
                "height", "lift of the inset face along the normal", 0.0, "0", safe=SAFE_LENGTH
            ),
            TWIST,
        ),
        roles=(TOP, SIDES),
        recipe=lambda c: stacked_recipe("inset", 1),
        place=_place_inset,
    )
)


def _doo_sabin_step(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    tau = sel.per_corner(p["tau"])[:, None]
    along = (1.0 - tau) * sel.points + tau * sel.points[sel.shifted(1)]
    cap = per_degree_mix(sel, along, doo_sabin_weights)
    cap += sel.per_corner(sel.normal) * sel.per_corner(p["height"])[:, None]
    scale = p["scale"]
    if np.any(scale != 1.0):
        centre = sel.per_corner(np.add.reduceat(cap, sel.corner_start) / sel.degree[:, None])
        factor = sel.per_corner(scale)[:, None]
        cap = np.where(factor == 1.0, cap, centre + factor * (cap - centre))
    return cap[None], _no_apex(sel)


def _place_doo_sabin(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    return place_repeated(sel, p, _doo_sabin_step, 1)


doo_sabin = register_operator(
    OperatorSpec(
        name="doo_sabin",
        summary="Doo-Sabin extrusion: as extrude, the cap a Doo-Sabin smoothing of the face",
        params=(
            ParamSpec(
                "height",
                "lift of the cap along the normal",
                lambda sel: 0.5 * sel.size,
                "0.5 * size",
                safe=SAFE_LENGTH,
            ),
            ParamSpec(
                "tau",
                "slide of each cap point along its edge (0: at the corner)",
                0.0,
                "0",
                0.0,
                1.0,
                safe=SafeRange(0.0, 0.9),
            ),
            ParamSpec(
                "scale",
                "cap size about its centroid, after the smoothing (TopMod's scale)",
                1.0,
                "1",
                0.0,
                low_open=True,
                safe=SafeRange(0.5, 1.5),
            ),
            REPEAT,
        ),
        roles=(TOP, SIDES),
        recipe=lambda c: repeated(stacked_recipe("doo_sabin", 1), int(c["repeat"])),
        place=_place_doo_sabin,
    )
)

DOME_RINGS = 5


@cache
def _dome_recipe() -> Recipe:
    faces = [_layer(k) for k in range(DOME_RINGS)]
    top = FaceTemplate("top", (ring(DOME_RINGS, 0), ring(DOME_RINGS, 1), apex(0)))
    return Recipe("dome", DOME_RINGS, 1, (*faces, top))


def _place_dome(sel: Selection, p: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    radial = corner_radial(sel)
    radius = sel.radius
    rings = []
    shape = radial
    slide = sel.per_corner(p["twist"] / DOME_RINGS)[:, None]
    for j in range(1, DOME_RINGS + 1):
        # Each ring is a Doo-Sabin smoothing of the one below (its points first slid along
        # their edges by the twist), sized to a spherical cap.
        if np.any(slide):
            slid = (1.0 - slide) * shape + slide * shape[sel.shifted(1)]
            shape = np.where(slide == 0.0, shape, slid)
        shape = per_degree_mix(sel, shape, doo_sabin_weights)
        mean = np.add.reduceat(np.linalg.norm(shape, axis=1), sel.corner_start) / sel.degree
        angle = 0.5 * math.pi * j / (DOME_RINGS + 1)
        factor = np.cos(angle) * radius / np.maximum(mean, 1e-300) * p["scale"]
        rings.append(lifted(sel, shape, factor, p["height"] * math.sin(angle)))
    apex_points = sel.centroid + sel.normal * p["height"][:, None]
    return np.stack(rings), apex_points[None]


dome = register_operator(
    OperatorSpec(
        name="dome",
        summary="dome: five rings of quads rising on a spherical profile, closed by a small fan",
        params=(
            ParamSpec(
                "height",
                "height of the dome's top (negative: a dimple)",
                lambda sel: sel.radius,
                "radius (mean centroid-corner distance)",
                safe=SAFE_LENGTH,
            ),
            ParamSpec(
                "scale",
                "radial size of every ring relative to the spherical profile (TopMod's scale)",
                1.0,
                "1",
                0.0,
                low_open=True,
                safe=SafeRange(0.5, 1.2),
            ),
            ParamSpec(
                "twist",
                "slide of each ring's points along their edges before it is smoothed, "
                "twist / 5 of an edge per ring (TopMod's dome rotation)",
                0.0,
                "0",
                0.0,
                5.0,
                safe=SafeRange(0.0, 2.0),
            ),
        ),
        roles=(
            RoleSpec("sides", "ring quads: side i stands over parent edge i, five layers"),
            RoleSpec("top", "the small triangles around the apex, one per parent edge"),
        ),
        recipe=lambda c: _dome_recipe(),
        place=_place_dome,
    )
)
