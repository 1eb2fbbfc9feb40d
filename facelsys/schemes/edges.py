"""Schemes that work edge by edge: sqrt(3) (Conway needle), gyro (pentagonalization), chamfer
(hexagonal preservation, the dual of Loop's) and quinto (pentagon preserving).

Counts for a closed mesh (V, E, F):

- sqrt3: V + F vertices; two triangles per old edge, across it (role `edge`): 2E faces.
- pentagonal (gyro): V + 2E + F vertices; n pentagons per n-gon (role `child`): 2E faces.
- hexagonal (chamfer): V + 2E vertices; per n-gon a shrunken copy (`face`), per edge a hexagon
  (`edge`): F + E faces.
- pentagon_preserving (quinto): V + 3E vertices; per n-gon an inner n-gon (`face`) and n
  pentagons (`child`): F + 2E faces.
"""

from __future__ import annotations

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, SafeRange
from facelsys.schemes.census import Part, Parts, fixed, same, twice
from facelsys.schemes.common import edge_thirds, midpoints, require_closed, scheme_key, vertex_sums
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.specs import CHILD, EDGE, FACE, SMOOTH, SchemeSpec, ratio, register_scheme


def sqrt3(mesh: PolyMesh, smooth: float = 0.0) -> SchemeResult:
    """Kobbelt's sqrt(3) remeshing: a point per face, every old edge flipped to join the two
    face points beside it. With `smooth`, old vertices move by Kobbelt's mask
    (1 - a) v + a * mean(neighbours), a = (4 - 2 cos(2 pi / k)) / 9."""
    require_closed(mesh, "sqrt3")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    vertices = mesh.vertices
    if smooth:
        k = topo.vertex_valence.astype(np.float64)
        alpha = (4.0 - 2.0 * np.cos(2.0 * np.pi / k)) / 9.0
        mean = vertex_sums(mesh, mesh.vertices[topo.corner_head]) / k[:, None]
        vertices = (1.0 - alpha)[:, None] * mesh.vertices + alpha[:, None] * mean
    points = np.concatenate([vertices, mesh.face_centroids])
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    left, right = mesh.n_vertices + face[c], mesh.n_vertices + face[o]
    tris = np.stack(
        [np.stack([cv[c], right, left], axis=1), np.stack([cv[o], left, right], axis=1)], axis=1
    ).reshape(-1)
    e = topo.n_edges
    parents = np.stack([face[c], face[o]], axis=1).reshape(-1)
    index = np.tile([0, 1], e)
    block = ("edge", np.full(2 * e, 3), tris, parents, index)
    return assemble(mesh, points, [block], scheme_key("sqrt3"))


register_scheme(
    SchemeSpec(
        "sqrt3",
        "two triangles per old edge",
        (SMOOTH,),
        (EDGE,),
        sqrt3,
        Parts(
            (Part("edge", "side", fixed(3)),),
            (Part("vertex", "vertex", same), Part("face", "face", twice)),
        ),
        conway="n",
        aliases=("needle", "root3"),  # Conway's; TopMod's "Root-3"
    )
)


def pentagonal(mesh: PolyMesh, offset: float = 0.0) -> SchemeResult:
    """Gyro: every edge in thirds, a point per face; per corner i the pentagon
    (centre, B_{i-1}, p_i, A_i, B_i), A_i and B_i the thirds of edge i near p_i and p_{i+1}.

    Each third point B_i is a spoke end of one face (the face whose edge i runs towards it)
    and the straight corner A of the face across. `offset` (TopMod's pentagonalization
    offset, `pentagonalSubdivide` in DLFLSubdiv.cc) moves every spoke end that fraction of the
    way to its own face's centroid, B += offset (c - B): the face across gets a real corner
    instead of a 180-degree one (whose triangulation has a zero-area triangle)."""
    require_closed(mesh, "pentagonal")
    topo = mesh.topology
    v, e = mesh.n_vertices, topo.n_edges
    thirds, near_tail, near_head = edge_thirds(mesh, 1.0 / 3.0)
    if offset:
        # Every third point is near the head of exactly one corner's edge: that corner's face
        # owns it as a spoke end.
        owner = np.empty(2 * e, dtype=np.int64)
        owner[near_head] = topo.corner_face
        thirds += offset * (mesh.face_centroids[owner] - thirds)
    points = np.concatenate([mesh.vertices, thirds, mesh.face_centroids])
    centre = v + 2 * e + topo.corner_face
    a, b = v + near_tail, v + near_head
    prev = topo.prev_corner
    pentagons = np.stack([centre, b[prev], mesh.corner_vertex, a, b], axis=1).reshape(-1)
    block = ("child", np.full(mesh.n_corners, 5), pentagons, topo.corner_face, topo.corner_index)
    return assemble(mesh, points, [block], scheme_key("pentagonal"))


register_scheme(
    SchemeSpec(
        "pentagonal",
        "pentagonalization: n pentagons per face",
        (
            ParamSpec(
                "offset",
                "move each spoke's end this fraction of the way to its face's centroid, so "
                "no pentagon has a straight corner (TopMod's offset)",
                0.0,
                "0 (straight corners at the edge thirds)",
                0.0,
                1.0,
                high_open=True,
                safe=SafeRange(0.0, 0.5),
            ),
        ),
        (CHILD,),
        pentagonal,
        Parts(
            (Part("child", "corner", fixed(5)),),
            (
                Part("vertex", "vertex", same),
                Part("edge", "edge", fixed(3), 2),
                Part("face", "face", same),
            ),
        ),
        conway="g",
        aliases=("gyro", "pentagonalization"),  # Conway's; the paper's and TopMod's
    )
)


def hexagonal(mesh: PolyMesh, ratio: float = 1.0 / 3.0) -> SchemeResult:
    """Chamfer: old vertices stay; a point per corner at `ratio` of the way to its centroid;
    each face's copy on its corner points, and a hexagon over every old edge."""
    require_closed(mesh, "hexagonal")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    p = mesh.vertices[cv]
    inner = p + ratio * (mesh.face_centroids[face] - p)
    points = np.concatenate([mesh.vertices, inner])
    v = mesh.n_vertices
    own = ("face", topo.face_degree, v + np.arange(mesh.n_corners), np.arange(mesh.n_faces),
           np.zeros(mesh.n_faces))  # fmt: skip
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    nxt = topo.next_corner
    hexagons = np.stack([cv[c], v + nxt[o], v + o, cv[o], v + nxt[c], v + c], axis=1).reshape(-1)
    edge = ("edge", np.full(topo.n_edges, 6), hexagons, face[c], np.zeros(topo.n_edges))
    return assemble(mesh, points, [own, edge], scheme_key("hexagonal"))


register_scheme(
    SchemeSpec(
        "hexagonal",
        "dual of Loop: face + edge hexagons",
        (ratio("corner points this far towards the centroid", 1.0 / 3.0, "1/3"),),
        (FACE, EDGE),
        hexagonal,
        Parts(
            (Part("face", "face", same), Part("edge", "edge", fixed(6))),
            (Part("vertex", "vertex", same), Part("corner", "corner", fixed(3))),
        ),
        conway="c",
        aliases=("chamfer",),
    )
)


def pentagon_preserving(mesh: PolyMesh, ratio: float = 0.5) -> SchemeResult:
    """Quinto: edge midpoints and, per corner, a point `ratio` of the way from its edge's
    midpoint to the centroid; an inner n-gon on those and a pentagon at every corner."""
    require_closed(mesh, "pentagon_preserving")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    v, e = mesh.n_vertices, topo.n_edges
    mid = midpoints(mesh)
    at_mid = mid[topo.edge_of_corner]
    inner = at_mid + ratio * (mesh.face_centroids[face] - at_mid)
    points = np.concatenate([mesh.vertices, mid, inner])
    m = v + topo.edge_of_corner
    q = v + e + np.arange(mesh.n_corners)
    prev = topo.prev_corner
    own = ("face", topo.face_degree, q, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    pentagons = np.stack([m[prev], cv, m, q, q[prev]], axis=1).reshape(-1)
    child = ("child", np.full(mesh.n_corners, 5), pentagons, face, topo.corner_index)
    return assemble(mesh, points, [own, child], scheme_key("pentagon_preserving"))


register_scheme(
    SchemeSpec(
        "pentagon_preserving",
        "face + n pentagons",
        (ratio("inner points this far from the edge midpoints to the centroid", 0.5, "1/2"),),
        (FACE, CHILD),
        pentagon_preserving,
        Parts(
            (Part("face", "face", same), Part("child", "corner", fixed(5))),
            (
                Part("vertex", "vertex", same),
                Part("edge", "edge", fixed(4)),
                Part("corner", "corner", fixed(3)),
            ),
        ),
        conway="q",
        aliases=("quinto",),
    )
)


def propeller(mesh: PolyMesh) -> SchemeResult:
    """Propeller: edges in thirds; per n-gon a central n-gon through the third points nearest
    each edge's start (`face`, turned against the old one) and a blade quad at every corner
    (`child`): V + 2E vertices, F + 2E faces."""
    require_closed(mesh, "propeller")
    topo = mesh.topology
    v = mesh.n_vertices
    thirds, near_tail, near_head = edge_thirds(mesh, 1.0 / 3.0)
    points = np.concatenate([mesh.vertices, thirds])
    a, b = v + near_tail, v + near_head
    prev = topo.prev_corner
    centre = ("face", topo.face_degree, a, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    blades = np.stack([mesh.corner_vertex, a, a[prev], b[prev]], axis=1).reshape(-1)
    child = ("child", np.full(mesh.n_corners, 4), blades, topo.corner_face, topo.corner_index)
    return assemble(mesh, points, [centre, child], scheme_key("propeller"))


register_scheme(
    SchemeSpec(
        "propeller",
        "a turned central face and a blade quad per corner",
        (),
        (FACE, CHILD),
        propeller,
        Parts(
            (Part("face", "face", same), Part("child", "corner", fixed(4))),
            (Part("vertex", "vertex", same), Part("edge", "edge", fixed(4), 2)),
        ),
        conway="p",
    )
)


def whirl(mesh: PolyMesh, ratio: float = 1.0 / 3.0) -> SchemeResult:
    """Whirl: gyro with its centre opened into a turned n-gon (`face`); per corner i the
    hexagon (q_{i-1}, B_{i-1}, p_i, A_i, B_i, q_i) (`child`), q_i a point `ratio` of the way
    from B_i to the centroid: V + 4E vertices, F + 2E faces."""
    require_closed(mesh, "whirl")
    topo = mesh.topology
    v, e = mesh.n_vertices, topo.n_edges
    thirds, near_tail, near_head = edge_thirds(mesh, 1.0 / 3.0)
    b_points = thirds[near_head]
    inner = b_points + ratio * (mesh.face_centroids[topo.corner_face] - b_points)
    points = np.concatenate([mesh.vertices, thirds, inner])
    a, b = v + near_tail, v + near_head
    q = v + 2 * e + np.arange(mesh.n_corners)
    prev = topo.prev_corner
    centre = ("face", topo.face_degree, q, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    hexagons = np.stack([q[prev], b[prev], mesh.corner_vertex, a, b, q], axis=1).reshape(-1)
    child = ("child", np.full(mesh.n_corners, 6), hexagons, topo.corner_face, topo.corner_index)
    return assemble(mesh, points, [centre, child], scheme_key("whirl"))


register_scheme(
    SchemeSpec(
        "whirl",
        "a turned central face and a hexagon per corner",
        (ratio("inner points this far towards the centre", 1.0 / 3.0, "1/3"),),
        (FACE, CHILD),
        whirl,
        Parts(
            (Part("face", "face", same), Part("child", "corner", fixed(6))),
            (
                Part("vertex", "vertex", same),
                Part("edge", "edge", fixed(3), 2),
                Part("corner", "corner", fixed(3)),
            ),
        ),
        conway="w",
    )
)
