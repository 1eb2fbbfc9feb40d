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

from facelsys.core.mesh import PolyMesh
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.subdivide import _midpoints, _require_closed


def _vertex_block(
    mesh: PolyMesh,
    corner_vertex_ids: np.ndarray,
    role: str = "vertex",
    chosen: np.ndarray | None = None,
):
    """One face per old vertex (or per `chosen` one) through `corner_vertex_ids[c]` for its
    corners c in orbit order; parent: the face of the orbit's first corner."""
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


def dual(mesh: PolyMesh) -> SchemeResult:
    """The dual: a vertex at every face centroid, a face around every old vertex."""
    _require_closed(mesh, "dual")
    block = _vertex_block(mesh, mesh.topology.corner_face)
    return assemble(mesh, mesh.face_centroids.copy(), [block], zlib.crc32(b"dual"))


def kis(mesh: PolyMesh, height: float = 0.0, degree: float = 0.0) -> SchemeResult:
    """Kis: every n-gon becomes n triangles around a new vertex at its centroid, raised by
    `height` times the face size along its normal. `degree` k > 0 kisses only the k-gons
    (Conway's k4 = degree 4); the other faces stay (role `face`)."""
    _require_closed(mesh, "kis")
    topo = mesh.topology
    chosen = topo.face_degree == degree if degree else np.ones(mesh.n_faces, dtype=bool)
    faces = np.flatnonzero(chosen)
    apex = (
        mesh.face_centroids[faces]
        + mesh.face_normals[faces] * (height * mesh.face_sizes[faces])[:, None]
    )
    vertices = np.concatenate([mesh.vertices, apex])
    apex_id = np.full(mesh.n_faces, -1, dtype=np.int64)
    apex_id[faces] = mesh.n_vertices + np.arange(len(faces))
    cv, face = mesh.corner_vertex, topo.corner_face
    corners = np.flatnonzero(chosen[face])
    tris = np.stack(
        [cv[corners], cv[topo.next_corner[corners]], apex_id[face[corners]]], axis=1
    ).reshape(-1)
    blocks = [("child", np.full(len(corners), 3), tris, face[corners], topo.corner_index[corners])]
    kept = np.flatnonzero(~chosen)
    if len(kept):
        kept_corners = np.flatnonzero(~chosen[face])
        blocks.append(("face", topo.face_degree[kept], cv[kept_corners], kept, np.zeros(len(kept))))
    return assemble(mesh, vertices, blocks, zlib.crc32(b"kis"))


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
        from facelsys.ops.placement import doo_sabin_weights, per_degree_mix
        from facelsys.ops.selection import Selection

        selection = Selection(mesh, np.arange(mesh.n_faces))
        points = per_degree_mix(selection, selection.points, doo_sabin_weights)
    else:
        p = mesh.vertices[cv]
        points = p + ratio * (mesh.face_centroids[face] - p)
    own = (
        "face",
        topo.face_degree,
        np.arange(mesh.n_corners),
        np.arange(mesh.n_faces),
        np.zeros(mesh.n_faces),
    )
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    nxt = topo.next_corner
    # The edge quad between corner c's face and its opposite's: c -> (corner after o) is the
    # shared edge in c's face, walked back in the other.
    quads = np.stack([nxt[c], c, nxt[o], o], axis=1).reshape(-1)
    edge = ("edge", np.full(topo.n_edges, 4), quads, face[c], np.zeros(topo.n_edges))
    vertex = _vertex_block(mesh, np.arange(mesh.n_corners))
    return assemble(mesh, points, [own, edge, vertex], zlib.crc32(b"corner_cutting"))


def _dual_of(mesh: PolyMesh, inner: SchemeResult, role_of_vertex: np.ndarray, key: bytes):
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
        corners = ordered[_ranges(starts, degree)]
        blocks.append(
            (role, degree, topo.corner_face[corners], parent[chosen], np.zeros(len(chosen)))
        )
    return assemble(mesh, out.face_centroids.copy(), blocks, zlib.crc32(key))


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ranges starts[k] .. starts[k] + lengths[k] as one index array."""
    total = int(lengths.sum())
    offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return np.repeat(starts - offsets[:-1], lengths) + np.arange(total)


def honeycomb(mesh: PolyMesh) -> SchemeResult:
    """Honeycomb (Conway zip, the dual of kis): each old face shrinks to an n-gon (`face`) and
    every old vertex of valence k becomes a 2k-gon (`vertex`); all vertices end 3-valent."""
    _require_closed(mesh, "honeycomb")
    inner = kis(mesh)
    role = np.where(np.arange(inner.mesh.n_vertices) < mesh.n_vertices, "vertex", "face")
    return _dual_of(mesh, inner, role, b"honeycomb")


def dual_pentagonal(mesh: PolyMesh) -> SchemeResult:
    """Snub (the dual of gyro): a face per old face (`face`), per old vertex (`vertex`), and two
    triangles per old edge (`edge`); all vertices end 5-valent."""
    from facelsys.schemes.edges import pentagonal

    _require_closed(mesh, "dual_pentagonal")
    inner = pentagonal(mesh)
    ids = np.arange(inner.mesh.n_vertices)
    v, e = mesh.n_vertices, mesh.n_edges
    role = np.where(ids < v, "vertex", np.where(ids < v + 2 * e, "edge", "face"))
    return _dual_of(mesh, inner, role, b"dual_pentagonal")


def truncate(mesh: PolyMesh, ratio: float = 1.0 / 3.0, degree: float = 0.0) -> SchemeResult:
    """Truncation: every corner cut off at `ratio` along its edges; each n-gon becomes a
    2n-gon (`face`) and each vertex of valence k a k-gon (`vertex`). `degree` k > 0 cuts only
    the vertices of valence k (Conway's t3 = degree 3): an n-gon gains one corner per cut
    corner, the other vertices stay."""
    from facelsys.schemes.edges import _edge_thirds

    _require_closed(mesh, "truncate")
    topo = mesh.topology
    cv = mesh.corner_vertex
    cut = topo.vertex_valence == degree if degree else np.ones(mesh.n_vertices, dtype=bool)
    points, near_tail, near_head = _edge_thirds(mesh, ratio)
    # Kept: the old vertices not cut, then the edge points beside a cut vertex.
    ends = topo.edge_vertices
    needed = np.concatenate([~cut, cut[ends].reshape(-1)])
    new_id = np.cumsum(needed) - 1
    old_id, point_id = new_id[: mesh.n_vertices], new_id[mesh.n_vertices :]
    vertices = np.concatenate([mesh.vertices, points])[needed]
    # Per corner c: the point after corner c's vertex (or the vertex itself, kept), then the
    # point before the next corner's vertex when that one is cut.
    head_cut = cut[cv[topo.next_corner]]
    ring = np.stack(
        [
            np.where(cut[cv], point_id[near_tail], old_id[cv]),
            np.where(head_cut, point_id[near_head], -1),
        ],
        axis=1,
    ).reshape(-1)
    ring = ring[ring >= 0]
    face_degree = topo.face_degree + np.bincount(
        topo.corner_face, head_cut, minlength=mesh.n_faces
    ).astype(np.int64)
    face = ("face", face_degree, ring, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    vertex = _vertex_block(mesh, point_id[near_tail], chosen=None if not degree else cut)
    return assemble(mesh, vertices, [face, vertex], zlib.crc32(b"truncate"))


def join(mesh: PolyMesh) -> SchemeResult:
    """Join (the dual of ambo): old vertices and face centres, a quad over every old edge
    (`edge`) through its two ends and the centres of the faces beside it."""
    _require_closed(mesh, "join")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    points = np.concatenate([mesh.vertices, mesh.face_centroids])
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    v = mesh.n_vertices
    quads = np.stack([cv[c], v + face[o], cv[o], v + face[c]], axis=1).reshape(-1)
    block = ("edge", np.full(topo.n_edges, 4), quads, face[c], np.zeros(topo.n_edges))
    return assemble(mesh, points, [block], zlib.crc32(b"join"))


def relax(mesh: PolyMesh, strength: float = 0.5) -> SchemeResult:
    """Plain Laplacian relaxation: every vertex moves `strength` of the way to the mean of its
    neighbours; the faces stay as they are (role `face`)."""
    _require_closed(mesh, "smooth")
    topo = mesh.topology
    from facelsys.schemes.subdivide import _vertex_sums

    mean = _vertex_sums(mesh, mesh.vertices[topo.corner_head]) / topo.vertex_valence[:, None]
    points = mesh.vertices + strength * (mean - mesh.vertices)
    block = (
        "face",
        topo.face_degree,
        mesh.corner_vertex,
        np.arange(mesh.n_faces),
        np.zeros(mesh.n_faces),
    )
    return assemble(mesh, points, [block], zlib.crc32(b"smooth"))
