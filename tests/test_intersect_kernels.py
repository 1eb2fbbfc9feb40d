"""The compiled self-intersection search against the numpy detector it replaced (kept whole in
tests/numpy_intersect_oracle.py): exactly the same pairs on random extrusions, triangle soups,
degenerate slivers, flat contact, contact at a vertex or an edge and near misses within the
tolerance; the verdict mode, the budget, thread-count independence, the contact regions and
the fallback where numba cannot write its cache."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy_intersect_oracle import triangle_intersections as oracle

from facelsys.core import intersect_kernels, seeds
from facelsys.core.intersect import (
    CROSSING,
    FLAT,
    FoundCap,
    PairBudget,
    default_tolerance,
    search_triangles,
    self_intersections,
)
from facelsys.core.printability import printability
from facelsys.core.triangulate import triangulate
from facelsys.ops import apply_operator
from facelsys.schemes.subdivide import catmull_clark


def pairs_of(vertices, triangles, tol=None) -> set[tuple[int, int]]:
    tol = default_tolerance(vertices) if tol is None else tol
    return {tuple(p) for p in search_triangles(vertices, triangles, None, tol)[0].tolist()}


def oracle_pairs(vertices, triangles, tol=None) -> set[tuple[int, int]]:
    tol = default_tolerance(vertices) if tol is None else tol
    return {tuple(p) for p in oracle(vertices, triangles, None, tol).tolist()}


def same_as_oracle(mesh) -> set[tuple[int, int]]:
    triangles, _ = triangulate(mesh)
    mine = pairs_of(mesh.vertices, triangles)
    assert mine == oracle_pairs(mesh.vertices, triangles)
    return mine


def extruded(mesh, faces, **params):
    return apply_operator(mesh, "extrude", faces, **params)


def poked_box(depth: float = -1.5, levels: int = 3):
    """The unit box with its inset top extruded by `depth` (-1.5: through the bottom, -1:
    flat on it), Catmull-Clark subdivided (flat faces stay flat) `levels` times."""
    box = seeds.cube()
    top = int(np.argmax(box.face_normals[:, 2]))
    inset = apply_operator(box, "inset", [top], scale=0.6)
    mesh = extruded(inset.mesh, np.flatnonzero(inset.role_mask(0, "top")), height=depth).mesh
    for _ in range(levels):
        mesh = catmull_clark(mesh).mesh
    return mesh


@st.composite
def random_meshes(draw):
    """A seed extruded a few times on random faces with random (also negative) heights and
    scales: crossings, contact and many near misses."""
    mesh = draw(st.sampled_from([seeds.cube(), seeds.tetrahedron(), seeds.prism(5)]))
    for _ in range(draw(st.integers(1, 3))):
        faces = draw(st.lists(st.integers(0, mesh.n_faces - 1), min_size=1, unique=True))
        op = draw(st.sampled_from(["extrude", "stellate", "octahedral", "inset"]))
        params = {"height": draw(st.floats(-1.5, 1.0).filter(lambda h: abs(h) > 0.05))}
        if op == "inset":
            params = {"scale": draw(st.floats(0.1, 0.95))}
        elif op == "extrude":
            params["scale"] = draw(st.floats(0.3, 1.3))
        mesh = apply_operator(mesh, op, sorted(faces), **params).mesh
    return mesh


@settings(max_examples=60, deadline=None)
@given(random_meshes())
def test_the_same_pairs_as_the_numpy_detector_on_random_meshes(mesh):
    same_as_oracle(mesh)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 300), st.booleans(), st.floats(1e-6, 1.0))
def test_the_same_pairs_on_triangle_soups(seed, count, share, spread):
    """Random triangles, large and tiny (octaves of size), some sharing vertices or edges."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, (count, 1, 3))
    sizes = spread ** rng.uniform(0, 1, (count, 1, 1))
    vertices = (centres + sizes * rng.uniform(-1, 1, (count, 3, 3))).reshape(-1, 3)
    triangles = np.arange(3 * count).reshape(-1, 3)
    if share:
        triangles = rng.integers(0, max(4, count), (count, 3))
        distinct = (triangles[:, 0] != triangles[:, 1]) & (triangles[:, 1] != triangles[:, 2])
        triangles = triangles[distinct & (triangles[:, 0] != triangles[:, 2])]
    assert pairs_of(vertices, triangles) == oracle_pairs(vertices, triangles)


def test_degenerate_slivers_of_a_many_segment_extrusion():
    """extrude(repeat: 8, segments: 16, height: 0.01) on a cube: 128 thin rings of slivers
    stacked on each face (with 64 and 64 the report took 75 s: benchmarks/bench_printability
    times that one)."""
    mesh = extruded(seeds.cube(), None, height=0.01, segments=16, repeat=8).mesh
    assert same_as_oracle(mesh) == set()
    dented = extruded(mesh, [int(np.argmax(mesh.face_normals[:, 2]))], height=-0.5).mesh
    assert same_as_oracle(dented)


def test_flat_contact_vertex_and_edge_touching_and_near_misses():
    """Two unit squares (two triangles each) at heights 0 and z: flat on each other at z = 0
    (coplanar), then touching along an edge and at a vertex (the second tilted and moved),
    then parted by a twentieth and by twenty times the tolerance."""
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    triangles = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    tilt = np.array([[1, 0, 0], [0, 0.6, 0.8], [0, -0.8, 0.6]])
    tol = 1e-10 * np.sqrt(3)
    shift = np.array  # offsets as arrays (a list would concatenate)
    cases = {
        "flat": square + shift([0.5, 0.5, 0]),
        "edge": square @ tilt.T + shift([0, 1, 0]),
        "vertex": square @ tilt.T + shift([1, 1, 0]) - square[0] @ tilt.T,
        "within": square + shift([0.5, 0.5, tol / 20]),
        "beyond": square + shift([0.5, 0.5, 20 * tol]),
    }
    for name, other in cases.items():
        vertices = np.concatenate([square, other])
        mine = pairs_of(vertices, triangles, tol)
        assert mine == oracle_pairs(vertices, triangles, tol), name
        assert bool(mine) == (name != "beyond"), name
    kinds = search_triangles(np.concatenate([square, cases["flat"]]), triangles, None, tol)[1]
    assert set(kinds.tolist()) == {FLAT}


def test_found_in_the_same_order_whatever_the_threads():
    mesh = poked_box()
    triangles, _ = triangulate(mesh)
    tol = default_tolerance(mesh.vertices)
    before = intersect_kernels.threads()
    runs = []
    try:
        for count in (1, before):
            intersect_kernels.numba.set_num_threads(count)
            runs.append(search_triangles(mesh.vertices, triangles, None, tol))
    finally:
        intersect_kernels.numba.set_num_threads(before)
    (one, one_kinds), (many, many_kinds) = runs
    assert len(one) > 20 and np.array_equal(one, many) and np.array_equal(one_kinds, many_kinds)
    assert {tuple(p) for p in one.tolist()} == oracle_pairs(mesh.vertices, triangles, tol)


def test_the_verdict_stops_at_the_same_first_pair():
    mesh = poked_box()
    full = self_intersections(mesh)
    first = self_intersections(mesh, first=True)
    assert len(first.triangle_pairs) == 1 and len(full) > 20
    assert {tuple(first.triangle_pairs[0])} <= {tuple(p) for p in full.triangle_pairs.tolist()}
    again = self_intersections(mesh, first=True)
    assert np.array_equal(first.triangle_pairs, again.triangle_pairs)
    assert len(self_intersections(seeds.torus(40, 80), first=True)) == 0
    report = printability(mesh, verdict=True)
    assert not report.complete and "stopped at this first pair" in report.findings[0].message


def test_a_budget_stops_the_search_where_it_says():
    mesh = poked_box(-1.0)
    triangles, _ = triangulate(mesh)
    tol = default_tolerance(mesh.vertices)
    roomy = PairBudget(10**9)
    full = search_triangles(mesh.vertices, triangles, None, tol, roomy)[0]
    assert not roomy.cut and len(full) == len(
        search_triangles(mesh.vertices, triangles, None, tol)[0]
    )
    examined = 10**9 - roomy.left
    tight = PairBudget(examined // 3)
    cut = search_triangles(mesh.vertices, triangles, None, tol, tight)[0]
    assert tight.cut and tight.left == 0 and len(cut) < len(full)
    assert {tuple(p) for p in cut.tolist()} < {tuple(p) for p in full.tolist()}


def test_contact_regions_group_the_faces_in_contact():
    """Two dents poked through the bottom of a box: two regions, crossing; a cap laid flat
    on the bottom: one region of flat contact."""
    box = seeds.cube()
    top = int(np.argmax(box.face_normals[:, 2]))
    inset = apply_operator(box, "inset", [top], scale=0.6)
    cap = np.flatnonzero(inset.role_mask(0, "top"))
    flat = extruded(inset.mesh, cap, height=-1.0).mesh
    report = printability(flat)
    (finding,) = report.defects
    assert finding.region_count == 1 and finding.regions[0].kind == "flat contact"
    assert finding.regions[0].faces == len(finding.faces)
    assert finding.regions[0].pairs == len(finding.pairs)  # face pairs, as the message counts
    assert "in one region (flat contact" in finding.message
    poked = extruded(inset.mesh, cap, height=-1.5).mesh
    (finding,) = printability(poked).defects
    assert finding.regions[0].kind == "crossing"
    assert sum(r.faces for r in finding.regions) == len(finding.faces)
    assert sum(r.pairs for r in finding.regions) == len(finding.pairs)
    data = finding.to_dict()
    assert data["region_count"] == finding.region_count and "bbox" in data["regions"][0]


def test_faces_are_computed_once():
    mesh = poked_box(-1.0, 2)
    hits = self_intersections(mesh)
    assert hits.faces is hits.faces
    assert np.array_equal(hits.faces, np.unique(hits.pairs))
    assert set(np.unique(hits.kinds).tolist()) <= {CROSSING, FLAT}


def test_kernels_compile_without_a_cache_where_none_can_be_written(monkeypatch):
    """numba refuses cache=True where it finds no writable cache folder (a read-only install,
    no writable home): the kernels are then compiled in memory."""
    from facelsys.core import compiled

    real = compiled.njit

    def no_cache(**options):
        if options.get("cache"):
            raise RuntimeError("cannot cache function 'f': no locator available for file 'x'")
        return real(**options)

    monkeypatch.setattr(compiled, "njit", no_cache)

    def twice(x):
        return 2 * x

    assert compiled.jit()(twice)(21) == 42


@pytest.mark.parametrize("bad", [[[0, 1, 7]], [[-1, 0, 1]]])
def test_corners_out_of_range_are_refused(bad):
    vertices = np.zeros((3, 3))
    with pytest.raises(ValueError, match="must index the 3 vertices"):
        search_triangles(vertices, np.array([[0, 1, 2], *bad]))


def test_a_cap_keeps_the_report_bounded_and_says_at_least() -> None:
    """Unasked, `run` stops the search at its share of AUTO_PAIRS per chunk: some of the
    pairs, the same whatever the thread count, said as "at least"; asked, all of them."""
    mesh = poked_box(-1.0, 4)  # a cap flat on the bottom: thousands of pairs in contact
    whole = self_intersections(mesh)
    cap = FoundCap(most=50)
    some = self_intersections(mesh, cap=cap)
    assert cap.cut and 0 < len(some.triangle_pairs) < len(whole.triangle_pairs)
    kept = {tuple(p) for p in whole.triangle_pairs.tolist()}
    assert {tuple(p) for p in some.triangle_pairs.tolist()} <= kept
    before = intersect_kernels.threads()
    try:
        for count in (1, 2):
            intersect_kernels.numba.set_num_threads(count)
            again = self_intersections(mesh, cap=FoundCap(most=50))
            assert np.array_equal(again.triangle_pairs, some.triangle_pairs)
    finally:
        intersect_kernels.numba.set_num_threads(before)
    roomy = FoundCap(most=10 * len(whole.triangle_pairs))
    assert np.array_equal(self_intersections(mesh, cap=roomy).pairs, whole.pairs)
    assert not roomy.cut
    capped = printability(mesh, most=50)
    (finding,) = capped.defects
    assert finding.message.startswith("at least ") and "--printability" in finding.message
    assert not capped.complete and printability(mesh).complete
