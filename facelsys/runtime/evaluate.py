"""Vectorized evaluation of IR expressions over a set of faces at once, and what expressions
mean on one number (the checker's constant folding and the prediction use the same).

An expression is evaluated for all faces of a rule's label together: queries read the mesh's
cached per-face geometry, label parameters come from a per-face array, `rand()` hashes the
face's lineage with the program seed, generation and draw number. Truth values are 0.0 / 1.0.

Every part of an expression must be a finite real number for every face it is evaluated on
(`and` and `or` evaluate both sides): 1 / 0, 0 ^ -1, sqrt(-2), (-8) ^ 0.5 and results beyond
±1.8e308 (1e308 * 10, 10 ^ 400) have none, and are an `ExpressionError` that names the
operation and its operands, never nan or inf passed on. Underflow is not an error (1e-200 ^ 2
is 0). The checker reports such a part when it is constant; otherwise the run stops where it
happens, naming what was evaluated and for how many faces.

Evaluation recurses once per level of an expression, which the parser keeps to at most
`facelsys.base.limits.MAX_EXPRESSION_DEPTH`; a chain (`ir.Chain`, `a + b + c ...`) is a loop, so
a painted block's 1,000-term `or` is one level.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from facelsys.base.errors import FacelsysError
from facelsys.base.hashing import uniform
from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir

# -- one number ----------------------------------------------------------------------------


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


_ARITHMETIC: dict[str, Callable[[float, float], float]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": operator.truediv,
    "^": operator.pow,
}
_TRUTH: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
    "and": lambda a, b: bool(a) and bool(b),
    "or": lambda a, b: bool(a) or bool(b),
}
_SCALAR_FUNCTIONS: dict[str, Callable[..., float]] = {
    "min": min,
    "max": max,
    "abs": abs,
    "sqrt": math.sqrt,
    "sin": math.sin,
    "cos": math.cos,
}


def literal(value: float) -> float:
    """A literal or a value from outside (a label argument read from a file): itself, or
    an `ExpressionError` when it is not finite."""
    if not math.isfinite(value):
        raise ExpressionError(
            "this number is not a number (nan)"
            if math.isnan(value)
            else "this number is too large (beyond ±1.8e308, the largest number)"
        )
    return float(value)


def unary(op: str, value: float) -> float:
    """`-value` or `not value` (1.0 / 0.0)."""
    return -value if op == "-" else float(not value)


def binary(op: str, left: float, right: float) -> float:
    """`left op right` for one face: arithmetic, or a comparison / `and` / `or` (1.0 / 0.0);
    an `ExpressionError` when the result is not a finite real number."""
    if op in _TRUTH:
        return float(_TRUTH[op](left, right))
    try:
        value: float | complex = _ARITHMETIC[op](left, right)
    except (ZeroDivisionError, OverflowError, ValueError):
        value = math.inf
    if isinstance(value, complex) or not math.isfinite(value):
        raise not_finite(op, (left, right))
    return float(value)


def function(name: str, values: Sequence[float]) -> float:
    """min, max (of two or more), abs, sqrt, sin, cos of one face's values; an
    `ExpressionError` when the result is not a finite real number (sqrt of a negative)."""
    try:
        value = _SCALAR_FUNCTIONS[name](*values)
    except (ValueError, OverflowError):
        value = math.nan
    if not math.isfinite(value):
        raise not_finite(name, tuple(values))
    return float(value)


def not_finite(op: str, operands: Sequence[float]) -> ExpressionError:
    """Why `op` on `operands` has no finite real value, and how to avoid it."""
    if op.isalpha():
        text = f"{op}({', '.join(f'{v:g}' for v in operands)})"
    else:
        text = f" {op} ".join(_show(v) for v in operands)
    if any(not math.isfinite(v) for v in operands):
        return ExpressionError(f"{text}: an operand is not a finite number")
    if op == "/" and operands[1] == 0:
        return ExpressionError(
            f"{text} divides by zero", "keep the divisor away from 0, e.g. x / max(d, 0.001)"
        )
    if op == "^" and operands[0] == 0 and operands[1] < 0:
        return ExpressionError(
            f"{text} divides by zero (0 to a negative power)",
            "a negative power needs a base other than 0",
        )
    if op == "^" and operands[0] < 0 and operands[1] != round(operands[1]):
        return ExpressionError(
            f"{text} has no real value (a negative number to a fractional power)",
            "take abs(x) ^ p, or use a whole exponent",
        )
    if op == "sqrt" and operands[0] < 0:
        return ExpressionError(
            f"{text} has no real value (the square root of a negative number)",
            "take sqrt(abs(x)) or sqrt(max(x, 0))",
        )
    return ExpressionError(f"{text} is too large (beyond ±1.8e308, the largest number)")


def _show(value: float) -> str:
    text = f"{value:g}"
    return f"({text})" if value < 0 else text


# -- all faces at once --------------------------------------------------------------------

_BINARY = {
    "+": np.add,
    "-": np.subtract,
    "*": np.multiply,
    "/": np.divide,
    "^": np.power,
    "<": np.less,
    "<=": np.less_equal,
    ">": np.greater,
    ">=": np.greater_equal,
    "==": np.equal,
    "!=": np.not_equal,
}
_FUNCTIONS = {"abs": np.abs, "sqrt": np.sqrt, "sin": np.sin, "cos": np.cos}
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass
class FaceContext:
    """The faces an expression is evaluated over, and what they know about themselves."""

    mesh: PolyMesh
    faces: np.ndarray  # (S,) face ids
    lineage: np.ndarray  # (S,) uint64 identities for rand()
    generation: int = 0
    seed: int = 0
    label_args: np.ndarray | None = None  # (S, arity)
    role_index: np.ndarray | None = None  # (S,) i
    role_count: np.ndarray | None = None  # (S,) n
    face_labels: np.ndarray | None = None  # (F,) labels of every face, for neighbour context

    def __len__(self) -> int:
        return len(self.faces)

    def subset(self, chosen: np.ndarray) -> FaceContext:
        """The same context for the faces `chosen` (a mask or indices) selects: what only
        those faces use is evaluated for them alone."""

        def pick(values: np.ndarray | None) -> np.ndarray | None:
            return None if values is None else values[chosen]

        return replace(
            self,
            faces=self.faces[chosen],
            lineage=self.lineage[chosen],
            label_args=pick(self.label_args),
            role_index=pick(self.role_index),
            role_count=pick(self.role_count),
        )

    @cached_property
    def neighbour_faces(self) -> tuple[np.ndarray, np.ndarray]:
        """(corners of the selected faces' neighbours, CSR offsets per selected face)."""
        topo = self.mesh.topology
        starts = self.mesh.face_offsets[self.faces]
        degree = topo.face_degree[self.faces]
        offsets = np.zeros(len(self.faces) + 1, dtype=np.int64)
        np.cumsum(degree, out=offsets[1:])
        corners = np.repeat(starts - offsets[:-1], degree) + np.arange(offsets[-1])
        return topo.face_neighbours[corners], offsets


def evaluate(expr: ir.Expr, ctx: FaceContext, what: str | None = None) -> np.ndarray:
    """(S,) float64 values of `expr` for every face of the context; an `ExpressionError`
    naming `what` was evaluated (e.g. "rule at f.flsys:4: its guard"), the generation and
    how many faces, when a part of it is not a finite real number for some of them."""
    try:
        result = _eval(expr, ctx)
        if len(ctx) and not np.all(np.isfinite(result)):  # a bare query on a broken face
            raise _NotFinite(ExpressionError("a per-face value is not a finite number"), result)
    except _NotFinite as failed:
        bad = np.broadcast_to(~np.isfinite(failed.values), (len(ctx),))
        faces = "seed faces" if ctx.generation == 0 else "faces"
        when = f" in generation {ctx.generation}" if ctx.generation else ""
        when += f" for {int(np.count_nonzero(bad)):,} of {len(ctx):,} {faces}"
        raise failed.error.at(what or "an expression", when) from None
    return np.broadcast_to(np.asarray(result, dtype=np.float64), (len(ctx),))


class _NotFinite(Exception):
    """Raised inside `_eval` at the first part that is not finite for some face."""

    def __init__(self, error: ExpressionError, values: np.ndarray | float) -> None:
        super().__init__(error.reason)
        self.error = error
        self.values = values


def _finite(
    out: np.ndarray | float, op: str, operands: Sequence[np.ndarray | float], ctx: FaceContext
) -> np.ndarray | float:
    """`out`, when it is finite for every face; else `_NotFinite`, its reason taken from the
    first face where it is not (the same words the checker and the prediction use)."""
    finite = np.isfinite(out)
    if len(ctx) == 0 or np.all(finite):
        return out
    first = int(np.argmin(np.broadcast_to(finite, (len(ctx),))))
    values = [float(np.broadcast_to(v, (len(ctx),))[first]) for v in operands]
    raise _NotFinite(not_finite(op, values), out)


def _eval(e: ir.Expr, ctx: FaceContext) -> np.ndarray | float:
    if isinstance(e, ir.Const):
        return e.value
    if isinstance(e, ir.Query):
        return _query(e.name, ctx)
    if isinstance(e, ir.LabelArg):
        assert ctx.label_args is not None
        return ctx.label_args[:, e.index]
    if isinstance(e, ir.Unary):
        value = _eval(e.operand, ctx)
        return np.negative(value) if e.op == "-" else np.logical_not(value).astype(np.float64)
    if isinstance(e, ir.Binary):
        left = _eval(e.left, ctx)
        return _binary(e.op, left, _eval(e.right, ctx), ctx)
    if isinstance(e, ir.Chain):  # left to right, one operation at a time, in a loop
        value = _eval(e.operands[0], ctx)
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            value = _binary(op, value, _eval(operand, ctx), ctx)
        return value
    if isinstance(e, ir.Func):
        args = [_eval(a, ctx) for a in e.args]
        if e.name in ("min", "max"):
            reduce = np.minimum if e.name == "min" else np.maximum
            out = args[0]
            for a in args[1:]:
                out = reduce(out, a)
            return out
        with np.errstate(invalid="ignore"):
            return _finite(_FUNCTIONS[e.name](args[0]), e.name, args, ctx)
    if isinstance(e, ir.Rand):
        return uniform(ctx.seed, ctx.lineage, ctx.generation, e.draw)
    if isinstance(e, ir.Neighbours):
        assert ctx.face_labels is not None
        neighbours, offsets = ctx.neighbour_faces
        hits = (ctx.face_labels[np.maximum(neighbours, 0)] == e.label) & (neighbours >= 0)
        count = np.add.reduceat(hits.astype(np.int64), offsets[:-1]) if len(ctx) else hits[:0]
        return (count > 0).astype(np.float64) if e.kind == "any" else count.astype(np.float64)
    raise AssertionError(e)  # pragma: no cover


def _binary(
    op: str, left: np.ndarray | float, right: np.ndarray | float, ctx: FaceContext
) -> np.ndarray | float:
    if op == "and":
        return np.logical_and(left, right).astype(np.float64)
    if op == "or":
        return np.logical_or(left, right).astype(np.float64)
    if op in _TRUTH:
        return _BINARY[op](left, right).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = _BINARY[op](left, right)
    return _finite(out, op, (left, right), ctx)


def _query(name: str, ctx: FaceContext) -> np.ndarray | float:
    mesh, faces = ctx.mesh, ctx.faces
    if name == "size":
        return mesh.face_sizes[faces]
    if name == "area":
        return mesh.face_areas[faces]
    if name == "degree":
        return mesh.face_degree[faces].astype(np.float64)
    if name == "gen":
        return float(ctx.generation)
    if name == "face":
        return faces.astype(np.float64)
    if name == "i":
        assert ctx.role_index is not None
        return ctx.role_index.astype(np.float64)
    if name == "n":
        assert ctx.role_count is not None
        return ctx.role_count.astype(np.float64)
    base, _, axis = name.partition(".")
    source = mesh.face_normals if base == "normal" else mesh.face_centroids
    return source[faces, _AXES[axis]]
