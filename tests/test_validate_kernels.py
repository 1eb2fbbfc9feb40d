"""The compiled validator passes (facelsys.core.validate_kernels) give the numpy path's answers:
the same reports, message for message and index for index, and the same topology, on valid,
broken and shuffled meshes, hypothesis-drawn ones and hand-made ones (long rows, pinches,
pieces of equal size, mixed degrees). And small meshes' sorted pairing builds scipy's
vertex adjacency, array for array."""

from __future__ import annotations

import sys

import defects
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.core import seeds, topology
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import ValidationReport, validate
from facelsys.core.validate_checks import component_labels
from facelsys.testing import closed_meshes


def _fresh(mesh: PolyMesh) -> PolyMesh:
    """The same arrays in a new mesh: nothing derived is cached yet."""
    return PolyMesh(mesh.vertices, mesh.face_offsets, mesh.corner_vertex)


def _both(mesh: PolyMesh) -> tuple[PolyMesh, PolyMesh]:
    """(numpy path, compiled path) meshes of the same arrays."""
    plain = _fresh(mesh)
    assert not plain.topology.compiled
    with pytest.MonkeyPatch.context() as monkeypatch:
        monkeypatch.setattr(topology, "COMPILED_CORNERS", 1)
        monkeypatch.setattr(topology, "COLD_CORNERS", 1)
        compiled = _fresh(mesh)
        assert compiled.topology.compiled  # decided as the topology is made
    return plain, compiled


def _facts(report: ValidationReport) -> list[object]:
    """Everything a report says, index arrays in full."""
    facts: list[object] = [
        report.n_vertices,
        report.n_edges,
        report.n_faces,
        report.euler_characteristic,
        report.components,
        report.genus,
        report.volume,
        str(report),
    ]
    for check in report.checks:
        facts += [check.name, check.ok, check.message]
        facts += [check.faces.tolist(), check.edges.tolist(), check.vertices.tolist()]
    return facts


def assert_same_answers(mesh: PolyMesh) -> None:
    """Report and topology of the compiled path equal the numpy path's."""
    plain, compiled = _both(mesh)
    expected, found = validate(plain), validate(compiled)
    assert _facts(found) == _facts(expected), f"numpy:\n{expected}\ncompiled:\n{found}"
    a, b = _both(mesh)
    ta, tb = a.topology, b.topology
    # The compiled check decides the pairing itself (a wrong 'not paired' would fall back to
    # the numpy search and hide behind its right answers).
    assert tb.fan_check.paired == (ta._adjacency is not None)
    assert tb.is_closed_manifold_edges == ta.is_closed_manifold_edges
    assert tb.n_edges == ta.n_edges
    assert np.array_equal(tb.edge_use_count, ta.edge_use_count)
    assert np.array_equal(tb.vertex_valence, ta.vertex_valence)
    assert np.array_equal(tb.opposite_corner, ta.opposite_corner)
    if expected.check("vertex_manifold").ok is not None:  # the walk's contract holds
        assert np.array_equal(tb.pinched_vertices, ta.pinched_vertices)
    if ta.is_closed_manifold_edges and len(ta.pinched_vertices) == 0:
        count_a, labels_a = component_labels(a, True)
        count_b, labels_b = component_labels(b, True)
        assert count_b == count_a
        assert np.array_equal(labels_b, labels_a)


def _shuffled(mesh: PolyMesh, seed: int) -> PolyMesh:
    """The same surface with vertex ids and face order permuted (rows of any order)."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(mesh.n_vertices)
    new_id = np.empty_like(order)
    new_id[order] = np.arange(len(order))
    faces = [[int(new_id[v]) for v in face] for face in mesh.faces()]
    faces = [faces[k] for k in rng.permutation(len(faces))]
    return PolyMesh.from_faces(mesh.vertices[order], faces)


def _joined(*meshes: PolyMesh, glue: bool = False) -> PolyMesh:
    """Pieces side by side (vertex ids after each other), or all sharing vertex 0 (`glue`)."""
    vertices, faces, base = [], [], 0
    for k, mesh in enumerate(meshes):
        vertices.append(mesh.vertices + 3.0 * k)
        for face in mesh.faces():
            faces.append([0 if glue and v == 0 else int(v) + base for v in face])
        base += mesh.n_vertices
    return PolyMesh.from_faces(np.concatenate(vertices), faces)


def _double_cone(n: int) -> PolyMesh:
    """An n-gon bipyramid: two apexes of valence n (long rows when n > SHORT_ROW)."""
    angles = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros(n)], axis=1)
    vertices = np.concatenate([[(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)], ring])
    a = 2 + np.arange(n)
    b = 2 + (np.arange(n) + 1) % n
    top = np.stack([np.zeros(n, np.int64), a, b], axis=1)
    bottom = np.stack([np.ones(n, np.int64), b, a], axis=1)
    corners = np.stack([top, bottom], axis=1).reshape(-1)
    return PolyMesh(vertices, np.arange(0, len(corners) + 1, 3), corners)


def _bouquet(fans: list[int]) -> PolyMesh:
    """Closed pieces sharing only vertex 0, a fan of k corners there each: a pillow of two
    triangles (2) or a tetrahedron (3); valence sum(fans) at vertex 0."""
    faces: list[list[int]] = []
    n = 1
    for k in fans:
        a, b, c = n, n + 1, n + 2
        n += k
        if k == 2:
            faces += [[0, a, b], [0, b, a]]
        else:
            faces += [[0, a, b], [0, b, c], [0, c, a], [a, c, b]]
    return PolyMesh.from_faces(np.random.default_rng(len(fans)).normal(size=(n, 3)), faces)


def _broken_cone(how: str) -> PolyMesh:
    """A bipyramid of 40 with an apex face doubled or flipped: a long row in error."""
    faces = _double_cone(40).faces()
    faces = [*faces, faces[6]] if how == "doubled" else [faces[6][::-1], *faces]
    return PolyMesh.from_faces(_double_cone(40).vertices, faces)


def _chain(count: int) -> PolyMesh:
    """`count` cubes, each sharing a corner with the next: count - 1 pinched vertices."""
    cube = seeds.cube()
    faces, vertices = [], []
    for k in range(count):
        base = 7 * k  # the previous cube's vertex 7 is this one's vertex 0
        vertices.append(cube.vertices[1:] + k if k else cube.vertices)
        faces += [[base + v for v in face] for face in cube.faces()]
    return PolyMesh.from_faces(np.concatenate(vertices), faces)


def _mixed() -> PolyMesh:
    """Triangles and quads and a hexagon: no uniform degree."""
    return seeds.prism(6)


MESHES = {
    "torus": lambda: seeds.torus(12, 7),
    "torus_shuffled": lambda: _shuffled(seeds.torus(12, 7), 1),
    "prism_mixed": _mixed,
    "prism_mixed_shuffled": lambda: _shuffled(_mixed(), 2),
    "double_cone_40": lambda: _double_cone(40),
    "double_cone_40_shuffled": lambda: _shuffled(_double_cone(40), 3),
    "two_tori_equal": lambda: _shuffled(_joined(seeds.torus(6, 4), seeds.torus(6, 4)), 4),
    "three_pieces": lambda: _shuffled(_joined(seeds.cube(), seeds.torus(6, 4), seeds.cube()), 5),
    **{f"bouquet_{fans}": lambda fans=fans: _bouquet(fans) for fans in ([2, 2], [2, 3], [3, 3])},
    "cone_doubled_face": lambda: _broken_cone("doubled"),
    "cone_flipped_face": lambda: _broken_cone("flipped"),
    "cones_glued_at_apex": lambda: _joined(_double_cone(20), _double_cone(24), glue=True),
    "cubes_glued_at_corner": lambda: _joined(seeds.cube(), seeds.cube(), glue=True),
    "cubes_chained_at_corners": lambda: _chain(4),
    "unused_vertex_in_piece": lambda: PolyMesh.from_faces(
        np.concatenate([[(5.0, 5.0, 5.0)], _joined(seeds.cube(), seeds.cube()).vertices]),
        [[v + 1 for v in f] for f in _joined(seeds.cube(), seeds.cube()).faces()],
    ),
    **{name: getattr(defects, name) for name in dir(defects) if name.endswith(("cube", "mesh"))},
}


@pytest.mark.parametrize("name", sorted(MESHES))
def test_compiled_passes_answer_as_numpy(name: str) -> None:
    assert_same_answers(MESHES[name]())


DAMAGE = ["none", "delete", "flip", "duplicate", "weld", "glue", "split", "nan", "loop"]


@st.composite
def damaged(draw: st.DrawFn) -> PolyMesh:
    """A random closed mesh, shuffled, then maybe broken in one way."""
    mesh = _shuffled(draw(closed_meshes(max_labels=1)), draw(st.integers(0, 2**32 - 1)))
    faces, vertices = mesh.faces(), mesh.vertices.copy()
    kind = draw(st.sampled_from(DAMAGE))
    pick = draw(st.integers(0, len(faces) - 1))
    if kind == "delete":
        del faces[pick]
    elif kind == "flip":
        faces[pick] = faces[pick][::-1]
    elif kind == "duplicate":
        faces.append(list(faces[pick]))
    elif kind == "weld":
        a, b = draw(st.permutations(range(len(vertices))))[:2]
        faces = [[a if v == b else v for v in f] for f in faces]
    elif kind == "glue":  # a second copy sharing one vertex: pinched there
        n, v = len(vertices), faces[pick][0]
        faces += [[v if x == v else x + n for x in f] for f in faces]
        vertices = np.concatenate([vertices, vertices + 3.0])
    elif kind == "split":  # one face on fresh copies of its vertices: open
        fresh = list(range(len(vertices), len(vertices) + len(faces[pick])))
        vertices = np.concatenate([vertices, vertices[faces[pick]]])
        faces[pick] = fresh
    elif kind == "nan":
        vertices[faces[pick][0], 2] = np.nan
    elif kind == "loop":
        faces[pick] = [faces[pick][0], *faces[pick]]
    return PolyMesh.from_faces(vertices, faces)


@settings(max_examples=200, deadline=None)
@given(damaged())
def test_compiled_passes_answer_as_numpy_on_random_meshes(mesh: PolyMesh) -> None:
    assert_same_answers(mesh)


def assert_same_adjacency(mesh: PolyMesh) -> None:
    """The sorted pairing of a small mesh and scipy's sparse one agree, dtypes included."""
    mine = _fresh(mesh).topology._sorted_adjacency()
    with pytest.MonkeyPatch.context() as monkeypatch:
        monkeypatch.setattr(topology, "SORTED_CORNERS", 0)
        theirs = _fresh(mesh).topology._adjacency
    assert (mine is None) == (theirs is None)
    if mine is not None:
        for name in ("offsets", "heads", "corner", "reverse_corner"):
            a, b = getattr(mine, name), getattr(theirs, name)
            assert a.dtype == b.dtype and np.array_equal(a, b), name


@pytest.mark.parametrize("name", sorted(MESHES))
def test_sorted_pairing_builds_scipys_adjacency(name: str) -> None:
    assert_same_adjacency(MESHES[name]())


@settings(max_examples=150, deadline=None)
@given(damaged())
def test_sorted_pairing_builds_scipys_adjacency_on_random_meshes(mesh: PolyMesh) -> None:
    assert_same_adjacency(mesh)


def test_a_big_mesh_takes_the_compiled_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    """From COMPILED_CORNERS on, with numba in the process, the topology answers from the
    compiled check, unpatched; without numba only from COLD_CORNERS on."""
    import facelsys.core.validate_kernels  # noqa: F401  (numba in the process)

    mesh = seeds.torus(256, 256)
    assert mesh.n_corners == topology.COMPILED_CORNERS
    assert mesh.topology.compiled
    report = validate(mesh)
    assert report.ok and report.genus == 1
    assert mesh.topology.__dict__["fan_check"].paired
    assert "_adjacency" not in mesh.topology.__dict__  # no sparse matrices were built
    monkeypatch.delitem(sys.modules, "numba")
    assert not _fresh(mesh).topology.compiled
    monkeypatch.setattr(topology, "COLD_CORNERS", mesh.n_corners)
    assert _fresh(mesh).topology.compiled


def test_a_million_corner_fan_is_not_quadratic(monkeypatch: pytest.MonkeyPatch) -> None:
    """An apex of valence 2**20 is sorted and bisected, not compared pairwise."""
    monkeypatch.setattr(topology, "COMPILED_CORNERS", 1)
    monkeypatch.setattr(topology, "COLD_CORNERS", 1)
    report = validate(_double_cone(1 << 20))
    assert report.ok and report.genus == 0


def test_pinched_long_row_is_found(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two fans of 20 and 24 corners at one vertex: a long row (sorted) that is pinched."""
    monkeypatch.setattr(topology, "COMPILED_CORNERS", 1)
    monkeypatch.setattr(topology, "COLD_CORNERS", 1)
    mesh = _joined(_double_cone(20), _double_cone(24), glue=True)
    assert mesh.topology.pinched_vertices.tolist() == [0]
    assert validate(mesh).check("vertex_manifold").ok is False


def test_a_one_corner_fan_is_a_pinch(monkeypatch: pytest.MonkeyPatch) -> None:
    """A 2-gon's corner is a fan of its own, as the numpy walk finds
    (tests/test_mesh.py), whichever corner the compiled walk starts from."""
    monkeypatch.setattr(topology, "COMPILED_CORNERS", 1)
    monkeypatch.setattr(topology, "COLD_CORNERS", 1)
    octahedron = seeds.make_seed("octahedron")
    vertices = np.concatenate([octahedron.vertices, [(2.0, 0.0, 0.0)]])
    for at in (0, 8):
        faces = octahedron.faces()
        faces.insert(at, [0, 6])
        mesh = PolyMesh.from_faces(vertices, faces)
        assert mesh.topology.is_closed_manifold_edges
        assert mesh.topology.pinched_vertices.tolist() == [0]


def test_warm_up_loads_the_passes_once_for_big_results(monkeypatch: pytest.MonkeyPatch) -> None:
    """A run predicted at WARM_FACES or more starts one loading thread while a core is spare;
    smaller ones, or a saturated machine, none."""
    from facelsys.core import validate as validate_module

    monkeypatch.setattr(validate_module, "_warming", [])
    monkeypatch.setattr(validate_module.os, "getloadavg", lambda: (9.0, 9.0, 9.0))
    assert validate_module.warm_up(validate_module.WARM_FACES) is None  # no core to spare
    monkeypatch.setattr(validate_module.os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    interval = sys.getswitchinterval()
    assert validate_module.warm_up(validate_module.WARM_FACES - 1) is None
    thread = validate_module.warm_up(validate_module.WARM_FACES)
    assert thread is not None
    assert validate_module.warm_up(10 * validate_module.WARM_FACES) is None  # started already
    thread.join(timeout=120)
    assert not thread.is_alive()
    assert "facelsys.core.validate_kernels" in sys.modules
    assert sys.getswitchinterval() == interval  # the loading thread's shorter one undone


def test_operators_questions_do_not_start_the_compiled_check() -> None:
    """A scheme asks `is_closed_manifold_edges` and then numbers edges: on a compiled mesh
    that stays the sparse pairing alone, with no compiled pass on top."""
    import facelsys.core.validate_kernels  # noqa: F401  (numba in the process)

    topo = seeds.torus(256, 256).topology
    assert topo.compiled
    assert topo.is_closed_manifold_edges and topo.n_edges == topo.n_corners // 2
    assert len(topo.edge_of_corner) == topo.n_corners
    assert "fan_check" not in topo.__dict__
