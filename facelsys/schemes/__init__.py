"""Global remeshing schemes: every face rewritten at once, new faces labelled by role.

Each kernel takes a closed manifold `PolyMesh` and returns a `SchemeResult`: the new mesh and,
per new face, the old face it belongs to (`parent`), its `role` and its index `i` in that role.
Names, parameters and roles are registered in `facelsys.schemes.specs`; `KERNELS` maps the
names that have a kernel to it.
"""

from facelsys.schemes.census import ALIASES
from facelsys.schemes.compose import DUALIZABLE, bevel, dual_of, loft, meta
from facelsys.schemes.conway import (
    ambo,
    corner_cutting,
    dual,
    dual_pentagonal,
    honeycomb,
    join,
    kis,
    relax,
    truncate,
)
from facelsys.schemes.edges import (
    hexagonal,
    pentagon_preserving,
    pentagonal,
    propeller,
    sqrt3,
    whirl,
)
from facelsys.schemes.result import SchemeResult
from facelsys.schemes.subdivide import catmull_clark, checkerboard, loop_style

KERNELS = {
    "loop_style": loop_style,
    "catmull_clark": catmull_clark,
    "checkerboard": checkerboard,
    "dual": dual,
    "kis": kis,
    "ambo": ambo,
    "corner_cutting": corner_cutting,
    "sqrt3": sqrt3,
    "honeycomb": honeycomb,
    "hexagonal": hexagonal,
    "pentagonal": pentagonal,
    "dual_pentagonal": dual_pentagonal,
    "pentagon_preserving": pentagon_preserving,
    "truncate": truncate,
    "join": join,
    "smooth": relax,
    "bevel": bevel,
    "meta": meta,
    "loft": loft,
    "propeller": propeller,
    "whirl": whirl,
}
# Conway's names (and `simplest`) for the same kernels: one table, in the census.
KERNELS.update({alias: KERNELS[name] for alias, name in ALIASES.items()})
KERNELS.update({f"dual_{name}": dual_of(name, KERNELS[name]) for name in DUALIZABLE})

# What each scheme makes of one n-gon with the step's constant arguments ({role: {degree:
# count}}), and the new vertex count from the old (V, E, F), or None when that depends on which
# faces the arguments select; the tests check the kernels against these (face-count
# prediction reads the fuller census of facelsys.schemes.census).
COUNTS = {
    "loop_style": (lambda n, args: {"face": {n: 1}, "corner": {3: n}}, lambda v, e, f: v + e),
    "catmull_clark": (lambda n, args: {"child": {4: n}}, lambda v, e, f: v + e + f),
    "checkerboard": (
        lambda n, args: {"face": {n: 1}, "edge": {4: n}, "corner": {4: n}},
        lambda v, e, f: v + 4 * e,
    ),
    "dual": (None, lambda v, e, f: f),
    "kis": (
        lambda n, args: (
            {"child": {3: n}} if not args.get("degree") or n == args["degree"] else {"face": {n: 1}}
        ),
        None,
    ),
    "ambo": (None, lambda v, e, f: e),
    "corner_cutting": (None, lambda v, e, f: 2 * e),
    "sqrt3": (None, lambda v, e, f: v + f),
    "honeycomb": (None, lambda v, e, f: 2 * e),
    "hexagonal": (None, lambda v, e, f: v + 2 * e),
    "pentagonal": (lambda n, args: {"child": {5: n}}, lambda v, e, f: v + 2 * e + f),
    "dual_pentagonal": (None, lambda v, e, f: 2 * e),
    "pentagon_preserving": (
        lambda n, args: {"face": {n: 1}, "child": {5: n}},
        lambda v, e, f: v + 3 * e,
    ),
    "truncate": (None, lambda v, e, f: 2 * e),
    "join": (None, lambda v, e, f: v + f),
    "smooth": (lambda n, args: {"face": {n: 1}}, lambda v, e, f: v),
    "bevel": (None, lambda v, e, f: 4 * e),
    "meta": (None, lambda v, e, f: v + e + f),
    "loft": (lambda n, args: {"face": {n: 1}, "edge": {4: n}}, lambda v, e, f: v + 2 * e),
    "propeller": (lambda n, args: {"face": {n: 1}, "child": {4: n}}, lambda v, e, f: v + 2 * e),
    "whirl": (lambda n, args: {"face": {n: 1}, "child": {6: n}}, lambda v, e, f: v + 4 * e),
}
COUNTS.update({alias: COUNTS[name] for alias, name in ALIASES.items()})
COUNTS.update({f"dual_{name}": (None, None) for name in DUALIZABLE})
# None: the scheme makes faces at old vertices or edges, whose degrees are valences, not a
# function of one face's degree.

__all__ = [
    "ALIASES",
    "COUNTS",
    "KERNELS",
    "SchemeResult",
    "ambo",
    "catmull_clark",
    "checkerboard",
    "corner_cutting",
    "dual",
    "kis",
    "loop_style",
]
