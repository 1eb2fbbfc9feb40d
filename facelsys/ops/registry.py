"""The operator registry: the one place that says which operators exist, their parameters
(type, default, valid range, meaning) and output roles.

The compiler checks rule files against it, the runtime calls its kernels, `facelsys ops` and the
README's operator table are printed from it. A face-local operator is a `Recipe` (topology, see
`patch.py`) plus a placement function computing new vertex positions for a whole selection.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from facelsys.base.arrays import distinct
from facelsys.base.errors import FacelsysError
from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, RoleSpec, SafeRange
from facelsys.ops.patch import rewrite
from facelsys.ops.recipe import Recipe, Rewrite, RewriteResult
from facelsys.ops.ring import RING, RING_ROLE, has_ring
from facelsys.ops.selection import Selection

ParamValues = Mapping[str, np.ndarray]
Placement = Callable[[Selection, ParamValues], tuple[np.ndarray, np.ndarray]]


class OperatorError(FacelsysError, ValueError):
    """An operator was asked for with a bad name or bad parameters."""

    def __init__(self, message: str, operator: str, parameter: str | None = None) -> None:
        super().__init__(message)
        self.operator = operator
        self.parameter = parameter


SAFE_LENGTH = SafeRange(0.1, 1.5, per_size=True)


def check_values(spec: ParamSpec, operator: str, values: np.ndarray) -> None:
    """Raise `OperatorError` naming the operator and parameter for any bad value."""
    if not np.all(np.isfinite(values)):
        raise OperatorError(
            f"{operator}: parameter '{spec.name}' must be a finite number, got "
            f"{values[~np.isfinite(values)][:1].tolist()[0]}",
            operator,
            spec.name,
        )
    below = values <= spec.low if spec.low_open else values < spec.low
    above = values >= spec.high if spec.high_open else values > spec.high
    bad = below | above
    if np.any(bad):
        raise OperatorError(
            f"{operator}: parameter '{spec.name}' = {values[bad][0]:g} is outside its "
            f"range {spec.range_text()}",
            operator,
            spec.name,
        )
    if spec.integer and np.any(values != np.round(values)):
        raise OperatorError(
            f"{operator}: parameter '{spec.name}' must be a whole number",
            operator,
            spec.name,
        )


@dataclass(frozen=True)
class OperatorSpec:
    """A face-local operator: parameters, roles, topology recipe and vertex placement."""

    name: str
    summary: str
    params: tuple[ParamSpec, ...]
    roles: tuple[RoleSpec, ...]
    recipe: Callable[[Mapping[str, float]], Recipe]
    place: Placement
    family: str = "extrusion"
    aliases: tuple[str, ...] = ()  # other names for it (the paper's, TopMod's): cubical

    def param(self, name: str) -> ParamSpec:
        for spec in self.params:
            if spec.name == name:
                return spec
        hint = _did_you_mean(name, [p.name for p in self.params])
        known = ", ".join(p.name for p in self.params) or "none"
        raise OperatorError(
            f"{self.name}: unknown parameter '{name}'{hint} (parameters: {known})",
            self.name,
            name,
        )

    def constant_params(self, given: Mapping[str, Any]) -> dict[str, float]:
        """Values of the parameters that shape the topology (one value per call)."""
        out: dict[str, float] = {}
        for spec in self.params:
            if spec.per_face:
                continue
            value = given.get(spec.name, spec.default)
            if callable(value):
                raise OperatorError(
                    f"{self.name}: '{spec.name}' needs a constant default", self.name, spec.name
                )
            array = np.atleast_1d(np.asarray(value, dtype=np.float64))
            if array.size > 1 and np.any(array != array[0]):
                raise OperatorError(
                    f"{self.name}: parameter '{spec.name}' changes the topology and must have "
                    "one value for all faces of a rule",
                    self.name,
                    spec.name,
                )
            check_values(spec, self.name, array[:1])
            out[spec.name] = float(array[0])
        return out

    def recipe_for(self, given: Mapping[str, Any] | None = None) -> Recipe:
        """The recipe for these constant parameters (all defaults when none are given)."""
        given = dict(given or {})
        for name in given:
            self.param(name)
        return self.recipe(self.constant_params(given))

    def resolve(self, selection: Selection, given: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """Per-face parameter arrays (S,) for the selection: given values checked, defaults
        filled in."""
        for name in given:
            self.param(name)
        count = len(selection)
        values: dict[str, np.ndarray] = {}
        for spec in self.params:
            raw = given.get(spec.name, spec.default)
            if callable(raw):
                array = np.asarray(raw(selection), dtype=np.float64)
            else:
                try:
                    array = np.asarray(raw, dtype=np.float64)
                except (TypeError, ValueError):
                    raise OperatorError(
                        f"{self.name}: parameter '{spec.name}' must be a number, got {raw!r}",
                        self.name,
                        spec.name,
                    ) from None
            if array.ndim == 0:
                array = np.full(count, float(array))
            if array.shape != (count,):
                raise OperatorError(
                    f"{self.name}: parameter '{spec.name}' needs one value or {count} values "
                    f"(one per face), got shape {array.shape}",
                    self.name,
                    spec.name,
                )
            check_values(spec, self.name, array)
            values[spec.name] = array
        return values

    def plan(self, mesh: PolyMesh, faces: Any, given: Mapping[str, Any] | None = None) -> Rewrite:
        """The rewrite group for applying this operator to `faces` of `mesh`."""
        return self.plan_selection(Selection(mesh, _face_indices(mesh, faces)), given or {})

    def plan_selection(self, selection: Selection, given: Mapping[str, Any]) -> Rewrite:
        """The rewrite group for a prepared selection; `given` values may be per-face arrays."""
        given = dict(given)
        recipe = self.recipe_for({k: v for k, v in given.items() if not self.param(k).per_face})
        values = self.resolve(selection, given)
        rings, apexes = self.place(selection, values)
        clamp = values["clamp"] > 0.5 if "clamp" in values else None
        return Rewrite(recipe, selection, rings, apexes, clamp)


def _face_indices(mesh: PolyMesh, faces: Any) -> np.ndarray:
    """Sorted unique face ids from an index array, a boolean mask or None (all faces)."""
    if faces is None:
        return np.arange(mesh.n_faces, dtype=np.int64)
    array = np.asarray(faces)
    if array.dtype == bool:
        if array.shape != (mesh.n_faces,):
            raise ValueError(f"a face mask needs {mesh.n_faces} entries, got {array.shape}")
        return np.flatnonzero(array)
    array = array.astype(np.int64).reshape(-1)
    if len(array) and (array.min() < 0 or array.max() >= mesh.n_faces):
        raise ValueError(f"face ids must lie in 0..{mesh.n_faces - 1}")
    unique = distinct(array)
    if len(unique) != len(array):
        raise ValueError("face ids must not repeat")
    if not np.array_equal(unique, array):
        raise ValueError("face ids must be sorted (per-face parameters follow their order)")
    return array


def _did_you_mean(name: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


OPERATORS: dict[str, OperatorSpec] = {}
# Every other name of an operator -> its name (`cubical` -> `extrude`), from its `aliases`.
OPERATOR_ALIASES: dict[str, str] = {}


def operator_names() -> list[str]:
    """Every name a rule file may give an operator: the operators', then their aliases."""
    return [*OPERATORS, *OPERATOR_ALIASES]


CLAMP = ParamSpec(
    "clamp",
    "shorten the height until the new faces clear the rest of the mesh (see README)",
    0.0,
    "false",
    kind="bool",
)


def check_name(kind: str, name: str) -> None:
    """Raise ValueError unless a rule file can spell `name` (a letter or _, then letters,
    digits or _)."""
    if not (isinstance(name, str) and name.isascii() and name.isidentifier()):
        raise ValueError(f"{kind} name {name!r} is not a name a rule file can spell")


def check_roles(owner: str, roles: Sequence[RoleSpec]) -> None:
    """Raise ValueError unless `roles` are at least one, well named and distinct."""
    if not roles:
        raise ValueError(f"{owner}: needs at least one role (the faces it makes)")
    for role in roles:
        check_name(f"{owner}: role", role.name)
    names = [r.name for r in roles]
    if len(set(names)) != len(names):
        raise ValueError(f"{owner}: roles repeat: {', '.join(names)}")


def check_params(owner: str, params: Sequence[ParamSpec]) -> None:
    """Raise ValueError for parameters a rule file could not use as documented: bad or
    repeated names, an unknown kind, a number default outside its range, a test range
    outside it."""
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise ValueError(f"{owner}: parameters repeat: {', '.join(names)}")
    for p in params:
        check_name(f"{owner}: parameter", p.name)
        if p.kind not in ("number", "bool"):
            raise ValueError(f"{owner}: parameter '{p.name}' has unknown kind {p.kind!r}")
        if not p.low <= p.high:
            raise ValueError(f"{owner}: parameter '{p.name}' has an empty range")
        if not callable(p.default):
            try:
                check_values(p, owner, np.array([p.default], dtype=np.float64))
            except (OperatorError, TypeError, ValueError) as error:
                raise ValueError(f"{owner}: default of '{p.name}': {error}") from None
        safe = p.safe
        if safe is not None and not (
            safe.low <= safe.high and (safe.per_size or (p.low <= safe.low and safe.high <= p.high))
        ):
            raise ValueError(f"{owner}: parameter '{p.name}': test range outside its range")


def register_operator(spec: OperatorSpec) -> OperatorSpec:
    """Add `spec` to the registry (rule files, `facelsys ops`, the prediction and the README
    table all read it), after checking it; every extrusion-family operator with parameters
    also takes `clamp`, and every operator that makes faces around its cap has the role
    `ring` (all of them as one role, `facelsys.ops.ring`). Its aliases name it too. Returns
    the registered spec."""
    for name in (spec.name, *spec.aliases):
        check_name("operator", name)
        if name in OPERATORS or name in OPERATOR_ALIASES:
            raise ValueError(f"operator {name} registered twice")
    if len(set(spec.aliases)) != len(spec.aliases) or spec.name in spec.aliases:
        raise ValueError(f"{spec.name}: aliases repeat: {', '.join(spec.aliases)}")
    if spec.family == "extrusion" and spec.params:
        spec = dataclasses.replace(spec, params=(*spec.params, CLAMP))
    check_roles(spec.name, spec.roles)
    if any(r.name == RING for r in spec.roles):
        raise ValueError(f"{spec.name}: the role '{RING}' is the registry's (facelsys.ops.ring)")
    check_params(spec.name, spec.params)
    recipe = spec.recipe_for()
    if has_ring(recipe):
        spec = dataclasses.replace(spec, roles=(*spec.roles, RING_ROLE))
    made = set(recipe.roles) - {r.name for r in spec.roles}
    if made:
        raise ValueError(f"{spec.name}: its recipe makes undeclared roles {sorted(made)}")
    OPERATORS[spec.name] = spec
    OPERATOR_ALIASES.update(dict.fromkeys(spec.aliases, spec.name))
    return spec


def unregister_operator(name: str) -> None:
    """Remove operator `name` and its aliases (for tests and plug-ins that add one for a
    while)."""
    spec = get_operator(name)
    del OPERATORS[spec.name]
    for alias in spec.aliases:
        del OPERATOR_ALIASES[alias]


def get_operator(name: str) -> OperatorSpec:
    """The registered operator `name` (or one of its aliases), or an error suggesting the
    nearest name or alias."""
    try:
        return OPERATORS[OPERATOR_ALIASES.get(name, name)]
    except KeyError:
        hint = _did_you_mean(name, operator_names())
        raise OperatorError(f"unknown operator '{name}'{hint}", name) from None


@dataclass(frozen=True)
class Application:
    """One operator applied to some faces with some parameters (values or per-face arrays)."""

    operator: str
    faces: Any
    params: Mapping[str, Any]


def apply_operators(mesh: PolyMesh, applications: Sequence[Application]) -> RewriteResult:
    """Apply several operators to disjoint face sets of `mesh` in one rewrite pass."""
    groups = [get_operator(app.operator).plan(mesh, app.faces, app.params) for app in applications]
    return rewrite(mesh, groups)


def apply_operator(
    mesh: PolyMesh, operator: str, faces: Any = None, **params: Any
) -> RewriteResult:
    """Apply one operator to `faces` (ids, mask, or None for all) of `mesh`."""
    return apply_operators(mesh, [Application(operator, faces, params)])
