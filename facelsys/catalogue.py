"""The default catalogue the compiler checks rule files against (the live operator and scheme
registries, the seed shapes, the mesh formats), and human-readable listings of the registry:
`facelsys ops` and the README's operator table are printed from here, so the documentation
cannot drift from the code."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from functools import cache
from pathlib import Path

from facelsys.base.errors import MeshFormatError
from facelsys.core.seeds import SEEDS, check_seed_args
from facelsys.lang.catalogue import Catalogue, SeedFileError
from facelsys.lang.specs import RoleSpec
from facelsys.ops.registry import OPERATOR_ALIASES, OPERATORS, OperatorSpec, operator_names
from facelsys.ops.ring import RING, ring_order
from facelsys.schemes import SCHEMES, SchemeSpec

SHAPES = {3: "triangle", 4: "quad", 5: "pentagon", 6: "hexagon"}


@cache
def default_catalogue() -> Catalogue:
    """The operators, schemes and seeds of this installation. It holds the registries
    themselves, not copies: an operator or scheme registered later is in it too. Operators
    are found by their aliases too (`cubical` is extrude's spec, whose name the IR keeps)."""
    return Catalogue(_Operators(), SCHEMES, SEEDS, check_seed_args, _MeshFiles())


class _Operators(Mapping[str, OperatorSpec]):
    """The live operator registry by every name a rule file may use: an operator's own
    and its aliases' (the schemes' registry holds its aliases as entries of their own)."""

    def __getitem__(self, name: str) -> OperatorSpec:
        return OPERATORS[OPERATOR_ALIASES.get(name, name)]

    def __iter__(self) -> Iterator[str]:
        return iter(operator_names())

    def __len__(self) -> int:
        return len(OPERATORS) + len(OPERATOR_ALIASES)


class _MeshFiles:
    """Seed mesh files in the formats of `facelsys.io`, imported when a program has one: the
    file formats take about 0.05 s to import, which `facelsys check` of a seed shape skips."""

    @property
    def formats(self) -> tuple[str, ...]:
        from facelsys.io import FORMATS  # lazy: start-up (only a seed mesh needs the formats)

        return tuple(FORMATS)

    def labels(self, path: Path) -> dict[str, int]:
        """Faces per label of a seed mesh file (read and validated as a seed is)."""
        from facelsys.core.validate import MeshValidityError  # lazy: start-up, as above
        from facelsys.io import load_mesh  # lazy: start-up, as above

        try:
            return load_mesh(path).label_counts()
        except (MeshFormatError, MeshValidityError) as error:
            raise SeedFileError(str(error)) from None


def _linear(at7: int, at8: int) -> str:
    """'2n+1'-style text for a count that is linear in the parent degree n."""
    a = at8 - at7
    b = at7 - 7 * a
    parts = [("n" if a == 1 else f"{a}n")] if a else []
    if b or not parts:
        parts.append(str(b))
    return "+".join(parts)


def _counts(spec: OperatorSpec) -> str:
    """'+n vertices; n quads (sides), 1 n-gon (top)': what replaces an n-gon."""
    recipe = spec.recipe_for()
    at7, at8 = recipe.faces_by_role(7), recipe.faces_by_role(8)
    parts = []
    for role in recipe.roles:
        for degree, count in at7[role].items():
            if degree == 7:  # the ring face: an n-gon in both evaluations
                parts.append(f"{_linear(count, at8[role][8])} n-gon ({role})")
            else:
                shape = SHAPES.get(degree, f"{degree}-gon")
                parts.append(f"{_linear(count, at8[role][degree])} {shape}s ({role})")
    vertices = _linear(recipe.new_vertices(7), recipe.new_vertices(8))
    return f"{', '.join(parts)}; {vertices} new vertices"


def ring_text(spec: OperatorSpec) -> str:
    """The order of the `ring` role ('at corner i: corners.i, sides.i (ring index 2i,
    2i+1)'), for an operator that has it, with its default constant parameters."""
    recipe = spec.recipe_for()
    order = ring_order(recipe)
    m = order.per_corner
    index = "i" if m == 1 else f"{m}i to {m}i+{m - 1}"
    return f"at corner i: {', '.join(order.segments(recipe))} (ring index {index})"


def _role_doc(spec: OperatorSpec, role: RoleSpec) -> str:
    return f"{role.doc}; {ring_text(spec)}" if role.name == RING else role.doc


def operator_text(spec: OperatorSpec) -> str:
    """One operator as plain text, for `facelsys ops` and `facelsys ops NAME`."""
    lines = [f"{spec.name}: {spec.summary}"]
    if spec.aliases:
        lines.append(f"  also called {', '.join(spec.aliases)}")
    lines.append(f"  an n-gon becomes {_counts(spec)}")
    for role in spec.roles:
        lines.append(f"  role {role.name}: {_role_doc(spec, role)}")
    for p in spec.params:
        constant = "" if p.per_face else ", one value per rule"
        lines.append(f"  param {p.name} = {p.default_doc}, {p.range_text()}{constant}: {p.doc}")
    return "\n".join(lines) + "\n"


def operators_text() -> str:
    """The registry as plain text, for `facelsys ops`."""
    return "\n".join(operator_text(spec) for spec in OPERATORS.values())


def _scheme_entries() -> list[SchemeSpec]:
    """Every scheme name a rule file can use: the declared schemes with their aliases first,
    then the `dual_X` ones, each in registration order."""
    entries = list(SCHEMES.values())
    return [s for s in entries if s.dual_of is None] + [s for s in entries if s.dual_of]


def scheme_text(spec: SchemeSpec) -> str:
    """One scheme entry as a line of plain text, for `facelsys ops` and `facelsys ops NAME`."""
    conway = f" (Conway {spec.conway})" if spec.conway else ""
    roles = ", ".join(r.name for r in spec.roles) or "none (it moves vertices only)"
    params = ", ".join(f"{p.name} = {p.default_doc}" for p in spec.params) or "-"
    return f"  {spec.name}{conway}: {spec.summary}; roles: {roles}; params: {params}"


def schemes_text() -> str:
    """The global schemes, for `facelsys ops`."""
    lines = ["global schemes (in each / at N / finally steps):"]
    lines += [scheme_text(spec) for spec in _scheme_entries()]
    return "\n".join(lines) + "\n"


def schemes_markdown() -> str:
    """The global schemes as a Markdown table, for the README."""
    rows = [
        "| scheme | Conway | what it does | roles | parameters |",
        "|---|---|---|---|---|",
    ]
    for spec in _scheme_entries():
        roles = ", ".join(f"`{r.name}`" for r in spec.roles) or "none (vertices only)"
        params = ", ".join(f"`{p.name}` = {p.default_doc}" for p in spec.params) or "—"
        conway = spec.conway or "—"
        rows.append(f"| `{spec.name}` | {conway} | {spec.summary} | {roles} | {params} |")
    return "\n".join(rows) + "\n"


def operators_markdown() -> str:
    """The registry as a Markdown table, for the README."""
    rows = [
        "| operator | what it does | replaces an n-gon by | roles | parameters (default) |",
        "|---|---|---|---|---|",
    ]
    for spec in OPERATORS.values():
        roles = "<br>".join(f"`{r.name}`: {_role_doc(spec, r)}" for r in spec.roles)
        params = "<br>".join(
            f"`{p.name}` = {p.default_doc}, {p.range_text()}"
            + ("" if p.per_face else ", one value per rule")
            + f": {p.doc}"
            for p in spec.params
        )
        also = f" (also {', '.join(f'`{a}`' for a in spec.aliases)})" if spec.aliases else ""
        rows.append(
            f"| `{spec.name}`{also} | {spec.summary} | {_counts(spec)} | {roles} "
            f"| {params or '—'} |"
        )
    return "\n".join(rows) + "\n"
