"""Global remeshing schemes: their names, parameters and label roles.

A scheme rewrites every face at once (the paper's section 3.4). Rule files name schemes in
`each`, `at N` and `finally` steps with a role mapping, so the compiler checks them against this
table; their kernels arrive with the remeshing issue, and until then running a program that
uses one stops with a clear error naming the scheme.

Roles (see the operator reference): `face`, the shrunken copy of an old face (inherits its
label by default); `child`, faces inside an old face (default: the parent's label); `edge`,
faces at old edges; `vertex`, faces at old vertices (default for both: the label of one of the
faces around them, documented per scheme once its kernel lands).
"""

from __future__ import annotations

from dataclasses import dataclass

from facelsys.lang.specs import ParamSpec, RoleSpec

FACE = RoleSpec("face", "the shrunken copy of each old face")
CHILD = RoleSpec("child", "the faces inside each old face, child i at old corner i")
EDGE = RoleSpec("edge", "the faces at old edges")
VERTEX = RoleSpec("vertex", "the faces at old vertices")
CORNER = RoleSpec("corner", "the faces at the old corners of each face")

SMOOTH = ParamSpec(
    "smooth", "move vertices by the scheme's smoothing masks", 0.0, "false", kind="bool"
)
RATIO = ParamSpec("ratio", "corner points at v + ratio (c - v)", 0.25, "1/4", 0.0, 1.0, True, True)
HEIGHT = ParamSpec("height", "apex lift in units of the face size", 0.0, "0")
RATIO3 = ParamSpec(
    "ratio", "inner points this far towards the centre", 1.0 / 3.0, "1/3", 0.0, 1.0, True, True
)
LOFT = ParamSpec("scale", "inner copy's size", 0.5, "1/2", 0.0, 1.0, True, True)
DEGREE = ParamSpec(
    "degree", "only faces of this many corners (0: all)", 0.0, "0", 0.0, 64.0, integer=True
)
VALENCE = ParamSpec(
    "degree", "only vertices where this many edges meet (0: all)", 0.0, "0", 0.0, 64.0, integer=True
)
CUT = ParamSpec(
    "ratio", "cut at this fraction of each edge", 1.0 / 3.0, "1/3", 0.0, 0.5, True, True
)
STRENGTH = ParamSpec(
    "strength", "fraction of the way to the neighbours' mean", 0.5, "1/2", 0.0, 1.0, True
)
THICKNESS = ParamSpec(
    "thickness", "width of the edge and corner bands", 1.0 / 3.0, "1/3", 0.0, 0.5, True, True
)


@dataclass(frozen=True)
class SchemeSpec:
    """A global scheme: what it does, its parameters and the roles of the faces it makes."""

    name: str
    summary: str
    params: tuple[ParamSpec, ...]
    roles: tuple[RoleSpec, ...]
    conway: str | None = None


SCHEMES: dict[str, SchemeSpec] = {
    s.name: s
    for s in (
        SchemeSpec(
            "loop_style",
            "central face on edge midpoints + a triangle at each corner",
            (SMOOTH,),
            (FACE, CORNER),
            "u",
        ),
        SchemeSpec("catmull_clark", "vertex insertion: n quads per face", (SMOOTH,), (CHILD,), "o"),
        SchemeSpec(
            "corner_cutting",
            "Doo-Sabin: face, edge quads and vertex faces",
            (SMOOTH, RATIO),
            (FACE, EDGE, VERTEX),
            "e",
        ),
        SchemeSpec("simplest", "face on midpoints + vertex faces", (), (FACE, VERTEX), "a"),
        SchemeSpec("ambo", "Conway ambo (= simplest): midpoint faces", (), (FACE, VERTEX), "a"),
        SchemeSpec(
            "kis",
            "a triangle fan on every face (or on the k-gons only)",
            (HEIGHT, DEGREE),
            (CHILD, FACE),
            "k",
        ),
        SchemeSpec(
            "truncate",
            "corners cut off: 2n-gons and vertex k-gons (or at the k-valent vertices only)",
            (CUT, VALENCE),
            (FACE, VERTEX),
            "t",
        ),
        SchemeSpec("join", "dual of ambo: a quad over every edge", (), (EDGE,), "j"),
        SchemeSpec(
            "bevel", "truncate ambo: 2n-gons, 2k-gons and edge quads", (), (FACE, VERTEX, EDGE), "b"
        ),
        SchemeSpec("meta", "kis join: triangle fans on the edge quads", (), (EDGE,), "m"),
        SchemeSpec(
            "propeller", "a turned central face and a blade quad per corner", (), (FACE, CHILD), "p"
        ),
        SchemeSpec(
            "whirl", "a turned central face and a hexagon per corner", (RATIO3,), (FACE, CHILD), "w"
        ),
        SchemeSpec(
            "loft",
            "every face (or every k-gon) inset: inner copy and edge quads",
            (LOFT, DEGREE),
            (FACE, EDGE),
            "l",
        ),
        SchemeSpec(
            "expand", "Conway expand (= corner_cutting)", (SMOOTH, RATIO), (FACE, EDGE, VERTEX), "e"
        ),
        SchemeSpec("ortho", "Conway ortho (= catmull_clark)", (SMOOTH,), (CHILD,), "o"),
        SchemeSpec("needle", "Conway needle (= sqrt3)", (SMOOTH,), (EDGE,), "n"),
        SchemeSpec("zip", "Conway zip (= honeycomb)", (), (FACE, VERTEX), "z"),
        SchemeSpec("chamfer", "Conway chamfer (= hexagonal)", (RATIO,), (FACE, EDGE), "c"),
        SchemeSpec("gyro", "Conway gyro (= pentagonal)", (), (CHILD,), "g"),
        SchemeSpec("snub", "Conway snub (= dual_pentagonal)", (), (FACE, VERTEX, EDGE), "s"),
        SchemeSpec("quinto", "Conway quinto (= pentagon_preserving)", (RATIO,), (FACE, CHILD), "q"),
        SchemeSpec("sqrt3", "two triangles per old edge", (SMOOTH,), (EDGE,), "n"),
        SchemeSpec("honeycomb", "dual of sqrt3: face + vertex 2k-gons", (), (FACE, VERTEX), "z"),
        SchemeSpec("hexagonal", "dual of Loop: face + edge hexagons", (RATIO,), (FACE, EDGE), "c"),
        SchemeSpec("pentagonal", "pentagonalization: n pentagons per face", (), (CHILD,), "g"),
        SchemeSpec(
            "dual_pentagonal",
            "face + vertex faces + two triangles per edge",
            (),
            (FACE, VERTEX, EDGE),
            "s",
        ),
        SchemeSpec(
            "checkerboard",
            "face + edge quads + corner quads (Menger look-alikes)",
            (THICKNESS,),
            (FACE, EDGE, CORNER),
        ),
        SchemeSpec("pentagon_preserving", "face + n pentagons", (RATIO,), (FACE, CHILD), "q"),
        SchemeSpec("dual", "one face per old vertex", (), (VERTEX,), "d"),
        SchemeSpec("smooth", "plain relaxation of vertex positions", (STRENGTH,), (FACE,)),
    )
}


def _dual_schemes() -> dict[str, SchemeSpec]:
    """`dual_X` = d X d for every scheme X but `dual` (see `DUALIZABLE`), with X's parameters;
    its roles say what of the original mesh each of X's vertices on the dual was made at."""
    from facelsys.schemes.census import ALIASES
    from facelsys.schemes.compose import DUALIZABLE, dual_roles

    roles = {"face": FACE, "edge": EDGE, "vertex": VERTEX, "corner": CORNER}
    out = {}
    for name, spec in SCHEMES.items():
        if name not in DUALIZABLE:
            continue
        selective = any(p.name == "degree" for p in spec.params)
        target = ALIASES.get(name)
        same = f" (= dual_{target})" if target in DUALIZABLE else f" (d {name} d)"
        out[f"dual_{name}"] = SchemeSpec(
            f"dual_{name}",
            f"the dual of {name}{same}",
            spec.params,
            tuple(roles[k] for k in dual_roles(name, selective)),
            f"d{spec.conway}d" if spec.conway else None,
        )
    return out


SCHEMES.update(_dual_schemes())
