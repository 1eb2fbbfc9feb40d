"""What an expression means, defined once: every query, function and operator of the language.

The checker types and folds expressions with this table (`facelsys.compiler.check`), the
lowering folds constant parts with it, the runtime evaluates expressions over all faces of a
label at once with the array forms (`facelsys.runtime.evaluate`), and the prediction evaluates
what it knows of a group of faces with `value`. Adding a query, a function or an operator is
one entry here (and its test); the grammar names the operators it can parse.

Values are numbers; truth values are 1.0 / 0.0. Every part of an expression must be a finite
real number for every face it is evaluated on (`and` and `or` evaluate both sides): 1 / 0,
0 ^ -1, sqrt(-2), (-8) ^ 0.5 and results beyond ±1.8e308 (1e308 * 10, 10 ^ 400) have none,
and are an `ExpressionError` that names the operation and its operands, never nan or inf passed
on. Underflow is not an error (1e-200 ^ 2 is 0).

Array forms take numpy as their first argument `np`, so that the compiler reads this table
without importing numpy; a query's array form reads a face context (`mesh`, `faces`,
`generation`, `role_index`, `role_count`: see `facelsys.runtime.evaluate.FaceContext`).
"""

from __future__ import annotations

import enum
import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import reduce
from typing import Any

from facelsys.base.errors import FacelsysError
from facelsys.lang import ir

NUMBER, TRUTH, VECTOR = "number", "truth value", "vector"
TOO_LARGE = "is too large (beyond ±1.8e308, the largest number)"

# (what is wrong, hint) for operands without a finite real result, or None when it is only
# too large.
Failure = tuple[str, str | None] | None


class Context(enum.Enum):
    """What an expression can see where it stands; `absent` is the hint for a name used where
    its context is not (`{name}`: the name)."""

    FACE = "'{name}' is per face; a constant is needed here"  # geometry, rand(), rule params
    GENERATION = "gen is not defined here"
    ROLE = "i and n are the role index and count, inside a role's output"
    PAINT = "face (the seed face index) is for paint lines"
    NEIGHBOURS = "neighbour context is not available here"

    @property
    def absent(self) -> str:
        return self.value

    __hash__ = object.__hash__  # members are singletons: scopes test them per name, fast


# -- queries ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Query:
    """A name an expression reads per face. `array(np, at)` gives its (S,) values for the
    faces of a face context `at` ((S, 3) for a vector, whose fields an expression reads as
    `normal.x`); `known`: the prediction knows its value for a group of faces (by this name,
    see `value`); `positive`: above 0 for every face (the diagnosis reads signs)."""

    name: str
    doc: str
    context: Context
    array: Callable[[Any, Any], Any]
    type: str = NUMBER
    known: bool = False
    positive: bool = False
    fields: tuple[str, ...] = ()  # a vector's components, in the array's column order


def _vector(name: str, doc: str, attribute: str) -> Query:
    return Query(
        name,
        doc,
        Context.FACE,
        lambda np, at: getattr(at.mesh, attribute)[at.faces],
        VECTOR,
        fields=("x", "y", "z"),
    )


QUERIES: dict[str, Query] = {
    q.name: q
    for q in (
        Query(
            "size",
            "the face's mean edge length",
            Context.FACE,
            lambda np, at: at.mesh.face_sizes[at.faces],
            positive=True,
        ),
        Query(
            "area",
            "the face's area",
            Context.FACE,
            lambda np, at: at.mesh.face_areas[at.faces],
            positive=True,
        ),
        Query(
            "degree",
            "how many corners the face has",
            Context.FACE,
            lambda np, at: at.mesh.face_degree[at.faces].astype(np.float64),
            known=True,
            positive=True,
        ),
        _vector("normal", "the face's unit normal", "face_normals"),
        _vector("center", "the face's centroid", "face_centroids"),
        Query(
            "gen",
            "the generation being run, from 1",
            Context.GENERATION,
            lambda np, at: float(at.generation),
            known=True,
            positive=True,
        ),
        Query(
            "i",
            "the role face's index (side i stands on parent edge i), from 0",
            Context.ROLE,
            lambda np, at: at.role_index.astype(np.float64),
            known=True,
        ),
        Query(
            "n",
            "the parent face's degree",
            Context.ROLE,
            lambda np, at: at.role_count.astype(np.float64),
            known=True,
            positive=True,
        ),
        Query(
            "face",
            "the seed face's index",
            Context.PAINT,
            lambda np, at: at.faces.astype(np.float64),
        ),
    )
}


def number_query(name: str) -> tuple[Query, int | None]:
    """The query an IR `Query` node reads, and the vector field's column (`normal.x`: 0)."""
    base, _, field = name.partition(".")
    query = QUERIES[base]
    return query, (query.fields.index(field) if field else None)


def per_generation(name: str) -> bool:
    """Whether the query an IR `Query` node reads changes from one generation to the next."""
    return number_query(name)[0].context is Context.GENERATION


# -- functions ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Function:
    """`name(args)`: between `fewest` and `most` (None: any number of) numbers. `scalar` on
    one face's values, `array(np, *values)` on all faces'; `failure(values)` says why values
    have no finite real result (see `Failure`; the checker also asks it with None for the
    operands that vary per face, for what fails whatever they are: mod(x, 0)); `total`:
    every finite input has one; `sign`: the result's sign (+1 or -1; None: unknown, or
    maybe 0) from its operands' signs (each +1, -1 or None), which the diagnosis reads."""

    name: str
    doc: str
    fewest: int
    most: int | None
    scalar: Callable[..., float]
    array: Callable[..., Any]
    total: bool = False
    failure: Callable[[Sequence[float | None]], Failure] = lambda values: None
    sign: Callable[[Sequence[float | None]], float | None] = lambda signs: None


def _least_sign(signs: Sequence[float | None]) -> float | None:
    """The sign of min(...): negative when one operand is, positive when all are."""
    if -1.0 in signs:
        return -1.0
    return 1.0 if all(s == 1.0 for s in signs) else None


def _greatest_sign(signs: Sequence[float | None]) -> float | None:
    """The sign of max(...): positive when one operand is, negative when all are."""
    if 1.0 in signs:
        return 1.0
    return -1.0 if all(s == -1.0 for s in signs) else None


def _sqrt_failure(values: Sequence[float | None]) -> Failure:
    if values[0] is not None and values[0] < 0:
        return (
            "has no real value (the square root of a negative number)",
            "take sqrt(abs(x)) or sqrt(max(x, 0))",
        )
    return None


def _mod_failure(values: Sequence[float | None]) -> Failure:
    if values[1] == 0:
        return (
            "divides by zero (a modulus of 0)",
            "the modulus must not be 0, e.g. mod(x, max(m, 1))",
        )
    return None


def _round(x: float) -> float:
    """x to the nearest whole number, halves away from zero (round(2.5) = 3, round(-2.5) =
    -3), exactly: x - trunc(x) is exact in floating point, so 0.49999999999999994 gives 0."""
    whole = float(math.trunc(x))
    return whole + math.copysign(1.0, x) if abs(x - whole) >= 0.5 else whole


def _round_array(np, v):
    whole = np.trunc(v)
    return np.where(np.abs(v - whole) >= 0.5, whole + np.copysign(1.0, v), whole)


FUNCTIONS: dict[str, Function] = {
    f.name: f
    for f in (
        Function(
            "min",
            "the least",
            2,
            None,
            min,
            lambda np, *v: reduce(np.minimum, v),
            total=True,
            sign=_least_sign,
        ),
        Function(
            "max",
            "the greatest",
            2,
            None,
            max,
            lambda np, *v: reduce(np.maximum, v),
            total=True,
            sign=_greatest_sign,
        ),
        Function("abs", "the magnitude", 1, 1, abs, lambda np, v: np.abs(v), total=True),
        Function(
            "sqrt",
            "the square root",
            1,
            1,
            math.sqrt,
            lambda np, v: np.sqrt(v),
            failure=_sqrt_failure,
        ),
        Function("sin", "the sine (radians)", 1, 1, math.sin, lambda np, v: np.sin(v), True),
        Function("cos", "the cosine (radians)", 1, 1, math.cos, lambda np, v: np.cos(v), True),
        # mod(i, m): the paper's modulus regrouping written out (section 3.3); the floored
        # remainder, with the sign of m, as Python's % and numpy's mod compute it alike:
        # mod(-1, 3) = 2, so mod(i + s, m) counts 0 .. m - 1 for any start s.
        Function(
            "mod",
            "the remainder of x / m, from 0 up to m (mod(7, 3) = 1, mod(-1, 3) = 2)",
            2,
            2,
            operator.mod,
            lambda np, x, m: np.mod(x, m),
            failure=_mod_failure,
        ),
        Function(
            "floor",
            "the greatest whole number not above",
            1,
            1,
            lambda x: float(math.floor(x)),
            lambda np, v: np.floor(v),
            total=True,
            sign=lambda signs: -1.0 if signs[0] == -1.0 else None,  # floor(0.5) is 0
        ),
        Function(
            "ceil",
            "the least whole number not below",
            1,
            1,
            lambda x: float(math.ceil(x)),
            lambda np, v: np.ceil(v),
            total=True,
            sign=lambda signs: 1.0 if signs[0] == 1.0 else None,  # ceil(-0.5) is 0
        ),
        Function(
            "round",
            "the nearest whole number (halves away from 0)",
            1,
            1,
            _round,
            _round_array,
            total=True,
        ),
    )
}
# Calls with a form of their own (`ir.Rand`, `ir.Neighbours`), typed by the checker itself.
RAND = "rand"  # rand(): a per-face uniform number in [0, 1)
COUNT = "count"  # count(neighbours, LABEL): how many of the face's neighbours carry LABEL
CALLS = (*FUNCTIONS, RAND, COUNT)

# -- operators ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Operator:
    """A unary or binary operator: its operands must be `operand`s, it gives a `result`.
    `precedence` as the grammar binds it (higher binds tighter); `chains`: a run of this
    level (`a + b - c`) is one `Chain` node, evaluated left to right. `scalar`, `array`,
    `total` and `failure` as for a `Function`."""

    symbol: str
    operand: str
    result: str
    precedence: int
    scalar: Callable[..., float]
    array: Callable[..., Any]
    chains: bool = False
    total: bool = True
    failure: Callable[[Sequence[float]], Failure] = lambda values: None


def _divide_failure(values: Sequence[float]) -> Failure:
    if values[1] == 0:
        return "divides by zero", "keep the divisor away from 0, e.g. x / max(d, 0.001)"
    return None


def _power_failure(values: Sequence[float]) -> Failure:
    base, exponent = values
    if base == 0 and exponent < 0:
        return (
            "divides by zero (0 to a negative power)",
            "a negative power needs a base other than 0",
        )
    if base < 0 and exponent != round(exponent):
        return (
            "has no real value (a negative number to a fractional power)",
            "take abs(x) ^ p, or use a whole exponent",
        )
    return None


def _arithmetic(symbol: str, precedence: int, scalar, array, chains=True, failure=None):
    return Operator(
        symbol,
        NUMBER,
        NUMBER,
        precedence,
        scalar,
        array,
        chains,
        total=False,
        failure=failure or (lambda values: None),
    )


def _comparison(symbol: str, scalar, array) -> Operator:
    return Operator(
        symbol,
        NUMBER,
        TRUTH,
        4,
        lambda a, b: float(scalar(a, b)),
        lambda np, a, b: array(np)(a, b).astype(np.float64),
    )


BINARY: dict[str, Operator] = {
    op.symbol: op
    for op in (
        Operator(
            "or",
            TRUTH,
            TRUTH,
            1,
            lambda a, b: float(bool(a) or bool(b)),
            lambda np, a, b: np.logical_or(a, b).astype(np.float64),
            chains=True,
        ),
        Operator(
            "and",
            TRUTH,
            TRUTH,
            2,
            lambda a, b: float(bool(a) and bool(b)),
            lambda np, a, b: np.logical_and(a, b).astype(np.float64),
            chains=True,
        ),
        _comparison("<", operator.lt, lambda np: np.less),
        _comparison("<=", operator.le, lambda np: np.less_equal),
        _comparison(">", operator.gt, lambda np: np.greater),
        _comparison(">=", operator.ge, lambda np: np.greater_equal),
        _comparison("==", operator.eq, lambda np: np.equal),
        _comparison("!=", operator.ne, lambda np: np.not_equal),
        _arithmetic("+", 5, operator.add, lambda np, a, b: np.add(a, b)),
        _arithmetic("-", 5, operator.sub, lambda np, a, b: np.subtract(a, b)),
        _arithmetic("*", 6, operator.mul, lambda np, a, b: np.multiply(a, b)),
        _arithmetic(
            "/", 6, operator.truediv, lambda np, a, b: np.divide(a, b), failure=_divide_failure
        ),
        # atom ^ unary: binds tighter than a unary minus on its left, never chains
        _arithmetic(
            "^",
            8,
            operator.pow,
            lambda np, a, b: np.power(a, b),
            chains=False,
            failure=_power_failure,
        ),
    )
}
UNARY: dict[str, Operator] = {
    "-": Operator("-", NUMBER, NUMBER, 7, operator.neg, lambda np, v: np.negative(v)),
    "not": Operator(
        "not",
        TRUTH,
        TRUTH,
        3,
        lambda v: float(not v),
        lambda np, v: np.logical_not(v).astype(np.float64),
    ),
}

# -- one value ----------------------------------------------------------------------------


class ExpressionError(FacelsysError, ValueError):
    """A part of an expression that is not a finite real number: `reason` says which
    operation on which operands (`(-2) ^ 0.5 has no real value ...`), `hint` how to avoid
    it. The message says where (rule, role, parameter) and for how many faces, when known."""

    def __init__(self, reason: str, hint: str | None = None, message: str | None = None):
        super().__init__(message or reason)
        self.reason = reason
        self.hint = hint

    def at(self, where: str, when: str = "") -> ExpressionError:
        """This error, located: `where` names what was evaluated ("rule at f.flsys:4: its
        guard"), `when` the generation and faces (" in generation 2 for 3 of 24 faces")."""
        hint = f"; hint: {self.hint}" if self.hint else ""
        message = f"{where} is not a finite real number{when}: {self.reason}{hint}"
        return ExpressionError(self.reason, self.hint, message)


def literal(value: float) -> float:
    """A literal or a value from outside (a label argument read from a file): itself, or
    an `ExpressionError` when it is not finite."""
    if not math.isfinite(value):
        raise ExpressionError(
            "this number is not a number (nan)" if math.isnan(value) else f"this number {TOO_LARGE}"
        )
    return float(value)


def unary(op: str, value: float) -> float:
    """`-value` or `not value` (1.0 / 0.0) of one face."""
    return float(UNARY[op].scalar(value))


def binary(op: str, left: float, right: float) -> float:
    """`left op right` for one face (a truth value is 1.0 / 0.0); an `ExpressionError` when
    the result is not a finite real number."""
    return _checked(BINARY[op], op, (left, right))


def function(name: str, values: Sequence[float]) -> float:
    """`name(values)` of one face's values; an `ExpressionError` when the result is not a
    finite real number (sqrt of a negative)."""
    return _checked(FUNCTIONS[name], name, tuple(values))


def _checked(entry: Operator | Function, name: str, operands: tuple[float, ...]) -> float:
    try:
        result: float | complex = entry.scalar(*operands)
    except (ZeroDivisionError, OverflowError, ValueError):
        result = math.inf
    if isinstance(result, complex) or not math.isfinite(result):
        raise not_finite(name, operands)
    return float(result)


def not_finite(name: str, operands: Sequence[float]) -> ExpressionError:
    """Why the operator or function `name` on `operands` has no finite real value, and how
    to avoid it (the words the checker, the run and the prediction all use)."""
    if name in FUNCTIONS:
        entry: Operator | Function = FUNCTIONS[name]
        text = f"{name}({', '.join(f'{v:g}' for v in operands)})"
    else:
        entry = BINARY[name] if len(operands) == 2 else UNARY[name]
        text = f" {name} ".join(_show(v) for v in operands)
    if any(not math.isfinite(v) for v in operands):
        return ExpressionError(f"{text}: an operand is not a finite number")
    what, hint = entry.failure(operands) or (TOO_LARGE, None)
    return ExpressionError(f"{text} {what}", hint)


def _show(value: float) -> str:
    text = f"{value:g}"
    return f"({text})" if value < 0 else text


def _combined(op: str, left: float | None, right: float | None) -> float | None:
    """`left op right` where either may be unknown (None): unknown, except that a known false
    side decides `and` and a known true side decides `or` (`gen == 5 and center.z > 0`
    is false in generation 4 whatever the face's centre)."""
    if left is not None and right is not None:
        return binary(op, left, right)
    side = right if left is None else left
    if side is not None and ((op == "and" and side == 0.0) or (op == "or" and side != 0.0)):
        return binary(op, side, side)
    return None


def value(e: ir.Expr, known: Mapping[str, float], args: Sequence[float]) -> float | None:
    """The value of `e` for faces alike in what is `known` of them (queries marked `known`,
    by name) and in their label arguments `args`; None when it needs more (another query,
    rand(), neighbours); an `ExpressionError` at a part that is not a finite real number
    (every part is evaluated, as the run does)."""
    if isinstance(e, ir.Const):
        return literal(e.value)
    if isinstance(e, ir.LabelArg):
        return args[e.index]
    if isinstance(e, ir.Query):
        query, _ = number_query(e.name)
        return known.get(e.name) if query.known else None
    if isinstance(e, ir.Unary):
        inner = value(e.operand, known, args)
        return None if inner is None else unary(e.op, inner)
    if isinstance(e, ir.Binary):
        left, right = value(e.left, known, args), value(e.right, known, args)
        return _combined(e.op, left, right)
    if isinstance(e, ir.Chain):  # left to right, each part evaluated as the run does
        result = value(e.operands[0], known, args)
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            result = _combined(op, result, value(operand, known, args))
        return result
    if isinstance(e, ir.Func):
        values = [value(a, known, args) for a in e.args]
        return None if any(v is None for v in values) else function(e.name, values)  # type: ignore[arg-type]
    return None  # rand(), neighbours
