"""The numpy connected components (and the vertex adjacency) against scipy as an oracle.

The validator finds components without scipy.sparse.csgraph (it costs start-up); these tests
check that the labels are the ones scipy's `connected_components` gives, numbering and dtype
alike, and that the vertex adjacency is the CSR scipy's conversion gives."""

from __future__ import annotations

import time

import numpy as np
import pytest

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.core.topology import connected_roots, index_type, label_components
from facelsys.core.validate_checks import component_labels

sparse = pytest.importorskip("scipy.sparse")
csgraph = pytest.importorskip("scipy.sparse.csgraph")


def scipy_labels(n: int, u: np.ndarray, v: np.ndarray) -> tuple[int, np.ndarray]:
    graph = sparse.csr_matrix((np.ones(len(u), np.int8), (u, v)), shape=(n, n))
    return csgraph.connected_components(graph, directed=False)


def ours(n: int, u: np.ndarray, v: np.ndarray) -> tuple[int, np.ndarray]:
    return label_components(connected_roots(n, u, v))


def random_graph(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    return rng.integers(0, n, m), rng.integers(0, n, m)


@pytest.mark.parametrize("seed", range(40))
def test_components_match_scipy_on_random_graphs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3000))
    # from almost no edges (mostly isolated nodes, many components) to one piece
    m = int(rng.integers(0, 2 * n))
    u, v = random_graph(rng, n, m)
    count, labels = ours(n, u, v)
    expected_count, expected = scipy_labels(n, u, v)
    assert count == expected_count
    np.testing.assert_array_equal(labels, expected)
    assert labels.dtype == expected.dtype


@pytest.mark.parametrize(
    "shape", ["path", "reversed path", "shuffled path", "star", "reversed star", "cycles", "none"]
)
def test_components_match_scipy_on_structured_graphs(shape: str) -> None:
    rng = np.random.default_rng(7)
    n = 5000
    nodes = np.arange(n)
    if shape in ("path", "reversed path", "shuffled path"):
        order = {"path": nodes, "reversed path": nodes[::-1], "shuffled path": rng.permutation(n)}
        u, v = order[shape][:-1], order[shape][1:]
    elif shape in ("star", "reversed star"):
        center = 0 if shape == "star" else n - 1
        u, v = np.full(n, center), rng.permutation(n)
    elif shape == "cycles":  # many components, interleaved numbering
        perm = rng.permutation(n)
        u = perm
        v = np.roll(perm.reshape(50, -1), 1, axis=1).ravel()
    else:
        u = v = np.zeros(0, np.int64)
    count, labels = ours(n, u, v)
    expected_count, expected = scipy_labels(n, u, v)
    assert count == expected_count
    np.testing.assert_array_equal(labels, expected)


def test_no_nodes() -> None:
    count, labels = ours(0, np.zeros(0, np.int64), np.zeros(0, np.int64))
    assert count == 0 and len(labels) == 0


@pytest.mark.parametrize("n", [1_000_000])
def test_long_paths_take_few_rounds(n: int) -> None:
    """A path is the longest chain for label propagation; pointer jumping keeps it to
    O(log n) whole-array passes in any numbering."""
    rng = np.random.default_rng(3)
    for order in (np.arange(n), np.arange(n)[::-1], rng.permutation(n)):
        start = time.perf_counter()
        count, labels = ours(n, order[:-1], order[1:])
        elapsed = time.perf_counter() - start
        assert count == 1 and not labels.any()
        assert elapsed < 10.0  # linear rounds would take minutes


def scipy_adjacency(mesh: PolyMesh) -> tuple[np.ndarray, ...]:
    """The adjacency as facelsys built it with scipy (CSR of directed edges, its transpose)."""
    tail = mesh.corner_vertex.astype(index_type(mesh.n_vertices))
    head = mesh.topology.step_within_faces(tail, 1)
    corners = np.arange(mesh.n_corners, dtype=index_type(mesh.n_corners))
    shape = (mesh.n_vertices, mesh.n_vertices)
    out_edges = sparse.csr_array((corners, (tail, head)), shape=shape)
    in_edges = out_edges.T.tocsr()
    return out_edges.indptr, out_edges.indices, out_edges.data, in_edges.data


def _meshes() -> list[PolyMesh]:
    rng = np.random.default_rng(5)
    cube = seeds.cube()
    shuffled = seeds.torus(30, 17)
    perm = rng.permutation(shuffled.n_vertices)
    inverse = np.argsort(perm)
    shuffled = PolyMesh(
        shuffled.vertices[perm], shuffled.face_offsets, inverse[shuffled.corner_vertex]
    )
    return [cube, seeds.torus(12, 7), shuffled, seeds.icosahedron()]


@pytest.mark.parametrize("index", range(4))
def test_adjacency_matches_scipy(index: int) -> None:
    mesh = _meshes()[index]
    adjacency = mesh.topology._adjacency
    assert adjacency is not None
    got = (adjacency.offsets, adjacency.heads, adjacency.corner, adjacency.reverse_corner)
    for ours_array, expected in zip(got, scipy_adjacency(mesh), strict=True):
        np.testing.assert_array_equal(ours_array, expected)
        assert ours_array.dtype == expected.dtype


def _pieces(count: int) -> PolyMesh:
    """`count` cubes apart, vertices interleaved, plus unused vertices."""
    cube = seeds.cube()
    rng = np.random.default_rng(count)
    n = cube.n_vertices * count + 5
    perm = rng.permutation(n)
    offsets = [0]
    corners = []
    for k in range(count):
        corners.append(perm[cube.corner_vertex + k * cube.n_vertices])
    corner_vertex = np.concatenate(corners)
    degree = np.diff(cube.face_offsets)
    offsets = np.concatenate([[0], np.cumsum(np.tile(degree, count))])
    vertices = rng.normal(size=(n, 3))
    return PolyMesh(vertices, offsets, corner_vertex)


def scipy_component_labels(mesh: PolyMesh, manifold: bool) -> tuple[int, np.ndarray]:
    """`component_labels` as facelsys computed it with scipy."""
    topo = mesh.topology
    if manifold:  # the vertex graph's strong components, then the used vertices renumbered
        offsets, neighbours = topo.vertex_graph
        weights = np.ones(len(neighbours))
        graph = sparse.csr_array((weights, neighbours, offsets), shape=(mesh.n_vertices,) * 2)
        count, vertex_labels = csgraph.connected_components(
            graph, directed=True, connection="strong"
        )
        face_labels = vertex_labels[mesh.corner_vertex[mesh.face_offsets[:-1]]]
        if count > 1:
            _, face_labels = np.unique(face_labels, return_inverse=True)
            count = int(face_labels.max()) + 1
        return count, face_labels
    # faces and edges, linked where a face has an edge
    n = mesh.n_faces + topo.n_edges
    graph = sparse.csr_matrix(
        (np.ones(mesh.n_corners, np.int8), (topo.corner_face, mesh.n_faces + topo.edge_of_corner)),
        shape=(n, n),
    )
    _, labels = csgraph.connected_components(graph, directed=False)
    _, face_labels = np.unique(labels[: mesh.n_faces], return_inverse=True)
    return int(face_labels.max()) + 1 if mesh.n_faces else 0, face_labels


@pytest.mark.parametrize("count", [1, 2, 7])
@pytest.mark.parametrize("manifold", [True, False])
def test_face_components_match_scipy(count: int, manifold: bool) -> None:
    mesh = _pieces(count)
    got_count, got = component_labels(mesh, manifold)
    expected_count, expected = scipy_component_labels(mesh, manifold)
    assert got_count == expected_count == count
    np.testing.assert_array_equal(got, expected)
    assert got.dtype == expected.dtype


def test_face_components_of_a_pinched_mesh_match_scipy() -> None:
    """Two cubes sharing a vertex: one piece of the vertex graph, two pieces of faces."""
    cube = seeds.cube()
    corner_vertex = np.concatenate(
        [cube.corner_vertex, np.where(cube.corner_vertex == 0, 0, cube.corner_vertex + 8)]
    )
    offsets = np.concatenate([cube.face_offsets, cube.face_offsets[1:] + cube.n_corners])
    mesh = PolyMesh(np.random.default_rng(1).normal(size=(16, 3)), offsets, corner_vertex)
    got = component_labels(mesh, False)
    expected = scipy_component_labels(mesh, False)
    assert got[0] == expected[0] == 2
    np.testing.assert_array_equal(got[1], expected[1])
