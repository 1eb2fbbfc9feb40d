"""The extrusion family: registry, counts, locality, anchors, geometry, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import TOPOLOGY_CHECKS, validate
from facelsys.ops import (
    OPERATORS,
    Application,
    OperatorError,
    apply_operator,
    apply_operators,
    get_operator,
)
from facelsys.ops.ring import in_ring
from facelsys.testing import closed_meshes, operator_params


def test_registry_roles_match_recipes() -> None:
    # and `ring` (every face but the top's, as one role) where the recipe has faces for it
    for spec in OPERATORS.values():
        recipe = spec.recipe_for()
        made = {*recipe.roles, *(["ring"] if in_ring(recipe) else [])}
        assert sorted(r.name for r in spec.roles) == sorted(made), spec.name
        assert all(r.gathers == (r.name == "ring") for r in spec.roles), spec.name
        for param in spec.params:
            assert param.doc and param.default_doc, (spec.name, param.name)


@st.composite
def operator_cases(draw: st.DrawFn):
    mesh = draw(closed_meshes())
    name = draw(st.sampled_from(sorted(OPERATORS)))
    mask = np.array(draw(st.lists(st.booleans(), min_size=mesh.n_faces, max_size=mesh.n_faces)))
    if not mask.any():
        mask[draw(st.integers(0, mesh.n_faces - 1))] = True
    faces = np.flatnonzero(mask)
    params = draw(operator_params(name, mesh, faces))
    return mesh, name, faces, params


def _patch_boundary(mesh: PolyMesh, faces: np.ndarray) -> set[tuple[int, int]]:
    directed = {
        (f[i], f[(i + 1) % len(f)])
        for f in (mesh.face(k).tolist() for k in faces)
        for i in range(len(f))
    }
    return {e for e in directed if e[::-1] not in directed}


@settings(max_examples=150, deadline=None)
@given(operator_cases())
def test_operators_keep_a_closed_manifold_and_touch_only_their_faces(case) -> None:
    mesh, name, faces, params = case
    result = apply_operator(mesh, name, faces, **params)
    out = result.mesh
    report = validate(out)
    for check in TOPOLOGY_CHECKS:
        assert report.check(check).ok, f"{name} {params}: {report}"
    before = validate(mesh)
    assert report.euler_characteristic == before.euler_characteristic

    # Counts exactly as the recipe says.
    recipe = get_operator(name).recipe_for(
        {k: v for k, v in params.items() if not get_operator(name).param(k).per_face}
    )
    degrees = mesh.face_degree[faces]
    assert out.n_vertices == mesh.n_vertices + sum(recipe.new_vertices(int(n)) for n in degrees)
    assert out.n_faces == mesh.n_faces - len(faces) + sum(
        recipe.face_count(int(n)) for n in degrees
    )
    made = result.group >= 0
    for role in recipe.roles:
        expected: dict[int, int] = {}
        for n in degrees.tolist():
            for degree, count in recipe.faces_by_role(n).get(role, {}).items():
                expected[degree] = expected.get(degree, 0) + count
        got = out.face_degree[result.role_mask(0, role)]
        assert dict(zip(*np.unique(got, return_counts=True), strict=True)) == expected

    # Faces outside the selection: same vertices, same positions, same labels.
    kept = np.flatnonzero(~made)
    assert np.array_equal(
        np.sort(result.parent[kept]), np.setdiff1d(np.arange(mesh.n_faces), faces)
    )
    for f in kept.tolist():
        assert np.array_equal(out.face(f), mesh.face(result.parent[f]))
    assert np.array_equal(out.face_label[kept], mesh.face_label[result.parent[kept]])
    assert np.array_equal(out.vertices[: mesh.n_vertices], mesh.vertices)

    # Every patch's boundary is its parent's boundary.
    for parent in faces.tolist():
        patch = np.flatnonzero(made & (result.parent == parent))
        ring = mesh.face(parent).tolist()
        expected_boundary = {(ring[i], ring[(i + 1) % len(ring)]) for i in range(len(ring))}
        assert _patch_boundary(out, patch) == expected_boundary


@settings(max_examples=60, deadline=None)
@given(operator_cases())
def test_positive_settings_give_fully_valid_meshes(case) -> None:
    mesh, name, faces, params = case
    lengths = {p.name for p in get_operator(name).params if p.safe and p.safe.per_size}
    if any(np.any(np.asarray(v) < 0) for k, v in params.items() if k in lengths):
        return  # a negative length (a pit) may cut through its neighbours
    report = validate(apply_operator(mesh, name, faces, **params).mesh)
    assert report.ok, f"{name} {params}\n{report}"


def test_side_i_stands_on_parent_edge_i() -> None:
    mesh = seeds.prism(5)
    for name in (
        "extrude",
        "stellate",
        "octahedral",
        "dodecahedral",
        "icosahedral",
        "rhombicuboctahedral",
    ):
        result = apply_operator(mesh, name, [0])
        sides = np.flatnonzero(result.role_mask(0, "sides"))
        ring = mesh.face(0).tolist()
        for f in sides.tolist():
            i = int(result.index[f])
            corners = result.mesh.face(f).tolist()
            assert corners[:2] == [ring[i], ring[(i + 1) % 5]], name


def test_cap_anchors() -> None:
    mesh = seeds.cube()
    n = mesh.face_normals[5]
    p = mesh.vertices[mesh.face(5)]
    result = apply_operator(mesh, "extrude", [5], height=0.3)
    top = result.mesh.vertices[result.mesh.face(np.flatnonzero(result.role_mask(0, "top"))[0])]
    np.testing.assert_allclose(top - p, np.tile(0.3 * n, (4, 1)), atol=1e-15)
    # Half-step caps: corner i over edge i's midpoint.
    result = apply_operator(mesh, "octahedral", [5], scale=math.cos(math.pi / 4))
    top = result.mesh.vertices[result.mesh.face(np.flatnonzero(result.role_mask(0, "top"))[0])]
    mid = 0.5 * (p + np.roll(p, -1, axis=0))
    rel = top - mid
    np.testing.assert_allclose(np.cross(rel, n), 0.0, atol=1e-12)


def test_extrude_height_scale_twist() -> None:
    mesh = seeds.cube()
    result = apply_operator(mesh, "extrude", [5], height=0.25, scale=0.5, twist=90.0)
    top_face = np.flatnonzero(result.role_mask(0, "top"))[0]
    top = result.mesh.vertices[result.mesh.face(top_face)]
    parent = mesh.vertices[mesh.face(5)]
    c = parent.mean(axis=0)
    np.testing.assert_allclose(top[:, 2], 0.75)
    np.testing.assert_allclose(
        np.linalg.norm(top - top.mean(0), axis=1), 0.5 * np.linalg.norm(parent - c, axis=1)
    )
    # A 90 degree twist puts corner i over where corner i+1 was (scaled).
    expected = c + 0.5 * (np.roll(parent, -1, axis=0) - c) + [0, 0, 0.25]
    np.testing.assert_allclose(top, expected, atol=1e-12)


def test_segments_split_the_sides_not_the_cap() -> None:
    mesh = seeds.cube()
    one = apply_operator(mesh, "extrude", [5], height=0.6, scale=0.5, twist=30.0)
    three = apply_operator(mesh, "extrude", [5], height=0.6, scale=0.5, twist=30.0, segments=3)
    cap = lambda r: r.mesh.vertices[r.mesh.face(np.flatnonzero(r.role_mask(0, "top"))[0])]  # noqa: E731
    np.testing.assert_allclose(cap(one), cap(three), atol=1e-12)
    assert three.role_mask(0, "sides").sum() == 12
    assert validate(three.mesh).ok


def _all_pairwise_distances(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None] - points[None], axis=2)[np.triu_indices(len(points), 1)]


@pytest.mark.parametrize(
    ("seed", "operator", "faces_expected", "degree"),
    [
        ("tetrahedron", "octahedral", 7, 3),  # + parent = the 8 faces of an octahedron
        ("dodecahedron", "dodecahedral", 11, 5),
        ("icosahedron", "icosahedral", 19, 3),
        ("tetrahedron", "stellate", 3, 3),
    ],
)
def test_regular_parents_make_regular_solids(seed, operator, faces_expected, degree) -> None:
    mesh = seeds.make_seed(seed)
    result = apply_operator(mesh, operator, [0])
    patch = np.flatnonzero(result.group == 0)
    assert len(patch) == faces_expected
    reference = _all_pairwise_distances(mesh.vertices[mesh.face(0)])
    for f in patch.tolist():
        corners = result.mesh.vertices[result.mesh.face(f)]
        assert len(corners) == degree
        # Congruent to the parent: the same multiset of corner-to-corner distances (this
        # pins edges and diagonals, so angles too) and planar.
        np.testing.assert_allclose(
            np.sort(_all_pairwise_distances(corners)), np.sort(reference), rtol=1e-12
        )
        normal = result.mesh.face_normals[f]
        assert np.ptp((corners - corners.mean(0)) @ normal) < 1e-12
    # The whole patch + parent is a convex regular solid: all vertices on one sphere.
    ids = np.unique(np.concatenate([result.mesh.face(f) for f in patch]))
    pts = result.mesh.vertices[ids]
    radii = np.linalg.norm(pts - pts.mean(0), axis=1)
    np.testing.assert_allclose(radii, radii[0], rtol=1e-12)


def test_octahedral_on_a_triangle_is_a_regular_octahedron() -> None:
    tetra = seeds.tetrahedron()
    result = apply_operator(tetra, "octahedral", [0])
    out = result.mesh
    assert out.n_vertices == 4 + 3
    # Opposite face distance of an octahedron with edge a is a * sqrt(2/3).
    a = tetra.face_sizes[0]
    cap = out.vertices[out.face(np.flatnonzero(result.role_mask(0, "top"))[0])]
    height = (cap.mean(0) - tetra.face_centroids[0]) @ tetra.face_normals[0]
    assert height == pytest.approx(a * math.sqrt(2.0 / 3.0))


def test_cuboctahedral_on_a_square_is_a_cuboctahedron() -> None:
    cube = seeds.cube()
    result = apply_operator(cube, "cuboctahedral", [5])
    patch = np.flatnonzero(result.group == 0)
    ids = np.unique(np.concatenate([result.mesh.face(f) for f in patch]))
    pts = result.mesh.vertices[ids]
    assert len(pts) == 12
    lengths = result.mesh.corner_edge_lengths[
        np.concatenate([np.arange(*result.mesh.face_offsets[f : f + 2]) for f in patch])
    ]
    np.testing.assert_allclose(lengths, 1.0, rtol=1e-12)
    radii = np.linalg.norm(pts - pts.mean(0), axis=1)
    np.testing.assert_allclose(radii, 1.0, rtol=1e-12)  # circumradius = edge


def test_several_operators_in_one_pass_equal_one_after_another() -> None:
    cube = seeds.cube()
    both = apply_operators(
        cube,
        [Application("extrude", [0, 1], {"height": 0.2}), Application("stellate", [5], {})],
    )
    assert validate(both.mesh).ok
    assert both.mesh.n_faces == 3 + 2 * 5 + 4
    assert set(both.group.tolist()) == {-1, 0, 1}
    first = apply_operator(cube, "extrude", [0, 1], height=0.2)
    moved_five = int(np.flatnonzero((first.group < 0) & (first.parent == 5))[0])
    second = apply_operator(first.mesh, "stellate", [moved_five])

    def shape(mesh: PolyMesh) -> list:
        # Faces as position tuples starting at their smallest corner: order-free.
        out = []
        for f in range(mesh.n_faces):
            pts = [tuple(np.round(mesh.vertices[v], 12)) for v in mesh.face(f)]
            k = pts.index(min(pts))
            out.append(tuple(pts[k:] + pts[:k]))
        return sorted(out)

    assert shape(both.mesh) == shape(second.mesh)


@pytest.mark.parametrize(
    ("operator", "params", "fragment"),
    [
        ("extrude", {"height": math.nan}, "'height' must be a finite number"),
        ("extrude", {"scale": 0.0}, "'scale' = 0 is outside its range (0, inf]"),
        ("extrude", {"scale": -1.0}, "'scale'"),
        ("extrude", {"hieght": 1.0}, "unknown parameter 'hieght'; did you mean 'height'?"),
        ("extrude", {"segments": 1.5}, "'segments' must be a whole number"),
        ("extrude", {"segments": [1, 2, 1, 1, 1, 1]}, "one value for all faces"),
        ("inset", {"scale": 1.0}, "outside its range (0, 1)"),
        ("extrude", {"height": [1.0, 2.0]}, "needs one value or 6 values"),
        ("extrude", {"height": "tall"}, "must be a number"),
    ],
)
def test_bad_parameters_name_operator_and_parameter(operator, params, fragment) -> None:
    with pytest.raises(OperatorError) as caught:
        apply_operator(seeds.cube(), operator, None, **params)
    assert fragment in str(caught.value)
    assert caught.value.operator == operator
    assert str(caught.value).startswith(operator)


def test_unknown_operator_suggests() -> None:
    with pytest.raises(OperatorError, match="did you mean 'extrude'"):
        get_operator("extrud")


def test_per_face_parameters_follow_the_selection() -> None:
    cube = seeds.cube()
    heights = np.array([0.1, 0.2, 0.3])
    result = apply_operator(cube, "stellate", [1, 3, 5], height=heights)
    for k, parent in enumerate([1, 3, 5]):
        tri = np.flatnonzero((result.group == 0) & (result.parent == parent))[0]
        apex = result.mesh.vertices[result.mesh.face(tri)[2]]
        lift = (apex - cube.face_centroids[parent]) @ cube.face_normals[parent]
        assert lift == pytest.approx(heights[k])


# New vertices and faces replacing one n-gon, per operator, as the paper's constructions give
# them: written out by hand, independently of the recipes.
CATALOGUE = {
    "extrude": (lambda n: n, lambda n: n + 1),
    "inset": (lambda n: n, lambda n: n + 1),
    "doo_sabin": (lambda n: n, lambda n: n + 1),
    "stellate": (lambda n: 1, lambda n: n),
    "double_stellate": (lambda n: n + 1, lambda n: 3 * n),
    "octahedral": (lambda n: n, lambda n: 2 * n + 1),
    "dodecahedral": (lambda n: 3 * n, lambda n: 2 * n + 1),
    "icosahedral": (lambda n: 3 * n, lambda n: 6 * n + 1),
    "cuboctahedral": (lambda n: 2 * n, lambda n: 3 * n + 1),
    "rhombicuboctahedral": (lambda n: 5 * n, lambda n: 6 * n + 1),
    "dome": (lambda n: 5 * n + 1, lambda n: 6 * n),
    "keep": (lambda n: 0, lambda n: 1),
    "relabel": (lambda n: 0, lambda n: 1),
}


@pytest.mark.parametrize("name", sorted(OPERATORS))
@pytest.mark.parametrize("seed", ["tetrahedron", "cube", "dodecahedron", "prism"])
def test_counts_match_the_catalogue(name: str, seed: str) -> None:
    mesh = seeds.make_seed(seed)
    assert name in CATALOGUE, f"add {name}'s new vertices and faces per n-gon to CATALOGUE"
    new_vertices, new_faces = CATALOGUE[name]
    out = apply_operator(mesh, name, None).mesh
    degrees = mesh.face_degree.tolist()
    assert out.n_vertices == mesh.n_vertices + sum(new_vertices(n) for n in degrees)
    assert out.n_faces == sum(new_faces(n) for n in degrees)
    assert validate(out).euler_characteristic == 2
