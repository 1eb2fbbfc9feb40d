"""Mesh files: round trips, triangulated exports checked by independent libraries, atomic
writes, and readers that reject malformed or invalid input with a useful message."""

from __future__ import annotations

import json
import os
import re
import struct
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import lib3mf
import manifold3d
import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from painting import CORE_3MF, SLIC3RPE, paint_label

import facelsys.io.obj
import facelsys.io.off
import facelsys.io.ply
import facelsys.io.stl
import facelsys.io.text
import facelsys.io.threemf
from facelsys.base.errors import MeshFormatError
from facelsys.core.geometry import unit_normals
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import STRAIGHT_TURN, _fan_safe, _triangulate_projected, triangulate
from facelsys.core.validate import MeshValidityError
from facelsys.io import FORMATS, atomic_write, load_mesh, parse_size, save_mesh, scaled_to
from facelsys.io.threemf import PAINTED_LABELS, paint_code
from facelsys.launch import run_command
from facelsys.testing import closed_meshes

POLYGON_FORMATS = ("obj", "ply", "off")
TRIANGLE_FORMATS = ("stl", "glb", "3mf")


# -- test meshes --------------------------------------------------------------------------
def unit_cube() -> PolyMesh:
    v = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [1, 3, 7, 5], [3, 2, 6, 7], [2, 0, 4, 6]]
    labels = LabelTable.from_names(["bottom", "top", "side"], [(255, 0, 0), (0, 128, 255), None])
    return PolyMesh.from_faces(v, faces, [0, 1, 2, 2, 2, 2], labels)


def prism(outline: np.ndarray, labels: LabelTable | None = None) -> PolyMesh:
    """Extrude a counter-clockwise 2D outline by 1: two n-gon caps and n quads."""
    n = len(outline)
    v = np.vstack([np.c_[outline, np.zeros(n)], np.c_[outline, np.ones(n)]])
    caps = [list(range(n - 1, -1, -1)), list(range(n, 2 * n))]
    sides = [[i, (i + 1) % n, (i + 1) % n + n, i + n] for i in range(n)]
    face_label = [0, 1] + [2] * n
    labels = labels or LabelTable.from_names(["cap_low", "cap_high", "wall"])
    return PolyMesh.from_faces(v, caps + sides, face_label, labels)


L_OUTLINE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)


def l_prism() -> PolyMesh:
    return prism(L_OUTLINE)


def hex_prism() -> PolyMesh:
    angle = np.arange(6) * np.pi / 3
    return prism(np.c_[np.cos(angle), np.sin(angle)])


def torus_grid(ring: int = 24, sides: int = 12, labels: int = 3) -> PolyMesh:
    i, j = np.meshgrid(np.arange(ring), np.arange(sides), indexing="ij")
    a, b = 2 * np.pi * i / ring, 2 * np.pi * j / sides
    r = 2.0 + np.cos(b)
    v = np.stack([r * np.cos(a), r * np.sin(a), np.sin(b)], axis=-1).reshape(-1, 3)
    i1, j1 = (i + 1) % ring, (j + 1) % sides
    quads = np.stack([i * sides + j, i1 * sides + j, i1 * sides + j1, i * sides + j1], axis=-1)
    face_label = ((i + j) % labels).reshape(-1)
    table = LabelTable.from_names([f"band{k}" for k in range(labels)])
    return PolyMesh.from_faces(v, quads.reshape(-1, 4), face_label, table)


def bent_l_prism() -> PolyMesh:
    """The L prism with one top corner raised: a non-planar concave L and two skew quads."""
    mesh = l_prism()
    v = mesh.vertices.copy()
    v[10, 2] = 1.5
    return mesh.replace(vertices=v)


VALID_MESHES = {
    "cube": unit_cube,
    "l_prism": l_prism,
    "bent_l_prism": bent_l_prism,
    "hex_prism": hex_prism,
    "torus": torus_grid,
}


def open_cube() -> PolyMesh:
    cube = unit_cube()
    return PolyMesh.from_faces(cube.vertices, cube.faces()[1:])


def canonical(mesh: PolyMesh) -> list[tuple[str, tuple[int, ...]]]:
    """Faces with their label names, each rotated to start at its smallest vertex, sorted:
    equal for meshes that differ only in face order and starting corner."""
    out = []
    for face, label in zip(mesh.faces(), mesh.face_label.tolist(), strict=True):
        k = face.index(min(face))
        out.append((mesh.labels.names[label], tuple(face[k:] + face[:k])))
    return sorted(out)


# -- round trips --------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", POLYGON_FORMATS)
@pytest.mark.parametrize("name", sorted(VALID_MESHES))
def test_polygon_round_trip(tmp_path: Path, fmt: str, name: str) -> None:
    mesh = VALID_MESHES[name]()
    path = tmp_path / f"mesh.{fmt}"
    save_mesh(mesh, path)
    back = load_mesh(path)
    assert np.array_equal(back.vertices, mesh.vertices)  # bit-exact
    assert back.n_faces == mesh.n_faces
    if fmt == "off":  # labels travel as colours only
        assert sorted(back.faces()) == sorted(mesh.faces())
        colors = mesh.labels.color_array()[mesh.face_label]
        assert np.array_equal(back.labels.color_array()[back.face_label], colors)
    else:
        assert back.labels == mesh.labels
        assert canonical(back) == canonical(mesh)
    if fmt in ("ply", "off"):  # these keep the face order
        assert back.faces() == mesh.faces()


def test_round_trip_keeps_awkward_coordinates(tmp_path: Path) -> None:
    cube = unit_cube()
    v = cube.vertices * np.array([1e-300, np.pi, 1 / 3]) + np.array([1e17, -0.1, 5e-324])
    mesh = cube.replace(vertices=v)
    for fmt in POLYGON_FORMATS:
        save_mesh(mesh, tmp_path / f"m.{fmt}")
        assert np.array_equal(load_mesh(tmp_path / f"m.{fmt}", validate=False).vertices, v)


def test_ply_keeps_unused_labels_and_reads_in_trimesh(tmp_path: Path) -> None:
    mesh = unit_cube().replace(labels=unit_cube().labels.with_label("spare", (1, 2, 3)))
    save_mesh(mesh, tmp_path / "m.ply")
    assert load_mesh(tmp_path / "m.ply").labels == mesh.labels
    loaded = trimesh.load(tmp_path / "m.ply", process=False)
    assert len(loaded.faces) == 12


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mesh=closed_meshes(), block=st.sampled_from([1, 3, 1 << 18]))
def test_ply_face_records_by_degree_run_equal_the_scatter(
    tmp_path_factory, mesh: PolyMesh, block: int
) -> None:
    """Face records written run by run of one degree, block by block, are the bytes the
    general scatter packs."""
    folder = tmp_path_factory.mktemp("ply")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(facelsys.io.ply, "_BLOCK_FACES", block)
        save_mesh(mesh, folder / "runs.ply")
        patch.setattr(facelsys.io.ply, "_MAX_DEGREE_RUNS", -1)
        save_mesh(mesh, folder / "scatter.ply")
    assert (folder / "runs.ply").read_bytes() == (folder / "scatter.ply").read_bytes()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mesh=closed_meshes(), fmt=st.sampled_from(POLYGON_FORMATS))
def test_random_closed_meshes_round_trip(tmp_path_factory, mesh: PolyMesh, fmt: str) -> None:
    path = tmp_path_factory.mktemp("rt") / f"m.{fmt}"
    save_mesh(mesh, path)
    back = load_mesh(path)
    assert np.array_equal(back.vertices, mesh.vertices)
    assert sorted(back.faces()) == sorted(mesh.faces())


# -- triangulated exports -----------------------------------------------------------------
def load_triangles(path: Path) -> trimesh.Trimesh:
    """The file as one trimesh mesh. GLB primitives share one POSITION accessor, but trimesh
    copies it into each primitive, so coincident vertices are merged back (exactly: they are
    the same float32 values; with Pillow installed trimesh gives each material its own texture
    visuals, which merging must ignore)."""
    loaded = trimesh.load(path, force="mesh")
    loaded.merge_vertices(merge_tex=True, merge_norm=True)
    return loaded


def manifold_of(tri: trimesh.Trimesh) -> manifold3d.Manifold:
    mesh = manifold3d.Mesh(
        vert_properties=np.asarray(tri.vertices, dtype=np.float32),
        tri_verts=np.asarray(tri.faces, dtype=np.uint32),
    )
    mesh.merge()
    return manifold3d.Manifold(mesh)


@pytest.mark.parametrize("fmt", TRIANGLE_FORMATS)
@pytest.mark.parametrize("name", sorted(VALID_MESHES))
def test_triangulated_export_is_a_closed_solid(tmp_path: Path, fmt: str, name: str) -> None:
    if fmt == "3mf":
        pytest.importorskip("lxml", reason="trimesh reads 3MF only with lxml installed")
    mesh = VALID_MESHES[name]()
    path = tmp_path / f"mesh.{fmt}"
    save_mesh(mesh, path)
    tri = load_triangles(path)
    assert len(tri.faces) == int((mesh.face_degree - 2).sum())
    assert tri.is_watertight
    assert tri.is_winding_consistent
    # the volume our own triangulation encloses (differs from mesh.volume for skew faces)
    p = mesh.vertices[triangulate(mesh)[0]]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert volume > 0
    assert tri.volume == pytest.approx(volume, rel=1e-5)
    solid = manifold_of(tri)
    assert solid.status() == manifold3d.Error.NoError
    assert solid.volume() == pytest.approx(volume, rel=1e-5)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mesh=closed_meshes())
def test_random_closed_meshes_triangulate_to_manifolds(mesh: PolyMesh) -> None:
    tris, _ = triangulate(mesh)
    solid = manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=mesh.vertices.astype(np.float32), tri_verts=tris.astype(np.uint32)
        )
    )
    assert solid.status() == manifold3d.Error.NoError
    assert solid.volume() > 0


def srgb_to_linear_reference(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def read_glb(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    json_length, json_kind = struct.unpack_from("<I4s", data, 12)
    assert json_kind == b"JSON" and json_length % 4 == 0
    bin_length, bin_kind = struct.unpack_from("<I4s", data, 20 + json_length)
    assert bin_kind == b"BIN\x00" and bin_length % 4 == 0
    body = data[28 + json_length :]
    assert len(body) == bin_length
    return json.loads(data[20 : 20 + json_length]), body


def test_glb_materials_are_linearised_label_colours(tmp_path: Path) -> None:
    mesh = unit_cube()
    save_mesh(mesh, tmp_path / "m.glb")
    doc, _ = read_glb(tmp_path / "m.glb")
    assert [m["name"] for m in doc["materials"]] == list(mesh.labels.names)
    for material, color in zip(doc["materials"], mesh.labels.colors, strict=True):
        pbr = material["pbrMetallicRoughness"]
        expected = [srgb_to_linear_reference(c / 255) for c in color] + [1.0]
        assert pbr["baseColorFactor"] == pytest.approx(expected, abs=1e-12)
        assert pbr["metallicFactor"] == 0.0
    # the top label is sRGB (0, 128, 255): 128/255 decodes to 0.2158605, not 0.502
    top = doc["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"]
    assert top == pytest.approx([0.0, 0.2158605, 1.0, 1.0], abs=1e-6)
    primitives = doc["meshes"][0]["primitives"]
    assert {p["attributes"]["POSITION"] for p in primitives} == {0}
    counts = {p["material"]: doc["accessors"][p["indices"]]["count"] // 3 for p in primitives}
    assert counts == {0: 2, 1: 2, 2: 8}
    assert "NORMAL" not in primitives[0]["attributes"]


def test_3mf_has_a_named_material_per_label(tmp_path: Path) -> None:
    mesh = l_prism()
    save_mesh(mesh, tmp_path / "m.3mf")
    with zipfile.ZipFile(tmp_path / "m.3mf") as package:
        root = ET.fromstring(package.read("3D/3dmodel.model"))
    ns = {"m": "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"}
    bases = root.findall(".//m:basematerials/m:base", ns)
    assert [b.get("name") for b in bases] == list(mesh.labels.names)
    expected = [f"#{r:02X}{g:02X}{b:02X}FF" for r, g, b in mesh.labels.colors]
    assert [b.get("displaycolor") for b in bases] == expected
    triangles = root.findall(".//m:triangle", ns)
    default = root.find(".//m:object", ns).get("pindex")  # triangles without p1 use it
    _, tri_face = triangulate(mesh)
    labels = [int(t.get("p1", default)) for t in triangles]
    assert labels == mesh.face_label[tri_face].tolist()
    coords = [float(v.get("x")) for v in root.findall(".//m:vertex", ns)]
    assert np.array_equal(np.float32(coords), mesh.vertices[:, 0].astype(np.float32))


def test_3mf_is_byte_identical_for_the_same_mesh_and_reads_back(tmp_path: Path) -> None:
    pytest.importorskip("lxml", reason="trimesh reads 3MF only with lxml installed")
    mesh = torus_grid()
    save_mesh(mesh, tmp_path / "a.3mf")
    os.utime(tmp_path, (0, 0))  # nothing of the clock or the folder reaches the package
    save_mesh(mesh, tmp_path / "b.3mf")
    assert (tmp_path / "a.3mf").read_bytes() == (tmp_path / "b.3mf").read_bytes()
    with zipfile.ZipFile(tmp_path / "a.3mf") as package:
        assert {(i.date_time, i.create_system, i.external_attr) for i in package.infolist()} == {
            ((1980, 1, 1, 0, 0, 0), 3, 0o644 << 16)
        }
    back = load_mesh(tmp_path / "a.3mf")  # validated on the way in
    assert back.n_faces == 2 * mesh.n_faces
    assert trimesh.load(tmp_path / "a.3mf", force="mesh").is_watertight


def test_3mf_reads_in_lib3mf_strictly_with_its_materials(tmp_path: Path) -> None:
    """lib3mf, the 3MF consortium's reference reader, in strict mode: no warning (the
    PrusaSlicer attributes are in a declared namespace of their own), the mesh, the unit and
    a base material per label with its colour."""
    mesh = l_prism()
    save_mesh(mesh, tmp_path / "m.3mf", units="in")
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.ReadFromFile(str(tmp_path / "m.3mf"))
    assert [reader.GetWarning(i) for i in range(reader.GetWarningCount())] == []
    assert model.GetUnit() == lib3mf.ModelUnit.Inch
    objects = model.GetMeshObjects()
    assert objects.MoveNext()
    part = objects.GetCurrentMeshObject()
    tris, tri_face = triangulate(mesh)
    assert part.IsManifoldAndOriented()
    assert part.GetTriangleCount() == len(tris) and part.GetVertexCount() == mesh.n_vertices
    group = model.GetBaseMaterialGroupByID(1)
    ids = group.GetAllPropertyIDs()
    assert [group.GetName(i) for i in ids] == list(mesh.labels.names)
    colours = [group.GetDisplayColor(i) for i in ids]
    assert [(c.Red, c.Green, c.Blue, c.Alpha) for c in colours] == [
        (*c, 255) for c in mesh.labels.colors
    ]
    properties = part.GetAllTriangleProperties()
    assert [ids.index(p.PropertyIDs[0]) for p in properties] == mesh.face_label[tri_face].tolist()


def test_3mf_paints_each_label_for_prusaslicer_with_its_colour(tmp_path: Path) -> None:
    """Per triangle, PrusaSlicer's painting names the label's extruder: the labels that have
    faces, in label order, the first 16 of them (later ones unpainted); its config gives one
    extruder per painted label in the label's colour. A label with no face takes none."""
    base = torus_grid()  # 288 quads
    names = [f"L{k}" for k in range(19)]
    colours = [(k * 13, 255 - k * 7, (k * 57) % 256) for k in range(19)]
    table = LabelTable.from_names(names, colours)
    labels = np.arange(base.n_faces, dtype=np.int32) % 18
    labels[labels >= 2] += 1  # L2 has no face
    mesh = base.replace(labels=table, face_label=labels)
    save_mesh(mesh, tmp_path / "m.3mf")
    with zipfile.ZipFile(tmp_path / "m.3mf") as package:
        root = ET.fromstring(package.read("3D/3dmodel.model"))
        config = package.read("Metadata/Slic3r_PE.config").decode()
    triangles = root.findall(f".//{{{CORE_3MF}}}triangle")
    painted = [paint_label(t.get(f"{{{SLIC3RPE}}}mmu_segmentation")) for t in triangles]
    _, tri_face = triangulate(mesh)
    extruder_of = {label: k for k, label in enumerate([0, 1, *range(3, 17)])}
    assert painted == [extruder_of.get(k) for k in mesh.face_label[tri_face].tolist()]
    settings = dict(line[2:].split(" = ") for line in config.splitlines()[1:])
    hexes = [f"#{r:02X}{g:02X}{b:02X}" for r, g, b in (colours[k] for k in extruder_of)]
    assert settings == {
        "extruder_colour": ";".join(hexes),
        "filament_colour": ";".join(hexes),
        "nozzle_diameter": ",".join(["0.4"] * PAINTED_LABELS),
    }
    assert [paint_label(paint_code(k)) for k in range(1, 17)] == list(range(16))
    with pytest.raises(ValueError, match="1 to 16"):
        paint_code(17)


def test_stl_normals_point_outward(tmp_path: Path) -> None:
    mesh = hex_prism()
    save_mesh(mesh, tmp_path / "m.stl")
    data = (tmp_path / "m.stl").read_bytes()
    assert not data.startswith(b"solid")
    (count,) = struct.unpack_from("<I", data, 80)
    records = np.frombuffer(data, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")],
                            offset=84)  # fmt: skip
    assert count == len(records) == int((mesh.face_degree - 2).sum())
    centre = records["v"].mean(axis=1) - mesh.vertices.mean(axis=0)
    assert np.all(np.einsum("ij,ij->i", records["n"], centre) > 0)
    assert np.allclose(np.linalg.norm(records["n"], axis=1), 1.0)


# -- triangulation ------------------------------------------------------------------------
def triangle_vectors(mesh: PolyMesh, tris: np.ndarray) -> np.ndarray:
    p = mesh.vertices[tris]
    return 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def check_triangulation(mesh: PolyMesh) -> None:
    tris, tri_face = triangulate(mesh)
    assert tris.dtype == tri_face.dtype == np.int64
    assert np.array_equal(np.bincount(tri_face, minlength=mesh.n_faces), mesh.face_degree - 2)
    assert np.all(np.diff(tri_face) >= 0)
    for f in range(mesh.n_faces):  # every triangle uses only its own face's vertices
        assert set(tris[tri_face == f].ravel()) <= set(mesh.face(f).tolist())
    area = triangle_vectors(mesh, tris)
    along = np.einsum("ij,ij->i", area, mesh.face_normals[tri_face])
    assert np.all(along > 0), "a triangle is flipped against its face or has no area"
    assert np.allclose(np.bincount(tri_face, weights=along), mesh.face_areas)


@pytest.mark.parametrize("name", sorted(VALID_MESHES))
def test_triangulation_covers_each_face_once(name: str) -> None:
    check_triangulation(VALID_MESHES[name]())


def test_l_faces_are_concave_and_triangulated_inside() -> None:
    mesh = l_prism()
    assert _fan_safe(mesh).tolist() == [False, False] + [True] * 6
    check_triangulation(mesh)
    tris, tri_face = triangulate(mesh)
    # The fan from the L's corner 0 would cross the notch: (0, 1, 2), (0, 2, 3) ... covers
    # area outside the L, so the per-face area check above would fail for a fan.
    assert np.bincount(tri_face, weights=np.linalg.norm(triangle_vectors(mesh, tris), axis=1))[
        :2
    ] == pytest.approx([3.0, 3.0])


def test_collinear_corners_make_no_slivers() -> None:
    # A square cap with a midpoint on every edge: a fan from corner 0 would make two
    # zero-area triangles along the edges through corner 0's neighbours.
    outline = np.array(
        [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], dtype=float
    )
    mesh = prism(outline)
    assert not _fan_safe(mesh)[0]
    check_triangulation(mesh)


def test_star_polygon_winding_twice_is_not_fanned() -> None:
    angle = np.arange(5) * 4 * np.pi / 5  # the pentagram {5/2}: all left turns, two turns
    v = np.c_[np.cos(angle), np.sin(angle), np.zeros(5)]
    mesh = PolyMesh.from_faces(v, [[0, 1, 2, 3, 4]])
    assert not _fan_safe(mesh)[0]
    tris, _ = triangulate(mesh)
    assert tris.shape == (3, 3)


@settings(max_examples=60, deadline=None)
@given(
    radii=st.lists(st.floats(0.1, 10.0), min_size=3, max_size=24),
    tilt=st.floats(-1.0, 1.0),
)
def test_star_shaped_polygons(radii: list[float], tilt: float) -> None:
    """Polygons star-shaped about the origin (simple, often concave), in a tilted plane."""
    n = len(radii)
    angle = 2 * np.pi * np.arange(n) / n
    flat = np.c_[np.array(radii) * np.cos(angle), np.array(radii) * np.sin(angle), np.zeros(n)]
    c, s = np.cos(tilt), np.sin(tilt)
    v = flat @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    mesh = PolyMesh.from_faces(v, [list(range(n))])
    if mesh.face_areas[0] < 1e-6:
        return
    check_triangulation(mesh)


@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(
        st.tuples(*[st.floats(-1.0, 1.0, allow_subnormal=False)] * 3), min_size=3, max_size=12
    )
)
def test_any_polygon_gets_degree_minus_two_triangles_of_its_own(points: list) -> None:
    """Random 3D polygons (non-planar, self-intersecting, repeated points): the count and the
    vertex ids are always right, even where no good triangulation exists."""
    mesh = PolyMesh.from_faces(np.array(points), [list(range(len(points)))])
    tris, tri_face = triangulate(mesh)
    assert tris.shape == (len(points) - 2, 3)
    assert np.all(tri_face == 0)
    assert np.all((tris >= 0) & (tris < len(points)))


def test_triangulation_of_mixed_convex_and_concave_faces_in_bulk() -> None:
    convex = torus_grid(16, 8)
    concave = l_prism()
    both = PolyMesh.from_faces(
        np.vstack([convex.vertices, concave.vertices + 10]),
        convex.faces() + [[i + convex.n_vertices for i in f] for f in concave.faces()],
    )
    check_triangulation(both)


# -- OBJ details --------------------------------------------------------------------------
def test_obj_writes_a_material_per_label(tmp_path: Path) -> None:
    mesh = unit_cube()
    save_mesh(mesh, tmp_path / "m.obj")
    obj = (tmp_path / "m.obj").read_text().splitlines()
    mtl = (tmp_path / "m.mtl").read_text().splitlines()
    assert "mtllib m.mtl" in obj
    assert [line for line in obj if line.startswith("usemtl")] == [
        "usemtl bottom",
        "usemtl top",
        "usemtl side",
    ]
    assert [line.split()[1] for line in mtl if line.startswith("newmtl")] == list(mesh.labels.names)
    kd = [tuple(float(x) for x in line.split()[1:]) for line in mtl if line.startswith("Kd")]
    assert kd[0] == (1.0, 0.0, 0.0)
    assert kd[1] == pytest.approx((0.0, 128 / 255, 1.0))
    quads = [line for line in obj if line.startswith("f ")]
    assert len(quads) == 6 and all(len(q.split()) == 5 for q in quads)  # n-gons kept


def test_obj_keeps_face_order_and_labels(tmp_path: Path) -> None:
    """Face K of the file is face K of the mesh (what `explain --face K` numbers), with a
    `usemtl` line only where the label changes."""
    mesh = torus_grid(ring=6, sides=5, labels=3)  # labels interleaved, runs of one and more
    mesh = mesh.replace(face_label=np.r_[mesh.face_label[:-4], [1, 1, 1, 1]].astype(np.int32))
    save_mesh(mesh, tmp_path / "m.obj")
    lines = (tmp_path / "m.obj").read_text().splitlines()
    switches = [line for line in lines if line.startswith("usemtl")]
    label = mesh.face_label
    assert len(switches) == 1 + int(np.count_nonzero(label[1:] != label[:-1]))
    back = load_mesh(tmp_path / "m.obj")
    assert back.faces() == mesh.faces()
    assert [back.labels.names[k] for k in back.face_label] == [
        mesh.labels.names[k] for k in mesh.face_label
    ]
    np.testing.assert_array_equal(back.vertices, mesh.vertices)


def test_obj_faces_written_in_blocks_read_the_same(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Blocks of faces and vertices (bounding memory on big meshes) change nothing in the
    file, also when a label run crosses a block boundary."""
    mesh = torus_grid(ring=6, sides=5, labels=2)
    (tmp_path / "whole").mkdir()
    (tmp_path / "blocks").mkdir()
    save_mesh(mesh, tmp_path / "whole" / "m.obj")
    monkeypatch.setattr(facelsys.io.obj, "ROWS", 7)
    monkeypatch.setattr(facelsys.io.text, "ROWS", 7)
    save_mesh(mesh, tmp_path / "blocks" / "m.obj")
    whole = (tmp_path / "whole" / "m.obj").read_bytes()
    assert (tmp_path / "blocks" / "m.obj").read_bytes() == whole
    label = mesh.face_label
    assert whole.count(b"usemtl") == 1 + np.count_nonzero(label[1:] != label[:-1]) > 30 // 7


def test_obj_reader_handles_indices_groups_and_unused_vertices(tmp_path: Path) -> None:
    text = """# a cube: relative indices, texture/normal indices, g names, stray vertices
v 9 9 9
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
v 0 0 1
v 1 0 1
v 0 1 1
v 1 1 1
vt 0 0
vn 0 0 1
g bottom
f 2/1 4/1 5/1 3/1
g top
f -4//1 -3//1 -1//1 -2//1
g wall side
f 2/1/1 3/1/1 7/1/1 6/1/1
f 3 5 9 7
f 5 4 8 9
f 4 2 6 8
v 5 5 5
"""
    (tmp_path / "c.obj").write_text(text)
    mesh = load_mesh(tmp_path / "c.obj")
    assert mesh.n_vertices == 8  # the two stray vertices are dropped
    assert mesh.labels.names == ("bottom", "top", "wall_side")
    assert mesh.face_label.tolist() == [0, 1, 2, 2, 2, 2]
    assert mesh.faces()[1] == [4, 5, 7, 6]
    assert mesh.volume == pytest.approx(1.0)


def test_obj_colours_from_mtl_or_palette(tmp_path: Path) -> None:
    save_mesh(unit_cube(), tmp_path / "m.obj")
    assert load_mesh(tmp_path / "m.obj").labels.colors[0] == (255, 0, 0)
    os.remove(tmp_path / "m.mtl")
    labels = load_mesh(tmp_path / "m.obj").labels
    assert labels.names == ("bottom", "top", "side")
    assert labels.colors[0] == LabelTable.default(3).colors[0]


# -- PLY and OFF readers ------------------------------------------------------------------
def ply_header(fmt: str, n_vertices: int, n_faces: int, face_props: str) -> bytes:
    return (
        f"ply\nformat {fmt} 1.0\nelement vertex {n_vertices}\nproperty float x\n"
        f"property float y\nproperty float z\nproperty uchar alpha\nelement face {n_faces}\n"
        f"{face_props}end_header\n"
    ).encode()


def test_ply_big_endian_mixed_degrees(tmp_path: Path) -> None:
    mesh = hex_prism()
    vertex = np.zeros(mesh.n_vertices, dtype=[("xyz", ">f4", 3), ("a", "u1")])
    vertex["xyz"] = mesh.vertices
    records = b"".join(
        struct.pack(f">i{len(f)}I", len(f), *f) + struct.pack(">h", 7) for f in mesh.faces()
    )
    props = "property list int uint vertex_index\nproperty short flags\n"
    header = ply_header("binary_big_endian", mesh.n_vertices, mesh.n_faces, props)
    (tmp_path / "be.ply").write_bytes(header + vertex.tobytes() + records)
    back = load_mesh(tmp_path / "be.ply")
    assert back.faces() == mesh.faces()
    assert np.array_equal(back.vertices, mesh.vertices.astype(np.float32))


_PLY_SCALARS = {"char": "b", "uchar": "B", "short": "h", "ushort": "H", "int": "i",
                "uint": "I", "float": "f", "double": "d"}  # fmt: skip


@st.composite
def ply_layouts(draw: st.DrawFn) -> tuple[bytes, list[list[int]], np.ndarray, list[int]]:
    """A binary PLY of random layout (byte order, count and index types, scalar properties
    before and after the index list, a second list), faces of random or runs of degrees;
    with the faces, vertices and labels it holds."""
    order = draw(st.sampled_from(["<", ">"]))
    n_vertices = draw(st.integers(3, 12))
    n_faces = draw(st.integers(1, 400))
    runs = draw(st.booleans())
    degrees = draw(
        st.lists(st.integers(3, 9), min_size=n_faces, max_size=n_faces)
        if not runs
        else st.lists(st.integers(3, 5), min_size=1, max_size=4).map(
            lambda kinds: [kinds[i * len(kinds) // n_faces] for i in range(n_faces)]
        )
    )
    faces = [
        draw(st.lists(st.integers(0, n_vertices - 1), min_size=d, max_size=d)) for d in degrees
    ]
    faces[0] = list(range(n_vertices))  # every vertex used: none is dropped on reading
    count = draw(st.sampled_from(["uchar", "ushort", "int", "uint"]))
    index = draw(st.sampled_from(["int", "uint"]))
    before = draw(st.lists(st.sampled_from(sorted(_PLY_SCALARS)), max_size=2))
    after = draw(st.lists(st.sampled_from(sorted(_PLY_SCALARS)), max_size=2))
    second = draw(st.booleans())
    labels = [draw(st.integers(0, 3)) for _ in faces]
    coordinates = st.lists(st.floats(-10, 10, width=32), min_size=3 * n_vertices,
                           max_size=3 * n_vertices)  # fmt: skip
    xyz = np.array(draw(coordinates), dtype=np.float32).reshape(-1, 3)
    header = [
        "ply",
        f"format binary_{'little' if order == '<' else 'big'}_endian 1.0",
        f"element vertex {n_vertices}",
        "property float x",
        "property uchar pad",
        "property float y",
        "property float z",
        f"element face {n_faces}",
        *(f"property {t} b{i}" for i, t in enumerate(before)),
        f"property list {count} {index} vertex_indices",
        *(["property list uchar float texcoord"] if second else []),
        "property int label",
        *(f"property {t} a{i}" for i, t in enumerate(after)),
        "end_header",
    ]
    body = b"".join(struct.pack(order + "fBff", x, 7, y, z) for x, y, z in xyz.tolist())
    for k, (face, label) in enumerate(zip(faces, labels, strict=True)):
        record = [struct.pack(order + _PLY_SCALARS[t], 1) for t in before]
        record.append(struct.pack(f"{order}{_PLY_SCALARS[count]}{len(face)}{_PLY_SCALARS[index]}",
                                  len(face), *face))  # fmt: skip
        if second:
            record.append(struct.pack(f"{order}B{k % 3}f", k % 3, *([0.5] * (k % 3))))
        record.append(struct.pack(order + "i", label))
        record += [struct.pack(order + _PLY_SCALARS[t], 2) for t in after]
        body += b"".join(record)
    return ("\n".join(header) + "\n").encode() + body, faces, xyz, labels


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ply_layouts())
def test_binary_ply_of_any_layout_reads_as_written(
    tmp_path_factory, case: tuple[bytes, list[list[int]], np.ndarray, list[int]]
) -> None:
    data, faces, xyz, labels = case
    path = tmp_path_factory.mktemp("ply") / "m.ply"
    path.write_bytes(data)
    back = load_mesh(path, validate=False)
    assert back.faces() == faces
    assert np.array_equal(back.vertices, xyz.astype(np.float64))
    assert back.face_label.tolist() == labels
    path.write_bytes(data[:-1])  # one byte short: truncated, never a wrong mesh
    with pytest.raises(MeshFormatError, match="truncated"):
        load_mesh(path, validate=False)


def test_binary_ply_records_are_found_without_a_python_step_per_record(tmp_path: Path) -> None:
    """Mixed-degree faces: the Python calls made while reading grow far slower than the
    faces (the record walk was a Python step, and a struct call, per record)."""
    import sys

    rng = np.random.default_rng(5)
    calls = {}
    for n_faces in (2_000, 200_000):
        degree = rng.integers(3, 7, n_faces)
        offsets = np.zeros(n_faces + 1, dtype=np.int64)
        np.cumsum(degree, out=offsets[1:])
        corners = rng.integers(0, 50, int(offsets[-1]))
        corners[:50] = np.arange(50)
        mesh = PolyMesh(rng.random((50, 3)), offsets, corners)
        save_mesh(mesh, tmp_path / "mixed.ply")  # degrees change at every few faces
        count = [0]

        def profile(frame, event, arg, count=count):
            if event in ("call", "c_call"):
                count[0] += 1

        sys.setprofile(profile)
        try:
            back = load_mesh(tmp_path / "mixed.ply", validate=False)
        finally:
            sys.setprofile(None)
        assert np.array_equal(back.face_offsets, offsets)
        assert np.array_equal(back.corner_vertex, corners)
        calls[n_faces] = count[0]
    # Whole-array steps per window of 64 KiB, not per record: under one call per 5 records
    # more (a walk made at least three per record: unpack, two appends).
    assert calls[200_000] - calls[2_000] < (200_000 - 2_000) / 5, calls


def test_ply_ascii_colours_become_labels(tmp_path: Path) -> None:
    mesh = unit_cube()
    colors = [(255, 0, 0), (0, 0, 255), (9, 9, 9), (9, 9, 9), (9, 9, 9), (255, 0, 0)]
    lines = [" ".join(map(repr, p)) + " 255" for p in mesh.vertices.tolist()]
    lines += [
        f"{len(f)} {' '.join(map(str, f))} {r} {g} {b}"
        for f, (r, g, b) in zip(mesh.faces(), colors, strict=True)
    ]
    props = (
        "property list uchar int vertex_indices\nproperty uchar red\n"
        "property uchar green\nproperty uchar blue\n"
    )
    header = ply_header("ascii", mesh.n_vertices, mesh.n_faces, props)
    (tmp_path / "a.ply").write_bytes(header + ("\n".join(lines) + "\n").encode())
    back = load_mesh(tmp_path / "a.ply")
    assert back.face_label.tolist() == [0, 1, 2, 2, 2, 0]
    assert back.labels.colors == ((255, 0, 0), (0, 0, 255), (9, 9, 9))


def test_off_reader_comments_and_float_colours(tmp_path: Path) -> None:
    mesh = unit_cube()
    lines = ["COFF  # coloured", f"{mesh.n_vertices} {mesh.n_faces} 12", ""]
    lines += [" ".join(map(repr, p)) + " 0.5 0.5 0.5 1" for p in mesh.vertices.tolist()]
    lines += [f"4 {' '.join(map(str, f))} 1.0 0.0 0.0 1.0" for f in mesh.faces()]
    (tmp_path / "c.off").write_text("\n".join(lines) + "\n")
    back = load_mesh(tmp_path / "c.off")
    assert back.faces() == mesh.faces()
    assert back.labels.colors == ((255, 0, 0),)


# -- malformed and invalid input ----------------------------------------------------------
MALFORMED = {
    "bad_number.obj": ("v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", ":2:", "coordinate"),
    "bad_index.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n", ":5:", "out of range"),
    "zero_index.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ":4:", "out of range"),
    "bad_token.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3a\n", ":4:", "vertex index"),
    "digon.obj": ("v 0 0 0\nv 1 0 0\nf 1 2\n", ":3:", "three vertices"),
    "short_vertex.obj": ("v 0 0\n", ":1:", "three coordinates"),
    "bad_count.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", ":6:", "vertex count"),
    "bad_index.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", ":6:", "out of range"),
    "short.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n", ":2:", "ends before"),  # at the counts
    "short_late.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n\n\n\n\n", ":5:", "ends before"),
    "not_off.off": ("PLY\n", ":1:", "not an OFF"),
    "ascii_bad.ply": (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 nope\n0 1 0\n3 0 1 2\n",
        ":11:",
        "bad number",
    ),
    "ascii_short.ply": (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n",
        ":13:",
        "wrong number of values",
    ),
    "bad_header.ply": ("ply\nformat ascii 1.0\nelement vertex\nend_header\n", ":3:", "header"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_text_names_file_and_line(tmp_path: Path, name: str) -> None:
    text, where, what = MALFORMED[name]
    (tmp_path / name).write_text(text)
    with pytest.raises(MeshFormatError, match=what) as error:
        load_mesh(tmp_path / name)
    assert f"{name}{where}" in str(error.value)


@pytest.mark.parametrize("cut", [1, 20, 200])
def test_truncated_binary_ply(tmp_path: Path, cut: int) -> None:
    save_mesh(hex_prism(), tmp_path / "m.ply")
    data = (tmp_path / "m.ply").read_bytes()
    (tmp_path / "m.ply").write_bytes(data[:-cut])
    with pytest.raises(MeshFormatError, match=r"m\.ply.*truncated"):
        load_mesh(tmp_path / "m.ply")


@pytest.mark.parametrize("text", ["garbage\n", "", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"])
def test_obj_without_faces_is_unreadable(tmp_path: Path, capsys, text: str) -> None:
    from facelsys.cli import main

    (tmp_path / "bad.obj").write_text(text)
    with pytest.raises(MeshFormatError, match="no faces"):
        load_mesh(tmp_path / "bad.obj", validate=False)
    assert main(["validate", str(tmp_path / "bad.obj")]) == 2  # unreadable, not "invalid"
    assert "bad.obj: no faces" in capsys.readouterr().err


def test_unknown_formats(tmp_path: Path) -> None:
    with pytest.raises(MeshFormatError, match="cannot write format 'xyz'"):
        save_mesh(unit_cube(), tmp_path / "m.xyz")
    (tmp_path / "m.xyz").write_text("1 2 3\n")
    with pytest.raises(MeshFormatError, match="cannot read format 'xyz'"):
        load_mesh(tmp_path / "m.xyz")
    assert set(FORMATS) == {*POLYGON_FORMATS, *TRIANGLE_FORMATS}


@pytest.mark.parametrize("fmt", POLYGON_FORMATS)
def test_open_mesh_is_rejected_with_the_reason(tmp_path: Path, fmt: str) -> None:
    save_mesh(open_cube(), tmp_path / f"open.{fmt}")
    with pytest.raises(MeshValidityError, match=r"open\.\w+.*closed") as error:
        load_mesh(tmp_path / f"open.{fmt}")
    assert error.value.report.check("closed").ok is False
    assert load_mesh(tmp_path / f"open.{fmt}", validate=False).n_faces == 5


def test_non_manifold_input_is_rejected(tmp_path: Path) -> None:
    cube = unit_cube()
    v = np.vstack([cube.vertices, cube.vertices + np.array([1.0, 1.0, 0.0])])
    shifted = [[i + 8 for i in f] for f in cube.faces()]
    # merge the second cube's vertices on the shared vertical edge into the first's
    edge = {8 + 0: 3, 8 + 4: 7}
    shifted = [[edge.get(i, i) for i in f] for f in shifted]
    mesh = PolyMesh.from_faces(v, cube.faces() + shifted)
    save_mesh(mesh, tmp_path / "two.ply")
    with pytest.raises(MeshValidityError, match=r"two\.ply") as error:
        load_mesh(tmp_path / "two.ply")
    assert "edge_manifold" in str(error.value)


# -- atomic writes ------------------------------------------------------------------------
def fail(*args, **kwargs):
    raise RuntimeError("disk on fire")


def test_atomic_write_commits_only_on_success(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    with atomic_write(target, "wb") as handle:
        handle.write(b"new")
        assert not target.exists()
    assert target.read_bytes() == b"new"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    with pytest.raises(RuntimeError), atomic_write(target, "w") as handle:
        handle.write("partial")
        fail()
    assert target.read_bytes() == b"new"
    assert os.listdir(tmp_path) == ["out.bin"]


@pytest.mark.parametrize("existing", [False, True])
def test_failing_writer_leaves_nothing_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, existing: bool
) -> None:
    if existing:
        (tmp_path / "m.ply").write_bytes(b"old ply")
        (tmp_path / "m.obj").write_bytes(b"old obj")
    before = sorted(os.listdir(tmp_path))
    monkeypatch.setattr(facelsys.io.ply, "_face_records", fail)  # after the header is written
    monkeypatch.setattr(facelsys.io.obj, "_face_lines", fail)  # after MTL and vertices
    for fmt in ("ply", "obj"):
        with pytest.raises(RuntimeError, match="disk on fire"):
            save_mesh(unit_cube(), tmp_path / f"m.{fmt}")
    assert sorted(os.listdir(tmp_path)) == before
    # 3MF: the failure comes mid-stream, inside the zip's model part.
    monkeypatch.setattr(facelsys.io.threemf, "_decimals", fail)  # after the header
    with pytest.raises(RuntimeError, match="disk on fire"):
        save_mesh(unit_cube(), tmp_path / "m.3mf")
    assert sorted(os.listdir(tmp_path)) == before
    if existing:
        assert (tmp_path / "m.ply").read_bytes() == b"old ply"
        assert (tmp_path / "m.obj").read_bytes() == b"old obj"


@pytest.mark.parametrize("fmt", ["glb", "stl", "3mf"])
def test_triangle_formats_read_back(tmp_path: Path, fmt: str) -> None:
    mesh = VALID_MESHES["cube"]()
    path = tmp_path / f"cube.{fmt}"
    save_mesh(mesh, path)
    back = load_mesh(path)  # validated on the way in
    assert back.n_faces == int((mesh.face_degree - 2).sum())
    assert back.n_vertices == mesh.n_vertices  # welded back into one surface
    np.testing.assert_allclose(back.bounds, mesh.bounds, atol=1e-6)  # Z-up again for GLB
    if fmt in ("glb", "3mf"):
        assert set(back.labels.names) == set(mesh.labels.names)
    if fmt == "3mf":  # base materials, per triangle, with their colours
        _, tri_face = triangulate(mesh)
        names = np.array(back.labels.names)[back.face_label]
        assert names.tolist() == np.array(mesh.labels.names)[mesh.face_label[tri_face]].tolist()
        assert dict(zip(back.labels.names, back.labels.colors, strict=True)) == dict(
            zip(mesh.labels.names, mesh.labels.colors, strict=True)
        )


def test_3mf_components_transforms_and_colour_groups(tmp_path: Path) -> None:
    """Objects placed by components and build items (transforms composed child first),
    labels from base materials and from a colour group of the materials extension."""
    tetra = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    triangles = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    vertices = "".join(f'<vertex x="{x}" y="{y}" z="{z}"/>' for x, y, z in tetra)
    tris = "".join(
        f'<triangle v1="{a}" v2="{b}" v3="{c}"' + (' pid="5" p1="1"' if k == 3 else "") + "/>"
        for k, (a, b, c) in enumerate(triangles)
    )
    model = f"""<?xml version="1.0" encoding="UTF-8"?>
<model unit="millimeter" xmlns="{CORE_3MF}"
       xmlns:m="http://schemas.microsoft.com/3dmanufacturing/material/2015/02">
 <resources>
  <basematerials id="4"><base name="Stone" displaycolor="#808080FF"/></basematerials>
  <m:colorgroup id="5"><m:color color="#FF0000"/><m:color color="#00FF00FF"/></m:colorgroup>
  <object id="1" type="model" pid="4" pindex="0"><mesh><vertices>{vertices}</vertices>
   <triangles>{tris}</triangles></mesh></object>
  <object id="2" type="model"><components>
   <component objectid="1" transform="1 0 0 0 1 0 0 0 1 10 0 0"/></components></object>
 </resources>
 <build><item objectid="2" transform="2 0 0 0 2 0 0 0 2 0 0 5"/></build>
</model>"""
    rels = (
        '<?xml version="1.0" encoding="UTF-8"?><Relationships xmlns="http://schemas.'
        'openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/a.model" '
        'Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>'
        "</Relationships>"
    )
    with zipfile.ZipFile(tmp_path / "t.3mf", "w", zipfile.ZIP_DEFLATED) as package:
        package.writestr("_rels/.rels", rels)
        package.writestr("3D/a.model", model)
    back = load_mesh(tmp_path / "t.3mf")
    expected = 2 * (np.array(tetra, dtype=float) + np.array([10.0, 0, 0])) + np.array([0, 0, 5.0])
    got = back.vertices[np.array(back.faces()).reshape(-1)]
    want = expected[np.array(triangles).reshape(-1)]
    np.testing.assert_allclose(got, want)
    assert back.labels.names == ("Stone", "m5_1")
    assert back.labels.colors == ((128, 128, 128), (0, 255, 0))
    assert back.face_label.tolist() == [0, 0, 0, 1]


def test_open_triangle_file_is_rejected(tmp_path: Path) -> None:
    save_mesh(open_cube(), tmp_path / "open.stl")
    with pytest.raises(MeshValidityError, match="closed"):
        load_mesh(tmp_path / "open.stl")


# -- vectorized triangle writers against plain references ---------------------------------
@st.composite
def bent_meshes(draw: st.DrawFn) -> PolyMesh:
    """`closed_meshes()` (one degree or mixed: triangles, quads, pentagons, n-gon caps)
    with every vertex moved by noise: none, slight (non-planar faces) or large (concave and
    folded faces); some faces collapsed to a point (no area); sometimes with the L prism
    beside it (concave caps)."""
    mesh = draw(closed_meshes())
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    v = mesh.vertices.copy()
    extent = float(np.ptp(v, axis=0).max())
    v += draw(st.sampled_from([0.0, 1e-3, 0.1, 0.4])) * extent * rng.normal(size=v.shape)
    for f in rng.choice(mesh.n_faces, draw(st.integers(0, 2)), replace=False):
        v[mesh.face(f)] = v[mesh.face(f)[0]]
    faces = mesh.faces()
    if draw(st.booleans()):
        faces += [[i + len(v) for i in f] for f in l_prism().faces()]
        v = np.vstack([v, l_prism().vertices * extent])
    labels = rng.integers(0, len(mesh.labels), len(faces))
    return PolyMesh.from_faces(v, faces, labels, mesh.labels)


def reference_fan_safe(mesh: PolyMesh) -> np.ndarray:
    """`_fan_safe` face by face from `mesh.face_normals` and `mesh.face_areas`, with the
    same formula for the turns."""
    safe = []
    for f in range(mesh.n_faces):
        p = mesh.vertices[mesh.face(f)].T
        ox, oy, oz = out = np.roll(p, -1, axis=1) - p
        ix, iy, iz = np.roll(out, 1, axis=1)
        nx, ny, nz = mesh.face_normals[f]
        sine = nx * (iy * oz - iz * oy) + ny * (iz * ox - ix * oz) + nz * (ix * oy - iy * ox)
        cosine = (ix * ox + iy * oy + iz * oz) - (ix * nx + iy * ny + iz * nz) * (
            ox * nx + oy * ny + oz * nz
        )
        turn = np.arctan2(sine, cosine)
        total = 0.0
        for t in turn:
            total += t
        convex = not np.any(turn < STRAIGHT_TURN) and total < 3.0 * np.pi
        safe.append(convex or not mesh.face_areas[f] > 0)
    return np.array(safe, dtype=bool)


def reference_triangulation(mesh: PolyMesh) -> tuple[np.ndarray, np.ndarray]:
    """Face by face: the fan (0, j + 1, j + 2) where `reference_fan_safe`, else the
    projected triangulation."""
    safe = reference_fan_safe(mesh)
    projected = [f for f in range(mesh.n_faces) if not safe[f] and mesh.face_degree[f] > 3]
    local = iter(_triangulate_projected(mesh, np.array(projected)).tolist() if projected else [])
    is_projected = set(projected)
    corners, tri_face = [], []
    for f in range(mesh.n_faces):
        first, k = int(mesh.face_offsets[f]), int(mesh.face_degree[f])
        fan = [[first, first + j + 1, first + j + 2] for j in range(k - 2)]
        corners += [next(local) for _ in fan] if f in is_projected else fan
        tri_face += [f] * (k - 2)
    corners = np.array(corners, dtype=np.int64).reshape(-1, 3)
    return mesh.corner_vertex[corners], np.array(tri_face, dtype=np.int64)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mesh=bent_meshes())
def test_triangulation_equals_the_face_by_face_reference(mesh: PolyMesh) -> None:
    """Blocks, column shifts and the blocks' own normals give the same faces fanned and
    the same triangles, in the same order, as the plain per-face computation."""
    assert np.array_equal(_fan_safe(mesh), reference_fan_safe(mesh))
    tris, tri_face = triangulate(mesh)
    expected, expected_face = reference_triangulation(mesh)
    assert tris.dtype == np.int64
    assert np.array_equal(tris, expected)
    assert np.array_equal(tri_face, expected_face)


def test_fan_safe_in_many_blocks_of_one_degree() -> None:
    """A quad mesh spanning several blocks, some faces concave (one corner pulled inward)
    and some collapsed: the block boundaries change nothing."""
    mesh = torus_grid(160, 120)
    v = mesh.vertices.copy()
    dents = mesh.corner_vertex[::4][::37]
    v[dents] = 0.5 * v[dents] + 0.5 * v[mesh.corner_vertex[2::4][::37]]
    v[mesh.corner_vertex[1::4][::501]] = v[mesh.corner_vertex[::4][::501]]
    mesh = mesh.replace(vertices=v)
    safe = _fan_safe(mesh)
    assert not safe.all()
    assert np.array_equal(safe, reference_fan_safe(mesh))
    expected, _ = reference_triangulation(mesh)
    assert np.array_equal(triangulate(mesh)[0], expected)


def reference_stl(mesh: PolyMesh) -> bytes:
    """Binary STL from a (T, 3, 3) gather, `np.cross` and `unit_normals`."""
    tris, _ = triangulate(mesh)
    corners = mesh.vertices[tris]
    records = np.zeros(len(tris), dtype=facelsys.io.stl._RECORD)
    records["normal"] = unit_normals(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    )
    records["corners"] = corners
    return facelsys.io.stl._HEADER + struct.pack("<I", len(tris)) + records.tobytes()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mesh=bent_meshes())
def test_stl_equals_the_plain_reference(tmp_path_factory, mesh: PolyMesh) -> None:
    path = tmp_path_factory.mktemp("stl") / "m.stl"
    save_mesh(mesh, path)
    assert path.read_bytes() == reference_stl(mesh)


def test_stl_in_many_blocks_and_with_degenerate_triangles(tmp_path: Path) -> None:
    mesh = torus_grid(160, 120)
    v = mesh.vertices.copy()
    v[mesh.corner_vertex[1::4][::7]] = v[mesh.corner_vertex[::4][::7]]  # zero normals
    mesh = mesh.replace(vertices=v)
    save_mesh(mesh, tmp_path / "m.stl")
    assert (tmp_path / "m.stl").read_bytes() == reference_stl(mesh)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mesh=bent_meshes())
def test_glb_buffer_equals_the_plain_reference(tmp_path_factory, mesh: PolyMesh) -> None:
    """Positions turned Y-up with -0.0 cleared, then the triangles stably sorted by label,
    and an index accessor per used label over its slice."""
    path = tmp_path_factory.mktemp("glb") / "m.glb"
    save_mesh(mesh, path)
    data = path.read_bytes()
    (json_length,) = struct.unpack_from("<I", data, 12)
    document = json.loads(data[20 : 20 + json_length])
    body = data[20 + json_length + 8 :]
    v = mesh.vertices
    positions = np.ascontiguousarray(
        np.stack([v[:, 0], v[:, 2], -v[:, 1]], axis=1) + 0.0, dtype="<f4"
    )
    tris, tri_face = triangulate(mesh)
    tri_label = mesh.face_label[tri_face]
    order = np.argsort(tri_label, kind="stable")
    indices = np.ascontiguousarray(tris[order], dtype="<u4")
    assert body == positions.tobytes() + indices.tobytes()
    bounds = np.searchsorted(tri_label[order], np.arange(len(mesh.labels) + 1))
    used = np.flatnonzero(np.diff(bounds))
    assert [(a["byteOffset"], a["count"]) for a in document["accessors"][1:]] == [
        (int(bounds[k]) * 12, int(bounds[k + 1] - bounds[k]) * 3) for k in used
    ]
    assert document["accessors"][0]["min"] == positions.min(axis=0).tolist()
    assert document["accessors"][0]["max"] == positions.max(axis=0).tolist()


# -- physical size ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "millimetres"),
    [("80mm", 80.0), ("8 cm", 80.0), (" 3.5in ", 88.9), ("0.2m", 200.0), (".5CM", 5.0)],
)
def test_sizes_read_in_millimetres(text: str, millimetres: float) -> None:
    assert parse_size(text) == pytest.approx(millimetres)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("80", "which unit? e.g. 80mm"),
        ("80 furlongs", "unknown unit 'furlongs'"),
        ("-3mm", "write a length and its unit"),
        ("1e3mm", "write a length and its unit"),
        ("nanmm", "write a length and its unit"),
        ("", "write a length and its unit"),
        ("0mm", "is 0 mm; a longest side from 0.1 mm to 10 m"),
        ("0.05mm", "is 0.05 mm"),
        ("20m", "is 20000 mm"),
        ("9" * 400 + "mm", "is inf mm"),
    ],
)
def test_malformed_or_absurd_sizes_are_refused(text: str, words: str) -> None:
    with pytest.raises(ValueError, match=re.escape(words)):
        parse_size(text)


def test_save_mesh_scales_to_a_size_in_the_unit_it_records(tmp_path: Path) -> None:
    mesh = l_prism()  # not a cube: the longest side decides
    extent = mesh.bounds[1] - mesh.bounds[0]
    save_mesh(mesh, tmp_path / "mm.3mf", size="80mm")
    save_mesh(mesh, tmp_path / "in.3mf", units="in", size="80mm")
    save_mesh(mesh, tmp_path / "f.ply", size=25.4)  # a number is millimetres
    for name, longest in (("mm.3mf", 80.0), ("in.3mf", 80 / 25.4), ("f.ply", 25.4)):
        back = load_mesh(tmp_path / name)
        back_extent = back.bounds[1] - back.bounds[0]
        assert back_extent.max() == pytest.approx(longest, rel=1e-6)
        np.testing.assert_allclose(back_extent / back_extent.max(), extent / extent.max(), 1e-6)
    with zipfile.ZipFile(tmp_path / "in.3mf") as package:
        assert b'unit="inch"' in package.read("3D/3dmodel.model")[:300]
    assert np.array_equal(scaled_to(mesh, "2cm").face_label, mesh.face_label)
    with pytest.raises(ValueError, match="a longest side from"):
        save_mesh(mesh, tmp_path / "x.ply", size=1e9)


def test_every_command_that_writes_meshes_takes_a_size(tmp_path: Path, capsys) -> None:
    spiky = Path(__file__).resolve().parent.parent / "examples" / "spiky-cube.flsys"
    out = tmp_path / "out"
    out.mkdir()
    runs = {
        "seed.ply": ["seed", "cube", "-o", str(out / "seed.ply"), "--size", "3in", "-q"],
        "apply.obj": [
            "apply", "extrude", str(out / "seed.ply"), "-o", str(out / "apply.obj"),
            "--size", "5cm", "-q",
        ],
        "run.3mf": ["run", str(spiky), "-o", str(out / "run.3mf"), "--size", "80mm", "-q"],
    }  # fmt: skip
    for name, argv in runs.items():
        assert run_command(argv) == 0, name
    longest = {"seed.ply": 76.2, "apply.obj": 50.0, "run.3mf": 80.0}
    for name, size in longest.items():
        mesh = load_mesh(out / name)
        assert np.max(mesh.bounds[1] - mesh.bounds[0]) == pytest.approx(size, rel=1e-6), name
    family = ["family", str(spiky), "--gens", "0..2", "--format", "stl", "-q"]
    assert run_command([*family, "-o", str(tmp_path / "unit")]) == 0
    assert run_command([*family, "-o", str(tmp_path / "sized"), "--size", "5cm"]) == 0
    unit = json.loads((tmp_path / "unit" / "family.json").read_text())["generations"]
    sized = json.loads((tmp_path / "sized" / "family.json").read_text())["generations"]
    for plain, scaled in zip(unit, sized, strict=True):
        lo, hi = (np.array(scaled["bounding_box"][k]) for k in ("min", "max"))
        assert np.max(hi - lo) == pytest.approx(50.0)
        mesh = load_mesh(tmp_path / "sized" / scaled["file"], validate=False)
        np.testing.assert_allclose(mesh.bounds, [lo, hi], rtol=1e-6)  # float32 STL
        box = plain["bounding_box"]
        factor = 50.0 / np.max(np.subtract(box["max"], box["min"]))
        assert scaled["volume"] == pytest.approx(plain["volume"] * factor**3)
    capsys.readouterr()
    for bad, words in (("80", "which unit?"), ("0mm", "a longest side from 0.1 mm")):
        argv = ["run", str(spiky), "-o", str(out / "x.3mf"), "--size", bad]
        assert run_command(argv) == 2
        err = capsys.readouterr().err
        assert f"argument --size: size '{bad}'" in err and words in err
    assert not (out / "x.3mf").exists()


def test_run_notes_the_labels_a_3mf_cannot_paint(tmp_path: Path, capsys) -> None:
    lines = ["seed icosahedron", "generations 0"]
    lines += [f"label L{k} #{k * 12:02x}8080" for k in range(18)]
    lines += [f"paint L{k} where face == {k}" for k in range(18)]
    program = tmp_path / "many.flsys"
    program.write_text("\n".join(lines) + "\n")
    note = "18 labels have faces; the 3MF paints the first 16 for PrusaSlicer"
    for name, noted in (("m.3mf", True), ("m.ply", False)):
        assert run_command(["run", str(program), "-o", str(tmp_path / name)]) == 0
        assert (note in capsys.readouterr().err) == noted, name


@pytest.mark.parametrize("rows", [7, 1 << 14])
def test_obj_and_off_text_is_python_formatting(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, rows: int
) -> None:
    """OBJ and OFF lines are what `%r` and `%d` print, in blocks with and without a face of
    more than MOST_DEGREE corners (those blocks go by `%` templates) and with coordinates
    the fast path hands to Python (tiny, powers of two, negative zero)."""
    from facelsys.core.seeds import prism

    mesh = prism(20)
    vertices = mesh.vertices.copy()
    vertices[0] = [1e-7, -0.0, 0.5]
    vertices[1, 2] += 1e-17
    table = LabelTable.from_names(["Body", "B"])
    face_label = np.arange(mesh.n_faces) % 3 // 2
    mesh = mesh.replace(vertices=vertices, face_label=face_label, labels=table)
    monkeypatch.setattr(facelsys.io.obj, "ROWS", rows)
    monkeypatch.setattr(facelsys.io.text, "ROWS", rows)
    save_mesh(mesh, tmp_path / "m.obj")
    save_mesh(mesh, tmp_path / "m.off")
    faces = mesh.faces()
    names = mesh.labels.names
    obj = ["# facelsys polygon mesh", "mtllib m.mtl"]
    obj += [f"v {x!r} {y!r} {z!r}" for x, y, z in mesh.vertices.tolist()]
    for k, face in enumerate(faces):
        label = int(mesh.face_label[k])
        if k == 0 or label != mesh.face_label[k - 1]:
            obj.append(f"usemtl {names[label]}")
        obj.append("f " + " ".join(str(i + 1) for i in face))
    assert (tmp_path / "m.obj").read_text().splitlines() == obj
    colors = mesh.labels.colors
    off = ["OFF", f"{mesh.n_vertices} {mesh.n_faces} 0"]
    off += [f"{x!r} {y!r} {z!r}" for x, y, z in mesh.vertices.tolist()]
    off += [
        " ".join(map(str, [len(face), *face, *colors[int(mesh.face_label[k])]]))
        for k, face in enumerate(faces)
    ]
    assert (tmp_path / "m.off").read_text().splitlines() == off


def _zipfile_package(path: Path, entries: list[tuple[str, bytes]], zip64: bool) -> None:
    """The entries as `zipfile` writes them with the 3MF writer's fixed headers."""
    with zipfile.ZipFile(path, "w") as package:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o644 << 16
            with package.open(info, "w", force_zip64=zip64 and name.endswith(".model")) as out:
                out.write(data)


@pytest.mark.parametrize("zip64", [False, True])
def test_package_lays_out_the_bytes_zipfile_does(tmp_path: Path, zip64: bool) -> None:
    """facelsys.io.package with zlib is byte for byte `zipfile`'s package, so 3MF files
    below the ISA-L size are what they were; ZIP64 sizes (forced for a model that may pass
    2 GiB) too."""
    from facelsys.io.package import Package

    rng = np.random.default_rng(3)
    model = b"".join(b'<v x="%d"/>\n' % k for k in rng.integers(0, 10**6, 50_000))
    entries = [("[Content_Types].xml", b"<Types/>\n"), ("3D/3dmodel.model", model),
               ("Metadata/x.config", b"; a = b\n")]  # fmt: skip
    _zipfile_package(tmp_path / "zipfile.zip", entries, zip64)
    with open(tmp_path / "package.zip", "wb") as out:
        package = Package(out)
        for name, data in entries:
            if name.endswith(".model"):
                with package.stream(name, fast=False, zip64=zip64) as write:
                    for k in range(0, len(data), 1 << 16):  # chunks do not change the deflate
                        write(data[k : k + (1 << 16)])
            else:
                package.add(name, data)
        package.close()
    assert (tmp_path / "package.zip").read_bytes() == (tmp_path / "zipfile.zip").read_bytes()


def test_large_3mf_deflated_by_isal_reads_everywhere(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past FAST_DEFLATE_BYTES the model part is deflated by ISA-L: the parts unpack to the
    same bytes as zlib's package, and zipfile (CRCs), lib3mf (strict), trimesh and facelsys's
    reader read the mesh."""
    pytest.importorskip("lxml", reason="trimesh reads 3MF only with lxml installed")
    mesh = torus_grid()
    save_mesh(mesh, tmp_path / "zlib.3mf")
    monkeypatch.setattr(facelsys.io.threemf, "FAST_DEFLATE_BYTES", 0)
    save_mesh(mesh, tmp_path / "isal.3mf")
    assert (tmp_path / "isal.3mf").read_bytes() != (tmp_path / "zlib.3mf").read_bytes()
    with (
        zipfile.ZipFile(tmp_path / "isal.3mf") as fast,
        zipfile.ZipFile(tmp_path / "zlib.3mf") as slow,
    ):
        assert fast.testzip() is None
        assert fast.namelist() == slow.namelist()
        assert all(fast.read(name) == slow.read(name) for name in slow.namelist())
    model = lib3mf.get_wrapper().CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.ReadFromFile(str(tmp_path / "isal.3mf"))
    assert reader.GetWarningCount() == 0
    objects = model.GetMeshObjects()
    assert objects.MoveNext()
    assert objects.GetCurrentMeshObject().GetTriangleCount() == 2 * mesh.n_faces
    assert trimesh.load(tmp_path / "isal.3mf", force="mesh").is_watertight
    back = load_mesh(tmp_path / "isal.3mf")
    assert back.n_faces == 2 * mesh.n_faces


def test_compiled_quad_test_agrees_with_the_numpy_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled test of clearly convex quads changes no quad's verdict: random quads in
    every shape (convex, concave, folded, nearly straight corners, zero area) judged with and
    without it."""
    import facelsys.core.triangulate as tri

    rng = np.random.default_rng(19)
    count = 40_000
    square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    scale = rng.choice([0.0, 1e-7, 1e-6, 1e-3, 0.3, 1.0], size=(count, 1, 1))
    corners = square + scale * rng.standard_normal((count, 4, 3))
    corners[: count // 8, 1] = (corners[: count // 8, 0] + corners[: count // 8, 2]) / 2  # 180°
    corners[count // 8 : count // 4] = 0.0  # no area
    mesh = PolyMesh.from_faces(corners.reshape(-1, 3), np.arange(4 * count).reshape(-1, 4))
    monkeypatch.setattr(tri, "QUAD_KERNEL_FACES", 0)
    with_kernel = tri._fan_safe(mesh)
    numpy_only = tri._fan_safe_of(mesh.vertices, mesh.face_offsets, mesh.corner_vertex)
    np.testing.assert_array_equal(with_kernel, numpy_only)
    assert 0.3 < numpy_only.mean() < 0.9
    from facelsys.core.triangulate_kernels import clearly_convex_quads

    clear = clearly_convex_quads(mesh.vertices, mesh.corner_vertex.reshape(-1, 4))
    assert not (clear & ~numpy_only).any() and clear.sum() > 0.9 * (numpy_only.sum() - count // 8)


@pytest.mark.parametrize("where", ["compress", "flush"])
def test_a_deflate_that_fails_raises_in_the_writer_never_hangs(monkeypatch, where: str) -> None:
    """A disk that fills up while the model part is deflated (in the second thread), even in
    its last flush, reaches the writer as its error; the writer does not wait for ever."""
    import io
    import threading
    import zlib

    from facelsys.io import package

    class Full:
        def __init__(self) -> None:
            self.inner = zlib.compressobj(6, zlib.DEFLATED, -15)

        def compress(self, data: bytes) -> bytes:
            if where == "compress":
                raise OSError(28, "No space left on device")
            return self.inner.compress(data)

        def flush(self) -> bytes:
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(package, "_deflater", lambda fast: (Full(), zlib.crc32))
    caught: list[BaseException] = []

    def write() -> None:
        try:
            with package.Package(io.BytesIO()).stream("3D/3dmodel.model", False, False) as out:
                for _ in range(20):
                    out(b"x" * 1000)
        except OSError as error:
            caught.append(error)

    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    writer.join(10)
    assert not writer.is_alive() and caught and caught[0].errno == 28
