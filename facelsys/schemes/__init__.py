"""Global remeshing schemes: every face rewritten at once, new faces labelled by role.

Each kernel takes a closed manifold `PolyMesh` and returns a `SchemeResult`: the new mesh and,
per new face, the old face it belongs to (`parent`), its `role` and its index `i` in that role.
A scheme is declared once, beside its kernel, as a `SchemeSpec` (name, parameters, roles,
kernel, census, Conway name and aliases) and registered in `SCHEMES`; importing this package
registers every family (subdivide, edges, conway, compose). `register_scheme` adds one more
(checked, with its aliases and `dual_X`), `unregister_scheme` takes it away again.
"""

# The families register in this order, which is the order `facelsys ops` lists them in.
from facelsys.schemes import subdivide

# isort: split
from facelsys.schemes import edges

# isort: split
from facelsys.schemes import conway

# isort: split
from facelsys.schemes import compose

# isort: split
from facelsys.schemes import displace

# isort: split
from facelsys.schemes.census import (
    Census,
    Dual,
    Elements,
    Layout,
    Made,
    Part,
    Parts,
    Run,
    Selective,
    fixed,
    same,
    twice,
)
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.specs import (
    SCHEMES,
    SchemeError,
    SchemeSpec,
    get_scheme,
    register_scheme,
    unregister_scheme,
)

__all__ = [
    "SCHEMES",
    "Census",
    "Dual",
    "Elements",
    "Layout",
    "Made",
    "Part",
    "Parts",
    "Run",
    "SchemeError",
    "SchemeResult",
    "SchemeSpec",
    "Selective",
    "assemble",
    "compose",
    "conway",
    "displace",
    "edges",
    "fixed",
    "get_scheme",
    "register_scheme",
    "same",
    "subdivide",
    "twice",
    "unregister_scheme",
]
