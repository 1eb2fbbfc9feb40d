"""The printability report's compiled per-triangle checks against their numpy formulation,
kept here as the oracle (facelsys.core.printability_kernels says why they are compiled)."""

import numpy as np
import pytest

from facelsys.core import printability_kernels as kernels
from facelsys.core.printability import ZERO_AREA


def float32_flags_numpy(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The report's float32 check as it was written in numpy, and a coordinate beyond
    float32's range (which that version let through)."""
    rounded = vertices.astype(np.float32).astype(np.float64)
    bad = np.zeros(len(triangles), dtype=bool)
    normals = []
    for coords in (vertices, rounded):
        p = coords[triangles]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        perimeter = sum(np.linalg.norm(p[:, (k + 1) % 3] - p[:, k], axis=1) for k in range(3))
        area = 0.5 * np.linalg.norm(n, axis=1)
        normals.append((n, area <= ZERO_AREA * perimeter**2))
    (n64, flat64), (n32, flat32) = normals
    p32 = rounded[triangles]
    for k in range(3):
        bad |= np.all(p32[:, k] == p32[:, (k + 1) % 3], axis=1)
    bad |= flat32 & ~flat64
    bad |= np.einsum("tx,tx->t", n64, n32) < 0
    bad |= ~np.isfinite(p32).all(axis=(1, 2))
    return bad


def hard_triangles(seed: int, n: int = 20_000):
    """Triangles far from the origin with tiny, sliver and flipped-by-rounding shapes: most
    verdicts are decided by float32 rounding."""
    rng = np.random.default_rng(seed)
    base = rng.uniform(-1, 1, (n, 1, 3)) * 10.0 ** rng.integers(0, 7, (n, 1, 1))
    ulp = np.spacing(np.abs(base).astype(np.float32)).astype(np.float64)
    shape = rng.integers(-3, 4, (n, 3, 3)) * ulp * rng.choice([0.3, 1.0, 4.0, 1e3], (n, 1, 1))
    corners = (base + shape).reshape(-1, 3)
    return corners, np.arange(3 * n, dtype=np.int64).reshape(-1, 3)


@pytest.mark.parametrize("seed", range(4))
def test_float32_flags_match_numpy(seed):
    vertices, triangles = hard_triangles(seed)
    expected = float32_flags_numpy(vertices, triangles)
    assert 0.05 < expected.mean() < 0.95  # the cases are hard ones, both ways
    assert np.array_equal(kernels.float32_flags(vertices, triangles, ZERO_AREA), expected)


def test_float32_flags_a_coordinate_beyond_float32s_range():
    import warnings

    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1e39, 0, 0], [1e39, 1, 0]])
    triangles = np.array([[0, 1, 2], [3, 4, 1]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy's overflow to inf, in the oracle
        expected = float32_flags_numpy(vertices, triangles)
    got = kernels.float32_flags(vertices, triangles, ZERO_AREA)
    assert got.tolist() == expected.tolist() == [False, True]


def test_float32_flags_on_shared_vertices():
    rng = np.random.default_rng(7)
    vertices = rng.uniform(-1, 1, (500, 3)) * 1e6
    vertices[:250] = vertices[250:] + rng.integers(-2, 3, (250, 3)) * 0.01
    triangles = rng.integers(0, 500, (5_000, 3))
    expected = float32_flags_numpy(vertices, triangles)
    assert expected.any() and not expected.all()
    assert np.array_equal(kernels.float32_flags(vertices, triangles, ZERO_AREA), expected)


def non_planarity_numpy(mesh) -> np.ndarray:
    """The report's non-planarity as it was written in numpy."""
    topo = mesh.topology
    offsets = mesh.corner_positions.T - mesh.face_centroids[topo.corner_face]
    distance = np.abs(np.einsum("cx,cx->c", offsets, mesh.face_normals[topo.corner_face]))
    worst = np.maximum.reduceat(distance, mesh.face_offsets[:-1])
    size = mesh.face_sizes
    return np.divide(worst, size, out=np.zeros_like(worst), where=size > 0)


@pytest.mark.parametrize("seed_mesh", ["torus", "prism", "dodecahedron", "pyramid"])
def test_non_planarity_matches_numpy(seed_mesh):
    from facelsys.core import seeds
    from facelsys.core.printability import non_planarity

    mesh = {
        "torus": lambda: seeds.torus(40, 20),
        "prism": lambda: seeds.prism(9),
        "dodecahedron": seeds.dodecahedron,
        "pyramid": lambda: seeds.pyramid(7),
    }[seed_mesh]()
    rng = np.random.default_rng(3)
    bent = mesh.replace(vertices=mesh.vertices + rng.normal(0, 0.01, mesh.vertices.shape))
    for m in (mesh, bent):
        got, expected = non_planarity(m), non_planarity_numpy(m)
        # the same formula; only the dot product's summation order may differ (einsum's)
        assert np.allclose(got, expected, rtol=1e-12, atol=1e-15)
    assert non_planarity(bent).max() > 1e-3 > non_planarity(mesh).max()


def test_report_shortest_edge_is_the_corner_lengths_minimum():
    from facelsys.core import seeds
    from facelsys.core.printability import printability

    mesh = seeds.torus(30, 11)
    mesh = mesh.replace(vertices=mesh.vertices * np.array([1.0, 0.7, 1.3]))
    assert printability(mesh).min_edge_length == float(mesh.corner_edge_lengths.min())
