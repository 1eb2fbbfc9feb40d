"""`clamp: true`: random extrusion sequences, inward ones included, never make a mesh
intersect itself — by the detector and by the independent all-pairs reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule
from printability_defects import _face_towards
from reference_intersections import reference_pairs

from facelsys.core import seeds
from facelsys.core.intersect import default_tolerance, self_intersections
from facelsys.core.triangulate import triangulate
from facelsys.core.validate import validate
from facelsys.ops import apply_operator
from facelsys.ops.clamp import ClampError

MAX_FACES = 150
OPERATORS = ["extrude", "stellate", "octahedral", "dome", "cuboctahedral"]
SEEDS = ["cube", "tetrahedron", "octahedron", "prism"]


class ClampedExtrusions(RuleBasedStateMachine):
    @initialize(name=st.sampled_from(SEEDS))
    def start(self, name: str) -> None:
        self.mesh = seeds.make_seed(name)
        self.history: list[str] = [name]

    @precondition(lambda self: self.mesh.n_faces >= MAX_FACES)
    @rule(name=st.sampled_from(SEEDS))
    def start_over(self, name: str) -> None:
        self.start(name)

    @precondition(lambda self: self.mesh.n_faces < MAX_FACES)
    @rule(data=st.data())
    def extrude_clamped(self, data: st.DataObject) -> None:
        mesh = self.mesh
        op = data.draw(st.sampled_from(OPERATORS), label="operator")
        faces = data.draw(
            st.lists(st.integers(0, mesh.n_faces - 1), min_size=1, max_size=12, unique=True),
            label="faces",
        )
        faces = np.sort(np.array(faces))
        depth = data.draw(st.floats(-3.0, 1.5).filter(lambda h: abs(h) > 0.05), label="height")
        params: dict[str, object] = {"height": depth * mesh.face_sizes[faces], "clamp": True}
        if op == "extrude":
            params["scale"] = data.draw(st.floats(0.3, 1.0), label="scale")
        self.history.append(f"{op}({faces.tolist()}, height {depth:.3g} * size)")
        try:
            self.mesh = apply_operator(mesh, op, faces, **params).mesh
        except ClampError as error:  # refused: no clear height for some face
            assert len(error.faces) and set(error.faces.tolist()) <= set(faces.tolist())

    @invariant()
    def never_self_intersects(self) -> None:
        assert len(self_intersections(self.mesh)) == 0, self.history
        triangles, _ = triangulate(self.mesh)
        tol = default_tolerance(self.mesh.vertices)
        assert reference_pairs(self.mesh.vertices, triangles, tol) == set(), self.history

    @invariant()
    def stays_a_valid_solid(self) -> None:
        report = validate(self.mesh)
        assert report.ok, f"{self.history}: {report}"


ClampedExtrusions.TestCase.settings = settings(
    max_examples=40, stateful_step_count=6, deadline=None
)
TestClampedExtrusions = ClampedExtrusions.TestCase


@pytest.mark.parametrize("depth", [-1.0, -1.5, -4.0])
def test_a_dent_deeper_than_the_cube_stops_inside(depth):
    """A unit cube's inset top pushed in: at 1 deep its cap would lie on the bottom face, so
    the clamped dent ends between the bottom (exclusive) and halfway down."""
    cube = seeds.cube()
    inset = apply_operator(cube, "inset", [_face_towards(cube, (0, 0, 1))])
    cap = np.flatnonzero(inset.role_mask(0, "top"))
    result = apply_operator(inset.mesh, "extrude", cap, height=depth, clamp=True)
    new_cap = result.mesh.face(int(np.flatnonzero(result.role_mask(0, "top"))[0]))
    floor = result.mesh.vertices[new_cap, 2]
    assert len(self_intersections(result.mesh)) == 0
    assert np.all(floor == floor[0]) and -0.5 < floor[0] <= 0.0


def test_clear_faces_keep_their_height():
    cube = seeds.cube()
    plain = apply_operator(cube, "extrude", None, height=-0.2, scale=0.5).mesh
    clamped = apply_operator(cube, "extrude", None, height=-0.2, scale=0.5, clamp=True).mesh
    assert np.array_equal(plain.vertices, clamped.vertices)


def test_a_face_no_height_can_clear_is_named():
    """Every face of a cube pushed in with scale 1: each side wall lies on the neighbouring
    face whatever the depth."""
    with pytest.raises(ClampError) as caught:
        apply_operator(seeds.cube(), "extrude", None, height=-0.3, clamp=True)
    assert sorted(caught.value.faces.tolist()) == list(range(6))


def _clamped_steps(seed: str, steps) -> tuple:
    """The mesh after clamped (operator, faces, depth in sizes, scale) steps, triangulated."""
    mesh = seeds.make_seed(seed)
    for op, faces, depth, scale in steps:
        chosen = np.array(faces)
        params: dict[str, object] = {"height": depth * mesh.face_sizes[chosen], "clamp": True}
        if scale is not None:
            params["scale"] = scale
        mesh = apply_operator(mesh, op, chosen, **params).mesh
    triangles, _ = triangulate(mesh)
    return mesh, triangles


def _apart_but_the_shared_vertex(vertices: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Exactly (rational arithmetic): triangles a and b share one vertex, and a's other
    corners lie strictly on one side of b's plane, so they meet only at that vertex."""
    from fractions import Fraction

    (shared,) = set(a.tolist()) & set(b.tolist())
    exact = {int(k): [Fraction(float(x)) for x in vertices[k]] for k in (*a, *b)}
    p, q, r = (exact[int(k)] for k in b)
    u, w = [x - y for x, y in zip(q, p, strict=True)], [x - y for x, y in zip(r, p, strict=True)]
    normal = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
    sides = [
        sum(n * (x - y) for n, x, y in zip(normal, exact[int(k)], p, strict=True))
        for k in a
        if k != shared
    ]
    return all(side > 0 for side in sides) or all(side < 0 for side in sides)


def test_a_near_parallel_edge_at_a_shared_vertex_is_no_intersection():
    """Found by the stateful test: the reference flagged triangles that only meet at a shared
    vertex, because one's edge runs 1e-4 rad outside the other in its plane and the
    reference's segment-plane intersection point is then ill-conditioned. Exact rational
    arithmetic settles it: the detector's answer (nothing) is right."""
    steps = [
        ("extrude", list(range(8)), -1.9375, 0.9609375),
        ("stellate", [1], 1.0, None),
        ("extrude", [0], -1.75, 0.3),
    ]
    mesh, triangles = _clamped_steps("prism", steps)
    assert len(self_intersections(mesh)) == 0
    assert _apart_but_the_shared_vertex(mesh.vertices, triangles[94], triangles[100])


def test_an_edge_nearly_in_the_plane_of_a_triangle_at_a_shared_vertex_is_no_intersection():
    """Found by the stateful test: two triangles meet at one vertex, a corner of one lies
    2e-19 off the other's plane, and the reference's edge tests flagged them. The first
    triangle's other corners lie 5e-6 on one side of the second's plane (exact rational
    arithmetic), so they touch only at the shared vertex: the detector's answer is right."""
    steps = [
        ("dome", [0, 1, 2], -1.917816497435526, None),
        ("extrude", [0, 11], -2.0086189061945774, 0.3857954115147467),
    ]
    mesh, triangles = _clamped_steps("octahedron", steps)
    assert len(self_intersections(mesh)) == 0
    assert _apart_but_the_shared_vertex(mesh.vertices, triangles[113], triangles[117])
    tol = default_tolerance(mesh.vertices)
    assert reference_pairs(mesh.vertices, triangles, tol) == set()


def test_a_run_names_the_rule_whose_faces_find_no_clear_height(tmp_path, capsys) -> None:
    from facelsys.cli import main

    rules = tmp_path / "wide.flsys"
    rules.write_text(
        "seed cube\nlabel A\nlabel B\nrule B -> extrude\n"
        "rule A -> extrude(height: -2 * size, scale: 1.5, clamp: true)\n"
    )
    assert main(["run", str(rules), "-n", "1", "-o", str(tmp_path / "w.ply"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "rule at " in err and "wide.flsys:5 (generation 1): clamp: 6 faces" in err
    assert "wide.flsys:4" not in err
