"""Schemes made of other schemes (Conway's recipes: bevel = truncate ambo, meta = kis join),
loft, which is the inset operator on every face, and `dual X` = d X d for every scheme X.
Roles of a composition follow the first scheme's faces unless the second scheme's role says
where they came from; the faces of d X d are X's vertices, so their roles say what each of
those vertices was made at (the census's vertex parts, listed in the kernel's order)."""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.schemes import census
from facelsys.schemes.conway import ambo, join, kis, truncate
from facelsys.schemes.result import SchemeResult, assemble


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


def meta(mesh: PolyMesh) -> SchemeResult:
    """Meta (kis join): every face's kite fan of triangles, by old edge (`edge`)."""
    joined = join(mesh)
    return then(mesh, joined, kis(joined.mesh), {"child": None})


def loft(mesh: PolyMesh, scale: float = 0.5, degree: float = 0.0) -> SchemeResult:
    """Loft: every face inset by `scale` (the inset operator on all faces): the inner copy
    (`face`) and a quad on every old edge (`edge`). `degree` k > 0 lofts only the k-gons
    (l4 = degree 4); the other faces stay (role `face`)."""
    from facelsys.ops import apply_operator

    faces = np.flatnonzero(mesh.face_degree == degree) if degree else None
    result = apply_operator(mesh, "inset", faces, scale=scale)
    out = result.mesh
    side = (result.group >= 0) & ~result.role_mask(0, "top")
    role = side.astype(np.int16)
    return SchemeResult(out, result.parent, role, ("face", "edge"), result.index)


def vertex_layout(name: str, mesh: PolyMesh, args: dict[str, float]) -> tuple[tuple[str, int], ...]:
    """Where scheme `name` puts its new vertices on `mesh`, in order, as (kind, count) runs:
    the census's vertex parts, which list them in the kernel's order (so the roles `dual_X`
    gives and the roles prediction counts are one table). The degree-selective forms (kis,
    truncate, loft with `degree`) depend on which faces or vertices have that degree."""
    base = census.ALIASES.get(name, name)
    degree = args.get("degree", 0.0)
    if degree and base == "kis":
        return (("vertex", mesh.n_vertices), ("face", int(np.sum(mesh.face_degree == degree))))
    if degree and base == "truncate":
        cut = int(np.sum(mesh.topology.vertex_valence == degree))
        return (("vertex", mesh.n_vertices - cut), ("edge", int(degree) * cut))
    if degree and base == "loft":  # the inset ring: one point per corner of the chosen faces
        chosen = mesh.face_degree[mesh.face_degree == degree]
        return (("vertex", mesh.n_vertices), ("corner", int(chosen.sum())))
    per = {
        "vertex": mesh.n_vertices,
        "face": mesh.n_faces,
        "edge": mesh.n_edges,
        "corner": mesh.n_corners,
        "vcorner": mesh.n_corners,
    }
    return tuple((part.role, part.count * per[part.at]) for part in census.SHAPES[base][1])


# Every scheme but `dual` (d d d is d) has a dual; `dual_pentagonal`'s is reached through its
# Conway name, as `dual_snub` (d s d, gyro's topology).
DUALIZABLE = tuple(
    name
    for name in (*census.SHAPES, *census.ALIASES)
    if name != "dual" and not name.startswith("dual_")
)

# In the dual, the input's vertices are the mesh's faces and the other way round.
_SWAPPED = {"vertex": "face", "face": "vertex", "edge": "edge", "corner": "corner"}


def dual_roles(name: str, selective: bool) -> tuple[str, ...]:
    """The roles of `dual_{name}`'s faces, in order: what each vertex kind of `name` is in the
    original mesh. `selective`: the scheme has a `degree` form, which may keep old vertices
    that the full form moves (truncate's uncut ones)."""
    parts = census.SHAPES[census.ALIASES.get(name, name)][1]
    kinds = dict.fromkeys(_SWAPPED[part.role] for part in parts)
    if selective:
        kinds.setdefault(_SWAPPED["vertex"])
    return tuple(kinds)


def dual_of(name: str, kernel: Callable[..., SchemeResult]) -> Callable[..., SchemeResult]:
    """The scheme `dual X` = d X d: one face per vertex that X makes on the dual mesh; its
    role says what of the original that vertex came from (a face's copy, an edge's, ...)."""

    def dual_scheme(mesh: PolyMesh, **args: float) -> SchemeResult:
        from facelsys.schemes.conway import _dual_of, dual

        outer = dual(mesh)
        d = outer.mesh
        inner = kernel(d, **args)
        kinds = np.concatenate(
            [
                np.full(count, _SWAPPED[kind], dtype=object)
                for kind, count in vertex_layout(name, d, args)
            ]
        )
        composed = SchemeResult(
            inner.mesh, outer.parent[inner.parent], inner.role, inner.roles, inner.index
        )
        key = f"dual_{census.ALIASES.get(name, name)}"  # an alias's dual is its target's
        return _dual_of(mesh, composed, kinds, key.encode())

    dual_scheme.__name__ = f"dual_{name}"
    dual_scheme.__doc__ = f"The dual of {name} (d {name} d)."
    return dual_scheme
