"""Every query of the semantics table computes what its doc says, checked face by face against
a reference written here by hand from the definitions (a loop over one face's corners, not the
table's array form). A query added to `facelsys.lang.semantics.QUERIES` without a reference
here fails `test_every_query_has_a_reference`."""

from __future__ import annotations

import numpy as np
import pytest

from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.lang import ir
from facelsys.lang.semantics import NUMBER, QUERIES
from facelsys.ops import apply_operator
from facelsys.ops.recipe import lineage_of
from facelsys.runtime.evaluate import FaceContext, evaluate


def _corners(mesh: PolyMesh, f: int) -> np.ndarray:
    return mesh.vertices[mesh.face(f)]


def _newell(p: np.ndarray) -> np.ndarray:
    q = np.roll(p, -1, axis=0)
    return np.array(
        [
            np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
            np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
            np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])),
        ]
    )


def _mean_edge(p: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)))


# name -> (mesh, face, context) -> the value, from the definition
REFERENCE = {
    "size": lambda m, f, c: _mean_edge(_corners(m, f)),
    "area": lambda m, f, c: 0.5 * float(np.linalg.norm(_newell(_corners(m, f)))),
    "degree": lambda m, f, c: float(len(m.face(f))),
    "normal": lambda m, f, c: _newell(_corners(m, f)) / np.linalg.norm(_newell(_corners(m, f))),
    "center": lambda m, f, c: _corners(m, f).mean(axis=0),
    "gen": lambda m, f, c: float(c.generation),
    "i": lambda m, f, c: float(c.role_index[f]),
    "n": lambda m, f, c: float(c.role_count[f]),
    "face": lambda m, f, c: float(f),
}


def _mesh() -> PolyMesh:
    """Triangles, quads and pentagons of different sizes and tilts (a stellated, extruded prism,
    sheared so no two faces are alike)."""
    mesh = make_seed("prism", 5)
    mesh = apply_operator(mesh, "extrude", [0, 2], height=0.3, scale=0.6).mesh
    mesh = apply_operator(mesh, "stellate", [1], height=0.2).mesh
    shear = np.array([[1.0, 0.2, 0.1], [0.0, 1.1, 0.3], [0.0, 0.0, 0.9]])
    return mesh.replace(vertices=mesh.vertices @ shear.T)


def test_every_query_has_a_reference() -> None:
    assert set(QUERIES) == set(REFERENCE), "add the new query's reference value to REFERENCE"


@pytest.mark.parametrize("name", sorted(QUERIES))
def test_a_query_computes_what_it_says(name: str) -> None:
    mesh = _mesh()
    faces = np.arange(mesh.n_faces)
    ctx = FaceContext(
        mesh,
        faces,
        lineage_of(mesh),
        generation=3,
        role_index=faces % 4,
        role_count=np.full(mesh.n_faces, 4) + faces % 2,
    )
    query = QUERIES[name]
    expected = np.array([REFERENCE[name](mesh, f, ctx) for f in faces])
    if query.type == NUMBER:
        got = evaluate(ir.Query(name), ctx)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    else:
        for column, field in enumerate(query.fields):
            got = evaluate(ir.Query(f"{name}.{field}"), ctx)
            np.testing.assert_allclose(got, expected[:, column], rtol=1e-12, atol=1e-15)
