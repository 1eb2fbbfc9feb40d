"""Gathers the scheme kernels share: closedness, edge midpoints and thirds, per-vertex sums,
the face around each vertex, and the dual of a scheme's result told in the old mesh's terms."""

from __future__ import annotations

import zlib

import numpy as np

from facelsys.base.errors import TopologyError
from facelsys.core.mesh import PolyMesh
from facelsys.schemes.result import SchemeResult, assemble


def require_closed(mesh: PolyMesh, scheme: str) -> None:
    """Raise TopologyError unless every edge of `mesh` has a face on both sides."""
    if not mesh.topology.is_closed_manifold_edges:
        raise TopologyError(f"{scheme} needs a closed manifold mesh")


def scheme_key(name: str) -> int:
    """The number a scheme's faces' lineage is hashed with."""
    return zlib.crc32(name.encode())


def corner_arrays(mesh: PolyMesh):
    """Per corner: its vertex, edge, previous corner, face and index in the face."""
    topo = mesh.topology
    return (
        mesh.corner_vertex,
        topo.edge_of_corner,
        topo.prev_corner,
        topo.corner_face,
        topo.corner_index,
    )


def midpoints(mesh: PolyMesh) -> np.ndarray:
    """(E, 3) edge midpoints, by edge."""
    edges = mesh.topology.edge_vertices
    return 0.5 * (mesh.vertices[edges[:, 0]] + mesh.vertices[edges[:, 1]])


def vertex_sums(mesh: PolyMesh, per_corner: np.ndarray) -> np.ndarray:
    """(V, 3) sums over each vertex's corners of per-corner vectors."""
    cv = mesh.corner_vertex
    return np.stack(
        [np.bincount(cv, per_corner[:, k], minlength=mesh.n_vertices) for k in range(3)], axis=1
    )


def edge_thirds(mesh: PolyMesh, at: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two points per edge at `at` from each end; per corner the ids (relative to V) of the
    point near its tail and near its head."""
    topo = mesh.topology
    ends = topo.edge_vertices
    a, b = mesh.vertices[ends[:, 0]], mesh.vertices[ends[:, 1]]
    points = np.stack([a + at * (b - a), b + at * (a - b)], axis=1).reshape(-1, 3)
    edge = topo.edge_of_corner
    from_low = mesh.corner_vertex == ends[edge, 0]
    near_tail = 2 * edge + np.where(from_low, 0, 1)
    near_head = 2 * edge + np.where(from_low, 1, 0)
    return points, near_tail, near_head


def ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ranges starts[k] .. starts[k] + lengths[k] as one index array."""
    total = int(lengths.sum())
    offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return np.repeat(starts - offsets[:-1], lengths) + np.arange(total)


def vertex_block(
    mesh: PolyMesh,
    corner_vertex_ids: np.ndarray,
    role: str = "vertex",
    chosen: np.ndarray | None = None,
):
    """One face per old vertex (or per `chosen` one) through `corner_vertex_ids[c]` for its
    corners c in orbit order; parent: the face of the orbit's first corner.

    `Topology.vertex_corners` lists each vertex's corners counter-clockwise seen from outside,
    so a face through them is oriented outward too."""
    topo = mesh.topology
    ordered = topo.vertex_corners
    offsets = topo.vertex_corner_offsets
    valence = topo.vertex_valence
    vertices = np.arange(mesh.n_vertices)
    if chosen is not None:
        ordered = ordered[chosen[mesh.corner_vertex[ordered]]]
        vertices = np.flatnonzero(chosen)
        valence = valence[vertices]
        offsets = np.zeros(len(vertices) + 1, dtype=np.int64)
        np.cumsum(valence, out=offsets[1:])
    first = ordered[offsets[:-1]]
    return (
        role,
        valence,
        corner_vertex_ids[ordered],
        topo.corner_face[first],
        np.zeros(len(vertices)),
    )


def dual_faces(
    mesh: PolyMesh, inner: SchemeResult, role_of_vertex: np.ndarray, key: bytes
) -> SchemeResult:
    """The dual of `inner.mesh`, told in terms of `mesh`: each new face (one per vertex of the
    inner mesh) takes the role `role_of_vertex` names and, as parent, the old face under the
    first inner face around it."""
    out = inner.mesh
    topo = out.topology
    ordered = topo.vertex_corners
    first = ordered[topo.vertex_corner_offsets[:-1]]
    parent = inner.parent[topo.corner_face[first]]
    roles = tuple(dict.fromkeys(role_of_vertex.tolist()))
    blocks = []
    for role in roles:
        chosen = np.flatnonzero(role_of_vertex == role)
        degree = topo.vertex_valence[chosen]
        starts = topo.vertex_corner_offsets[chosen]
        corners = ordered[ranges(starts, degree)]
        blocks.append(
            (role, degree, topo.corner_face[corners], parent[chosen], np.zeros(len(chosen)))
        )
    return assemble(mesh, out.face_centroids.copy(), blocks, zlib.crc32(key))
