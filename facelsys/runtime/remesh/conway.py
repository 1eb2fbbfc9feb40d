"""Dual-type schemes built on vertex orbits: dual, kis, ambo (the paper's Simplest) and corner
cutting (Doo-Sabin's remeshing, Conway's expand).

Vertex faces need the corners around each vertex in order: `Topology.vertex_corners` lists them
counter-clockwise seen from outside, so a face through them is oriented outward too. Counts for
a closed mesh (V, E, F):

- dual: F vertices, one face per old vertex (role `vertex`): V faces.
- kis: V + F vertices; n triangles per n-gon (role `child`): 2E faces.
- ambo / simplest: E vertices (edge midpoints); per old face its midpoint polygon (`face`), per
  old vertex the polygon of its edges' midpoints (`vertex`): F + V faces.
- corner_cutting: 2E vertices (corner points); per old face a shrunken copy (`face`), per old
  edge a quad (`edge`), per old vertex a polygon (`vertex`): F + E + V faces.
"""

from __future__ import annotations

import zlib

import numpy as np

from facelsys.runtime.mesh import PolyMesh
from facelsys.runtime.remesh.result import SchemeResult, assemble
from facelsys.runtime.remesh.subdivide import _midpoints, _require_closed


def _vertex_block(mesh: PolyMesh, corner_vertex_ids: np.ndarray, role: str = "vertex"):
    """One face per old vertex through `corner_vertex_ids[c]` for its corners c in orbit
    order; parent: the face of the orbit's first corner."""
    topo = mesh.topology
    ordered = topo.vertex_corners
    offsets = topo.vertex_corner_offsets
    first = ordered[offsets[:-1]]
    return (
        role,
        topo.vertex_valence,
        corner_vertex_ids[ordered],
        topo.corner_face[first],
        np.zeros(mesh.n_vertices),
    )


def dual(mesh: PolyMesh) -> SchemeResult:
    """The dual: a vertex at every face centroid, a face around every old vertex."""
    _require_closed(mesh, "dual")
    block = _vertex_block(mesh, mesh.topology.corner_face)
    return assemble(mesh, mesh.face_centroids.copy(), [block], zlib.crc32(b"dual"))


def kis(mesh: PolyMesh, height: float = 0.0) -> SchemeResult:
    """Kis: every n-gon becomes n triangles around a new vertex at its centroid, raised by
    `height` times the face size along its normal."""
    _require_closed(mesh, "kis")
    topo = mesh.topology
    apex = mesh.face_centroids + mesh.face_normals * (height * mesh.face_sizes)[:, None]
    vertices = np.concatenate([mesh.vertices, apex])
    cv, face = mesh.corner_vertex, topo.corner_face
    tris = np.stack([cv, cv[topo.next_corner], mesh.n_vertices + face], axis=1).reshape(-1)
    block = ("child", np.full(mesh.n_corners, 3), tris, face, topo.corner_index)
    return assemble(mesh, vertices, [block], zlib.crc32(b"kis"))


def ambo(mesh: PolyMesh) -> SchemeResult:
    """Ambo (rectification), the paper's Simplest scheme: edge midpoints, each face's midpoint
    polygon and each vertex's."""
    _require_closed(mesh, "ambo")
    topo = mesh.topology
    mid = topo.edge_of_corner
    face = ("face", topo.face_degree, mid, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    return assemble(mesh, _midpoints(mesh), [face, _vertex_block(mesh, mid)], zlib.crc32(b"ambo"))


def corner_cutting(mesh: PolyMesh, smooth: float = 0.0, ratio: float = 0.25) -> SchemeResult:
    """Corner cutting: a point per corner at `ratio` of the way to its face centroid (with
    `smooth`, Doo-Sabin's weights instead); the face's copy, a quad per edge, a polygon per
    vertex."""
    _require_closed(mesh, "corner_cutting")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    if smooth:
        from facelsys.runtime.ops.placement import doo_sabin_weights, per_degree_mix
        from facelsys.runtime.ops.selection import Selection

        selection = Selection(mesh, np.arange(mesh.n_faces))
        points = per_degree_mix(selection, selection.points, doo_sabin_weights)
    else:
        p = mesh.vertices[cv]
        points = p + ratio * (mesh.face_centroids[face] - p)
    own = ("face", topo.face_degree, np.arange(mesh.n_corners), np.arange(mesh.n_faces),
           np.zeros(mesh.n_faces))  # fmt: skip
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    nxt = topo.next_corner
    # The edge quad between corner c's face and its opposite's: c -> (corner after o) is the
    # shared edge in c's face, walked back in the other.
    quads = np.stack([nxt[c], c, nxt[o], o], axis=1).reshape(-1)
    edge = ("edge", np.full(topo.n_edges, 4), quads, face[c], np.zeros(topo.n_edges))
    vertex = _vertex_block(mesh, np.arange(mesh.n_corners))
    return assemble(mesh, points, [own, edge, vertex], zlib.crc32(b"corner_cutting"))
