"""The validator rejects every defect, says where, and accepts every control."""

from __future__ import annotations

import dataclasses
import re

import defects
import numpy as np
import pytest
from hypothesis import given, settings

from facelsys.core import seeds
from facelsys.core import validate as validate_module
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import TOPOLOGY_CHECKS, MeshValidityError, require_valid, validate
from facelsys.core.validate_checks import CHECKS
from facelsys.testing import closed_meshes, genus_two, operated_meshes, polycube

CONTROLS = {
    **{name: (lambda name=name: seeds.make_seed(name)) for name in seeds.SEEDS},
    "prism_3": lambda: seeds.prism(3),
    "antiprism_9": lambda: seeds.antiprism(9),
    "pyramid_7": lambda: seeds.pyramid(7),
    "torus_fine": lambda: seeds.torus(40, 17),
    "genus_two": genus_two,
    "block_3x3x3": lambda: polycube(np.ones((3, 3, 3), bool)),
}

EXPECTED_GENUS = {"torus": 1, "torus_fine": 1, "genus_two": 2}


@pytest.mark.parametrize("name", sorted(CONTROLS))
def test_controls_are_valid(name: str) -> None:
    report = validate(CONTROLS[name]())
    assert report.ok, str(report)
    assert report.components == 1
    assert report.genus == EXPECTED_GENUS.get(name, 0)
    assert report.euler_characteristic == 2 - 2 * report.genus
    assert report.volume is not None and report.volume > 0


def failed(report) -> set[str]:
    return {c.name for c in report.failures}


def test_open_mesh_names_its_boundary_edges() -> None:
    report = validate(defects.open_cube())
    assert "closed" in failed(report)
    check = report.check("closed")
    assert len(check.edges) == 4
    # The removed +z face had vertices 1, 5, 7, 3: its four edges are the boundary.
    assert {tuple(e) for e in check.edges.tolist()} == {(1, 5), (5, 7), (3, 7), (1, 3)}
    assert report.check("vertex_manifold").ok is None  # not run, not passed
    # An open surface encloses no volume: its signed sum depends on the origin.
    assert report.check("volume").ok is None and report.volume is None


def test_one_flipped_face_is_pinpointed() -> None:
    report = validate(defects.flipped_face_cube(face=2))
    assert failed(report) == {"oriented"}
    assert report.check("volume").ok is None
    assert report.check("oriented").faces.tolist() == [2]
    assert len(report.check("oriented").edges) == 4


def test_inside_out_mesh_fails_only_on_volume() -> None:
    report = validate(defects.inside_out_cube())
    assert failed(report) == {"volume"}
    assert report.volume == pytest.approx(-1.0)
    assert "inside-out" in report.check("volume").message


def test_two_solids_sharing_an_edge() -> None:
    report = validate(defects.cubes_sharing_edge())
    assert "edge_manifold" in failed(report)
    assert len(report.check("edge_manifold").edges) == 1


def test_two_solids_sharing_a_vertex() -> None:
    mesh = defects.cubes_sharing_vertex()
    report = validate(mesh)
    assert "vertex_manifold" in failed(report)
    pinched = report.check("vertex_manifold").vertices
    assert len(pinched) == 1
    np.testing.assert_allclose(mesh.vertices[pinched[0]], [0.5, 0.5, 0.5])
    # Faces meeting only at a point are not one surface either.
    assert "connected" in failed(report)


def test_separate_solids_are_not_connected() -> None:
    report = validate(defects.separate_cubes())
    assert failed(report) == {"connected"}
    assert report.components == 2
    assert len(report.check("connected").faces) == 6


def test_nan_vertex() -> None:
    report = validate(defects.nan_vertex_cube())
    assert "finite" in failed(report)
    assert report.check("finite").vertices.tolist() == [3]
    assert report.check("volume").ok is None


def test_zero_area_sliver() -> None:
    mesh = defects.sliver_cube()
    report = validate(mesh)
    assert failed(report) == {"zero_area"}, str(report)
    assert report.check("zero_area").faces.tolist() == [mesh.n_faces - 1]


def test_duplicated_face_is_named() -> None:
    report = validate(defects.duplicated_face_cube())
    assert "edge_manifold" in failed(report)
    assert "duplicated faces: 1 = 6" in report.check("edge_manifold").message


def test_near_zero_edge() -> None:
    report = validate(defects.short_edge_cube(1e-12))
    assert failed(report) == {"short_edge"}, str(report)
    assert len(report.check("short_edge").edges) == 1
    assert validate(defects.short_edge_cube(1e-3)).ok


def test_repeated_vertex_in_a_face() -> None:
    report = validate(defects.repeated_vertex_mesh())
    assert "repeated_vertex" in failed(report)
    assert report.check("repeated_vertex").faces.tolist() == [0]


def test_unused_vertex() -> None:
    report = validate(defects.unused_vertex_cube())
    assert failed(report) == {"unused_vertex"}
    assert report.check("unused_vertex").vertices.tolist() == [8]


def test_face_with_two_corners() -> None:
    report = validate(defects.digon_mesh())
    assert "face_degree" in failed(report)
    assert report.check("face_degree").faces.tolist() == [4]


def test_empty_mesh_is_invalid() -> None:
    report = validate(PolyMesh(np.zeros((0, 3)), [0], np.zeros(0, np.int64)))
    assert not report.ok


def test_require_valid_raises_with_the_report() -> None:
    with pytest.raises(MeshValidityError) as caught:
        require_valid(defects.open_cube(), "open.obj")
    assert "open.obj" in str(caught.value)
    assert "boundary edges" in str(caught.value)
    assert not caught.value.report.ok


def test_report_serialises() -> None:
    data = validate(defects.flipped_face_cube()).to_dict()
    assert data["ok"] is False
    oriented = next(c for c in data["checks"] if c["name"] == "oriented")
    assert oriented["faces"] == [2]


def test_tiny_faces_far_from_origin_are_not_degenerate() -> None:
    """Fractal detail: a cube of size 1e-6 placed at 1e3 keeps its area and volume."""
    cube = seeds.cube()
    small = cube.replace(vertices=cube.vertices * 1e-6 + 1e3)
    report = validate(small)
    assert report.ok, str(report)
    assert report.volume == pytest.approx(1e-18, rel=1e-6)


@settings(max_examples=60, deadline=None)
@given(closed_meshes())
def test_random_closed_meshes_validate(mesh: PolyMesh) -> None:
    report = validate(mesh)
    assert report.ok, str(report)
    assert report.n_vertices - report.n_edges + report.n_faces == 2 - 2 * report.genus


@settings(max_examples=60, deadline=None)
@given(closed_meshes())
def test_any_single_flip_is_caught(mesh: PolyMesh) -> None:
    faces = mesh.faces()
    faces[len(faces) // 2] = faces[len(faces) // 2][::-1]
    report = validate(PolyMesh.from_faces(mesh.vertices, faces))
    assert "oriented" in failed(report)
    assert len(faces) // 2 in report.check("oriented").faces.tolist()


@settings(max_examples=60, deadline=None)
@given(closed_meshes())
def test_any_removed_face_opens_the_mesh(mesh: PolyMesh) -> None:
    faces = mesh.faces()
    removed = faces.pop(0)
    report = validate(PolyMesh.from_faces(mesh.vertices, faces))
    assert "closed" in failed(report)
    assert len(report.check("closed").edges) == len(removed)


@settings(max_examples=40, deadline=None)
@given(operated_meshes())
def test_operated_meshes_keep_their_topology(mesh: PolyMesh) -> None:
    report = validate(mesh)
    for name in ("closed", "edge_manifold", "oriented", "vertex_manifold", "connected", "euler"):
        assert report.check(name).ok, str(report)


def test_a_two_gon_leaves_the_fan_walk_not_run() -> None:
    """A 2-gon is a one-corner fan, which the fan walk assumes away: with a 2-gon in the
    mesh the vertex check is not run (never passed), and the pieces are counted apart."""
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    mesh = PolyMesh.from_faces(vertices, [[0, 1], [0, 2, 3], [0, 3, 2]])
    report = validate(mesh)
    assert report.check("face_degree").ok is False
    assert report.check("vertex_manifold").ok is None
    assert report.check("connected").ok is False and report.components == 2
    assert report.check("euler").ok is None


@pytest.mark.filterwarnings("ignore:overflow encountered", "ignore:invalid value encountered")
def test_faces_too_big_to_measure_count_as_without_area() -> None:
    """A cube 1e200 wide: its areas overflow to NaN ratios, which must fail zero_area (a
    minimum that skipped NaN would pass it). (The overflow warnings come from the geometry
    worker thread, which np.errstate in this one would not reach.)"""
    cube = seeds.cube()
    report = validate(cube.replace(vertices=cube.vertices * 1e200))
    assert report.check("zero_area").ok is False
    assert sorted(report.check("zero_area").faces.tolist()) == list(range(6))


def test_no_worker_outlives_validate(monkeypatch: pytest.MonkeyPatch) -> None:
    """When a check raises, the validator's worker threads are waited for, not left running."""
    import threading

    def broken(found):
        raise RuntimeError("a bug in a check")

    # The edge checks run while the workers look for repeated vertices and measure the mesh.
    table = tuple(
        dataclasses.replace(spec, check=broken) if spec.name == "closed" else spec
        for spec in CHECKS
    )
    monkeypatch.setattr(validate_module, "CHECKS", table)
    before = {t.ident for t in threading.enumerate()}
    with pytest.raises(RuntimeError, match="a bug in a check"):
        validate(seeds.make_seed("torus", 40, 30))
    assert {t.ident for t in threading.enumerate() if t.is_alive()} <= before


def test_the_checks_run_in_the_documented_order() -> None:
    """The table of checks is the list the validator's docstring gives, in its order; the
    report names them so."""
    documented = re.findall(r"^- `(\w+)`:", validate_module.__doc__ or "", re.MULTILINE)
    assert [spec.name for spec in CHECKS] == documented
    report = validate(seeds.cube())
    assert [check.name for check in report.checks] == documented
    assert set(TOPOLOGY_CHECKS) == set(documented) - {"short_edge", "zero_area", "volume"}
