"""Vectorized evaluation of IR expressions over a set of faces at once, with the array forms
of `facelsys.lang.semantics` (the table the checker and the prediction read too).

An expression is evaluated for all faces of a rule's label together: queries read the mesh's
cached per-face geometry, label parameters come from a per-face array, `rand()` hashes the
face's lineage with the program seed, generation and draw number. Truth values are 0.0 / 1.0.

Every part of an expression must be a finite real number for every face it is evaluated on;
the checker reports a part without one when it is constant; otherwise the run stops where it
happens with an `ExpressionError` naming what was evaluated and for how many faces.

Evaluation recurses once per level of an expression, which the parser keeps to at most
`facelsys.base.limits.MAX_EXPRESSION_DEPTH`; a chain (`ir.Chain`, `a + b + c ...`) is a loop, so
a painted block's 1,000-term `or` is one level.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from facelsys.base.hashing import uniform
from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir
from facelsys.lang.semantics import (
    BINARY,
    FUNCTIONS,
    UNARY,
    ExpressionError,
    Function,
    Operator,
    not_finite,
    number_query,
)

# -- all faces at once --------------------------------------------------------------------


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
        query, field = number_query(e.name)
        values = query.array(np, ctx)
        return values if field is None else values[:, field]
    if isinstance(e, ir.LabelArg):
        assert ctx.label_args is not None
        return ctx.label_args[:, e.index]
    if isinstance(e, ir.Unary):
        return _apply(UNARY[e.op], e.op, (_eval(e.operand, ctx),), ctx)
    if isinstance(e, ir.Binary):
        left = _eval(e.left, ctx)
        return _apply(BINARY[e.op], e.op, (left, _eval(e.right, ctx)), ctx)
    if isinstance(e, ir.Chain):  # left to right, one operation at a time, in a loop
        value = _eval(e.operands[0], ctx)
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            value = _apply(BINARY[op], op, (value, _eval(operand, ctx)), ctx)
        return value
    if isinstance(e, ir.Func):
        return _apply(FUNCTIONS[e.name], e.name, [_eval(a, ctx) for a in e.args], ctx)
    if isinstance(e, ir.Rand):
        return uniform(ctx.seed, ctx.lineage, ctx.generation, e.draw)
    if isinstance(e, ir.Neighbours):
        assert ctx.face_labels is not None
        neighbours, offsets = ctx.neighbour_faces
        hits = (ctx.face_labels[np.maximum(neighbours, 0)] == e.label) & (neighbours >= 0)
        count = np.add.reduceat(hits.astype(np.int64), offsets[:-1]) if len(ctx) else hits[:0]
        return (count > 0).astype(np.float64) if e.kind == "any" else count.astype(np.float64)
    raise AssertionError(e)  # pragma: no cover


def _apply(
    entry: Operator | Function,
    name: str,
    operands: Sequence[np.ndarray | float],
    ctx: FaceContext,
) -> np.ndarray | float:
    """The operator or function `entry` on every face's operands; one that can leave the
    finite reals is checked (`_finite`)."""
    if entry.total:
        return entry.array(np, *operands)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = entry.array(np, *operands)
    return _finite(out, name, operands, ctx)
