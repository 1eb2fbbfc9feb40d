"""PolyMesh construction, immutability, derived topology and geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.base.errors import MeshStructureError, TopologyError
from facelsys.core import seeds
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.testing import closed_meshes

TRI = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], float)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"vertices": np.zeros((3, 2))}, "shape (V, 3)"),
        ({"vertices": np.array([["a"] * 3] * 3)}, "numbers"),
        ({"face_offsets": [1, 3]}, "start at 0"),
        ({"face_offsets": [0, 4]}, "corners"),
        ({"face_offsets": [0, 0, 3]}, "no corners"),
        ({"corner_vertex": [0, 1, 5]}, "outside 0..2"),
        ({"corner_vertex": [0, 1, -1]}, "outside 0..2"),
        ({"corner_vertex": [0.0, 1.0, 2.0]}, "integers"),
        ({"face_label": [0, 1]}, "shape (1,)"),
        ({"face_label": [3], "labels": LabelTable.default(2)}, "label table"),
        ({"face_label": [-1]}, "label table"),
        ({"face_attrs": {"gen": [1, 2]}}, "'gen' must have 1 rows"),
    ],
)
def test_construction_rejects_bad_arrays(kwargs: dict, fragment: str) -> None:
    args = {"vertices": TRI, "face_offsets": [0, 3], "corner_vertex": [0, 1, 2]} | kwargs
    with pytest.raises(MeshStructureError, match=None) as caught:
        PolyMesh(**args)
    assert fragment in str(caught.value)


def test_mesh_is_immutable() -> None:
    mesh = seeds.cube()
    with pytest.raises(ValueError):
        mesh.vertices[0, 0] = 5.0
    with pytest.raises(ValueError):
        mesh.corner_vertex[0] = 1
    with pytest.raises(AttributeError):
        mesh.vertices = np.zeros((8, 3))
    with pytest.raises(ValueError):
        mesh.topology.opposite_corner[0] = 3


def test_construction_does_not_alias_caller_arrays_writably() -> None:
    verts = seeds.cube().vertices.copy()
    mesh = PolyMesh.from_faces(verts, seeds.cube().faces())
    assert not mesh.vertices.flags.writeable


def test_labels_and_attributes_travel() -> None:
    table = LabelTable.from_names(["Body", "Spike"], [(200, 200, 200), None])
    cube = seeds.cube()
    mesh = cube.replace(
        face_label=np.array([0, 1, 0, 1, 0, 1]),
        labels=table,
        face_attrs={"generation": np.arange(6)},
    )
    assert mesh.label_counts() == {"Body": 3, "Spike": 3}
    assert mesh.face_attrs["generation"].tolist() == list(range(6))
    assert mesh.labels.colors[1] == (0xF2, 0x8E, 0x2B)
    assert mesh.face_label.dtype == np.int32


def test_cube_topology() -> None:
    mesh = seeds.cube()
    topo = mesh.topology
    assert topo.n_edges == 12
    assert topo.face_degree.tolist() == [4] * 6
    assert topo.corner_face.tolist() == np.repeat(np.arange(6), 4).tolist()
    assert topo.corner_index.tolist() == [0, 1, 2, 3] * 6
    assert topo.vertex_valence.tolist() == [3] * 8
    assert topo.edge_use_count.tolist() == [2] * 12
    assert topo.is_closed_manifold_edges


@settings(max_examples=80, deadline=None)
@given(closed_meshes())
def test_corner_topology_laws(mesh: PolyMesh) -> None:
    topo = mesh.topology
    c = np.arange(mesh.n_corners)
    cv = mesh.corner_vertex
    assert np.array_equal(topo.prev_corner[topo.next_corner], c)
    assert np.array_equal(topo.corner_face[topo.next_corner], topo.corner_face)
    opp = topo.opposite_corner
    assert np.all(opp >= 0) and np.array_equal(opp[opp], c)
    assert np.all(opp != c)
    # The opposite corner runs the same edge backwards.
    assert np.array_equal(cv[opp], topo.corner_head)
    assert np.array_equal(topo.edge_of_corner[opp], topo.edge_of_corner)
    ev = topo.edge_vertices[topo.edge_of_corner]
    assert np.array_equal(ev[:, 0], np.minimum(cv, topo.corner_head))
    assert topo.n_edges * 2 == mesh.n_corners
    # Swing stays at the vertex; orbits list each vertex's corners once, in swing order.
    assert np.array_equal(cv[topo.swing], cv)
    assert topo.pinched_vertices.tolist() == []
    offsets, neighbours = topo.vertex_graph  # every edge from both ends
    tails = np.repeat(np.arange(mesh.n_vertices), np.diff(offsets))
    both_ways = np.unique(np.concatenate([ev, ev[:, ::-1]]), axis=0)
    assert np.array_equal(np.unique(np.stack([tails, neighbours], 1), axis=0), both_ways)
    offsets, ordered = topo.vertex_corner_offsets, topo.vertex_corners
    assert np.array_equal(np.sort(ordered), c)
    assert np.array_equal(np.diff(offsets), topo.vertex_valence)
    vertex_of_slot = np.repeat(np.arange(mesh.n_vertices), np.diff(offsets))
    assert np.array_equal(cv[ordered], vertex_of_slot)
    slot = np.arange(mesh.n_corners)
    following = np.where(slot + 1 == offsets[vertex_of_slot + 1], offsets[vertex_of_slot], slot + 1)
    assert np.array_equal(topo.swing[ordered], ordered[following])


def test_vertex_orbits_run_counter_clockwise_from_outside() -> None:
    mesh = seeds.cube()
    topo = mesh.topology
    normals = mesh.face_normals
    for v in range(mesh.n_vertices):
        start, stop = topo.vertex_corner_offsets[v : v + 2]
        corners = topo.vertex_corners[start:stop]
        a, b = normals[topo.corner_face[corners[0]]], normals[topo.corner_face[corners[1]]]
        outward = mesh.vertices[v]  # the cube is centred: the vertex points outward
        assert np.dot(np.cross(a, b), outward) > 0


def test_orbits_refuse_pinched_vertices() -> None:
    import defects

    mesh = defects.cubes_sharing_vertex()
    assert mesh.topology.vertex_fan_count.max() == 2
    with pytest.raises(TopologyError):
        _ = mesh.topology.vertex_corners


def test_swing_needs_closed_edges() -> None:
    import defects

    with pytest.raises(TopologyError):
        _ = defects.open_cube().topology.swing


def test_open_and_crowded_edges_have_no_opposite() -> None:
    import defects

    topo = defects.open_cube().topology
    assert (topo.opposite_corner < 0).sum() == 4
    assert sorted(np.unique(topo.edge_use_count).tolist()) == [1, 2]


def test_geometry_of_the_cube() -> None:
    mesh = seeds.cube()
    np.testing.assert_allclose(mesh.face_areas, 1.0)
    np.testing.assert_allclose(mesh.face_sizes, 1.0)
    np.testing.assert_allclose(
        mesh.face_normals,
        [(-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)],
        atol=1e-15,
    )
    np.testing.assert_allclose(mesh.face_centroids, 0.5 * mesh.face_normals, atol=1e-15)
    assert mesh.volume == pytest.approx(1.0)
    np.testing.assert_allclose(mesh.bounds, [[-0.5] * 3, [0.5] * 3])


def test_regular_polygon_area_and_volume() -> None:
    hexagonal = seeds.prism(6)
    top = hexagonal.face_areas[1]
    edge = hexagonal.face_sizes[1]
    assert top == pytest.approx(3 * math.sqrt(3) / 2 * edge * edge)
    height = float(np.ptp(hexagonal.vertices[:, 2]))
    assert hexagonal.volume == pytest.approx(top * height)


def test_non_planar_face_area_is_the_centroid_fan() -> None:
    v = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 1), (0, 1, 0)], float)
    mesh = PolyMesh.from_faces(v, [[0, 1, 2, 3]])
    c = v.mean(axis=0)
    expected = sum(0.5 * np.linalg.norm(np.cross(v[i] - c, v[(i + 1) % 4] - c)) for i in range(4))
    # Not equal in general: the Newell vector sums the fan triangles' vector areas.
    newell = sum(np.cross(v[i] - c, v[(i + 1) % 4] - c) for i in range(4))
    assert mesh.face_areas[0] == pytest.approx(0.5 * np.linalg.norm(newell))
    assert mesh.face_areas[0] <= expected + 1e-12


@settings(max_examples=40, deadline=None)
@given(closed_meshes())
def test_volume_and_area_are_invariant_under_rigid_motion(mesh: PolyMesh) -> None:
    rotation = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)
    moved = mesh.replace(vertices=mesh.vertices @ rotation.T + 7.0)
    assert moved.volume == pytest.approx(mesh.volume, rel=1e-9)
    np.testing.assert_allclose(moved.face_areas, mesh.face_areas, rtol=1e-9, atol=1e-12)


def test_caller_arrays_cannot_reach_the_mesh() -> None:
    verts = seeds.cube().vertices.copy()
    mesh = PolyMesh.from_faces(verts, seeds.cube().faces())
    area = mesh.face_areas.copy()
    verts[:] *= 3.0
    np.testing.assert_array_equal(mesh.face_areas, area)
    np.testing.assert_array_equal(mesh.vertices, seeds.cube().vertices)


def test_label_names_must_be_identifiers() -> None:
    with pytest.raises(ValueError, match="label name 'two words'"):
        LabelTable.from_names(["two words"])


@pytest.mark.parametrize("index_type", [np.int64, np.int32])
@pytest.mark.parametrize("max_bits", [64, 30, 24])
def test_edge_key_sort_paths_agree(max_bits: int, index_type: type) -> None:
    from facelsys.core.topology import sort_edge_keys

    rng = np.random.default_rng(max_bits)
    n_vertices = 3000
    a = rng.integers(0, n_vertices, 5000)
    b = rng.integers(0, n_vertices, 5000)
    low, high = np.minimum(a, b), np.maximum(a, b)
    corners, keys = sort_edge_keys(
        low.astype(index_type), high.astype(index_type), n_vertices, max_bits=max_bits
    )
    assert keys.dtype == np.int64
    expected = low * n_vertices + high
    assert np.array_equal(np.sort(corners), np.arange(5000))
    assert np.array_equal(keys, expected[corners])
    assert np.all(np.diff(keys) >= 0)


def _general_topology(mesh: PolyMesh):
    """The same mesh's topology forced onto the general edge search (no oriented pairing)."""
    from facelsys.core.topology import Topology

    topo = Topology(mesh.face_offsets, mesh.corner_vertex, mesh.n_vertices)
    topo.__dict__["_adjacency"] = None
    return topo


@settings(max_examples=60, deadline=None)
@given(closed_meshes())
def test_oriented_pairing_agrees_with_the_general_edge_search(mesh: PolyMesh) -> None:
    fast, general = mesh.topology, _general_topology(mesh)
    assert fast._adjacency is not None
    assert fast.n_edges == general.n_edges
    names = ("edge_of_corner", "edge_corner", "edge_vertices", "opposite_corner", "swing")
    for name in (*names, "pinched_vertices"):
        assert np.array_equal(getattr(fast, name), getattr(general, name)), name


@pytest.mark.parametrize(
    "defect",
    [
        "open_cube",
        "flipped_face_cube",
        "cubes_sharing_edge",
        "duplicated_face_cube",
        "loop_edges_cube",
    ],
)
def test_broken_edges_fall_back_to_the_general_search(defect: str) -> None:
    import defects

    topo = getattr(defects, defect)().topology
    assert topo._adjacency is None
    assert not topo.is_closed_manifold_edges
    assert np.any(topo.opposite_corner < 0)


@pytest.mark.parametrize("walk_limit", [4096, 2])
def test_pinched_vertices_by_walking_agree_with_pointer_jumping(
    walk_limit: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    import defects

    from facelsys.core import topology

    monkeypatch.setattr(topology, "_MAX_WALK", walk_limit)
    pinched = defects.cubes_sharing_vertex()
    topo = pinched.topology
    assert topo.pinched_vertices.tolist() == np.flatnonzero(topo.vertex_fan_count > 1).tolist()
    assert len(topo.pinched_vertices) == 1
    for mesh in (seeds.cube(), seeds.make_seed("torus", 6, 4)):
        assert mesh.topology.pinched_vertices.tolist() == []


def _bouquet(fans: list[int]) -> PolyMesh:
    """Closed pieces that share only vertex 0, one fan of `k` corners there each: a pillow
    of two triangles (2), a tetrahedron (3) or an octahedron (4)."""
    faces: list[list[int]] = []
    n = 1
    for k in fans:
        ring = list(range(n, n + k))
        n += k
        if k == 2:
            faces += [[0, ring[0], ring[1]], [0, ring[1], ring[0]]]
        elif k == 3:
            a, b, c = ring
            faces += [[0, a, b], [0, b, c], [0, c, a], [a, c, b]]
        else:
            bottom, n = n, n + 1
            for i in range(4):
                e, f = ring[i], ring[(i + 1) % 4]
                faces += [[0, e, f], [bottom, f, e]]
    vertices = np.random.default_rng(len(fans)).normal(size=(n, 3))
    return PolyMesh.from_faces(vertices, faces)


@pytest.mark.parametrize("walk_limit", [4096, 2])
@pytest.mark.parametrize("fans", [[3], [4], [2, 2], [2, 3], [3, 3], [2, 2, 2], [2, 4], [4, 4]])
def test_pinched_vertices_of_every_fan_split(
    fans: list[int], walk_limit: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A vertex is pinched however its corners split into fans, the smallest fan of a
    valid mesh (2 corners) included."""
    from facelsys.core import topology

    monkeypatch.setattr(topology, "_MAX_WALK", walk_limit)
    topo = _bouquet(fans).topology
    assert topo.is_closed_manifold_edges
    assert topo.vertex_valence[0] == sum(fans)
    assert topo.pinched_vertices.tolist() == ([0] if len(fans) > 1 else [])
    assert topo.vertex_fan_count[0] == len(fans)


def test_a_one_corner_fan_at_a_walked_vertex_is_a_pinch() -> None:
    """A 2-gon's corner is a fan of its own: outside the validator's contract for the walk,
    yet found, whichever corner the walk starts from."""
    octahedron = seeds.make_seed("octahedron")
    vertices = np.concatenate([octahedron.vertices, [(2.0, 0.0, 0.0)]])
    mesh = PolyMesh.from_faces(vertices, [*octahedron.faces(), [0, 6]])
    assert mesh.topology.is_closed_manifold_edges
    assert mesh.topology.pinched_vertices.tolist() == [0]


@settings(max_examples=40, deadline=None)
@given(closed_meshes(), st.sampled_from([1, 7, 1 << 18]))
def test_measures_in_blocks_equal_whole_mesh_arrays(mesh: PolyMesh, block: int) -> None:
    """Blocking is invisible: every face gets the values of the whole-mesh formulas, bit for
    bit, whatever the block size (a block of quads in a mixed mesh must not take the
    quad shortcut)."""
    from facelsys.core import geometry

    measures = geometry.measure_faces(
        mesh.vertices, mesh.face_offsets, mesh.corner_vertex, block_corners=block
    )
    offsets = mesh.face_offsets
    degree = geometry.uniform_degree(offsets)
    xyz = geometry.corner_positions(mesh.vertices, mesh.corner_vertex)
    edges = geometry.edge_vectors(xyz, mesh.topology.next_corner)
    lengths = geometry.edge_lengths(edges)
    centroids = geometry.face_centroids(xyz, offsets, degree)
    newell = geometry.newell_vectors(
        xyz, edges, mesh.topology.corner_face, offsets, centroids, degree
    )
    assert np.array_equal(measures.centroids, centroids)
    assert np.array_equal(measures.newell, newell)
    assert np.array_equal(measures.perimeters, geometry.face_sums(lengths, offsets, degree))


@settings(max_examples=40, deadline=None)
@given(closed_meshes(), st.sampled_from([1, 7, 1 << 15]))
def test_solid_measures_reduce_the_face_measures(mesh: PolyMesh, block: int) -> None:
    """The validator's reductions in blocks equal the reductions of the per-face values:
    shortest edge, flattest face and bounds exactly, the volume within rounding of the sum
    order."""
    from facelsys.core import geometry

    origin = mesh.bounds.mean(axis=0)
    solid = geometry.measure_solid(
        mesh.vertices, mesh.face_offsets, mesh.corner_vertex, origin, block_corners=block
    )
    measures = mesh.face_measures
    assert np.array_equal(solid.bounds, mesh.bounds)
    assert solid.shortest_edge == mesh.corner_edge_lengths.min()
    flatness = geometry.flatness(measures.newell, measures.perimeters)
    assert solid.flattest_face == flatness.min()
    points = (
        mesh.vertices[mesh.corner_vertex[0::3]]
        if geometry.uniform_degree(mesh.face_offsets) == 3
        else measures.centroids
    )
    whole = geometry.signed_volume(points, measures.newell, origin)
    scale = np.abs(np.einsum("ij,ij->i", points - origin, measures.newell)).sum() / 6.0
    assert abs(solid.volume - whole) <= 1e-12 * scale


def test_quad_volume_shortcut_is_the_centroid_fan_volume() -> None:
    """All-quad meshes take the volume from corners 0 and 1 (c.N = (p0 + p1).N / 2 for a
    quad's diagonal-cross-product N), bent quads included."""
    from facelsys.core import geometry

    torus = seeds.make_seed("torus", 12, 8)
    bent = torus.vertices + np.random.default_rng(5).normal(scale=0.05, size=torus.vertices.shape)
    for vertices in (torus.vertices, bent):
        mesh = PolyMesh(vertices, torus.face_offsets, torus.corner_vertex)
        origin = vertices[mesh.corner_vertex[0]]
        measures = mesh.face_measures
        whole = geometry.signed_volume(measures.centroids, measures.newell, origin)
        solid = geometry.measure_solid(vertices, mesh.face_offsets, mesh.corner_vertex, origin)
        assert solid.volume == pytest.approx(whole, rel=1e-12)


def test_solid_bounds_leave_unused_vertices_out() -> None:
    import defects

    mesh = defects.unused_vertex_cube()  # a stray vertex at (9, 9, 9)
    assert np.array_equal(mesh.solid_measures.bounds, mesh.bounds)
    assert mesh.bounds.max() < 9.0


def test_replacing_labels_checks_them_and_shares_the_topology() -> None:
    """A relabelled mesh keeps the geometry arrays and derived topology of the original (no
    copy, no re-check), but its new labels and attributes are checked like a new mesh's; a
    mesh with its vertices moved keeps the topology too (`displace`), not the geometry."""
    cube = seeds.cube()
    topology = cube.topology
    relabelled = cube.replace(face_label=np.zeros(6, dtype=np.int32))
    assert relabelled.topology is topology
    assert relabelled.corner_vertex is cube.corner_vertex
    with pytest.raises(MeshStructureError, match="face_label must have shape"):
        cube.replace(face_label=np.zeros(5, dtype=np.int32))
    with pytest.raises(MeshStructureError, match="must have 6 rows"):
        cube.replace(face_attrs={"rule": np.zeros(4, dtype=np.int32)})
    cube.face_centroids  # noqa: B018 (geometry cached on the original)
    moved = cube.replace(vertices=cube.vertices + 1.0)
    assert moved.topology is topology  # connectivity alone makes it; geometry is recomputed
    assert np.array_equal(moved.face_centroids, cube.face_centroids + 1.0)
    with pytest.raises(MeshStructureError, match="outside"):
        cube.replace(corner_vertex=cube.corner_vertex + 100)


# A 32-bit word, one whose top bucket's end needs bit 32 (so a 64-bit word), a 64-bit word.
@pytest.mark.parametrize("index_bits", [13, 26, 40])
def test_bucket_order_is_the_stable_argsort(index_bits: int) -> None:
    from facelsys.core.topology import _bucket_order

    bucket = np.random.default_rng(index_bits).integers(0, 1 << 6, 5000)
    order, bounds = _bucket_order(bucket, 6, index_bits)
    assert np.array_equal(order, np.argsort(bucket, kind="stable"))
    assert np.array_equal(bounds, np.searchsorted(np.sort(bucket), np.arange(65)))
