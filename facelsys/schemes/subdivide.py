"""Face-preserving and quadrilateral remeshing schemes: Loop-style, Catmull-Clark (vertex
insertion) and checkerboard (the paper's Menger-sponge scheme, section 3.4).

Each is a few gathers over corner, edge and face indices: new vertices are laid out as old
vertices, then per-edge points, then per-face or per-corner points; new faces are built per old
corner, so every face's patch follows its corners. Counts for a closed mesh (V, E, F):

- loop_style: V + E vertices; per n-gon a central n-gon (role `face`) and n corner triangles
  (role `corner`, i at old corner i): F + 2E faces.
- catmull_clark: V + E + F vertices; per n-gon n quads (role `child`, i at old corner i): 2E.
- checkerboard: V + 4E vertices; per n-gon a shrunken n-gon (`face`), n edge quads (`edge`, i on
  old edge i) and n corner quads (`corner`): F + 4E faces; on a quad, its 3 x 3 grid.
"""

from __future__ import annotations

import numpy as np

from facelsys.base.errors import TopologyError
from facelsys.core import geometry
from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, SafeRange
from facelsys.schemes.census import Part, Parts, fixed, same
from facelsys.schemes.common import (
    corner_arrays,
    midpoints,
    require_closed,
    scheme_key,
    vertex_sums,
)
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.specs import CHILD, CORNER, EDGE, FACE, SMOOTH, SchemeSpec, register_scheme


def loop_style(mesh: PolyMesh, smooth: float = 0.0, length: float = 1.0) -> SchemeResult:
    """Loop's remeshing on any polygons: edge midpoints, a central face on them, a triangle at
    every corner. `smooth` (triangle meshes only) applies Loop's masks (Loop's beta).

    `length` (TopMod's Loop-style length, `loopStyleSubdivide` in DLFLSubdiv.cc) keeps that
    much of each old vertex: v' = length v + (1 - length) m, m the mean of the new points on
    its edges (their midpoints; with `smooth`, Loop's edge points). 1 leaves it in place, 0
    pulls it into the plane of its edge points, so the corner triangles shrink."""
    require_closed(mesh, "loop_style")
    topo = mesh.topology
    cv, edge, prev, face, index = corner_arrays(mesh)
    v = mesh.n_vertices
    if smooth:
        if np.any(topo.face_degree != 3):
            raise TopologyError("loop_style(smooth: true) needs a triangle mesh")
        old, edge_points = _loop_vertices(mesh), _loop_edge_points(mesh)
    else:
        old, edge_points = mesh.vertices, midpoints(mesh)
    if length != 1.0:
        # Each old vertex's edges, once each: the edges its corners start (closed mesh).
        around = vertex_sums(mesh, edge_points[edge]) / topo.vertex_valence[:, None]
        old = length * old + (1.0 - length) * around
    vertices = np.concatenate([old, edge_points])
    mid = v + edge
    centre = ("face", topo.face_degree, mid, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    corners = np.stack([cv, mid, mid[prev]], axis=1).reshape(-1)
    corner = ("corner", np.full(mesh.n_corners, 3), corners, face, index)
    return assemble(mesh, vertices, [centre, corner], scheme_key("loop_style"))


register_scheme(
    SchemeSpec(
        "loop_style",
        "central face on edge midpoints + a triangle at each corner",
        (
            SMOOTH,
            ParamSpec(
                "length",
                "how much of each old vertex stays: v' = length v + (1 - length) (mean of "
                "the new points on its edges), TopMod's Loop-style length",
                1.0,
                "1 (old vertices stay)",
                0.0,
                1.0,
                safe=SafeRange(0.2, 1.0),
            ),
        ),
        (FACE, CORNER),
        loop_style,
        Parts(
            (Part("face", "face", same), Part("corner", "corner", fixed(3))),
            (Part("vertex", "vertex", same), Part("edge", "edge", fixed(6))),
        ),
        conway="u",
        aliases=("loop",),  # the paper's "Loop style remeshing", "Loop remeshing scheme"
    )
)


def _loop_edge_points(mesh: PolyMesh) -> np.ndarray:
    topo = mesh.topology
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    cv = mesh.corner_vertex
    a, b = mesh.vertices[cv[c]], mesh.vertices[cv[o]]
    left, right = mesh.vertices[cv[topo.prev_corner[c]]], mesh.vertices[cv[topo.prev_corner[o]]]
    return 0.375 * (a + b) + 0.125 * (left + right)


def _loop_vertices(mesh: PolyMesh) -> np.ndarray:
    topo = mesh.topology
    k = topo.vertex_valence.astype(np.float64)
    # Loop's beta = (5/8 - (3/8 + cos(2 pi / k) / 4)^2) / k.
    beta = (40.0 - (2.0 * np.cos(2.0 * np.pi / k) + 3.0) ** 2) / (64.0 * k)
    neighbours = vertex_sums(mesh, mesh.vertices[topo.corner_head])
    return (1.0 - k * beta)[:, None] * mesh.vertices + beta[:, None] * neighbours


def catmull_clark(mesh: PolyMesh, smooth: float = 0.0) -> SchemeResult:
    """Vertex insertion: a point per edge and per face, n quads per n-gon. With `smooth`, the
    Catmull-Clark masks: face point the centroid, edge point (a + b + f_l + f_r) / 4, vertex
    ((k - 2) v + (sum of neighbours + sum of face points) / k) / k.

    Positions are computed one coordinate at a time on contiguous rows (the corner positions
    the centroids already needed), written straight into the output array."""
    require_closed(mesh, "catmull_clark")
    topo = mesh.topology
    v, e = mesh.n_vertices, topo.n_edges
    face = topo.corner_face
    vertices = np.empty((v + e + mesh.n_faces, 3))
    xyz = mesh.corner_positions  # (3, C)
    # Face points: the centroids, per coordinate from the corner rows (the same values as
    # PolyMesh.face_centroids, without its other per-face measures).
    count = topo.face_degree
    centroids = [
        geometry.face_sums(xyz[k], mesh.face_offsets, topo.uniform_degree) / count for k in range(3)
    ]
    for k in range(3):
        vertices[v + e :, k] = centroids[k]
    c = topo.edge_corner
    o = topo.opposite_corner[c]  # c runs from one end of its edge, o from the other
    if smooth:
        left, right = face[c], face[o]
        valence = topo.vertex_valence.astype(np.float64)
        for k in range(3):
            centroid = centroids[k]
            ends = xyz[k][c] + xyz[k][o]
            vertices[v : v + e, k] = 0.25 * (ends + centroid[left] + centroid[right])
            # Per corner, its edge's far end plus its face point, summed around each vertex.
            around = topo.step_within_faces(xyz[k], 1) + centroid[face]
            total = np.bincount(mesh.corner_vertex, around, minlength=v)
            vertices[:v, k] = ((valence - 2.0) * mesh.vertices[:, k] + total / valence) / valence
    else:
        vertices[:v] = mesh.vertices
        for k in range(3):
            vertices[v : v + e, k] = 0.5 * (xyz[k][c] + xyz[k][o])
    quads = np.empty((mesh.n_corners, 4), dtype=np.int64)
    quads[:, 0] = mesh.corner_vertex
    edge_point = topo.edge_of_corner + v
    quads[:, 1] = edge_point
    np.add(face, v + e, out=quads[:, 2])
    quads[:, 3] = topo.step_within_faces(edge_point, -1)
    child = ("child", 4, quads.reshape(-1), face, topo.corner_index)
    return assemble(mesh, vertices, [child], scheme_key("catmull_clark"))


register_scheme(
    SchemeSpec(
        "catmull_clark",
        "vertex insertion: n quads per face",
        (SMOOTH,),
        (CHILD,),
        catmull_clark,
        Parts(
            (Part("child", "corner", fixed(4)),),
            (
                Part("vertex", "vertex", same),
                Part("edge", "edge", fixed(4)),
                Part("face", "face", same),
            ),
        ),
        conway="o",
        # Conway's; the paper's "vertex insertion"; TopMod's "Linear Vertex Insertion"
        aliases=("ortho", "vertex_insertion", "linear_vertex_insertion"),
    )
)


def checkerboard(mesh: PolyMesh, thickness: float = 1.0 / 3.0) -> SchemeResult:
    """The checkerboard scheme: two points on every edge at `thickness` from its ends, an
    inner point per corner at 2 * thickness of the way to the centroid; per n-gon a shrunken
    copy, n edge quads and n corner quads (on a quad with thickness 1/3, its 3 x 3 grid)."""
    require_closed(mesh, "checkerboard")
    if not 0.0 < thickness < 0.5:
        raise ValueError(f"checkerboard: thickness must lie in (0, 0.5), got {thickness}")
    topo = mesh.topology
    cv, edge, prev, face, index = corner_arrays(mesh)
    v, e = mesh.n_vertices, topo.n_edges
    ends = topo.edge_vertices
    a, b = mesh.vertices[ends[:, 0]], mesh.vertices[ends[:, 1]]
    edge_points = np.stack([a + thickness * (b - a), b + thickness * (a - b)], axis=1)
    centroid = mesh.face_centroids[face]
    p = mesh.vertices[cv]
    inner_points = p + 2.0 * thickness * (centroid - p)
    vertices = np.concatenate([mesh.vertices, edge_points.reshape(-1, 3), inner_points])
    from_low = cv == ends[edge, 0]  # does the corner's edge run from its low vertex?
    near_tail = v + 2 * edge + np.where(from_low, 0, 1)
    near_head = v + 2 * edge + np.where(from_low, 1, 0)
    inner = v + 2 * e + np.arange(mesh.n_corners)
    nxt = topo.next_corner
    centre = ("face", topo.face_degree, inner, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    edge_quads = np.stack([near_tail, near_head, inner[nxt], inner], axis=1).reshape(-1)
    corner_quads = np.stack([cv, near_tail, inner, near_head[prev]], axis=1).reshape(-1)
    blocks = [
        centre,
        ("edge", np.full(mesh.n_corners, 4), edge_quads, face, index),
        ("corner", np.full(mesh.n_corners, 4), corner_quads, face, index),
    ]
    return assemble(mesh, vertices, blocks, scheme_key("checkerboard"))


register_scheme(
    SchemeSpec(
        "checkerboard",
        "face + edge quads + corner quads (Menger look-alikes)",
        (
            ParamSpec(
                "thickness",
                "width of the edge and corner bands",
                1.0 / 3.0,
                "1/3",
                0.0,
                0.5,
                True,
                True,
                safe=SafeRange(0.1, 0.45),
            ),
        ),
        (FACE, EDGE, CORNER),
        checkerboard,
        Parts(
            (
                Part("face", "face", same),
                Part("edge", "corner", fixed(4)),
                Part("corner", "corner", fixed(4)),
            ),
            (
                Part("vertex", "vertex", same),
                Part("edge", "edge", fixed(4), 2),
                Part("corner", "corner", fixed(4)),
            ),
        ),
    )
)
