"""Dual-type schemes built on vertex orbits: dual, kis, ambo (the paper's Simplest), corner
cutting (Doo-Sabin's remeshing, Conway's expand), honeycomb, snub, truncation, join and plain
relaxation. Counts for a closed mesh (V, E, F):

- dual: F vertices, one face per old vertex (role `vertex`): V faces.
- kis: V + F vertices; n triangles per n-gon (role `child`): 2E faces.
- ambo / simplest: E vertices (edge midpoints); per old face its midpoint polygon (`face`), per
  old vertex the polygon of its edges' midpoints (`vertex`): F + V faces.
- corner_cutting: 2E vertices (corner points); per old face a shrunken copy (`face`), per old
  edge a quad (`edge`), per old vertex a polygon (`vertex`): F + E + V faces.
"""

from __future__ import annotations

import zlib
from collections import defaultdict

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.lang.specs import ParamSpec, SafeRange
from facelsys.ops.placement import doo_sabin_weights, per_degree_mix
from facelsys.ops.selection import Selection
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
from facelsys.schemes.common import (
    dual_faces,
    edge_thirds,
    midpoints,
    require_closed,
    vertex_block,
    vertex_sums,
)
from facelsys.schemes.dualize import dual
from facelsys.schemes.edges import pentagonal
from facelsys.schemes.result import SchemeResult, assemble
from facelsys.schemes.specs import (
    CHILD,
    DEGREE,
    EDGE,
    FACE,
    SMOOTH,
    VALENCE,
    VERTEX,
    SchemeSpec,
    ratio,
    register_scheme,
)

register_scheme(
    SchemeSpec(
        "dual",
        "one face per old vertex",
        (),
        (VERTEX,),
        dual,
        Parts((Part("vertex", "vertex", same),), (Part("face", "face", same),)),
        conway="d",
        dualize=False,  # d d d is d
    )
)


def kis(mesh: PolyMesh, height: float = 0.0, degree: float = 0.0) -> SchemeResult:
    """Kis: every n-gon becomes n triangles around a new vertex at its centroid, raised by
    `height` times the face size along its normal. `degree` k > 0 kisses only the k-gons
    (Conway's k4 = degree 4); the other faces stay (role `face`)."""
    require_closed(mesh, "kis")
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


def _kis_at(degree: int, faces: Hist, valence: Hist | None, vertices: float) -> Made:
    """Kis on the `degree`-gons only; the other faces stay (role `face`). An old vertex gains
    an edge per selected face around it: known only when all faces or none are selected."""
    out = Made(defaultdict(list), [], [])
    for n in faces:
        if n != degree:
            out.per_face[n].append(("face", n, 1.0, 0))
        else:
            out.per_face[n] += [("child", 3, 1.0, i) for i in range(n)]
    selected = faces.get(degree, 0.0)
    out.kinds += selected_faces_vertices(degree, selected, faces, valence, vertices, out)
    out.kinds.append(("face", degree, selected))
    return out


def _kis_layout(el: Elements, degree: int) -> Layout:
    """The child triangles of the chosen faces' corners, then the faces kept; the old
    vertices (each one edge more per chosen face around it), then one apex per chosen face."""
    chosen = el.face_degree == degree
    corners = int(el.face_degree[chosen].sum())
    return Layout(
        (Run("child", np.full(corners, 3)), Run("face", el.face_degree[~chosen])),
        (
            Run("vertex", el.valence + el.faces_around(chosen)),
            Run("face", np.full(int(chosen.sum()), degree)),
        ),
    )


register_scheme(
    SchemeSpec(
        "kis",
        "a triangle fan on every face (or on the k-gons only)",
        (
            ParamSpec(
                "height",
                "apex lift in units of the face size",
                0.0,
                "0",
                safe=SafeRange(-0.5, 0.5),
            ),
            DEGREE,
        ),
        (CHILD, FACE),
        kis,
        Parts(
            (Part("child", "corner", fixed(3)),),
            (Part("vertex", "vertex", twice), Part("face", "face", same)),
            Selective(_kis_at, _kis_layout, ("child", "face"), ("vertex", "face")),
        ),
        conway="k",
    )
)


def ambo(mesh: PolyMesh) -> SchemeResult:
    """Ambo (rectification), the paper's Simplest scheme: edge midpoints, each face's midpoint
    polygon and each vertex's."""
    require_closed(mesh, "ambo")
    topo = mesh.topology
    mid = topo.edge_of_corner
    face = ("face", topo.face_degree, mid, np.arange(mesh.n_faces), np.zeros(mesh.n_faces))
    return assemble(mesh, midpoints(mesh), [face, vertex_block(mesh, mid)], zlib.crc32(b"ambo"))


register_scheme(
    SchemeSpec(
        "ambo",
        "midpoint faces: face on midpoints + vertex faces",
        (),
        (FACE, VERTEX),
        ambo,
        Parts(
            (Part("face", "face", same), Part("vertex", "vertex", same)),
            (Part("edge", "edge", fixed(4)),),
        ),
        conway="a",
        aliases=("simplest",),
    )
)


def corner_cutting(mesh: PolyMesh, smooth: float = 0.0, ratio: float = 0.25) -> SchemeResult:
    """Corner cutting: a point per corner at `ratio` of the way to its face centroid (with
    `smooth`, Doo-Sabin's weights instead); the face's copy, a quad per edge, a polygon per
    vertex."""
    require_closed(mesh, "corner_cutting")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    if smooth:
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
    vertex = vertex_block(mesh, np.arange(mesh.n_corners))
    return assemble(mesh, points, [own, edge, vertex], zlib.crc32(b"corner_cutting"))


register_scheme(
    SchemeSpec(
        "corner_cutting",
        "Doo-Sabin: face, edge quads and vertex faces",
        (SMOOTH, ratio("corner points at v + ratio (c - v)", 0.25, "1/4")),
        (FACE, EDGE, VERTEX),
        corner_cutting,
        Parts(
            (
                Part("face", "face", same),
                Part("edge", "edge", fixed(4)),
                Part("vertex", "vertex", same),
            ),
            (Part("corner", "corner", fixed(4)),),
        ),
        conway="e",
        aliases=("expand",),
    )
)


def honeycomb(mesh: PolyMesh) -> SchemeResult:
    """Honeycomb (Conway zip, the dual of kis): each old face shrinks to an n-gon (`face`) and
    every old vertex of valence k becomes a 2k-gon (`vertex`); all vertices end 3-valent."""
    require_closed(mesh, "honeycomb")
    inner = kis(mesh)
    role = np.where(np.arange(inner.mesh.n_vertices) < mesh.n_vertices, "vertex", "face")
    return dual_faces(mesh, inner, role, b"honeycomb")


register_scheme(
    SchemeSpec(
        "honeycomb",
        "dual of sqrt3: face + vertex 2k-gons",
        (),
        (FACE, VERTEX),
        honeycomb,
        Parts(
            (Part("vertex", "vertex", twice), Part("face", "face", same)),
            (Part("corner", "corner", fixed(3)),),
        ),
        conway="z",
        aliases=("zip",),
    )
)


def snub(mesh: PolyMesh) -> SchemeResult:
    """Snub (the dual of gyro): a face per old face (`face`), per old vertex (`vertex`), and two
    triangles per old edge (`edge`); all vertices end 5-valent. Its lineage key is
    `dual_pentagonal`, its name before the registry (which keeps programs' outputs)."""
    require_closed(mesh, "snub")
    inner = pentagonal(mesh)
    ids = np.arange(inner.mesh.n_vertices)
    v, e = mesh.n_vertices, mesh.n_edges
    role = np.where(ids < v, "vertex", np.where(ids < v + 2 * e, "edge", "face"))
    return dual_faces(mesh, inner, role, b"dual_pentagonal")


register_scheme(
    SchemeSpec(
        "snub",
        "face + vertex faces + two triangles per edge",
        (),
        (FACE, VERTEX, EDGE),
        snub,
        Parts(
            (
                Part("vertex", "vertex", same),
                Part("edge", "edge", fixed(3), 2),
                Part("face", "face", same),
            ),
            (Part("corner", "edge", fixed(5), 2),),
        ),
        conway="s",
        key="dual_pentagonal",
    )
)


def truncate(mesh: PolyMesh, ratio: float = 1.0 / 3.0, degree: float = 0.0) -> SchemeResult:
    """Truncation: every corner cut off at `ratio` along its edges; each n-gon becomes a
    2n-gon (`face`) and each vertex of valence k a k-gon (`vertex`). `degree` k > 0 cuts only
    the vertices of valence k (Conway's t3 = degree 3): an n-gon gains one corner per cut
    corner, the other vertices stay."""
    require_closed(mesh, "truncate")
    topo = mesh.topology
    cv = mesh.corner_vertex
    cut = topo.vertex_valence == degree if degree else np.ones(mesh.n_vertices, dtype=bool)
    points, near_tail, near_head = edge_thirds(mesh, ratio)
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
    vertex = vertex_block(mesh, point_id[near_tail], chosen=None if not degree else cut)
    return assemble(mesh, vertices, [face, vertex], zlib.crc32(b"truncate"))


def _truncate_at(degree: int, faces: Hist, valence: Hist | None, vertices: float) -> Made | None:
    """Truncate at the `degree`-valent vertices only: a vertex face each (degree `degree`),
    every face one corner more per cut corner, `degree` points per cut vertex. Which faces
    have cut corners is known only when all vertices or none are cut."""
    if valence is None:
        return None
    cut = valence.get(degree, 0.0)
    total = sum(valence.values())
    corners = sum(n * c for n, c in faces.items())
    share = degree * cut / corners if corners else 0.0  # of the corners, those at cut vertices
    out = Made(defaultdict(list), [], [], exact_degrees=cut in (0.0, total))
    for n in faces:
        out.per_face[n].append(("face", n + round(n * share), 1.0, 0))
    out.shared.append(("vertex", degree, cut, 0))
    out.kinds = [("vertex", k, c) for k, c in valence.items() if k != degree]
    out.kinds.append(("edge", 3, degree * cut))
    return out


def _truncate_layout(el: Elements, degree: int) -> Layout:
    """Every face (one corner more per cut corner), then a face per cut vertex; the vertices
    not cut, then `degree` points per cut vertex."""
    cut = el.valence == degree
    gained = np.bincount(el.corner_face, cut[el.corner_vertex], minlength=len(el.face_degree))
    return Layout(
        (
            Run("face", el.face_degree + gained.astype(np.int64)),
            Run("vertex", np.full(int(cut.sum()), degree)),
        ),
        (Run("vertex", el.valence[~cut]), Run("edge", np.full(degree * int(cut.sum()), 3))),
    )


register_scheme(
    SchemeSpec(
        "truncate",
        "corners cut off: 2n-gons and vertex k-gons (or at the k-valent vertices only)",
        (ratio("cut at this fraction of each edge", 1.0 / 3.0, "1/3", high=0.5), VALENCE),
        (FACE, VERTEX),
        truncate,
        Parts(
            (Part("face", "face", twice), Part("vertex", "vertex", same)),
            (Part("edge", "edge", fixed(3), 2),),
            Selective(_truncate_at, _truncate_layout, ("face", "vertex"), ("vertex", "edge")),
        ),
        conway="t",
        aliases=("vertex_truncation",),  # TopMod's "Vertex Truncation"
    )
)


def join(mesh: PolyMesh) -> SchemeResult:
    """Join (the dual of ambo): old vertices and face centres, a quad over every old edge
    (`edge`) through its two ends and the centres of the faces beside it."""
    require_closed(mesh, "join")
    topo = mesh.topology
    cv, face = mesh.corner_vertex, topo.corner_face
    points = np.concatenate([mesh.vertices, mesh.face_centroids])
    c = topo.edge_corner
    o = topo.opposite_corner[c]
    v = mesh.n_vertices
    quads = np.stack([cv[c], v + face[o], cv[o], v + face[c]], axis=1).reshape(-1)
    block = ("edge", np.full(topo.n_edges, 4), quads, face[c], np.zeros(topo.n_edges))
    return assemble(mesh, points, [block], zlib.crc32(b"join"))


register_scheme(
    SchemeSpec(
        "join",
        "dual of ambo: a quad over every edge",
        (),
        (EDGE,),
        join,
        Parts(
            (Part("edge", "edge", fixed(4)),),
            (Part("vertex", "vertex", same), Part("face", "face", same)),
        ),
        conway="j",
    )
)


def relax(mesh: PolyMesh, strength: float = 0.5) -> SchemeResult:
    """Plain Laplacian relaxation: every vertex moves `strength` of the way to the mean of its
    neighbours; the faces stay as they are (role `face`)."""
    require_closed(mesh, "smooth")
    topo = mesh.topology
    mean = vertex_sums(mesh, mesh.vertices[topo.corner_head]) / topo.vertex_valence[:, None]
    points = mesh.vertices + strength * (mean - mesh.vertices)
    block = (
        "face",
        topo.face_degree,
        mesh.corner_vertex,
        np.arange(mesh.n_faces),
        np.zeros(mesh.n_faces),
    )
    return assemble(mesh, points, [block], zlib.crc32(b"smooth"))


register_scheme(
    SchemeSpec(
        "smooth",
        "plain relaxation of vertex positions",
        (
            ParamSpec(
                "strength",
                "fraction of the way to the neighbours' mean",
                0.5,
                "1/2",
                0.0,
                1.0,
                True,
                safe=SafeRange(0.1, 1.0),
            ),
        ),
        (FACE,),
        relax,
        Parts((Part("face", "face", same),), (Part("vertex", "vertex", same),)),
    )
)
