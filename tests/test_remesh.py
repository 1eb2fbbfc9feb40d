"""Remeshing schemes: counts as the table says, closed manifolds, positions against
independent implementations."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import validate
from facelsys.schemes import SCHEMES
from facelsys.testing import operated_meshes, scheme_args

# V', E', F' of each scheme from the old mesh's V, E, F, as the schemes' definitions give them:
# written out by hand, independently of the kernels and their censuses.
TABLE = {
    "loop_style": lambda v, e, f: (v + e, 4 * e, f + 2 * e),
    "catmull_clark": lambda v, e, f: (v + e + f, 4 * e, 2 * e),
    "checkerboard": lambda v, e, f: (v + 4 * e, 9 * e, f + 4 * e),
    "dual": lambda v, e, f: (f, e, v),
    "kis": lambda v, e, f: (v + f, 3 * e, 2 * e),
    "ambo": lambda v, e, f: (e, 2 * e, v + f),
    "simplest": lambda v, e, f: (e, 2 * e, v + f),
    "corner_cutting": lambda v, e, f: (2 * e, 4 * e, v + e + f),
    "sqrt3": lambda v, e, f: (v + f, 3 * e, 2 * e),
    "honeycomb": lambda v, e, f: (2 * e, 3 * e, v + f),
    "hexagonal": lambda v, e, f: (v + 2 * e, 4 * e, f + e),
    "pentagonal": lambda v, e, f: (v + 2 * e + f, 5 * e, 2 * e),
    "dual_pentagonal": lambda v, e, f: (2 * e, 5 * e, v + f + 2 * e),
    "pentagon_preserving": lambda v, e, f: (v + 3 * e, 6 * e, f + 2 * e),
    "truncate": lambda v, e, f: (2 * e, 3 * e, v + f),
    "join": lambda v, e, f: (v + f, 2 * e, e),
    "smooth": lambda v, e, f: (v, e, f),
    "bevel": lambda v, e, f: (4 * e, 6 * e, v + e + f),
    "meta": lambda v, e, f: (v + e + f, 6 * e, 4 * e),
    "loft": lambda v, e, f: (v + 2 * e, 5 * e, f + 2 * e),
    "propeller": lambda v, e, f: (v + 2 * e, 5 * e, f + 2 * e),
    "whirl": lambda v, e, f: (v + 4 * e, 7 * e, f + 2 * e),
    "displace": lambda v, e, f: (v, e, f),
}
TABLE.update({s.name: TABLE[s.alias_of] for s in SCHEMES.values() if s.alias_of in TABLE})
# "snub" was the kernel of `dual_pentagonal` before the registry: d g, gyro's dual.
TABLE["snub"] = lambda v, e, f: (2 * e, 5 * e, v + f + 2 * e)


def _dual_counts(name: str):
    """dual X = d X d: X's counts on the dual (F, E, V), read back as (F', E', V')."""
    return lambda v, e, f: tuple(reversed(TABLE[name](f, e, v)))


TABLE.update({s.name: _dual_counts(s.dual_of) for s in SCHEMES.values() if s.dual_of})


def test_every_scheme_is_in_the_table() -> None:
    assert set(SCHEMES) == set(TABLE)


@settings(max_examples=40, deadline=None)
@given(operated_meshes(max_steps=2, max_faces=600), st.data())
def test_schemes_keep_a_closed_manifold_with_the_table_counts(mesh: PolyMesh, data) -> None:
    """Every scheme, with arguments from its parameters' safe ranges: a closed manifold of
    the same Euler characteristic, and (without `degree`) the counts the table says."""
    before = validate(mesh)
    v, e, f = mesh.n_vertices, mesh.n_edges, mesh.n_faces
    for name, spec in SCHEMES.items():
        args = data.draw(scheme_args(name), label=name)
        out = spec.kernel(mesh, **args).mesh
        report = validate(out)
        for check in ("closed", "edge_manifold", "oriented", "vertex_manifold", "connected"):
            assert report.check(check).ok, f"{name}({args}): {report}"
        assert report.euler_characteristic == before.euler_characteristic
        if not args.get("degree"):
            assert (out.n_vertices, out.n_edges, out.n_faces) == TABLE[name](v, e, f), name


def test_labels_and_parents_pass_on() -> None:
    from facelsys.core.labels import LabelTable

    cube = seeds.cube().replace(
        face_label=np.arange(6, dtype=np.int32), labels=LabelTable.default(6)
    )
    for spec in SCHEMES.values():
        result = spec.kernel(cube)
        assert np.array_equal(result.mesh.face_label, cube.face_label[result.parent])


def _sorted_rows(points: np.ndarray) -> np.ndarray:
    rounded = np.round(points, 10)
    return rounded[np.lexsort(rounded.T[::-1])]


@pytest.mark.parametrize("seed", ["icosahedron", "octahedron", "tetrahedron"])
def test_loop_smoothing_equals_trimesh(seed: str) -> None:
    mesh = seeds.make_seed(seed)
    ours = SCHEMES["loop_style"].kernel(mesh, smooth=1.0).mesh
    theirs, faces = trimesh.remesh.subdivide_loop(mesh.vertices, mesh.corner_vertex.reshape(-1, 3))
    np.testing.assert_allclose(_sorted_rows(ours.vertices), _sorted_rows(theirs), atol=1e-9)
    assert ours.n_faces == len(faces)


def _reference_catmull_clark(mesh: PolyMesh) -> np.ndarray:
    """Catmull-Clark vertex positions from plain dicts and loops (independent of facelsys)."""
    faces = mesh.faces()
    points = [np.asarray(p) for p in mesh.vertices]
    face_point = [np.mean([points[v] for v in f], axis=0) for f in faces]
    edge_faces = defaultdict(list)
    for k, f in enumerate(faces):
        for i, a in enumerate(f):
            edge_faces[frozenset((a, f[(i + 1) % len(f)]))].append(k)
    edge_point = {
        e: (sum(points[v] for v in e) + sum(face_point[k] for k in fs)) / 4.0
        for e, fs in edge_faces.items()
    }
    moved = []
    for v in range(len(points)):
        around = [k for k, f in enumerate(faces) if v in f]
        edges = [e for e in edge_faces if v in e]
        n = len(around)
        mid = np.mean([sum(points[u] for u in e) / 2.0 for e in edges], axis=0)
        avg_face = np.mean([face_point[k] for k in around], axis=0)
        moved.append((avg_face + 2.0 * mid + (n - 3.0) * points[v]) / n)
    return np.array(moved + list(edge_point.values()) + face_point)


@pytest.mark.parametrize("seed", ["cube", "dodecahedron", "prism", "torus"])
def test_catmull_clark_equals_an_independent_implementation(seed: str) -> None:
    mesh = seeds.make_seed(seed)
    rng = np.random.default_rng(1)
    mesh = mesh.replace(vertices=mesh.vertices + rng.normal(0, 0.01, mesh.vertices.shape))
    ours = SCHEMES["catmull_clark"].kernel(mesh, smooth=1.0).mesh.vertices
    np.testing.assert_allclose(
        _sorted_rows(ours), _sorted_rows(_reference_catmull_clark(mesh)), atol=1e-9
    )


def test_checkerboard_on_a_quad_is_its_three_by_three_grid() -> None:
    square = seeds.cube()
    out = SCHEMES["checkerboard"].kernel(square).mesh
    top = out.vertices[np.isclose(out.vertices[:, 2], 0.5)]
    grid = np.array(
        [(x, y) for x in (-0.5, -1 / 6, 1 / 6, 0.5) for y in (-0.5, -1 / 6, 1 / 6, 0.5)]
    )
    np.testing.assert_allclose(_sorted_rows(top[:, :2]), _sorted_rows(grid), atol=1e-12)
    np.testing.assert_allclose(out.face_areas[np.isclose(out.face_centroids[:, 2], 0.5)], 1 / 9)


def test_dual_of_dual_gives_back_the_mesh() -> None:
    for seed in ("cube", "dodecahedron", "torus", "prism"):
        mesh = seeds.make_seed(seed)
        twice = SCHEMES["dual"].kernel(SCHEMES["dual"].kernel(mesh).mesh).mesh
        assert (twice.n_vertices, twice.n_edges, twice.n_faces) == (
            mesh.n_vertices,
            mesh.n_edges,
            mesh.n_faces,
        )
        degrees = np.sort(twice.face_degree)
        assert np.array_equal(degrees, np.sort(mesh.face_degree))
        assert validate(twice).ok


def test_composition_identities_on_counts() -> None:
    """expand = ambo ambo (corner cutting's topology); ortho = dual expand (Catmull-Clark's)."""
    mesh = seeds.make_seed("dodecahedron")
    expand = SCHEMES["corner_cutting"].kernel(mesh).mesh
    ambo_ambo = SCHEMES["ambo"].kernel(SCHEMES["ambo"].kernel(mesh).mesh).mesh
    counts = lambda m: (m.n_vertices, m.n_edges, m.n_faces, sorted(m.face_degree.tolist()))  # noqa: E731
    assert counts(expand) == counts(ambo_ambo)
    ortho = SCHEMES["dual"].kernel(expand).mesh
    assert counts(ortho) == counts(SCHEMES["catmull_clark"].kernel(mesh).mesh)


def test_conversion_schemes_reach_their_valence_or_degree() -> None:
    """sqrt3 triangulates, pentagonal makes pentagons; honeycomb is 3-valent, snub 5-valent."""
    mesh = seeds.make_seed("dodecahedron")
    assert set(SCHEMES["sqrt3"].kernel(mesh).mesh.face_degree.tolist()) == {3}
    assert set(SCHEMES["pentagonal"].kernel(mesh).mesh.face_degree.tolist()) == {5}
    assert set(SCHEMES["honeycomb"].kernel(mesh).mesh.topology.vertex_valence.tolist()) == {3}
    assert set(SCHEMES["snub"].kernel(mesh).mesh.topology.vertex_valence.tolist()) == {5}
    assert set(SCHEMES["dual_pentagonal"].kernel(mesh).mesh.topology.vertex_valence.tolist()) == {5}
    assert set(SCHEMES["corner_cutting"].kernel(mesh).mesh.topology.vertex_valence.tolist()) == {4}
    snub = SCHEMES["snub"].kernel(seeds.cube())
    assert int(snub.role_mask("edge").sum()) == 2 * 12


def test_sqrt3_twice_is_a_ternary_refinement() -> None:
    """Two sqrt(3) steps split every triangle in 9 (Kobbelt's 1-to-9)."""
    mesh = seeds.make_seed("icosahedron")
    twice = SCHEMES["sqrt3"].kernel(SCHEMES["sqrt3"].kernel(mesh).mesh).mesh
    assert twice.n_faces == 9 * mesh.n_faces


def test_kis_on_one_degree_only() -> None:
    prism = seeds.prism(6)
    result = SCHEMES["kis"].kernel(prism, degree=4)
    assert result.mesh.n_faces == 2 + 6 * 4
    assert int(result.role_mask("face").sum()) == 2
    assert validate(result.mesh).ok


def test_composite_roles_follow_their_origin() -> None:
    cube = seeds.cube()
    bevel = SCHEMES["bevel"].kernel(cube)
    assert sorted(bevel.mesh.face_degree[bevel.role_mask("face")].tolist()) == [8] * 6
    assert sorted(bevel.mesh.face_degree[bevel.role_mask("vertex")].tolist()) == [6] * 8
    assert sorted(bevel.mesh.face_degree[bevel.role_mask("edge")].tolist()) == [4] * 12
    assert set(bevel.parent[bevel.role_mask("face")].tolist()) == set(range(6))


def test_dual_schemes_agree_with_their_named_twins() -> None:
    """dual Loop (d u d) is the hexagonal (chamfer) scheme, dual kis (d k d) truncation."""
    for seed in ("cube", "dodecahedron"):
        mesh = seeds.make_seed(seed)
        for dual_name, twin in (("dual_loop_style", "hexagonal"), ("dual_kis", "truncate")):
            a, b = SCHEMES[dual_name].kernel(mesh).mesh, SCHEMES[twin].kernel(mesh).mesh
            assert (a.n_vertices, a.n_edges, a.n_faces) == (b.n_vertices, b.n_edges, b.n_faces)
            assert sorted(a.face_degree.tolist()) == sorted(b.face_degree.tolist())
