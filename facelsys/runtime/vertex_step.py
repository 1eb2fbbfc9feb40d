"""Running a global step that moves vertices and rewrites no face (`VertexStep`: `displace`):
its per-vertex parameters evaluated at every vertex, its constants once, the positions it
gives checked; faces, labels, lineage, paths and provenance kept as they are."""

from __future__ import annotations

import numpy as np

from facelsys.core.mesh import PolyMesh, frozen
from facelsys.lang import ir
from facelsys.lang.semantics import TOO_LARGE, ExpressionError
from facelsys.runtime.evaluate import FaceContext, evaluate
from facelsys.schemes.displace import VertexStep, VertexView, step_key


def vertex_step(
    mesh: PolyMesh, spec: VertexStep, step: ir.Scheme, generation: int, seed: int
) -> PolyMesh:
    """`mesh` with its vertices moved by `step`, `times` times (each repetition draws anew
    and reads the positions the one before left)."""
    assert spec.move is not None
    where = f"scheme {step.name} at {step.source}"
    given = dict(step.args)
    for repetition in range(step.times):
        view = VertexView(mesh)
        count = mesh.n_vertices
        # The vertices as faces of an expression: `VertexView` reads the queries per vertex,
        # and its identities key rand().
        ctx = FaceContext(view, np.arange(count), view.identity, generation, seed)  # type: ignore[arg-type]
        args: dict[str, float | np.ndarray] = {}
        for param in spec.params:
            expr = given.get(param.name)
            if expr is None:
                default = param.default
                args[param.name] = default(view) if callable(default) else default
                continue
            values = _at_vertices(expr, ctx, f"{where}: parameter '{param.name}'", count)
            args[param.name] = values if param.per_vertex else float(values[0])
        vertices = spec.move(view, step_key(seed, generation, repetition), **args)
        lost = ~np.isfinite(vertices).all(axis=1)
        if lost.any():
            hint = "keep the amount near the shape's size, e.g. size / 10"
            raise ExpressionError(
                f"a new position {TOO_LARGE}",
                hint,
                f"{where} (generation {generation}) moves {int(lost.sum()):,} of {count:,} "
                f"vertices to positions that are not finite real numbers: a new position "
                f"{TOO_LARGE}; hint: {hint}",
            )
        mesh = mesh.replace(vertices=frozen(vertices))
    return mesh


def _at_vertices(expr: ir.Expr, ctx: FaceContext, what: str, count: int) -> np.ndarray:
    """`evaluate` over the vertices, its errors counting vertices, not faces."""
    try:
        return evaluate(expr, ctx, what)
    except ExpressionError as error:
        message = str(error).replace(f" of {count:,} faces", f" of {count:,} vertices", 1)
        raise ExpressionError(error.reason, error.hint, message) from None
