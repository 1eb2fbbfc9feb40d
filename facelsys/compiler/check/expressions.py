"""Expressions: typed (number or truth value) in the scope they stand in, and folded, in one
bottom-up walk: each node's type and constant value (None: it varies per face) come from its
parts', by `facelsys.lang.semantics`, the table the run and the prediction read too. A part
with no finite real value (1 / 0, sqrt(-1), (-8) ^ 0.5, 10 ^ 1000) is a located error where it
is constant, even beside a part that varies per face.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from facelsys.compiler import ast
from facelsys.compiler.check.state import State
from facelsys.compiler.diagnostics import (
    FlsysNameError,
    FlsysTypeError,
    FlsysValueError,
    did_you_mean,
)
from facelsys.lang import semantics
from facelsys.lang.semantics import (
    BINARY,
    CALLS,
    COUNT,
    FUNCTIONS,
    NUMBER,
    QUERIES,
    RAND,
    TRUTH,
    UNARY,
    VECTOR,
    Context,
    ExpressionError,
)

_VECTORS = {q.name: q for q in QUERIES.values() if q.type == VECTOR}
# "normal.x/y/z, center.x/y/z"
_VECTOR_TEXT = ", ".join(f"{q.name}.{'/'.join(q.fields)}" for q in _VECTORS.values())


@dataclass(frozen=True)
class Scope:
    """Which names an expression may use where it stands: the rule's parameters (`formals`,
    which shadow params of the same name) and the contexts it sees."""

    formals: tuple[str, ...] = ()
    contexts: frozenset[Context] = frozenset((Context.FACE, Context.GENERATION, Context.NEIGHBOURS))

    def sees(self, context: Context) -> bool:
        return context in self.contexts


CONSTANT = Scope(contexts=frozenset())
PAINT = Scope(contexts=frozenset((Context.FACE, Context.PAINT)))
# A global step's per-vertex parameter (`ParamSpec.per_vertex`): the per-face queries, read
# as the vertex's own, rand() and gen; no neighbours, roles or rule parameters.
VERTEX = Scope(contexts=frozenset((Context.FACE, Context.GENERATION)))


def role_scope(formals: tuple[str, ...]) -> Scope:
    """Inside a role's output: the rule's scope, and i and n."""
    return Scope(formals, Scope().contexts | {Context.ROLE})


class Typed(NamedTuple):
    """An expression's type and its constant value (None: it varies per face, or names a
    param whose own value has an error)."""

    type: str
    value: float | None


# (comparison, operator as if gen stood left, the constant, how the test reads)
GenTest = tuple[ast.Binary, str, float, str]
_MIRRORED = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}


class Expressions:
    """Types and folds expressions; `gen_tests`, while a list, collects each comparison of
    `gen` with a constant (a rule guard's, for the rules part to judge)."""

    def __init__(self, state: State) -> None:
        self.state = state
        self.gen_tests: list[GenTest] | None = None

    # -- entries -----------------------------------------------------------------------
    def expect(self, e: ast.Expr, wanted: str, scope: Scope, what: str) -> Typed | None:
        """`e` typed and folded; None after an error (a wrong type: "`what` must be a ...")."""
        typed = self.type(e, scope)
        if typed is not None and typed.type != wanted:
            self._mismatch(e, wanted, typed, what)
            return None
        return typed

    def constant(self, e: ast.Expr, what: str) -> float | None:
        """The value of a constant number (a param, a seed argument), or None after an error
        (or when it names a param whose value has one)."""
        typed = self.expect(e, NUMBER, CONSTANT, what)
        return None if typed is None else typed.value

    def any_value(self, e: ast.Expr, scope: Scope) -> None:
        """Check an expression whose wanted type is not known (the value of an unknown
        operator's or parameter's argument): its names, functions and constants."""
        self.type(e, scope)

    def _mismatch(self, e: ast.Expr, wanted: str, typed: Typed, what: str) -> None:
        self.state.error(
            FlsysTypeError,
            f"{what} must be a {wanted}, got a {typed.type}",
            e.span,
            "compare it, e.g. x > 0" if wanted == TRUTH else None,
        )

    def _side(self, e: ast.Expr, wanted: str, scope: Scope, side: str, op: str) -> Typed | None:
        """An operand (`side`: "left side", "right side", "operand") of `op`: `expect`,
        with its words made only for an error."""
        typed = self.type(e, scope)
        if typed is not None and typed.type != wanted:
            self._mismatch(e, wanted, typed, f"the {side} of {op}")
            return None
        return typed

    # -- the walk: one method per kind of node -----------------------------------------
    def type(self, e: ast.Expr, scope: Scope) -> Typed | None:
        return self._KINDS[e.__class__](self, e, scope)

    def _number(self, e: ast.Number, scope: Scope) -> Typed | None:
        return self._computed(e, NUMBER, semantics.literal, e.value)

    def _bool(self, e: ast.Bool, scope: Scope) -> Typed | None:
        return Typed(TRUTH, 1.0 if e.value else 0.0)

    def _neighbour(self, e: ast.AnyNeighbour, scope: Scope) -> Typed | None:
        known = self.state.label(e.label, e.span)
        if not scope.sees(Context.NEIGHBOURS):
            self.state.error(FlsysTypeError, Context.NEIGHBOURS.absent, e.span)
            return None
        return Typed(TRUTH, None) if known else None

    def _unary(self, e: ast.Unary, scope: Scope) -> Typed | None:
        op = UNARY[e.op]
        operand = self._side(e.operand, op.operand, scope, "operand", e.op)
        if operand is None:
            return None
        if operand.value is None:
            return Typed(op.result, None)
        return self._computed(e, op.result, semantics.unary, e.op, operand.value)

    def _binary(self, e: ast.Binary, scope: Scope) -> Typed | None:
        op = BINARY[e.op]
        left = self._side(e.left, op.operand, scope, "left side", e.op)
        right = self._side(e.right, op.operand, scope, "right side", e.op)
        if left is None or right is None:
            return None
        if self.gen_tests is not None and e.op in _MIRRORED:
            self._gen_test(e, left, right, scope)
        return self._step(e, e.op, left.value, right.value)

    def _chain(self, e: ast.Chain, scope: Scope) -> Typed | None:
        wanted = BINARY[e.ops[0]].operand
        parts = [self._side(e.operands[0], wanted, scope, "left side", e.ops[0])]
        parts += [
            self._side(operand, wanted, scope, "right side", op)
            for op, operand in zip(e.ops, e.operands[1:], strict=True)
        ]
        if any(part is None for part in parts):
            return None
        result: Typed | None = parts[0]
        for op, part in zip(e.ops, parts[1:], strict=True):  # left to right, as (a op b) op c
            assert result is not None and part is not None
            result = self._step(e, op, result.value, part.value)
            if result is None:
                return None
        return result

    def _step(self, e: ast.Expr, op: str, left: float | None, right: float | None) -> Typed | None:
        """`left op right` for `e` (a Binary, or a step of a Chain): its type and value."""
        result = BINARY[op].result
        if op == "/" and right == 0 and left is None:  # whatever the left side is
            self.state.error(
                FlsysValueError,
                "cannot compute this value: this divides by zero (its divisor is 0 for every face)",
                e.span,
                "keep the divisor away from 0, e.g. x / max(d, 0.001)",
            )
            return None
        if left is None or right is None:
            return Typed(result, None)
        return self._computed(e, result, semantics.binary, op, left, right)

    def _computed(self, e: ast.Expr, type_: str, compute, *operands) -> Typed | None:
        """`compute(*operands)` as `e`'s value, or None after a located error when it has no
        finite real value."""
        try:
            return Typed(type_, compute(*operands))
        except ExpressionError as error:
            self.state.error(
                FlsysValueError, f"cannot compute this value: {error.reason}", e.span, error.hint
            )
            return None

    # -- names -------------------------------------------------------------------------
    def _name(self, e: ast.Name, scope: Scope) -> Typed | None:
        name, symbols, state = e.id, self.state.symbols, self.state
        if name in scope.formals:
            if scope.sees(Context.FACE):
                return Typed(NUMBER, None)
            state.error(
                FlsysTypeError,
                f"rule parameter '{name}' varies per face; a constant is needed here",
                e.span,
            )
            return None
        if name in symbols.params:
            return Typed(NUMBER, symbols.params[name])
        if name in state.unvalued:
            return Typed(NUMBER, None)
        query = QUERIES.get(name)
        number = query is not None and query.type == NUMBER
        if number and scope.sees(query.context):
            return Typed(NUMBER, None)
        if name in symbols.labels:
            hint = f"'{name}' is a label, not a number"
        elif number:
            hint = query.context.absent.format(name=name)
        else:
            available = set(symbols.params) | set(scope.formals)
            available |= {
                q.name for q in QUERIES.values() if q.type == NUMBER and scope.sees(q.context)
            }
            hint = did_you_mean(name, available | set(FUNCTIONS))
        state.error(FlsysNameError, f"unknown name '{name}'", e.span, hint)
        return None

    def _member(self, e: ast.Member, scope: Scope) -> Typed | None:
        query = _VECTORS.get(e.base)
        if query is None or e.field not in query.fields:
            self.state.error(
                FlsysNameError,
                f"unknown query '{e.base}.{e.field}'",
                e.span,
                f"queries: {_VECTOR_TEXT}",
            )
            return None
        if not scope.sees(query.context):
            self.state.error(
                FlsysTypeError,
                f"'{e.base}.{e.field}' is per face; a constant is needed here",
                e.span,
            )
            return None
        return Typed(NUMBER, None)

    # -- calls -------------------------------------------------------------------------
    def _call(self, e: ast.Call, scope: Scope) -> Typed | None:
        if e.function == RAND:
            return self._rand(e, scope)
        if e.function == COUNT:
            return self._count(e, scope)
        function = FUNCTIONS.get(e.function)
        if function is None:
            self.state.error(
                FlsysNameError,
                f"unknown function '{e.function}'",
                e.span,
                did_you_mean(e.function, CALLS),
            )
            for a in e.args:  # a mistake inside is a mistake of its own
                self.any_value(a, scope)
            return None
        low, high = function.fewest, function.most
        what = f"an argument of {e.function}"
        if len(e.args) < low or (high is not None and len(e.args) > high):
            count = f"{low}" if low == high else f"at least {low}"
            noun = "argument" if low == high == 1 else "arguments"
            self.state.error(
                FlsysTypeError, f"{e.function} takes {count} {noun}, got {len(e.args)}", e.span
            )
            for a in e.args:
                self.expect(a, NUMBER, scope, what)
            return None
        values = []
        for a in e.args:  # up to the first argument in error
            typed = self.expect(a, NUMBER, scope, what)
            if typed is None:
                return None
            values.append(typed.value)
        if any(v is None for v in values):
            failed = function.failure(values)  # whatever the faces give: mod(x, 0)
            if failed is not None:
                what, hint = failed
                self.state.error(
                    FlsysValueError,
                    f"cannot compute this value: this {what} for every face",
                    e.span,
                    hint,
                )
                return None
            return Typed(NUMBER, None)
        return self._computed(e, NUMBER, semantics.function, e.function, values)

    def _rand(self, e: ast.Call, scope: Scope) -> Typed | None:
        if e.args:
            self.state.error(FlsysTypeError, "rand() takes no arguments", e.span)
            for a in e.args:
                self.any_value(a, scope)
        if not scope.sees(Context.FACE):
            self.state.error(
                FlsysTypeError, "rand() is per face; a constant is needed here", e.span
            )
            return None
        return Typed(NUMBER, None)

    def _count(self, e: ast.Call, scope: Scope) -> Typed | None:
        """`count(neighbours, LABEL)`."""
        state = self.state
        if not scope.sees(Context.NEIGHBOURS):
            state.error(FlsysTypeError, Context.NEIGHBOURS.absent, e.span)
            if len(e.args) == 2 and isinstance(e.args[1], ast.Name):
                state.label(e.args[1].id, e.args[1].span)
            return None
        if (
            len(e.args) != 2
            or not isinstance(e.args[0], ast.Name)
            or e.args[0].id != "neighbours"
            or not isinstance(e.args[1], ast.Name)
        ):
            misspelt = (
                e.args
                and isinstance(e.args[0], ast.Name)
                and e.args[0].id != "neighbours"
                and did_you_mean(e.args[0].id, ["neighbours"])
            )
            state.error(FlsysTypeError, "count takes (neighbours, LABEL)", e.span, misspelt or None)
            return None
        return Typed(NUMBER, None) if state.label(e.args[1].id, e.args[1].span) else None

    # -- gen in rule guards ------------------------------------------------------------
    def _gen_test(self, e: ast.Binary, left: Typed, right: Typed, scope: Scope) -> None:
        """Note `gen OP constant` (or `constant OP gen`) for the guard being checked."""
        assert self.gen_tests is not None
        if _is_gen(e.left, scope):
            if right.value is not None:
                self.gen_tests.append((e, e.op, right.value, "gen {} {:g}"))
        elif _is_gen(e.right, scope) and left.value is not None:
            self.gen_tests.append((e, _MIRRORED[e.op], left.value, "{1:g} {0} gen"))

    _KINDS: ClassVar[dict[object, Callable[..., Typed | None]]] = {
        ast.Number: _number,
        ast.Bool: _bool,
        ast.Name: _name,
        ast.Member: _member,
        ast.AnyNeighbour: _neighbour,
        ast.Call: _call,
        ast.Unary: _unary,
        ast.Binary: _binary,
        ast.Chain: _chain,
    }


def _is_gen(e: ast.Expr, scope: Scope) -> bool:
    return isinstance(e, ast.Name) and e.id == "gen" and e.id not in scope.formals
