"""The scheme registry: one declaration per global scheme (`SchemeSpec`), the one place that
says which schemes exist, their parameters, roles, kernel and census.

A scheme rewrites every face at once (the paper's section 3.4). Rule files name schemes in
`each`, `at N` and `finally` steps with a role mapping; the compiler checks them against this
registry (through the catalogue), the interpreter runs their kernels, the prediction counts
through their censuses, and `facelsys ops` and the README's scheme table are printed from it.
`register_scheme` derives the rest of a declaration's entries: one per alias (Conway's names)
and, unless the scheme says otherwise, `dual_X` = d X d for its name and each alias.

Roles (see the operator reference): `face`, the shrunken copy of an old face (inherits its
label by default); `child`, faces inside an old face (default: the parent's label); `edge`,
faces at old edges; `vertex`, faces at old vertices; `corner`, faces at the corners of old
faces (default for faces at edges and vertices: the label of one of the faces around them).
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
from collections.abc import Callable
from dataclasses import dataclass

from facelsys.base.errors import FacelsysError
from facelsys.lang.specs import ParamSpec, RoleSpec, SafeRange
from facelsys.ops.registry import (
    OPERATOR_ALIASES,
    OPERATORS,
    check_name,
    check_params,
    check_roles,
)
from facelsys.schemes.census import SWAPPED, Census, Dual
from facelsys.schemes.dualize import dual_kernel
from facelsys.schemes.result import SchemeResult

FACE = RoleSpec("face", "the shrunken copy of each old face")
CHILD = RoleSpec("child", "the faces inside each old face, child i at old corner i")
EDGE = RoleSpec("edge", "the faces at old edges")
VERTEX = RoleSpec("vertex", "the faces at old vertices")
CORNER = RoleSpec("corner", "the faces at the old corners of each face")
# The roles a dual_X can have: what of the original mesh X's vertices were made at.
_DUAL_ROLES = {r.name: r for r in (FACE, EDGE, VERTEX, CORNER)}

SMOOTH = ParamSpec(
    "smooth", "move vertices by the scheme's smoothing masks", 0.0, "false", kind="bool"
)
DEGREE = ParamSpec(
    "degree",
    "only faces of this many corners (0: all)",
    0.0,
    "0",
    0.0,
    64.0,
    integer=True,
    safe=SafeRange(0.0, 6.0),
)
VALENCE = ParamSpec(
    "degree",
    "only vertices where this many edges meet (0: all)",
    0.0,
    "0",
    0.0,
    64.0,
    integer=True,
    safe=SafeRange(0.0, 6.0),
)


def ratio(doc: str, default: float, default_doc: str, high: float = 1.0) -> ParamSpec:
    """A `ratio` parameter in (0, high): where a scheme puts its new points."""
    return ParamSpec(
        "ratio", doc, default, default_doc, 0.0, high, True, True, safe=SafeRange(0.1, 0.45)
    )


Kernel = Callable[..., SchemeResult]


class SchemeError(FacelsysError, ValueError):
    """A scheme was asked for by a name no scheme has."""


@dataclass(frozen=True)
class SchemeSpec:
    """A global scheme: what it does, its parameters, the roles of the faces it makes, its
    kernel (mesh and constant arguments -> `SchemeResult`) and its census (what the kernel
    makes, in closed form, and in which order: see `census.Census`).

    `conway`: its letter in Conway's notation; `aliases`: other names for it (Conway's words,
    the paper's); `dualize`: whether `dual_X` entries are derived from it; `key`: the name its
    faces' lineage is hashed under in `dual_X` (default: its name; a renamed scheme keeps its
    old key so programs keep their outputs). `alias_of` and `dual_of` are set by the registry
    on the entries it derives.
    """

    name: str
    summary: str
    params: tuple[ParamSpec, ...]
    roles: tuple[RoleSpec, ...]
    kernel: Kernel
    census: Census
    conway: str | None = None
    aliases: tuple[str, ...] = ()
    dualize: bool = True
    key: str | None = None
    alias_of: str | None = None
    dual_of: str | None = None

    @property
    def canonical(self) -> str:
        """The name of the declaration this entry belongs to."""
        return self.alias_of or self.name


# Every name a rule file can use -> its entry (aliases and dual_X entries included).
SCHEMES: dict[str, SchemeSpec] = {}


def get_scheme(name: str) -> SchemeSpec:
    """The registered scheme `name`, or an error suggesting the nearest name."""
    try:
        return SCHEMES[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(SCHEMES), n=1, cutoff=0.6)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise SchemeError(f"unknown scheme '{name}'{hint}") from None


def _aliased(spec: SchemeSpec, alias: str, summary: str) -> SchemeSpec:
    return dataclasses.replace(spec, name=alias, summary=summary, aliases=(), alias_of=spec.name)


def _dual(spec: SchemeSpec) -> SchemeSpec:
    """`dual_X` = d X d, with X's parameters; its roles say what of the original mesh each of
    X's vertices on the dual was made at."""
    census = Dual(spec.census)
    return SchemeSpec(
        f"dual_{spec.name}",
        f"the dual of {spec.name} (d {spec.name} d)",
        spec.params,
        tuple(_DUAL_ROLES[role] for role in census.roles),
        dual_kernel(spec.name, spec.kernel, spec.census, f"dual_{spec.key or spec.name}"),
        census,
        f"d{spec.conway}d" if spec.conway else None,
        tuple(f"dual_{alias}" for alias in spec.aliases),
        dualize=False,
        dual_of=spec.name,
    )


def _entries(spec: SchemeSpec) -> list[SchemeSpec]:
    """The declaration's entries: itself, its aliases, its dual and the dual's aliases."""
    out = [spec] + [_aliased(spec, a, f"{spec.summary} (= {spec.name})") for a in spec.aliases]
    if spec.dualize:
        dual = _dual(spec)
        out.append(dual)
        out += [
            _aliased(dual, f"dual_{a}", f"the dual of {a} (= {dual.name})") for a in spec.aliases
        ]
    return out


def _check(spec: SchemeSpec) -> None:
    """Raise ValueError for a declaration a rule file, the prediction or `dual_X` could not
    use as it says."""
    if spec.alias_of or spec.dual_of:
        raise ValueError(f"{spec.name}: alias_of and dual_of are the registry's to set")
    for name in (spec.name, *spec.aliases):
        check_name("scheme", name)
        if name.startswith("dual_"):
            raise ValueError(f"scheme {name}: dual_ names are the registry's (d X d)")
    if spec.roles or spec.census.roles:  # a step that keeps every face (displace) has none
        check_roles(spec.name, spec.roles)
    check_params(spec.name, spec.params)
    names = {r.name for r in spec.roles}
    if set(spec.census.roles) != names:
        raise ValueError(
            f"{spec.name}: its census makes roles {list(spec.census.roles)}, "
            f"it declares {sorted(names)}"
        )
    if spec.dualize and not set(spec.census.vertex_kinds) <= set(SWAPPED):
        raise ValueError(
            f"{spec.name}: to have a dual, its vertex kinds must be among {sorted(SWAPPED)}"
        )
    kernel = inspect.signature(spec.kernel).parameters
    for p in spec.params:
        if p.name not in kernel:
            raise ValueError(f"{spec.name}: its kernel takes no parameter '{p.name}'")
        if kernel[p.name].default != p.default:
            raise ValueError(
                f"{spec.name}: parameter '{p.name}' defaults to {p.default} here and to "
                f"{kernel[p.name].default} in the kernel"
            )


def register_scheme(spec: SchemeSpec) -> SchemeSpec:
    """Add `spec` to the registry after checking it (names a rule file can spell, none taken
    by a scheme or an operator; distinct roles and parameters, defaults in range and equal
    to the kernel's; the census's roles the declared ones), with its derived entries
    (aliases, `dual_X`). Returns `spec`."""
    _check(spec)
    entries = _entries(spec)
    for entry in entries:
        if entry.name in SCHEMES:
            raise ValueError(f"scheme {entry.name} registered twice")
        if entry.name in OPERATORS or entry.name in OPERATOR_ALIASES:
            raise ValueError(f"scheme {entry.name}: an operator has that name")
    SCHEMES.update({entry.name: entry for entry in entries})
    return spec


def unregister_scheme(name: str) -> None:
    """Remove the declaration of scheme `name` and every entry derived from it (for tests
    and plug-ins that add one for a while)."""
    spec = get_scheme(name)
    root = spec.dual_of or spec.canonical
    for key in [k for k, s in SCHEMES.items() if root in (s.canonical, s.dual_of)]:
        del SCHEMES[key]
