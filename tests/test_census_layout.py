"""The layout contract between every scheme's census and its kernel (`census.Census`): the
census's faces and vertices, run by run, with their predicted roles, degrees and valences,
are the kernel's, in the kernel's order, on meshes of every kind."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from facelsys.core import seeds
from facelsys.core.mesh import PolyMesh
from facelsys.ops import apply_operator
from facelsys.schemes import SCHEMES, Elements, Part, Parts, SchemeSpec, fixed, same


def _irregular() -> PolyMesh:
    """A cube with one face extruded and two others stellated: triangles and quads, vertices
    of valence 3 to 6."""
    mesh = apply_operator(seeds.cube(), "extrude", [0]).mesh
    return apply_operator(mesh, "stellate", [1, 4]).mesh


MESHES = {
    "tetrahedron": seeds.tetrahedron(),
    "cube": seeds.cube(),
    "pyramid(5)": seeds.pyramid(5),  # a pentagon and triangles, valences 3 and 5
    "irregular": _irregular(),
    "torus": seeds.torus(),
}


def _args(spec: SchemeSpec) -> list[dict[str, float]]:
    """Defaults, and for degree-selective schemes the degrees 3 and 4."""
    if any(p.name == "degree" for p in spec.params):
        return [{}, {"degree": 3.0}, {"degree": 4.0}]
    return [{}]


def mismatch(spec: SchemeSpec, mesh: PolyMesh, args: dict[str, float]) -> str | None:
    """Where the kernel's output differs from what the census lays out, or None."""
    result = spec.kernel(mesh, **args)
    out = result.mesh
    layout = spec.census.layout(Elements.of(mesh), args)
    roles = np.concatenate([np.full(len(r.sizes), r.kind, dtype=object) for r in layout.faces])
    degrees = np.concatenate([r.sizes for r in layout.faces])
    valences = np.concatenate([r.sizes for r in layout.vertices])
    made_roles = np.asarray(result.roles, dtype=object)[result.role]
    if len(roles) != out.n_faces or len(valences) != out.n_vertices:
        made = f"{out.n_faces}, {out.n_vertices}"
        return f"{len(roles)} faces, {len(valences)} vertices laid out; the kernel made {made}"
    if not np.array_equal(roles, made_roles):
        return f"face roles: first differ at face {np.flatnonzero(roles != made_roles)[0]}"
    if not np.array_equal(degrees, out.face_degree):
        return f"face degrees: first differ at face {np.flatnonzero(degrees != out.face_degree)[0]}"
    valence = out.topology.vertex_valence
    if not np.array_equal(valences, valence):
        return f"valences: first differ at vertex {np.flatnonzero(valences != valence)[0]}"
    return None


@pytest.mark.parametrize("mesh_name", sorted(MESHES))
@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_every_census_lays_out_what_its_kernel_makes(name: str, mesh_name: str) -> None:
    spec = SCHEMES[name]
    for args in _args(spec):
        assert mismatch(spec, MESHES[mesh_name], args) is None, (name, args)


def test_a_census_listing_parts_out_of_order_is_caught() -> None:
    """The contract is about order: loop_style's parts, counts right but vertex parts
    swapped, are told apart from its kernel."""
    spec = SCHEMES["loop_style"]
    assert isinstance(spec.census, Parts)
    swapped = Parts(spec.census.faces, tuple(reversed(spec.census.vertices)))
    wrong = dataclasses.replace(spec, census=swapped)
    assert "valences" in (mismatch(wrong, seeds.cube(), {}) or "")
    faces_swapped = Parts(
        (Part("corner", "corner", fixed(3)), Part("face", "face", same)), spec.census.vertices
    )
    wrong = dataclasses.replace(spec, census=faces_swapped)
    assert "roles" in (mismatch(wrong, seeds.cube(), {}) or "")
