"""The operator and scheme parameters that follow TopMod (issue 18): each placement against the
formula read in TopMod's sources (TopModLab/TopMod, topmodx/include/dlflaux/DLFLExtrude.cc
and DLFLSubdiv.cc), recomputed here face by face with plain loops, independently of facelsys's
vectorized code; then validity and exact counts.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from facelsys.catalogue import default_catalogue
from facelsys.compiler import compile_source
from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.core.printability import printability
from facelsys.core.triangulate import triangulate
from facelsys.core.validate import validate
from facelsys.ops import OPERATORS, apply_operator, get_operator
from facelsys.ops.selection import Selection
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.runtime.predict import predict
from facelsys.runtime.predict.prediction import predict_once
from facelsys.schemes import SCHEMES

SEEDS = ["tetrahedron", "cube", "dodecahedron", "prism"]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _newell(points: np.ndarray) -> np.ndarray:
    """The unit Newell normal of one polygon."""
    total = np.zeros(3)
    for i in range(len(points)):
        total += np.cross(points[i], points[(i + 1) % len(points)])
    return _unit(total)


def _facenext(edge: np.ndarray, normal: np.ndarray, alpha: float) -> np.ndarray:
    """TopMod's `tempv = enext % anormal; facenext = cos(alpha) * tempv + sin(alpha) *
    anormal` (normalized): the normal of the plane through an edge leaning -alpha outward."""
    return _unit(math.cos(alpha) * _unit(np.cross(edge, normal)) + math.sin(alpha) * normal)


def _rotated(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """Rodrigues: v turned about the unit `axis`, counter-clockwise seen from its tip."""
    t = math.radians(degrees)
    return v * math.cos(t) + np.cross(axis, v) * math.sin(t) + axis * (axis @ v) * (1 - math.cos(t))


def _new_rings(mesh: PolyMesh, face: int, operator: str, **params) -> tuple[PolyMesh, np.ndarray]:
    """The result of `operator` on one face and its new vertices as (rings, n, 3): the patch
    lays them out ring by ring, corner by corner."""
    out = apply_operator(mesh, operator, [face], **params).mesh
    n = int(mesh.face_degree[face])
    return out, out.vertices[mesh.n_vertices :].reshape(-1, n, 3)


def _corners(mesh: PolyMesh, face: int) -> np.ndarray:
    return mesh.vertices[mesh.face(face)]


# -- Doo-Sabin extrusion: scale and repeat (extrudeFaceDS) --------------------------------


def _doo_sabin_weights(n: int) -> np.ndarray:
    w = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            w[i, j] = (
                0.25 + 5.0 / (4.0 * n)
                if i == j
                else (3.0 + 2.0 * math.cos(2.0 * (i - j) * math.pi / n)) / (4.0 * n)
            )
    return w


def _topmod_doo_sabin(points, d, twist, sf, num):
    """extrudeFaceDS(obj, fptr, d, num, twist, sf): num times, on the face it returns:
    new_i = d N + (1 - twist) p_i + twist p_{i+1}; p'_i = sum_j w_ij new_j; p' scaled sf about
    its centroid. Returns every step's ring."""
    rings = []
    for _ in range(num):
        n = len(points)
        normal = _newell(points)
        new = [d * normal + (1 - twist) * points[i] + twist * points[(i + 1) % n] for i in range(n)]
        mixed = _doo_sabin_weights(n) @ np.array(new)
        centre = mixed.mean(axis=0)
        points = centre + sf * (mixed - centre)
        rings.append(points)
    return np.array(rings)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("tau", "scale", "repeat"), [(0.0, 0.7, 1), (0.3, 1.2, 3), (0.5, 0.8, 2)])
def test_doo_sabin_scale_and_repeat_follow_extrudeFaceDS(seed, tau, scale, repeat) -> None:
    mesh = seeds.make_seed(seed)
    for face in (0, mesh.n_faces - 1):
        d = 0.3 * float(mesh.face_sizes[face])
        out, rings = _new_rings(
            mesh, face, "doo_sabin", height=d, tau=tau, scale=scale, repeat=repeat
        )
        expected = _topmod_doo_sabin(_corners(mesh, face), d, tau, scale, repeat)
        np.testing.assert_allclose(rings, expected, atol=1e-12)
        assert validate(out).ok


# -- cubical extrusion repeated (extrudeFace(obj, fptr, d, num, rot, sf)) -----------------


@pytest.mark.parametrize("seed", SEEDS)
def test_extrude_repeat_follows_extrudeFace_num(seed) -> None:
    """num times duplicateFace(d, rot, sf) on the face it returns: scaled sf about the
    centroid, turned rot about the normal, moved d along it; segments split each step's
    sides (facelsys's form) without moving its cap."""
    mesh = seeds.make_seed(seed)
    face = 0
    d, rot, sf, num = 0.2, 12.0, 0.85, 3
    out, rings = _new_rings(mesh, face, "extrude", height=d, twist=rot, scale=sf, repeat=num)
    points = _corners(mesh, face)
    for step in range(num):
        normal, centre = _newell(points), points.mean(axis=0)
        points = np.array(
            [centre + sf * _rotated(p - centre, normal, rot) + d * normal for p in points]
        )
        np.testing.assert_allclose(rings[step], points, atol=1e-12)
    assert validate(out).ok
    _, split = _new_rings(
        mesh, face, "extrude", height=d, twist=rot, scale=sf, repeat=num, segments=2
    )
    np.testing.assert_allclose(split[1::2], rings, atol=1e-12)


# -- repeat is the operator applied again to its own cap ----------------------------------

REPEATABLE = {
    "extrude": {"height": 0.3, "scale": 0.8, "twist": 10.0},
    "doo_sabin": {"height": 0.2, "tau": 0.2, "scale": 1.1},
    "octahedral": {"height": 0.3, "scale": 0.7, "twist": 5.0},
    "dodecahedral": {"angle": 30.0, "scale": 0.9},
    "icosahedral": {"height": 0.6, "scale": 0.8, "angle": 40.0},
    "cuboctahedral": {"height": 0.5, "scale": 0.7},
    "rhombicuboctahedral": {"angle": 40.0, "length2": 0.8},
}


def _face_shapes(mesh: PolyMesh) -> list[tuple]:
    """Faces as position tuples from their smallest corner: free of face and vertex order."""
    out = []
    for f in range(mesh.n_faces):
        pts = [tuple(np.round(mesh.vertices[v], 9)) for v in mesh.face(f)]
        k = pts.index(min(pts))
        out.append(tuple(pts[k:] + pts[:k]))
    return sorted(out)


def test_every_operator_with_a_repeat_is_in_the_table() -> None:
    declared = {n for n, s in OPERATORS.items() if any(p.name == "repeat" for p in s.params)}
    assert declared == set(REPEATABLE)


@pytest.mark.parametrize("operator", sorted(REPEATABLE))
@pytest.mark.parametrize("seed", ["cube", "dodecahedron"])
def test_repeat_is_the_operator_again_on_its_cap(operator: str, seed: str) -> None:
    """TopMod's loop `for (i < num) exface = extrude...(obj, exface, ...)`: repeat k makes
    the faces k applications to the cap make, one after the other."""
    mesh = seeds.make_seed(seed)
    params = REPEATABLE[operator]
    once = mesh
    result = apply_operator(mesh, operator, [0], **params)
    for _ in range(3):
        once = result.mesh
        top = int(np.flatnonzero(result.role_mask(0, "top"))[0])
        result = apply_operator(once, operator, [top], **params)
    three = apply_operator(mesh, operator, [0], repeat=4, **params)
    assert _face_shapes(three.mesh) == _face_shapes(result.mesh)
    assert validate(three.mesh).ok


# -- dodecahedral: angle, three lengths, hexagonalize (extrudeFaceDodeca) -----------------


def _topmod_dodecahedral(points, angle, l1, l2, l3):
    """extrudeFaceDodeca(obj, fptr, angle, ex_dist1, ex_dist2, ex_dist3), its repositioning
    loops: alpha = -angle; a_i = p_i + l_base ex_dist1 (faceprev x facenext); b_i = mid(a_i,
    a_{i+1}) + l_base cos 54 ex_dist2 (facenext x enext); t_i = b_i + (mean of the edges at
    corner i) ex_dist3 (faceprev x facenext) of the planes (b_{i-1}, a_i, b_i) and (b_i,
    a_{i+1}, b_{i+1}) (TopMod multiplies by ex_dist3 twice there; not copied)."""
    n = len(points)
    normal = _newell(points)
    alpha = -math.radians(angle)
    l_base = np.mean([np.linalg.norm(points[(i + 1) % n] - points[i]) for i in range(n)])
    a, b, t = [], [], []
    for i in range(n):
        eprev = _unit(points[i - 1] - points[i])
        enext = _unit(points[(i + 1) % n] - points[i])
        facenext = _unit(
            math.cos(alpha) * _unit(np.cross(enext, normal)) + math.sin(alpha) * normal
        )
        faceprev = _unit(
            math.cos(alpha) * _unit(np.cross(normal, eprev)) + math.sin(alpha) * normal
        )
        a.append(points[i] + l_base * l1 * _unit(np.cross(faceprev, facenext)))
    for i in range(n):
        enext = _unit(points[(i + 1) % n] - points[i])
        facenext = _unit(
            math.cos(alpha) * _unit(np.cross(enext, normal)) + math.sin(alpha) * normal
        )
        rise = _unit(np.cross(facenext, enext))
        b.append((a[i] + a[(i + 1) % n]) / 2 + l_base * math.cos(math.radians(54)) * l2 * rise)
    for i in range(n):
        length = (
            (
                np.linalg.norm(points[i - 1] - points[i])
                + np.linalg.norm(points[(i + 1) % n] - points[i])
            )
            / 2
            * l3
        )
        f1, f2, f3 = b[i - 1], a[i], b[i]
        faceprev = _unit(np.cross(_unit(f3 - f2), _unit(f1 - f2)))
        f1, f2, f3 = b[i], a[(i + 1) % n], b[(i + 1) % n]
        facenext = _unit(np.cross(_unit(f3 - f2), _unit(f1 - f2)))
        t.append(b[i] + length * _unit(np.cross(faceprev, facenext)))
    return np.array([a, b, t])


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(
    ("angle", "l1", "l2", "l3"),
    [(26.5650512, 1.0, 1.0, 1.0), (40.0, 0.5, 1.0, 1.0), (15.0, 0.8, 1.3, 0.7)],
)
def test_dodecahedral_follows_extrudeFaceDodeca(seed, angle, l1, l2, l3) -> None:
    mesh = seeds.make_seed(seed)
    for face in (0, 1):
        out, rings = _new_rings(
            mesh, face, "dodecahedral", angle=angle, length1=l1, length2=l2, length3=l3
        )
        expected = _topmod_dodecahedral(_corners(mesh, face), angle, l1, l2, l3)
        np.testing.assert_allclose(rings, expected, atol=1e-12)
        report = validate(out)
        assert report.ok, report
        # Every new pentagon planar, on any parent.
        for f in range(mesh.n_faces - 1, out.n_faces):
            corners = out.vertices[out.face(f)]
            assert np.ptp((corners - corners.mean(0)) @ out.face_normals[f]) < 1e-12


def test_dodecahedral_length_and_scale_keep_their_meaning() -> None:
    mesh = seeds.make_seed("dodecahedron")
    _, plain = _new_rings(mesh, 0, "dodecahedral", length1=0.9, length2=1.1, length3=0.8)
    _, both = _new_rings(mesh, 0, "dodecahedral", length=0.5, length1=1.8, length2=2.2, length3=1.6)
    np.testing.assert_allclose(plain, both, atol=1e-12)
    _, scaled = _new_rings(mesh, 0, "dodecahedral", scale=0.6)
    _, regular = _new_rings(mesh, 0, "dodecahedral")
    centre = regular[2].mean(axis=0)
    np.testing.assert_allclose(scaled[2], centre + 0.6 * (regular[2] - centre), atol=1e-12)
    np.testing.assert_allclose(scaled[:2], regular[:2], atol=0)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("repeat", [2, 3])
def test_hexagonalize_joins_each_upper_pentagon_to_the_next_lower_one(seed, repeat) -> None:
    """extrudeFaceDodeca(..., num, ..., hexagonalize = true): num extrusions, each on the cap
    of the one before, with the caps' edges deleted between them. The new vertices are the
    plain repeat's without its inner caps, and each inner cap edge's two pentagons are one
    hexagon."""
    mesh = seeds.make_seed(seed)
    n = int(mesh.face_degree[0])
    out, rings = _new_rings(mesh, 0, "dodecahedral", repeat=repeat, hexagonalize=True, angle=20.0)
    _, plain = _new_rings(mesh, 0, "dodecahedral", repeat=repeat, angle=20.0)
    inner = [3 * s + 2 for s in range(repeat - 1)]
    np.testing.assert_allclose(rings, np.delete(plain, inner, axis=0), atol=1e-12)
    made = out.face_degree[mesh.n_faces - 1 :]
    assert sorted(made.tolist()) == sorted([5] * 2 * n + [6] * (repeat - 1) * n + [n])
    assert validate(out).ok
    assert out.n_faces == mesh.n_faces - 1 + get_operator("dodecahedral").recipe_for(
        {"repeat": repeat, "hexagonalize": 1.0}
    ).face_count(n)
    # hexagonalize alone changes nothing.
    single, _ = _new_rings(mesh, 0, "dodecahedral", hexagonalize=True)
    assert np.array_equal(single.vertices, apply_operator(mesh, "dodecahedral", [0]).mesh.vertices)


# -- icosahedral angle (extrudeFaceIcosa's first ring) ------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("angle", [30.0, 50.0, 65.0])
def test_icosahedral_angle_tilts_the_side_triangles(seed, angle) -> None:
    """TopMod's first ring: u_i = p_i + e_i / 2 + l (facenext x enext), facenext = cos(alpha)
    (enext x N) + sin(alpha) N, alpha = -angle: u_i over edge i's midpoint on the plane through
    the edge leaning `angle` outward, as far from the midpoint as the regular profile puts it
    (on a regular face)."""
    mesh = seeds.make_seed(seed)
    face = 0
    out, rings = _new_rings(mesh, face, "icosahedral", angle=angle)
    _, regular = _new_rings(mesh, face, "icosahedral")
    points = _corners(mesh, face)
    n, normal = len(points), _newell(points)
    alpha = -math.radians(angle)
    for i in range(n):
        enext = _unit(points[(i + 1) % n] - points[i])
        facenext = _unit(
            math.cos(alpha) * _unit(np.cross(enext, normal)) + math.sin(alpha) * normal
        )
        rise = _unit(np.cross(facenext, enext))
        mid = (points[i] + points[(i + 1) % n]) / 2
        np.testing.assert_allclose(_unit(rings[0][i] - mid), rise, atol=1e-12)
        assert np.linalg.norm(rings[0][i] - mid) == pytest.approx(
            np.linalg.norm(regular[0][i] - mid), rel=1e-12
        )
    np.testing.assert_allclose(rings[1:], regular[1:], atol=0)
    assert validate(out).ok


def test_icosahedral_default_angle_is_the_regular_tilt() -> None:
    tetra = seeds.tetrahedron()
    regular = math.degrees(math.acos(-math.sqrt(5.0) / 3.0)) - 90.0  # dihedral 138.19 deg
    spec = get_operator("icosahedral").param("angle")
    tilt = spec.default(Selection(tetra, np.arange(4)))
    np.testing.assert_allclose(tilt, regular, atol=1e-9)
    given = apply_operator(tetra, "icosahedral", [0], angle=float(tilt[0])).mesh
    assert np.array_equal(given.vertices, apply_operator(tetra, "icosahedral", [0]).mesh.vertices)


# -- double stellation: TopMod's star pyramid (doubleStellateFace) ------------------------


@pytest.mark.parametrize("seed", SEEDS)
def test_star_double_stellation_follows_doubleStellateFace(seed) -> None:
    """Zero-length stellation (apex at the centroid c), zero-length stellations of its
    triangles (b_i at the centroid of (p_i, p_{i+1}, c)), then the apex moved d along N."""
    mesh = seeds.make_seed(seed)
    for face in (0, 2):
        d = 0.4 * float(mesh.face_sizes[face])
        out = apply_operator(mesh, "double_stellate", [face], star=True, height=d).mesh
        points = _corners(mesh, face)
        n, c = len(points), points.mean(axis=0)
        b = out.vertices[mesh.n_vertices : mesh.n_vertices + n]
        apex = out.vertices[-1]
        np.testing.assert_allclose(apex, c + d * _newell(points), atol=1e-12)
        for i in range(n):
            np.testing.assert_allclose(b[i], (points[i] + points[(i + 1) % n] + c) / 3, atol=1e-12)
        assert validate(out).ok


# -- small rhombicuboctahedral extrusion (extrudeFaceSmallRhombiCubOcta) --------------------


def _fold(vnext, face_normal, alpha):
    """TopMod's `tempv = vnext % face_normal; facenext = cos(alpha) tempv + sin(alpha)
    face_normal; finaldir = facenext % vnext` (all normalized)."""
    tempv = _unit(np.cross(vnext, face_normal))
    facenext = _unit(math.cos(alpha) * tempv + math.sin(alpha) * face_normal)
    return _unit(np.cross(facenext, vnext))


def _topmod_rhombicuboctahedral(points, angle, l1, l2, l3):
    """Its three repositioning loops, rings (r1, m1, r2, m2, r3) in facelsys's ring order."""
    n = len(points)
    normal = _newell(points)
    alpha = -math.radians(angle)
    lb = np.mean([np.linalg.norm(points[(i + 1) % n] - points[i]) for i in range(n)])
    r1, m1 = [None] * n, [None] * n
    for i in range(n):
        finaldir = _fold(_unit(points[(i + 1) % n] - points[i]), normal, alpha)
        m1[i] = points[i] + finaldir * lb * l1
        r1[(i + 1) % n] = points[(i + 1) % n] + finaldir * lb * l1
    r2, m2 = [None] * n, [None] * n
    for i in range(n):
        vnext = _unit(r1[(i + 1) % n] - m1[i])
        vprev = _unit(points[i] - m1[i])
        face_normal = _unit(-np.cross(vprev, vnext))
        finaldir = _fold(vnext, face_normal, alpha)
        r2[(i + 1) % n] = r1[(i + 1) % n] + finaldir * lb * l2
        m2[i] = m1[i] + finaldir * lb * l2
    r3 = []
    for i in range(n):
        vnext = _unit(r2[(i + 1) % n] - m2[i])
        vprev = _unit(r1[(i + 1) % n] - r2[(i + 1) % n])
        finaldir = _fold(vnext, _unit(-np.cross(vprev, vnext)), alpha)
        vnext = _unit(r2[i] - m2[i - 1])
        vprev = _unit(r1[i] - r2[i])
        finaldir_2 = _fold(vnext, _unit(-np.cross(vprev, vnext)), alpha)
        r3.append(0.5 * ((m2[i] + finaldir * lb * l3) + (r2[i] + finaldir_2 * lb * l3)))
    return np.array([r1, m1, r2, m2, r3])


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(
    ("angle", "l1", "l2", "l3"), [(45.0, 1.0, 1.0, 1.0), (30.0, 0.7, 1.2, 0.9)]
)
def test_rhombicuboctahedral_follows_extrudeFaceSmallRhombiCubOcta(seed, angle, l1, l2, l3) -> None:
    mesh = seeds.make_seed(seed)
    for face in (0, 1):
        out, rings = _new_rings(
            mesh, face, "rhombicuboctahedral", angle=angle, length1=l1, length2=l2, length3=l3
        )
        expected = _topmod_rhombicuboctahedral(_corners(mesh, face), angle, l1, l2, l3)
        np.testing.assert_allclose(rings, expected, atol=1e-12)
        assert validate(out).ok


def test_rhombicuboctahedral_on_a_square_is_a_small_rhombicuboctahedron() -> None:
    cube = seeds.cube()
    result = apply_operator(cube, "rhombicuboctahedral", [5])
    patch = np.flatnonzero(result.group == 0)
    assert sorted(result.mesh.face_degree[patch].tolist()) == [3] * 8 + [4] * 17
    ids = np.unique(np.concatenate([result.mesh.face(f) for f in patch]))
    pts = result.mesh.vertices[ids]
    assert len(pts) == 24
    lengths = result.mesh.corner_edge_lengths[
        np.concatenate([np.arange(*result.mesh.face_offsets[f : f + 2]) for f in patch])
    ]
    np.testing.assert_allclose(lengths, 1.0, rtol=1e-12)
    radii = np.linalg.norm(pts - pts.mean(0), axis=1)
    np.testing.assert_allclose(radii, math.sqrt(5.0 + 2.0 * math.sqrt(2.0)) / 2.0, rtol=1e-12)


# -- dome: scale and twist (extrudeFaceDome) ----------------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("scale", "twist"), [(0.8, 0.0), (1.0, 1.5), (0.9, 2.5)])
def test_dome_scale_and_twist(seed, scale, twist) -> None:
    """extrudeFaceDome hands each of its five extrudeFaceDS steps the slide rot / 5 and the
    scale sf (times its profile's factor): each ring's points slid twist / 5 along their
    edges, then smoothed by the Doo-Sabin mask, then sized to facelsys's spherical profile
    times `scale`."""
    mesh = seeds.make_seed(seed)
    face = 0
    points = _corners(mesh, face)
    n, c, normal = len(points), points.mean(axis=0), _newell(points)
    h = 0.4
    out = apply_operator(mesh, "dome", [face], height=h, scale=scale, twist=twist).mesh
    rings = out.vertices[mesh.n_vertices : -1].reshape(5, n, 3)  # then the apex
    radius = np.mean([np.linalg.norm(p - c) for p in points])
    shape = points - c
    t = twist / 5
    for j in range(1, 6):
        shape = np.array([(1 - t) * shape[i] + t * shape[(i + 1) % n] for i in range(n)])
        shape = _doo_sabin_weights(n) @ shape
        mean = np.mean([np.linalg.norm(s) for s in shape])
        angle = 0.5 * math.pi * j / 6
        ring = c + math.cos(angle) * radius / mean * scale * shape + h * math.sin(angle) * normal
        np.testing.assert_allclose(rings[j - 1], ring, atol=1e-12)
    np.testing.assert_allclose(out.vertices[-1], c + h * normal, atol=1e-12)
    assert validate(out).ok


# -- pentagonalization offset (pentagonalSubdivide) ---------------------------------------


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("offset", [0.1, 0.35])
def test_pentagonal_offset_follows_pentagonalSubdivide(seed, offset) -> None:
    """Every edge in thirds; per face, its spoke (centroid to a third point) ends at the
    point moved `vp->coords += (cen - vp->coords) * offset`. Here face F's pentagon at corner
    i is (c, B_{i-1}, p_i, A_i, B_i), its spokes end at the thirds B near each edge's head.
    (TopMod's loop skips the last spoke of each face; every spoke moves here.)"""
    mesh = seeds.make_seed(seed)
    result = SCHEMES["pentagonal"].kernel(mesh, offset=offset)
    out = result.mesh
    for f in range(mesh.n_faces):
        points = _corners(mesh, f)
        n, c = len(points), points.mean(axis=0)
        pentagons = np.flatnonzero(result.parent == f)
        for k in pentagons.tolist():
            i = int(result.index[k])
            spoke = points[i] + 2.0 / 3.0 * (points[(i + 1) % n] - points[i])
            corners = out.vertices[out.face(k)]
            np.testing.assert_allclose(corners[4], spoke + offset * (c - spoke), atol=1e-12)
            np.testing.assert_allclose(corners[0], c, atol=1e-12)
            np.testing.assert_allclose(corners[2], points[i], atol=0)
    assert validate(out).ok


def _triangle_areas(mesh: PolyMesh) -> np.ndarray:
    """The areas of the triangles an STL gets (facelsys's triangulation)."""
    v = mesh.vertices[triangulate(mesh)[0]]
    return 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)


@pytest.mark.parametrize(("seed", "times"), [("octahedron", 1), ("dodecahedron", 1), ("cube", 2)])
def test_pentagonal_offset_leaves_no_zero_area_triangle_and_prints(seed, times) -> None:
    """With offset 0 every pentagon has a straight corner: the STL's triangulation gets
    triangles without area there and the printability report finds faces that touch. Any
    offset gives every triangle an area and a printable report."""
    straight = bent = seeds.make_seed(seed)
    for _ in range(times):
        straight = SCHEMES["pentagonal"].kernel(straight).mesh
        bent = SCHEMES["pentagonal"].kernel(bent, offset=0.15).mesh
    flat = _triangle_areas(straight)
    assert np.any(flat < 1e-12 * flat.mean())
    assert not printability(straight).ok
    areas = _triangle_areas(bent)
    assert areas.min() > 0.3 * areas.mean()
    report = printability(bent)
    assert report.ok, report.lines()


# -- Loop-style length (loopStyleSubdivide) -----------------------------------------------


@pytest.mark.parametrize("seed", [*SEEDS, "torus"])
@pytest.mark.parametrize("length", [0.0, 0.4, 0.9])
def test_loop_style_length_follows_loopStyleSubdivide(seed, length) -> None:
    """After splitting every edge at its midpoint, each old vertex moves to length * old +
    (1 - length) * the mean of the corners after it (its edges' midpoints)."""
    mesh = seeds.make_seed(seed)
    out = SCHEMES["loop_style"].kernel(mesh, length=length).mesh
    neighbours: dict[int, set[int]] = {v: set() for v in range(mesh.n_vertices)}
    for face in mesh.faces():
        for i, v in enumerate(face):
            neighbours[v].add(face[(i + 1) % len(face)])
            neighbours[v].add(face[i - 1])
    for v, around in neighbours.items():
        p = mesh.vertices[v]
        mids = [(p + mesh.vertices[w]) / 2 for w in around]
        np.testing.assert_allclose(
            out.vertices[v], length * p + (1 - length) * np.mean(mids, axis=0), atol=1e-12
        )
    assert validate(out).ok
    np.testing.assert_array_equal(
        SCHEMES["loop_style"].kernel(mesh, length=1.0).mesh.vertices,
        SCHEMES["loop_style"].kernel(mesh).mesh.vertices,
    )


# -- prediction: counts read off the recipes, exact -------------------------------------

PROGRAMS = [
    "rule A -> extrude(repeat: 3, height: 0.2 * size, scale: 0.8, segments: 2)"
    " { top: A, sides: [B, C] }\nrule B -> doo_sabin(repeat: 2, scale: 0.9) { top: C }",
    "rule A -> dodecahedral(repeat: 3, hexagonalize: true, angle: 20)"
    " { top: A, sides: B, corners: [B, C] }\nrule B -> octahedral(repeat: 2, scale: 0.6)",
    "rule A -> rhombicuboctahedral(repeat: 2, angle: 40) { top: A, band: [B, C], upper: C }"
    "\nrule C -> double_stellate(star: true) { corners: B }",
    "rule A -> icosahedral(repeat: 2, angle: 35, height: 0.5 * size) { top: A, corners: C }"
    "\nrule C -> dome(scale: 0.9, twist: 1) { top: B }\neach { rules pentagonal(offset: 0.1) }",
    "rule A -> cuboctahedral(repeat: 2, scale: 0.7) { top: A, upper: B }"
    "\neach { loop_style(length: 0.5) { face: A } rules }",
]


@pytest.mark.parametrize("rules", PROGRAMS)
def test_prediction_is_exact_with_the_new_parameters(rules: str) -> None:
    """`check --predict`'s counts (the run on the real mesh, and the census alone) are the
    run's, generation by generation and label by label: a repeated extrusion multiplies the
    faces as its recipe says."""
    text = f"seed cube\ngenerations 2\nlabel A\nlabel B\nlabel C\npaint A\n{rules}\n"
    program = compile_source(text, catalogue=default_catalogue()).program
    start = painted_seed(program, seed_mesh(program, None), program.random_seed)
    interpreter = Interpreter(program)
    meshes = [interpreter.start()]
    interpreter.run(meshes[0], program.generations, progress=lambda g, n, m: meshes.append(m))
    names = meshes[-1].labels.names

    def per_label(mesh: PolyMesh) -> dict[str, float]:
        return {names[k]: float(c) for k, c in Counter(mesh.face_label.tolist()).items()}

    census, _ = predict_once(program, start, None, None)
    for prediction in (predict(program, start), census):
        assert prediction.exact, prediction.notes
        assert [row.faces for row in prediction.rows] == [m.n_faces for m in meshes]
        assert prediction.rows[-1].vertices == meshes[-1].n_vertices
        for row, mesh in zip(prediction.rows, meshes, strict=True):
            assert {k: v for k, v in row.per_label.items() if v} == per_label(mesh)
    assert validate(meshes[-1]).ok


@pytest.mark.parametrize(
    "call",
    [f"{name}(repeat: 3)" for name in sorted(REPEATABLE)]
    + ["dodecahedral(repeat: 3, hexagonalize: true)", "extrude(repeat: 2, segments: 3)"],
)
def test_every_face_of_a_repeat_has_a_path_of_its_own(call: str) -> None:
    """A repeat's steps make several faces of one role at one index (`sides.1.2`: side 1 of
    the third step): they are told apart by their order in the recipe."""
    text = f"seed prism(5)\ngenerations 2\nlabel A\npaint A\nrule A -> {call} {{ top: A }}\n"
    program = compile_source(text, catalogue=default_catalogue()).program
    interpreter = Interpreter(program)
    mesh = interpreter.run(interpreter.start(), program.generations)
    assert len(np.unique(mesh.face_attrs["path"])) == mesh.n_faces
