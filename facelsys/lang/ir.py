"""The operation IR: all the runtime sees of a program.

Params are folded to constants (a `-D` override recompiles), names are resolved to label ids,
operator and scheme names are checked against the compiler's catalogue. Expressions stay trees
of a few node kinds that the runtime evaluates over all faces of a label at once. Printable as
text (`facelsys compile FILE --ir`) and JSON (`--ir --json`), and back to `.flsys` source
(`to_source`), which compiles to the same IR.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

from facelsys.base.colours import Shades

# -- expressions ------------------------------------------------------------------------


@dataclass(frozen=True)
class Const:
    value: float
    boolean: bool = False  # a folded truth value (1.0 / 0.0)


@dataclass(frozen=True)
class Query:
    """A per-face value, by name (`size`, `normal.x`): `facelsys.lang.semantics.QUERIES`."""

    name: str


@dataclass(frozen=True)
class LabelArg:
    """The rule's label parameter number `index` (`k` in `rule Spike(k)`)."""

    index: int
    name: str


@dataclass(frozen=True)
class Unary:
    op: str  # "-" or "not"
    operand: Expr


@dataclass(frozen=True)
class Binary:
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True)
class Chain:
    """`a + b - c`, `x or y or z`: three or more operands, evaluated left to right as
    ((a op b) op c) ...; a long chain is one node, not a tree as deep as it is long."""

    ops: tuple[str, ...]  # len(operands) - 1 operators, all of one precedence level
    operands: tuple[Expr, ...]


@dataclass(frozen=True)
class Func:
    """A function of numbers, by name (`min`, `sqrt`): `facelsys.lang.semantics.FUNCTIONS`."""

    name: str
    args: tuple[Expr, ...]


@dataclass(frozen=True)
class Rand:
    """A per-face uniform number in [0, 1); `draw` tells calls in one program apart."""

    draw: int


@dataclass(frozen=True)
class Neighbours:
    """`any neighbour is L` (kind "any") or `count(neighbours, L)` (kind "count")."""

    kind: str
    label: int


Expr = Const | Query | LabelArg | Unary | Binary | Chain | Func | Rand | Neighbours


def children(e: Expr) -> tuple[Expr, ...]:
    """The expressions directly inside `e` (none for a leaf), in evaluation order."""
    if isinstance(e, Unary):
        return (e.operand,)
    if isinstance(e, Binary):
        return (e.left, e.right)
    if isinstance(e, Chain):
        return e.operands
    if isinstance(e, Func):
        return e.args
    return ()


# -- outputs and rules ------------------------------------------------------------------


@dataclass(frozen=True)
class LabelOut:
    label: int
    args: tuple[Expr, ...] = ()


@dataclass(frozen=True)
class Modulus:
    """Role face i gets labels[(i + start) mod m]; start None draws it per parent face."""

    labels: tuple[LabelOut, ...]
    start: int | None


@dataclass(frozen=True)
class Apply:
    operator: str
    args: tuple[tuple[str, Expr], ...]
    outputs: tuple[tuple[str, Output], ...]


Output = LabelOut | Modulus | Apply


@dataclass(frozen=True)
class Alternative:
    weight: float  # percent, as written (100 for a rule without alternatives)
    apply: Apply


@dataclass(frozen=True)
class Rule:
    label: int
    params: tuple[str, ...]  # names of the label's parameters in this rule
    guard: Expr | None
    alternatives: tuple[Alternative, ...]
    source: str = field(default="", compare=False)  # file:line, for provenance


@dataclass(frozen=True)
class Paint:
    label: LabelOut
    where: Expr | None
    source: str = field(default="", compare=False)  # file:line, for errors


FINAL = "final"  # `paint L at final on ...`: after the `finally` steps


@dataclass(frozen=True)
class PathPaint:
    """`paint L at K on 3/top/sides.1, ...`: the faces with these paths take the label after
    generation K's steps (0: on the painted seed), or after the `finally` steps (`FINAL`).
    `paths` are canonical (`facelsys.compiler.paths`: `.0` left out), sorted, each once."""

    label: LabelOut
    at: int | str
    paths: tuple[str, ...]
    source: str = field(default="", compare=False)  # file:line, for warnings
    column: int = field(default=0, compare=False)  # where the path list starts on that line
    end_column: int = field(default=0, compare=False)


@dataclass(frozen=True)
class RulesPass:
    """Where the face rules run within a generation's steps."""


@dataclass(frozen=True)
class Scheme:
    name: str
    args: tuple[tuple[str, Expr], ...]
    outputs: tuple[tuple[str, Output], ...]
    times: int
    source: str = field(default="", compare=False)  # file:line, for provenance


@dataclass(frozen=True)
class Label:
    name: str
    color: tuple[int, int, int] | None
    arity: int
    shades: Shades | None = None  # a palette or ramp by the first argument (`label S(k) [..]`)


@dataclass(frozen=True)
class Param:
    name: str
    value: float
    low: float | None
    high: float | None


@dataclass(frozen=True)
class SeedShape:
    name: str
    args: tuple[float, ...]


@dataclass(frozen=True)
class SeedMesh:
    path: str


@dataclass(frozen=True)
class Program:
    seed: SeedShape | SeedMesh
    generations: int
    random_seed: int
    labels: tuple[Label, ...]
    params: tuple[Param, ...]
    paints: tuple[Paint, ...]
    rules: tuple[Rule, ...]
    each: tuple[RulesPass | Scheme, ...]
    at: tuple[tuple[int, tuple[RulesPass | Scheme, ...]], ...]
    final: tuple[Scheme, ...]
    path_paints: tuple[PathPaint, ...] = ()

    def paints_at(self, at: int | str) -> tuple[PathPaint, ...]:
        """The path paint lines applied after generation `at` (or `FINAL`), in file order."""
        return tuple(p for p in self.path_paints if p.at == at)

    def steps_of(self, generation: int) -> tuple[RulesPass | Scheme, ...]:
        """What runs in generation `generation` (1-based): the `each` steps, then that
        generation's `at` steps, with one face-rule pass: where `rules` places it (in the
        `at` steps for that generation, else in `each`), else first."""
        extra = next((items for g, items in self.at if g == generation), ())
        if any(isinstance(s, RulesPass) for s in extra):
            return (*(s for s in self.each if not isinstance(s, RulesPass)), *extra)
        if any(isinstance(s, RulesPass) for s in self.each):
            return (*self.each, *extra)
        return (RulesPass(), *self.each, *extra)

    def rules_for(self, label: int) -> tuple[Rule, ...]:
        return tuple(rule for rule in self.rules if rule.label == label)

    def to_dict(self) -> dict[str, Any]:
        return _to_data(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)


def _to_data(value: Any) -> Any:
    if is_dataclass(value):
        data = {f.name: _to_data(getattr(value, f.name)) for f in fields(value)}
        return {"node": type(value).__name__, **data}
    if isinstance(value, tuple | list):
        return [_to_data(v) for v in value]
    return value
