"""Vectorized evaluation of IR expressions over a set of faces at once.

An expression is evaluated for all faces of a rule's label together: queries read the mesh's
cached per-face geometry, label parameters come from a per-face array, `rand()` hashes the
face's lineage with the program seed, generation and draw number. Truth values are 0.0 / 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from facelsys.compiler import ir
from facelsys.runtime.hashing import uniform
from facelsys.runtime.mesh import PolyMesh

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


def evaluate(expr: ir.Expr, ctx: FaceContext) -> np.ndarray:
    """(S,) float64 values of `expr` for every face of the context."""
    result = _eval(expr, ctx)
    return np.broadcast_to(np.asarray(result, dtype=np.float64), (len(ctx),))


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
        right = _eval(e.right, ctx)
        if e.op == "and":
            return np.logical_and(left, right).astype(np.float64)
        if e.op == "or":
            return np.logical_or(left, right).astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            out = _BINARY[e.op](left, right)
        return out.astype(np.float64) if e.op in ("<", "<=", ">", ">=", "==", "!=") else out
    if isinstance(e, ir.Func):
        args = [_eval(a, ctx) for a in e.args]
        if e.name in ("min", "max"):
            reduce = np.minimum if e.name == "min" else np.maximum
            out = args[0]
            for a in args[1:]:
                out = reduce(out, a)
            return out
        with np.errstate(invalid="ignore"):
            return _FUNCTIONS[e.name](args[0])
    if isinstance(e, ir.Rand):
        return uniform(ctx.seed, ctx.lineage, ctx.generation, e.draw)
    if isinstance(e, ir.Neighbours):
        assert ctx.face_labels is not None
        neighbours, offsets = ctx.neighbour_faces
        hits = (ctx.face_labels[np.maximum(neighbours, 0)] == e.label) & (neighbours >= 0)
        count = np.add.reduceat(hits.astype(np.int64), offsets[:-1]) if len(ctx) else hits[:0]
        return (count > 0).astype(np.float64) if e.kind == "any" else count.astype(np.float64)
    raise AssertionError(e)  # pragma: no cover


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
