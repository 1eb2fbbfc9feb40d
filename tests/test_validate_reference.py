"""The validator agrees with an independent naive checker on random meshes and random damage."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_checker import euler_characteristic, topology_ok

from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import TOPOLOGY_CHECKS, validate
from facelsys.testing import closed_meshes

DAMAGE = ["none", "delete", "flip", "duplicate", "weld", "reverse_all", "glue_vertex", "split"]


@st.composite
def damaged_meshes(draw: st.DrawFn) -> tuple[str, int, list[list[int]], np.ndarray]:
    mesh = draw(closed_meshes(max_labels=1))
    faces = mesh.faces()
    vertices = mesh.vertices.copy()
    kind = draw(st.sampled_from(DAMAGE))
    pick = st.integers(0, len(faces) - 1)
    if kind == "delete":
        del faces[draw(pick)]
    elif kind == "flip":
        k = draw(pick)
        faces[k] = faces[k][::-1]
    elif kind == "duplicate":
        k = draw(pick)
        faces.append(list(faces[k]) if draw(st.booleans()) else faces[k][::-1])
    elif kind == "weld":
        # Merge two vertices: can pinch, crowd edges, collapse faces or do nothing harmful.
        a = draw(st.integers(0, len(vertices) - 1))
        b = draw(st.integers(0, len(vertices) - 1).filter(lambda x: x != a))
        faces = [[a if v == b else v for v in f] for f in faces]
    elif kind == "reverse_all":
        faces = [f[::-1] for f in faces]
    elif kind == "glue_vertex":
        # A second copy glued at one vertex: a pinched, two-fan vertex.
        n = len(vertices)
        v = draw(st.integers(0, n - 1))
        copy = [[v if x == v else x + n for x in f] for f in faces]
        vertices = np.concatenate([vertices, vertices + 3.0])
        faces = faces + copy
    elif kind == "split":
        # Detach one face by giving it fresh copies of its vertices: opens the mesh.
        k = draw(pick)
        fresh = list(range(len(vertices), len(vertices) + len(faces[k])))
        vertices = np.concatenate([vertices, vertices[faces[k]]])
        faces[k] = fresh
    return kind, len(vertices), faces, vertices


COMBINATORIAL = tuple(c for c in TOPOLOGY_CHECKS if c not in ("finite", "euler"))


@settings(max_examples=300, deadline=None)
@given(damaged_meshes())
def test_validator_matches_reference(case) -> None:
    kind, n_vertices, faces, vertices = case
    if not faces:
        return
    mesh = PolyMesh.from_faces(vertices, faces)
    report = validate(mesh)
    expected = topology_ok(n_vertices, faces)
    for name in COMBINATORIAL:
        verdict = report.check(name).ok
        if name in expected and verdict is not None:
            assert verdict == expected[name], f"{kind}: {name}\n{report}"
        if verdict is None:
            # A skipped check is only allowed when an earlier check already failed.
            assert not report.ok
    reference_all_ok = all(expected.values())
    topology_verdict = all(report.check(n).ok for n in COMBINATORIAL)
    assert topology_verdict == reference_all_ok, f"{kind}\n{report}\n{expected}"
    assert report.euler_characteristic == euler_characteristic(faces)
    if kind == "none":
        assert report.ok
    if kind == "reverse_all":
        assert report.check("volume").ok is False
