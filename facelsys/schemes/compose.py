"""Schemes made of other schemes (Conway's recipes: bevel = truncate ambo, meta = kis join)
and loft, which is the inset operator on every face. Roles of a composition follow the first
scheme's faces unless the second scheme's role says where they came from."""

from __future__ import annotations

import zlib
from collections import defaultdict

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, SafeRange
from facelsys.ops import apply_operator
from facelsys.schemes.census import (
    Elements,
    Hist,
    Layout,
    Made,
    Part,
    Parts,
    Run,
    Selective,
    fixed,
    same,
    selected_faces_vertices,
    twice,
)
from facelsys.schemes.conway import ambo, join, kis, truncate
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.specs import DEGREE, EDGE, FACE, VERTEX, SchemeSpec, register_scheme


def then(
    mesh: PolyMesh, first: SchemeResult, second: SchemeResult, roles: dict[str, str | None]
) -> SchemeResult:
    """`second` applied to `first.mesh`, told in terms of `mesh`: parents composed; a face of
    role r in `second` gets role `roles[r]`, or its first-scheme parent's role when None."""
    out = second.mesh
    parent = first.parent[second.parent]
    inherited = np.asarray(first.roles, dtype=object)[first.role[second.parent]]
    mapped = np.array([roles.get(n) for n in second.roles], dtype=object)[second.role]
    role_names = np.where(mapped == None, inherited, mapped)  # noqa: E711 (object array)
    order = tuple(dict.fromkeys(role_names.tolist()))
    blocks = []
    offsets = out.face_offsets
    for role in order:
        faces = np.flatnonzero(role_names == role)
        degree = out.face_degree[faces]
        starts = offsets[faces]
        total = int(degree.sum())
        run = np.zeros(len(faces) + 1, dtype=np.int64)
        np.cumsum(degree, out=run[1:])
        corners = np.repeat(starts - run[:-1], degree) + np.arange(total)
        blocks.append(
            (role, degree, out.corner_vertex[corners], parent[faces], second.index[faces])
        )
    key = zlib.crc32(f"{first.roles}{second.roles}".encode())
    return assemble(mesh, out.vertices.copy(), blocks, key)


def bevel(mesh: PolyMesh) -> SchemeResult:
    """Bevel (truncate ambo): every face a 2n-gon (`face`), every vertex a 2k-gon (`vertex`),
    every edge a quad (`edge`)."""
    return then(mesh, ambo(mesh), truncate(ambo(mesh).mesh), {"face": None, "vertex": "edge"})


register_scheme(
    SchemeSpec(
        "bevel",
        "truncate ambo: 2n-gons, 2k-gons and edge quads",
        (),
        (FACE, VERTEX, EDGE),
        bevel,
        Parts(
            (
                Part("face", "face", twice),
                Part("vertex", "vertex", twice),
                Part("edge", "edge", fixed(4)),
            ),
            (Part("edge", "edge", fixed(3), 4),),
        ),
        conway="b",
    )
)


def meta(mesh: PolyMesh) -> SchemeResult:
    """Meta (kis join): every face's kite fan of triangles, by old edge (`edge`)."""
    joined = join(mesh)
    return then(mesh, joined, kis(joined.mesh), {"child": None})


register_scheme(
    SchemeSpec(
        "meta",
        "kis join: triangle fans on the edge quads",
        (),
        (EDGE,),
        meta,
        Parts(
            (Part("edge", "edge", fixed(3), 4),),
            (
                Part("vertex", "vertex", twice),
                Part("face", "face", twice),
                Part("edge", "edge", fixed(4)),
            ),
        ),
        conway="m",
    )
)


def loft(mesh: PolyMesh, scale: float = 0.5, degree: float = 0.0) -> SchemeResult:
    """Loft: every face inset by `scale` (the inset operator on all faces): the inner copy
    (`face`) and a quad on every old edge (`edge`). `degree` k > 0 lofts only the k-gons
    (l4 = degree 4); the other faces stay (role `face`)."""
    faces = np.flatnonzero(mesh.face_degree == degree) if degree else None
    result = apply_operator(mesh, "inset", faces, scale=scale)
    out = result.mesh
    side = (result.group >= 0) & ~result.role_mask(0, "top")
    role = side.astype(np.int16)
    return SchemeResult(out, result.parent, role, ("face", "edge"), result.index)


def _loft_at(degree: int, faces: Hist, valence: Hist | None, vertices: float) -> Made:
    """Loft on the `degree`-gons only; the other faces stay (role `face`). An old vertex gains
    an edge per selected face around it: known only when all faces or none are selected."""
    out = Made(defaultdict(list), [], [])
    for n in faces:
        if n != degree:
            out.per_face[n].append(("face", n, 1.0, 0))
        else:
            out.per_face[n] += [("edge", 4, 1.0, i) for i in range(n)] + [("face", n, 1.0, 0)]
    selected = faces.get(degree, 0.0)
    out.kinds += selected_faces_vertices(degree, selected, faces, valence, vertices, out)
    out.kinds.append(("corner", 3, degree * selected))
    return out


def _loft_layout(el: Elements, degree: int) -> Layout:
    """The faces kept, then the chosen faces' edge quads and their inner copies (the inset
    operator's order); the old vertices (each one edge more per chosen face around it), then
    the inner copies' corners."""
    chosen = el.face_degree == degree
    count = int(chosen.sum())
    return Layout(
        (
            Run("face", el.face_degree[~chosen]),
            Run("edge", np.full(degree * count, 4)),
            Run("face", np.full(count, degree)),
        ),
        (
            Run("vertex", el.valence + el.faces_around(chosen)),
            Run("corner", np.full(degree * count, 3)),
        ),
    )


register_scheme(
    SchemeSpec(
        "loft",
        "every face (or every k-gon) inset: inner copy and edge quads",
        (
            ParamSpec(
                "scale",
                "inner copy's size",
                0.5,
                "1/2",
                0.0,
                1.0,
                True,
                True,
                safe=SafeRange(0.2, 0.9),
            ),
            DEGREE,
        ),
        (FACE, EDGE),
        loft,
        Parts(
            (Part("edge", "corner", fixed(4)), Part("face", "face", same)),
            (Part("vertex", "vertex", twice), Part("corner", "corner", fixed(3))),
            Selective(_loft_at, _loft_layout, ("face", "edge"), ("vertex", "corner")),
        ),
        conway="l",
    )
)
