"""Reading the triangle formats (GLB / glTF, STL, 3MF) through trimesh.

These files store triangles, often with each material's vertices copied apart (trimesh loads a
GLB as one geometry per primitive). Connectivity is rebuilt by welding vertices whose float32
coordinates are exactly equal — the file's own positions, not a tolerance — so nothing is
repaired: a file whose triangles do not close up still fails validation. Each geometry (GLB
primitive / material, 3MF object) becomes a label named after it. glTF's Y-up is turned back to
facelsys's Z-up, undoing what the GLB writer does.
"""

from __future__ import annotations

import numpy as np

from facelsys.io._common import PathLike, assemble, format_error
from facelsys.runtime.labels import LabelTable, sanitize_label_name
from facelsys.runtime.mesh import PolyMesh


def load_triangles(path: PathLike, validate: bool = True) -> PolyMesh:
    """A PolyMesh of triangles from a GLB, STL or 3MF file."""
    import trimesh

    try:
        loaded = trimesh.load(path, process=False)
    except Exception as error:  # trimesh raises many kinds on a bad file
        raise format_error(path, f"cannot read: {error}") from None
    if isinstance(loaded, trimesh.Scene):
        parts = []
        for node in loaded.graph.nodes_geometry:
            transform, name = loaded.graph.get(node)
            parts.append((name, loaded.geometry[name].copy().apply_transform(transform)))
    else:
        parts = [("L0", loaded)]
    if not parts:
        raise format_error(path, "the file holds no triangles")
    names = []
    vertices, faces, labels = [], [], []
    base = 0
    for k, (name, mesh) in enumerate(parts):
        material = getattr(getattr(mesh.visual, "material", None), "name", None)
        label = sanitize_label_name(str(material or name or f"L{k}"))
        if label not in names:
            names.append(label)
        vertices.append(np.asarray(mesh.vertices, dtype=np.float64))
        faces.append(np.asarray(mesh.faces, dtype=np.int64) + base)
        labels.append(np.full(len(mesh.faces), names.index(label), dtype=np.int32))
        base += len(mesh.vertices)
    points = np.concatenate(vertices)
    if str(path).lower().endswith((".glb", ".gltf")):  # glTF is Y-up, facelsys Z-up
        points = np.stack([points[:, 0], -points[:, 2], points[:, 1]], axis=1) + 0.0
    corners = np.concatenate(faces).reshape(-1)
    # Weld exactly equal positions (as stored: float32 in these formats).
    key = np.ascontiguousarray(points.astype(np.float32)).view(np.dtype((np.void, 12)))
    _, first, inverse = np.unique(key.reshape(-1), return_index=True, return_inverse=True)
    welded = points[first]
    corners = inverse.reshape(-1)[corners]
    degree = np.full(len(corners) // 3, 3, dtype=np.int64)
    return assemble(
        path,
        welded,
        degree,
        corners,
        np.concatenate(labels),
        LabelTable.from_names(names),
        validate,
    )
