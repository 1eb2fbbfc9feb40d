"""Hypothesis strategies for *valid* `.flsys` programs, as source text.

`valid_programs()` draws a whole program that the compiler must accept: a seed with valid
arguments, generations and random lines, 1-6 labels (some parametric, some coloured), params
with ranges, paint lines with `where` conditions, rules with guards and stochastic
alternatives whose operators, arguments and output roles come from the registry, and
`each` / `at N` / `finally` steps with schemes. Every expression is typed for the place it
stands in (per-face queries only where they are allowed, `i` / `n` only inside role outputs,
neighbour context only in rules), and every argument the compiler range-checks (a constant)
lies inside the parameter's range.

Imported by the compiler tests as a top-level module (tests/ has no `__init__.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from hypothesis import strategies as st

from facelsys.core.seeds import SEEDS
from facelsys.lang.semantics import CALLS, NUMBER, QUERIES, VECTOR, Context
from facelsys.ops import OPERATORS
from facelsys.ops.registry import ParamSpec
from facelsys.schemes.specs import SCHEMES

# Words the grammar gives a meaning, and every name of the semantics table; generated names
# avoid them all.
RESERVED = frozenset(
    [
        "import", "seed", "mesh", "generations", "random", "label", "paint", "where", "param",
        "in", "rule", "when", "each", "at", "finally", "times", "rules", "start", "true",
        "false", "and", "or", "not", "any", "neighbour", "is", "neighbours",
        *QUERIES, *CALLS,
    ]
)  # fmt: skip
# The per-face queries a rule's expressions may read, and the vectors read by their fields.
FACE_NUMBERS = [n for n, q in QUERIES.items() if q.context is Context.FACE and q.type == NUMBER]
FACE_VECTORS = [n for n, q in QUERIES.items() if q.context is Context.FACE and q.type == VECTOR]
LABEL_NAMES = ("Body", "Spike", "RimA", "RimB", "Cap", "Tip", "Ring", "Hole", "Frame", "Stem")
FORMAL_NAMES = ("k", "j", "depth", "t")
PARAM_NAMES = ("h", "s", "w", "ratio_", "amount", "tw", "lift", "p2")
FUNCTIONS_1 = ("abs", "sin", "cos")
SEED_ARGS = {
    # valid positional arguments, in order: each a strategy of source text
    "n": st.integers(3, 12).map(str),
    "height": st.sampled_from(["0.5", "1", "1.25", "2.0", "3e-1"]),
    "ring": st.integers(3, 32).map(str),
    "sides": st.integers(3, 16).map(str),
    "thickness": st.sampled_from(["0.1", "0.25", "0.4", "0.75", "9e-1"]),
}


@dataclass(frozen=True)
class Label:
    name: str
    arity: int


@dataclass(frozen=True)
class Scope:
    """What an expression may use where it stands (mirrors the checker's scopes)."""

    params: tuple[tuple[str, float], ...] = ()
    labels: tuple[Label, ...] = ()
    formals: tuple[str, ...] = ()
    per_face: bool = False
    roles: bool = False
    paint: bool = False
    neighbours: bool = False
    generation: bool = False


def number_text(draw, low: float = 0.0, high: float = 4.0) -> str:
    """A number literal in [low, high] (low >= 0), written in one of the grammar's forms."""
    value = draw(st.integers(math.ceil(low * 100), math.floor(high * 100))) / 100
    form = draw(st.sampled_from(["plain", "repr", "exp", "int"]))
    if form == "int" and value == int(value):
        return str(int(value))
    if form == "exp":
        return f"{value:.2e}"
    if form == "repr":
        return repr(value)
    return f"{value:g}" if "e" not in f"{value:g}" else repr(value)


def numeric(draw, scope: Scope, depth: int = 2) -> str:
    """A number-valued expression over what `scope` allows (never divides by zero, never
    raises a negative constant to a fractional power)."""
    atoms = ["literal"]
    if scope.params:
        atoms.append("param")
    if scope.per_face:
        atoms += ["query", "member", "rand"]
    if scope.formals:
        atoms.append("formal")
    if scope.roles:
        atoms.append("role")
    if scope.paint:
        atoms.append("face")
    if scope.generation:
        atoms.append("gen")
    if scope.neighbours and scope.labels:
        atoms.append("count")
    kinds = atoms + (["binary", "neg", "func", "minmax", "paren"] if depth > 0 else [])
    kind = draw(st.sampled_from(kinds))
    if kind == "literal":
        return number_text(draw)
    if kind == "param":
        return draw(st.sampled_from(scope.params))[0]
    if kind == "query":
        return draw(st.sampled_from(FACE_NUMBERS))
    if kind == "member":
        vector = QUERIES[draw(st.sampled_from(FACE_VECTORS))]
        return f"{vector.name}.{draw(st.sampled_from(vector.fields))}"
    if kind == "rand":
        return "rand()"
    if kind == "formal":
        return draw(st.sampled_from(scope.formals))
    if kind == "role":
        return draw(st.sampled_from(["i", "n"]))
    if kind == "face":
        return "face"
    if kind == "gen":
        return "gen"
    if kind == "count":
        return f"count(neighbours, {draw(st.sampled_from(scope.labels)).name})"
    if kind == "neg":
        return f"-{numeric(draw, scope, depth - 1)}"
    if kind == "paren":
        return f"({numeric(draw, scope, depth - 1)})"
    if kind == "func":
        name = draw(st.sampled_from([*FUNCTIONS_1, "sqrt"]))
        inner = numeric(draw, scope, depth - 1)
        return f"sqrt(abs({inner}))" if name == "sqrt" else f"{name}({inner})"
    if kind == "minmax":
        count = draw(st.integers(2, 3))
        args = ", ".join(numeric(draw, scope, depth - 1) for _ in range(count))
        return f"{draw(st.sampled_from(['min', 'max']))}({args})"
    # binary
    op = draw(st.sampled_from(["+", "-", "*", "/", "^"]))
    left = numeric(draw, scope, depth - 1)
    if op == "/":
        return f"({left}) / {number_text(draw, 0.5, 4.0)}"
    if op == "^":
        base = draw(st.sampled_from(["size", "area", number_text(draw, 0.1, 2.0)]))
        if not scope.per_face:
            base = number_text(draw, 0.1, 2.0)
        return f"{base} ^ {draw(st.sampled_from(['2', '0.5', '3', '-1']))}"
    return f"({left} {op} {numeric(draw, scope, depth - 1)})"


def boolean(draw, scope: Scope, depth: int = 2) -> str:
    """A truth-valued expression over what `scope` allows."""
    kinds = ["compare", "compare", "literal"]
    if scope.neighbours and scope.labels:
        kinds.append("any")
    if depth > 0:
        kinds += ["not", "and", "or"]
    kind = draw(st.sampled_from(kinds))
    if kind == "literal":
        return draw(st.sampled_from(["true", "false"]))
    if kind == "any":
        return f"any neighbour is {draw(st.sampled_from(scope.labels)).name}"
    if kind == "compare":
        op = draw(st.sampled_from(["<", "<=", ">", ">=", "==", "!="]))
        return f"{numeric(draw, scope, 1)} {op} {numeric(draw, scope, 1)}"
    if kind == "not":
        return f"not ({boolean(draw, scope, depth - 1)})"
    op = "and" if kind == "and" else "or"
    return f"({boolean(draw, scope, depth - 1)}) {op} ({boolean(draw, scope, depth - 1)})"


def in_range(spec: ParamSpec, value: float) -> bool:
    below = value <= spec.low if spec.low_open else value < spec.low
    above = value >= spec.high if spec.high_open else value > spec.high
    return not (below or above) and (not spec.integer or value == int(value))


def argument(draw, spec: ParamSpec, scope: Scope) -> str:
    """A value for an operator or scheme parameter that the checker accepts."""
    if not spec.per_face:  # one value per rule (it shapes the topology): constants only
        scope = Scope(params=scope.params, labels=scope.labels)
    if spec.kind == "bool":
        if draw(st.booleans()):
            return boolean(draw, scope)
        return draw(st.sampled_from(["true", "false"]))
    if spec.integer:
        low = -3 if math.isinf(spec.low) else math.ceil(spec.low)
        low += 1 if spec.low_open and low == spec.low else 0
        high = low + 5 if math.isinf(spec.high) else math.floor(spec.high)
        high -= 1 if spec.high_open and high == spec.high else 0
        value = draw(st.integers(low, min(high, low + 5)))
        text = str(value) if value >= 0 else f"-{-value}"
        return draw(st.sampled_from([text, f"{text} - 1 + 1", f"({text})"]))
    unbounded = math.isinf(spec.low) and math.isinf(spec.high)
    if unbounded and draw(st.booleans()):
        return numeric(draw, scope)
    positive = spec.low == 0.0 and math.isinf(spec.high)
    if positive and scope.per_face and draw(st.booleans()):
        # length-like: a positive multiple of the face size
        return f"{number_text(draw, 0.1, 2.0)} * {draw(st.sampled_from(['size', 'sqrt(area)']))}"
    bounded = not (math.isinf(spec.low) or math.isinf(spec.high))
    if bounded and draw(st.booleans()):
        margin = (spec.high - spec.low) / 10  # clamped strictly inside the range
        low, high = spec.low + margin, spec.high - margin
        return f"min({high!r}, max({low!r}, {numeric(draw, scope, 1)}))"
    usable = [name for name, value in scope.params if in_range(spec, value)]
    if usable and draw(st.booleans()):
        return draw(st.sampled_from(usable))
    low = -2.0 if math.isinf(spec.low) else spec.low
    high = 2.0 if math.isinf(spec.high) else spec.high
    value = draw(st.integers(math.ceil(low * 100), math.floor(high * 100))) / 100
    if not in_range(spec, value):
        value = (low + high) / 2 if not math.isinf(spec.high) else low + 0.5
    return repr(value) if value >= 0 else f"-{-value!r}"


def _colour(draw) -> str:
    """`#rrggbb`, hex digits of either case."""
    return "#" + "".join(draw(st.lists(st.sampled_from("0123456789abcdefABCDEF"),
                                       min_size=6, max_size=6)))  # fmt: skip


def label_ref(draw, scope: Scope) -> str:
    label = draw(st.sampled_from(scope.labels))
    if not label.arity:
        return label.name
    args = ", ".join(numeric(draw, scope, 1) for _ in range(label.arity))
    return f"{label.name}({args})"


def target(draw, scope: Scope, depth: int) -> str:
    kinds = ["label", "label", "list"] + (["nested"] if depth > 0 else [])
    kind = draw(st.sampled_from(kinds))
    if kind == "label":
        return label_ref(draw, scope)
    if kind == "list":
        items = ", ".join(label_ref(draw, scope) for _ in range(draw(st.integers(1, 3))))
        start = draw(st.sampled_from(["", " start random", f" start {draw(st.integers(0, 3))}"]))
        return f"[{items}]{start}"
    return application(draw, scope, depth - 1, nested=True)


def outputs(draw, roles: list[str], scope: Scope, depth: int) -> str:
    if not roles:
        return " {}" if draw(st.booleans()) else ""
    chosen = draw(st.lists(st.sampled_from(roles), unique=True, max_size=len(roles)))
    if not chosen and draw(st.booleans()):
        return ""
    role_scope = replace(scope, roles=True, per_face=True)
    items = [f"{role}: {target(draw, role_scope, depth)}" for role in chosen]
    separator = draw(st.sampled_from([", ", ",\n    ", " ,"]))
    return " { " + separator.join(items) + " }"


def named_args(draw, params: tuple[ParamSpec, ...], scope: Scope, nested: bool) -> str:
    chosen = draw(st.lists(st.sampled_from(params), unique_by=lambda p: p.name)) if params else []
    if not chosen and not nested and draw(st.booleans()):
        return ""
    return "(" + ", ".join(f"{p.name}: {argument(draw, p, scope)}" for p in chosen) + ")"


def application(draw, scope: Scope, depth: int, nested: bool = False) -> str:
    spec = OPERATORS[draw(st.sampled_from(sorted(OPERATORS)))]
    args = named_args(draw, spec.params, scope, nested)
    return spec.name + args + outputs(draw, [r.name for r in spec.roles], scope, depth)


def scheme_call(draw, scope: Scope) -> str:
    spec = SCHEMES[draw(st.sampled_from(sorted(SCHEMES)))]
    # a scheme's arguments are constants (one value for the whole mesh)
    constants = Scope(params=scope.params, labels=scope.labels)
    text = spec.name + named_args(draw, spec.params, constants, nested=False)
    # its roles take labels (no nested operators), without rule formals or neighbours
    text += outputs(draw, [r.name for r in spec.roles], replace(scope, neighbours=False), 0)
    if draw(st.booleans()):
        text += f" times {draw(st.integers(1, 3))}"
    return text


def weights(draw) -> list[str]:
    count = draw(st.integers(2, 3))
    cuts = sorted(draw(st.lists(st.integers(0, 100), min_size=count - 1, max_size=count - 1)))
    parts = [b - a for a, b in zip([0, *cuts], [*cuts, 100], strict=True)]
    return [draw(st.sampled_from([str(p), f"{p}.0"])) for p in parts]


def seed_line(draw) -> str:
    name = draw(st.sampled_from(sorted(SEEDS)))
    if draw(st.integers(0, 9)) == 0:
        return 'seed mesh "shells/seed.obj"'
    params = SEEDS[name].params
    count = draw(st.integers(0, len(params)))
    if not count:
        return f"seed {name}" + draw(st.sampled_from(["", "()"]))
    args = ", ".join(draw(SEED_ARGS[p]) for p in params[:count])
    return f"seed {name}({args})"


@st.composite
def valid_programs(
    draw, max_labels: int = 6, max_rules: int = 6, canonical_steps: bool = True
) -> str:
    """The source text of a program `compile_source` must accept.

    Labels are declared before or after the lines that use them, paint and rule lines are
    interleaved in any order. With `canonical_steps` the `each` / `at N` / `finally` blocks
    come in the order `to_source` prints them (all `each`, then `at` by generation, then
    `finally`): `rand()` draws are numbered in source order, so another order changes the
    IR through a print (fixed; see test_compiler_regressions.py).
    """
    head: list[str] = []

    def lines(statement: str) -> list[str]:
        extra = draw(st.sampled_from(["", "", "", "blank", "comment"]))
        if extra == "blank":
            return [statement, ""]
        if extra == "comment":
            return [statement, "# " + draw(st.sampled_from(["note", "more below", "x = 1"]))]
        return [statement]

    head += lines(seed_line(draw))
    if draw(st.booleans()):
        head += lines(f"generations {draw(st.integers(0, 6))}")
    if draw(st.booleans()):
        head += lines(f"random {draw(st.integers(0, 2**31))}")

    names = draw(st.lists(st.sampled_from(LABEL_NAMES), min_size=1, max_size=max_labels,
                          unique=True))  # fmt: skip
    labels = tuple(Label(name, draw(st.sampled_from([0, 0, 0, 1, 2]))) for name in names)
    declarations: list[str] = []
    for label in labels:
        formals = f"({', '.join(FORMAL_NAMES[: label.arity])})" if label.arity else ""
        colour = ""
        if draw(st.booleans()):
            colour = " " + _colour(draw)
        if label.arity and draw(st.booleans()):  # a palette or a ramp, by the first argument
            colours = [_colour(draw) for _ in range(draw(st.integers(1, 4)))]
            if len(colours) > 1 and draw(st.booleans()):
                bounds = draw(st.sampled_from(["", " in 0 .. 5", " in -1 .. 1.5"]))
                colour = " " + " .. ".join(colours) + bounds
            else:
                colour = f" [{', '.join(colours)}]"
        trailing = draw(st.sampled_from(["", "", " # a label"]))
        declarations += lines(f"label {label.name}{formals}{colour}{trailing}")

    params: list[tuple[str, float]] = []
    for name in draw(st.lists(st.sampled_from(PARAM_NAMES), max_size=3, unique=True)):
        value = draw(st.integers(1, 300)) / 100
        text = repr(value)
        if params and draw(st.booleans()):
            other, other_value = draw(st.sampled_from(params))
            value = other_value * 2
            text = f"{other} * 2"
        bounds = ""
        if draw(st.booleans()):
            bounds = f" in {math.floor(value)!r} .. {math.ceil(value) + 1!r}"
        head += lines(f"param {name} = {text}{bounds}")
        params.append((name, value))
    constants = Scope(params=tuple(params), labels=labels)

    body: list[list[str]] = []
    paint_scope = replace(constants, per_face=True, paint=True)
    for _ in range(draw(st.integers(0, 3))):
        where = f" where {boolean(draw, paint_scope)}" if draw(st.booleans()) else ""
        body.append(lines(f"paint {label_ref(draw, paint_scope)}{where}"))

    for _ in range(draw(st.integers(0, max_rules))):
        label = draw(st.sampled_from(labels))
        formals = FORMAL_NAMES[: label.arity]
        rule_head = f"{label.name}({', '.join(formals)})" if formals else label.name
        scope = replace(constants, formals=formals, per_face=True, neighbours=True, generation=True)
        guard = f" when {boolean(draw, scope)}" if draw(st.booleans()) else ""
        if draw(st.integers(0, 3)) == 0:
            action = " | ".join(f"{w}%: {application(draw, scope, 1)}" for w in weights(draw))
        else:
            action = draw(st.sampled_from(["", "100%: "])) + application(draw, scope, 1)
        body.append(lines(f"rule {rule_head}{guard} -> {action}"))
    body = draw(st.permutations(body))

    step_scope = replace(constants, per_face=True, generation=True)
    steps: list[tuple[int, list[str]]] = []
    placed: set[int | None] = set()  # one `rules` for `each` and one per `at` generation
    for _ in range(draw(st.integers(0, 3))):
        when = draw(st.sampled_from(["each", "at", "finally"]))
        generation = draw(st.integers(1, 6))
        key = generation if when == "at" else None
        items = []
        for _ in range(draw(st.integers(0, 3))):
            if when != "finally" and key not in placed and draw(st.integers(0, 3)) == 0:
                items.append("rules")
                placed.add(key)
            else:
                items.append(scheme_call(draw, step_scope))
        step_head = f"at {generation}" if when == "at" else when
        order = {"each": 0, "at": generation, "finally": 100}[when]
        steps.append((order, lines(f"{step_head} {{ {' '.join(items)} }}")))
    if canonical_steps:
        steps.sort(key=lambda step: step[0])

    out = head[:]
    labels_last = draw(st.integers(0, 3)) == 0
    if not labels_last:
        out += declarations
    for chunk in body:
        out += chunk
    for _, chunk in steps:
        out += chunk
    if labels_last:
        out += declarations
    return "\n".join(out) + "\n"


# -- IR helpers for properties ------------------------------------------------------------
