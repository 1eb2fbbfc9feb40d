"""Meshes that are valid 2-manifolds but not printable, each with its exact expected findings,
and clean controls that must give none."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.ops import apply_operator
from facelsys.schemes.subdivide import catmull_clark
from facelsys.testing import genus_two

# A rule file with a dent as deep as d (format `high`: d's upper bound): its floor meets the
# cube's far side past d = 1, so `run` reports it (tests/test_printability, tests/test_sweep).
DENT = """seed cube
generations 2
label Body #c0c0c0
label Dent #e03c28
label Floor #404040
paint Body
param d = 0.3 in 0.1 .. {high}
rule Body when normal.z > 0.9 -> inset(scale: 0.5) {{ top: Dent, sides: Floor }}
rule Dent -> extrude(height: -d) {{ top: Floor, sides: Floor }}
"""


@dataclass(frozen=True)
class Defect:
    mesh: PolyMesh
    pairs: set[tuple[int, int]]  # exactly the intersecting face pairs expected


def _face_towards(mesh: PolyMesh, direction, among=None) -> int:
    """The face whose normal points most along `direction` (among `among` faces)."""
    faces = np.arange(mesh.n_faces) if among is None else np.asarray(among)
    return int(faces[np.argmax(mesh.face_normals[faces] @ np.asarray(direction, float))])


def _pairs(a: int, others) -> set[tuple[int, int]]:
    return {(min(a, int(b)), max(a, int(b))) for b in others}


def _dented_cube(height: float) -> tuple[PolyMesh, int, np.ndarray, int]:
    """A unit cube whose top is inset (scale 0.5) and the inset face extruded by `height`:
    (mesh, bottom face, the extrusion's side faces, its cap)."""
    cube = seeds.cube()
    top = _face_towards(cube, (0, 0, 1))
    inset = apply_operator(cube, "inset", [top])
    mesh = inset.mesh
    cap = int(np.flatnonzero(inset.role_mask(0, "top"))[0])
    result = apply_operator(mesh, "extrude", [cap], height=height)
    out = result.mesh
    sides = np.flatnonzero(result.role_mask(0, "sides"))
    new_cap = int(np.flatnonzero(result.role_mask(0, "top"))[0])
    return out, _face_towards(out, (0, 0, -1)), sides, new_cap


def poke_through() -> Defect:
    """The dent goes 1.5 deep into a cube 1 high: its four sides cross the bottom face (the
    cap ends up outside, touching nothing)."""
    mesh, bottom, sides, _ = _dented_cube(-1.5)
    return Defect(mesh, _pairs(bottom, sides))


def flat_contact() -> Defect:
    """The dent goes exactly 1 deep: the cap lies flat on the bottom face, the sides' lower
    edges on it too."""
    mesh, bottom, sides, cap = _dented_cube(-1.0)
    return Defect(mesh, _pairs(bottom, [*sides, cap]))


def cube_on_cube() -> Defect:
    """A half-size cube standing on the +x face of a unit cube, no vertex shared: its -x face
    lies flat on that face and the edges of its four side faces touch it."""
    a, b = seeds.cube(), seeds.cube()
    vb = b.vertices * 0.5 + np.array([0.75, 0.0, 0.0])
    faces = a.faces() + [[v + a.n_vertices for v in f] for f in b.faces()]
    mesh = PolyMesh.from_faces(np.concatenate([a.vertices, vb]), faces)
    plus_x = _face_towards(mesh, (1, 0, 0), range(6))
    far = _face_towards(mesh, (1, 0, 0), range(6, 12))
    return Defect(mesh, _pairs(plus_x, [f for f in range(6, 12) if f != far]))


@dataclass(frozen=True)
class Unprintable:
    """A valid mesh with exactly these printability findings ({check: faces}), checked with
    `min_feature`."""

    mesh: PolyMesh
    findings: dict[str, set[int]]
    min_feature: float | None = None


def thin_slab() -> Unprintable:
    """A box 1 x 1 x 0.05: its top and bottom are 0.05 apart (a thin wall), its sides 1
    apart but only 0.05 high (short edges)."""
    cube = seeds.cube()
    mesh = cube.replace(vertices=cube.vertices * np.array([1.0, 1.0, 0.05]))
    top, bottom = _face_towards(mesh, (0, 0, 1)), _face_towards(mesh, (0, 0, -1))
    sides = set(range(6)) - {top, bottom}
    return Unprintable(mesh, {"thin_wall": {top, bottom}, "short_edge": sides}, 0.1)


def tiny_step_far_out() -> Unprintable:
    """A cube 10,000 units from the origin with a 1e-5 high extrusion on top: float32 keeps
    about 1e-3 there, so the step's four side walls lose their vertical edges."""
    cube = seeds.cube()
    moved = cube.replace(vertices=cube.vertices + 1e4)
    result = apply_operator(moved, "extrude", [_face_towards(moved, (0, 0, 1))], height=1e-5)
    sides = np.flatnonzero(result.role_mask(0, "sides"))
    return Unprintable(result.mesh, {"float32": set(sides.tolist())})


def twisted_tower() -> Unprintable:
    """A cube's top extruded with a 40 degree twist: the side quads are bent."""
    cube = seeds.cube()
    top = _face_towards(cube, (0, 0, 1))
    result = apply_operator(cube, "extrude", [top], height=1.0, scale=0.7, twist=40.0)
    sides = np.flatnonzero(result.role_mask(0, "sides"))
    return Unprintable(result.mesh, {"non_planar": set(sides.tolist())})


def short_step() -> Unprintable:
    """A cube's top extruded by 0.01: the four side walls have edges shorter than 0.05."""
    cube = seeds.cube()
    result = apply_operator(cube, "extrude", [_face_towards(cube, (0, 0, 1))], height=0.01)
    sides = np.flatnonzero(result.role_mask(0, "sides"))
    return Unprintable(result.mesh, {"short_edge": set(sides.tolist())}, min_feature=0.05)


UNPRINTABLE = {
    "thin_slab": thin_slab,
    "tiny_step_far_out": tiny_step_far_out,
    "twisted_tower": twisted_tower,
    "short_step": short_step,
}

DEFECTS = {
    "poke_through": poke_through,
    "flat_contact": flat_contact,
    "cube_on_cube": cube_on_cube,
}


def clean_controls() -> dict[str, PolyMesh]:
    """Valid embedded meshes that share vertices and edges in every way a mesh can: seeds,
    a torus, a genus-2 polycube (coplanar neighbours everywhere), Catmull-Clark output,
    spikes, a shallow dent, fine and nearly flat extrusions."""
    out = {name: seeds.make_seed(name) for name in sorted(seeds.SEEDS)}
    out["genus_two"] = genus_two()
    cube = seeds.cube()
    smooth = cube
    for _ in range(3):
        smooth = catmull_clark(smooth, 1.0).mesh
    out["catmull_clark"] = smooth
    out["spikes"] = apply_operator(smooth, "stellate", None, height=2.0).mesh
    out["shallow_dent"] = _dented_cube(-0.9)[0]
    out["fine_extrusion"] = apply_operator(cube, "extrude", None, height=1e-6).mesh
    out["pyramids_in"] = apply_operator(seeds.icosahedron(), "stellate", None, height=-0.1).mesh
    out["twisted_towers"] = apply_operator(
        seeds.dodecahedron(), "extrude", None, height=0.5, scale=0.5, twist=30.0
    ).mesh
    return out
