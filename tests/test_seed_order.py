"""An imported seed grows the same whatever order another tool wrote its faces and vertices
in: random draws follow the faces' geometry (they gave 409, 463 and 425 faces for three orders
of one seed, against 421). Where each face starts is part of the seed: side i stands on edge i,
and modulus patterns and the sides' draws count from there."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import facelsys
from facelsys.base.hashing import geometric_lineage
from facelsys.core.mesh import PolyMesh

PROGRAM = """seed mesh "seed.obj"
generations 2
random 11
label Rock #888888
label Moss #2a8a2a
label Crack #aa4422
paint Rock
rule Rock -> 50%: extrude(height: 0.3 * size, scale: 0.7) { sides: Moss }
           | 30%: inset(scale: 0.6) { top: Crack } | 20%: keep
rule Moss -> 50%: stellate(height: 0.2 * size) | 50%: keep
"""


def shuffled(mesh: PolyMesh, rng: np.random.Generator, rotate: bool = False) -> PolyMesh:
    """The same surface with faces and vertices renumbered (and each face's corners started
    elsewhere, with `rotate`)."""
    vertex_order = rng.permutation(mesh.n_vertices)
    new_id = np.empty_like(vertex_order)
    new_id[vertex_order] = np.arange(mesh.n_vertices)
    faces = [new_id[mesh.face(f)] for f in rng.permutation(mesh.n_faces)]
    if rotate:
        faces = [np.roll(f, int(rng.integers(len(f)))) for f in faces]
    offsets = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
    return PolyMesh(mesh.vertices[vertex_order], offsets, np.concatenate(faces))


def canonical(mesh: PolyMesh) -> list[tuple]:
    """Faces as (label, rounded centroid), sorted: the mesh up to numbering."""
    names = mesh.labels.names
    centres = np.round(mesh.face_centroids, 9)
    labels = [names[int(label)] for label in mesh.face_label]
    return sorted((label, *map(float, c)) for label, c in zip(labels, centres, strict=True))


def test_face_order_is_not_part_of_an_imported_seed(tmp_path: Path) -> None:
    seed = facelsys.make_seed("torus", 12, 8)
    results = []
    rng = np.random.default_rng(5)
    for k, variant in enumerate([seed, *(shuffled(seed, rng) for _ in range(4))]):
        folder = tmp_path / f"v{k}"
        folder.mkdir()
        facelsys.save_mesh(variant, folder / "seed.obj")
        (folder / "grow.flsys").write_text(PROGRAM)
        results.append(canonical(facelsys.generate(folder / "grow.flsys")))
    counts = [len(r) for r in results]
    assert len(set(counts)) == 1, counts
    assert all(r == results[0] for r in results[1:])


def test_geometric_lineage_ignores_numbering_and_start_corner() -> None:
    mesh = facelsys.make_seed("dodecahedron")
    rng = np.random.default_rng(0)
    base = geometric_lineage(mesh.vertices, mesh.face_offsets, mesh.corner_vertex)
    assert len(np.unique(base)) == mesh.n_faces
    other = shuffled(mesh, rng, rotate=True)
    again = geometric_lineage(other.vertices, other.face_offsets, other.corner_vertex)
    assert sorted(base.tolist()) == sorted(again.tolist())
    mirrored = PolyMesh(mesh.vertices * [1, 1, -1], mesh.face_offsets, mesh.corner_vertex)
    moved = geometric_lineage(mirrored.vertices, mirrored.face_offsets, mirrored.corner_vertex)
    assert not set(moved.tolist()) & set(base.tolist())  # another shape, other draws
