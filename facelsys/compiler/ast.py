"""The typed syntax tree of a rule file: every node carries the source span it came from.

Built from Lark's parse tree by `parse.py`; read by the checker and the lowering pass. Nodes are
frozen dataclasses: a pass never edits the tree it is given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from facelsys.compiler.diagnostics import FlsysWarning, Span
from facelsys.compiler.paths import PathList, PathText

# -- expressions ------------------------------------------------------------------------


@dataclass(frozen=True)
class Number:
    value: float
    span: Span


@dataclass(frozen=True)
class Bool:
    value: bool
    span: Span


@dataclass(frozen=True)
class Name:
    """A param, a rule's label parameter, or a per-face query (`size`, `area`, `i`, ...)."""

    id: str
    span: Span


@dataclass(frozen=True)
class Member:
    """`normal.x`, `center.z`."""

    base: str
    field: str
    span: Span


@dataclass(frozen=True)
class Call:
    """`min(a, b)`, `rand()`, `count(neighbours, Spike)`."""

    function: str
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class Unary:
    op: str  # "-" or "not"
    operand: Expr
    span: Span


@dataclass(frozen=True)
class Binary:
    op: str  # + - * / ^ < <= > >= == != and or
    left: Expr
    right: Expr
    span: Span


@dataclass(frozen=True)
class Chain:
    """`a + b - c`, `x or y or z`: three or more operands of one precedence level (or, and,
    + -, * /), left-associative: ((a op b) op c) .... One node however long the chain, so a
    painted block's 1,000-term `or` is one level deep, not 1,000 (two operands: `Binary`)."""

    ops: tuple[str, ...]  # len(operands) - 1 operators
    operands: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class AnyNeighbour:
    """`any neighbour is Spike`."""

    label: str
    span: Span


Expr = Number | Bool | Name | Member | Call | Unary | Binary | Chain | AnyNeighbour

# -- labels and outputs -----------------------------------------------------------------


@dataclass(frozen=True)
class LabelRef:
    """`Spike` or `Spike(k + 1)`."""

    name: str
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class LabelList:
    """`[A, B] start random`: modulus labelling of a role."""

    labels: tuple[LabelRef, ...]
    start: float | str | None  # a number, "random", or None (0)
    span: Span


@dataclass(frozen=True)
class NamedArg:
    name: str
    value: Expr
    span: Span


@dataclass(frozen=True)
class Output:
    role: str
    target: LabelRef | LabelList | Action
    span: Span


@dataclass(frozen=True)
class Action:
    """An operator application `extrude(height: 1) { top: A }`; also a nested output."""

    operator: str
    args: tuple[NamedArg, ...]
    outputs: tuple[Output, ...]
    span: Span
    name_span: Span


# -- statements -------------------------------------------------------------------------


@dataclass(frozen=True)
class Import:
    path: str
    span: Span


@dataclass(frozen=True)
class SeedShape:
    name: str
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class SeedMesh:
    path: str
    span: Span


@dataclass(frozen=True)
class Generations:
    count: float
    span: Span


@dataclass(frozen=True)
class RandomSeed:
    value: float
    span: Span


@dataclass(frozen=True)
class Shades:
    """A label's palette (`[#a, #b]`) or ramp (`#a .. #b in low .. high`, `ramp`): the
    colours as written, each with its place, and the ramp's range (None: not given)."""

    colors: tuple[str, ...]
    color_spans: tuple[Span, ...]
    ramp: bool
    low: Expr | None
    high: Expr | None
    span: Span


@dataclass(frozen=True)
class LabelDecl:
    name: str
    params: tuple[str, ...]
    color: str | None
    span: Span
    shades: Shades | None = None


@dataclass(frozen=True)
class Paint:
    label: LabelRef
    where: Expr | None
    span: Span


@dataclass(frozen=True)
class PathPaint:
    """`paint Roof at 2 on 3/top/sides.1, 5/top`: faces named by their paths take the label
    after generation `at`'s steps (0: the painted seed; "final": after the `finally` steps).
    `paths` is the list's text until the parser reads it (`parse.parse` does, after Lark)."""

    label: LabelRef
    at: float | str
    at_span: Span
    paths: PathText | PathList
    span: Span


@dataclass(frozen=True)
class ParamDecl:
    name: str
    value: Expr
    low: Expr | None
    high: Expr | None
    span: Span


@dataclass(frozen=True)
class Alternative:
    weight: float | None  # percent, None when the rule has a single alternative
    action: Action
    span: Span


@dataclass(frozen=True)
class Rule:
    label: str
    params: tuple[str, ...]
    guard: Expr | None
    alternatives: tuple[Alternative, ...]
    span: Span
    label_span: Span


@dataclass(frozen=True)
class RulesMarker:
    """`rules` inside `each { ... }`: where the face-rule pass runs."""

    span: Span


@dataclass(frozen=True)
class SchemeCall:
    name: str
    args: tuple[NamedArg, ...]
    outputs: tuple[Output, ...]
    times: float
    span: Span
    name_span: Span


@dataclass(frozen=True)
class Step:
    """`each { ... }`, `at N { ... }` or `finally { ... }`."""

    when: str  # "each", "at", "finally"
    generation: float | None
    items: tuple[RulesMarker | SchemeCall, ...]
    span: Span


Statement = (
    Import
    | SeedShape
    | SeedMesh
    | Generations
    | RandomSeed
    | LabelDecl
    | Paint
    | PathPaint
    | ParamDecl
    | Rule
    | Step
)


@dataclass(frozen=True)
class Module:
    """One parsed file, and the warnings only its text shows (comments are gone from the
    tree)."""

    file: str
    statements: tuple[Statement, ...] = field(default_factory=tuple)
    warnings: tuple[FlsysWarning, ...] = ()
