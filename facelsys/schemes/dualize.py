"""The dual, and `dual X` = d X d for a scheme X: one face per vertex X makes on the dual
mesh, its role saying what of the original mesh that vertex was made at (the vertex kinds of
X's census layout, `census.SWAPPED`)."""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.schemes.census import SWAPPED, Census, Elements
from facelsys.schemes.common import dual_faces, require_closed, vertex_block
from facelsys.schemes.result import SchemeResult, assemble

Kernel = Callable[..., SchemeResult]


def dual(mesh: PolyMesh) -> SchemeResult:
    """The dual: a vertex at every face centroid, a face around every old vertex (role
    `vertex`): F vertices, V faces."""
    require_closed(mesh, "dual")
    block = vertex_block(mesh, mesh.topology.corner_face)
    return assemble(mesh, mesh.face_centroids.copy(), [block], zlib.crc32(b"dual"))


def dual_kernel(name: str, kernel: Kernel, census: Census, key: str) -> Kernel:
    """The kernel of `dual_{name}`: `kernel` (whose output `census` lays out) on the dual
    mesh, dualized back; its faces' lineage is hashed under `key`."""

    def dual_scheme(mesh: PolyMesh, **args: float) -> SchemeResult:
        outer = dual(mesh)
        d = outer.mesh
        inner = kernel(d, **args)
        runs = census.layout(Elements.of(d), args).vertices
        kinds = np.concatenate(
            [np.full(len(run.sizes), SWAPPED[run.kind], dtype=object) for run in runs]
        )
        composed = SchemeResult(
            inner.mesh, outer.parent[inner.parent], inner.role, inner.roles, inner.index
        )
        return dual_faces(mesh, composed, kinds, key.encode())

    dual_scheme.__name__ = f"dual_{name}"
    dual_scheme.__doc__ = f"The dual of {name} (d {name} d)."
    return dual_scheme
