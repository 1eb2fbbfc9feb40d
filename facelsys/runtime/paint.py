"""The start of a run: the seed mesh, labelled by the program's paint lines.

Labels are the program's, in declaration order. A seed shape starts all faces on the first
declared label; an imported mesh keeps the labels its file gave it, matched by name (file labels
the program does not declare are appended and kept). Paint lines then apply in order, later
ones overriding earlier ones, each to the faces its `where` condition selects.
Parametric labels carry their argument values per face in the attribute `label_args`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from facelsys.base.hashing import geometric_lineage
from facelsys.core.labels import LABEL_ARGS, LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.io import load_mesh
from facelsys.lang import ir
from facelsys.ops.recipe import LINEAGE, lineage_of
from facelsys.runtime.evaluate import FaceContext, evaluate


def label_table(program: ir.Program) -> LabelTable:
    """The program's labels, their colours and the palettes or ramps declared with them."""
    return LabelTable.from_names(
        [label.name for label in program.labels],
        [label.color for label in program.labels],
        [label.shades for label in program.labels],
    )


def max_arity(program: ir.Program) -> int:
    return max((label.arity for label in program.labels), default=0)


def seed_mesh(program: ir.Program, base: Path | None = None) -> PolyMesh:
    """The unpainted seed: a seed shape, or the mesh file (relative to the program's folder)."""
    seed = program.seed
    if isinstance(seed, ir.SeedMesh):
        path = Path(seed.path)
        if base is not None and not path.is_absolute():
            path = base / path
        mesh = load_mesh(path)
        # A file's face order is another tool's choice: draws follow the faces' geometry.
        lineage = geometric_lineage(mesh.vertices, mesh.face_offsets, mesh.corner_vertex)
        return mesh.replace(face_attrs={**mesh.face_attrs, LINEAGE: lineage})
    return make_seed(seed.name, *seed.args)


def painted_seed(program: ir.Program, mesh: PolyMesh, seed: int | None = None) -> PolyMesh:
    """`mesh` relabelled into the program's label table and painted."""
    table = label_table(program)
    if isinstance(program.seed, ir.SeedMesh):
        ids = []
        for name in mesh.labels.names:
            table = table.with_label(name)
            ids.append(table.id(name))
        labels = np.asarray(ids, dtype=np.int32)[mesh.face_label]
    else:
        labels = np.zeros(mesh.n_faces, dtype=np.int32)
    args = np.zeros((mesh.n_faces, max_arity(program)))
    lineage = lineage_of(mesh)
    everything = FaceContext(
        mesh,
        np.arange(mesh.n_faces),
        lineage,
        generation=0,
        seed=program.random_seed if seed is None else seed,
    )
    for paint in program.paints:
        name = table.names[paint.label.label]
        where = f"{paint.source}: " if paint.source else ""
        chosen = (
            np.ones(mesh.n_faces, dtype=bool)
            if paint.where is None
            else evaluate(paint.where, everything, f"{where}paint {name}: its where condition") != 0
        )
        labels[chosen] = paint.label.label
        for k, expr in enumerate(paint.label.args):  # for the faces it paints
            what = f"{where}paint {name}: argument {k + 1} of label {name}"
            args[chosen, k] = evaluate(expr, everything.subset(chosen), what)
    attrs = {**mesh.face_attrs, LINEAGE: lineage, LABEL_ARGS: args}
    return mesh.replace(face_label=labels, labels=table, face_attrs=attrs)
