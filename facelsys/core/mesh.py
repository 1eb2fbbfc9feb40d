"""`PolyMesh`: an immutable labelled polygon mesh held as plain numpy arrays.

- `vertices` (V, 3) float64 positions;
- `face_offsets` (F+1,) int64 CSR offsets: face `f` owns corners `offsets[f]:offsets[f+1]`;
- `corner_vertex` (C,) int64 vertex of each corner, counter-clockwise seen from outside;
- `face_label` (F,) int32 ids into `labels`, a `LabelTable`;
- `face_attrs` name -> (F, ...) arrays travelling with faces (provenance: rule, generation,
  parent face, ...).

The arrays are made read-only on construction. Topology and geometry are derived on first use
and cached; they are never stale because nothing can change the arrays.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from facelsys.base.errors import MeshStructureError
from facelsys.core import geometry
from facelsys.core.labels import LabelTable
from facelsys.core.topology import Topology


def _readonly(array: np.ndarray) -> np.ndarray:
    """A read-only view of an array this module just computed."""
    if array.flags.writeable:
        array = array.view()
        array.flags.writeable = False
    return array


def _owned(array: np.ndarray) -> np.ndarray:
    """`array` if it is already read-only, else a read-only copy: the caller may still write
    to what it passed in, which must not reach the mesh (its cached geometry would go stale).
    Kernels hand over fresh arrays marked read-only (`frozen`) to skip the copy."""
    if array.flags.writeable:
        array = array.copy()
        array.flags.writeable = False
    return array


def frozen(array: np.ndarray) -> np.ndarray:
    """Mark a freshly built array read-only, handing it over to a PolyMesh without a copy."""
    array.flags.writeable = False
    return array


def _as_index_array(name: str, values: Any, ndim: int = 1) -> np.ndarray:
    array = np.asarray(values)
    if array.size == 0:
        array = array.astype(np.int64)
    if array.ndim != ndim:
        raise MeshStructureError(f"{name} must be {ndim}-dimensional, got shape {array.shape}")
    if not np.issubdtype(array.dtype, np.integer):
        raise MeshStructureError(f"{name} must hold integers, got dtype {array.dtype}")
    return array.astype(np.int64, copy=False)


def _checked_structure(
    vertices: Any, face_offsets: Any, corner_vertex: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vertex, offset and corner arrays as float64 / int64, or a MeshStructureError
    saying what is wrong with them."""
    verts = np.asarray(vertices)
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise MeshStructureError(f"vertices must have shape (V, 3), got {verts.shape}")
    if not (np.issubdtype(verts.dtype, np.floating) or np.issubdtype(verts.dtype, np.integer)):
        raise MeshStructureError(f"vertices must be numbers, got dtype {verts.dtype}")
    verts = verts.astype(np.float64, copy=False)

    offsets = _as_index_array("face_offsets", face_offsets)
    corners = _as_index_array("corner_vertex", corner_vertex)
    if len(offsets) < 1 or offsets[0] != 0:
        raise MeshStructureError("face_offsets must start at 0 (length F+1)")
    if offsets[-1] != len(corners):
        raise MeshStructureError(
            f"face_offsets ends at {offsets[-1]} but there are {len(corners)} corners"
        )
    if np.any(offsets[1:] <= offsets[:-1]):  # one compare, no degree array
        bad = np.flatnonzero(np.diff(offsets) < 1)
        raise MeshStructureError(f"faces {bad[:8].tolist()} have no corners")
    # Seen unsigned, a negative id is above every valid one: one pass for both bounds.
    if len(corners) and corners.view(np.uint64).max() >= len(verts):
        bad = np.flatnonzero((corners < 0) | (corners >= len(verts)))
        raise MeshStructureError(
            f"corner_vertex holds indices outside 0..{len(verts) - 1} "
            f"(corners {bad[:8].tolist()}, values {corners[bad[:8]].tolist()})"
        )
    return verts, offsets, corners


class PolyMesh:
    """A polygon mesh with labelled faces. Construct directly from CSR arrays, or with
    `PolyMesh.from_faces` from a list of vertex-index lists."""

    __slots__ = (
        "__dict__",
        "corner_vertex",
        "face_attrs",
        "face_label",
        "face_offsets",
        "labels",
        "vertices",
    )

    def __init__(
        self,
        vertices: Any,
        face_offsets: Any,
        corner_vertex: Any,
        face_label: Any = None,
        labels: LabelTable | None = None,
        face_attrs: Mapping[str, Any] | None = None,
    ) -> None:
        verts, offsets, corners = _checked_structure(vertices, face_offsets, corner_vertex)
        self.vertices = _owned(verts)
        self.face_offsets = _owned(offsets)
        self.corner_vertex = _owned(corners)
        self._set_labels(face_label, labels, face_attrs)

    def _set_labels(
        self, face_label: Any, labels: LabelTable | None, face_attrs: Mapping[str, Any] | None
    ) -> None:
        """Check and set the per-face labels, label table and attributes."""
        n_faces = len(self.face_offsets) - 1
        if face_label is None:
            label_array = np.zeros(n_faces, dtype=np.int32)
        else:
            label_array = np.asarray(face_label)
            if label_array.shape != (n_faces,):
                raise MeshStructureError(
                    f"face_label must have shape ({n_faces},), got {label_array.shape}"
                )
            if not np.issubdtype(label_array.dtype, np.integer):
                raise MeshStructureError(f"face_label must hold integers, got {label_array.dtype}")
            label_array = label_array.astype(np.int32, copy=False)
        # Seen unsigned, a negative label is above every valid one: one pass for both bounds.
        top = int(label_array.view(np.uint32).max()) if n_faces else 0
        if labels is None:
            labels = LabelTable.default(max(top + 1, 1) if top < 2**31 else 1)
        if n_faces and top >= len(labels):
            raise MeshStructureError(
                f"face labels must lie in 0..{len(labels) - 1} (the label table), "
                f"got {int(label_array.min())}..{int(label_array.max())}"
            )

        attrs: dict[str, np.ndarray] = {}
        for name, values in (face_attrs or {}).items():
            array = np.asarray(values)
            if array.ndim < 1 or array.shape[0] != n_faces:
                raise MeshStructureError(
                    f"face attribute {name!r} must have {n_faces} rows, got shape {array.shape}"
                )
            attrs[name] = _owned(array)

        self.face_label = _owned(label_array)
        self.labels = labels
        self.face_attrs: Mapping[str, np.ndarray] = MappingProxyType(attrs)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in PolyMesh.__slots__ and hasattr(self, name):
            raise AttributeError(f"PolyMesh is immutable: cannot set {name!r}")
        object.__setattr__(self, name, value)

    # -- construction helpers ------------------------------------------------------------
    @classmethod
    def from_faces(
        cls,
        vertices: Any,
        faces: Sequence[Sequence[int]] | np.ndarray,
        face_label: Any = None,
        labels: LabelTable | None = None,
        face_attrs: Mapping[str, Any] | None = None,
    ) -> PolyMesh:
        """A mesh from an (F, k) array or a list of vertex-index lists."""
        if isinstance(faces, np.ndarray) and faces.ndim == 2:
            degree = np.full(len(faces), faces.shape[1], dtype=np.int64)
            corners = faces.reshape(-1)
        else:
            degree = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
            corners = (
                np.concatenate([np.asarray(f, dtype=np.int64) for f in faces])
                if len(faces)
                else np.zeros(0, dtype=np.int64)
            )
        offsets = np.zeros(len(degree) + 1, dtype=np.int64)
        np.cumsum(degree, out=offsets[1:])
        return cls(vertices, offsets, corners, face_label, labels, face_attrs)

    def replace(self, **changes: Any) -> PolyMesh:
        """A copy with some arrays (or the label table) replaced."""
        fields = {
            "vertices": self.vertices,
            "face_offsets": self.face_offsets,
            "corner_vertex": self.corner_vertex,
            "face_label": self.face_label,
            "labels": self.labels,
            "face_attrs": self.face_attrs,
        }
        unknown = set(changes) - set(fields)
        if unknown:
            raise TypeError(f"unknown PolyMesh fields {sorted(unknown)}")
        fields.update(changes)
        if changes.keys() & {"face_offsets", "corner_vertex"}:
            return PolyMesh(**fields)
        if "vertices" in changes:
            moved = PolyMesh(**fields)
            # Connectivity alone makes the topology: vertices moved in place keep it.
            if "topology" in self.__dict__ and len(moved.vertices) == self.n_vertices:
                moved.__dict__["topology"] = self.topology
            return moved
        # Same geometry and connectivity: only the labels and attributes are checked anew,
        # and the derived topology (which depends on nothing else) is shared.
        mesh = object.__new__(PolyMesh)
        mesh.vertices = self.vertices
        mesh.face_offsets = self.face_offsets
        mesh.corner_vertex = self.corner_vertex
        mesh._set_labels(fields["face_label"], fields["labels"], fields["face_attrs"])
        if "topology" in self.__dict__:
            mesh.__dict__["topology"] = self.topology
        return mesh

    # -- sizes ---------------------------------------------------------------------------
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.face_offsets) - 1

    @property
    def n_corners(self) -> int:
        return len(self.corner_vertex)

    @property
    def n_edges(self) -> int:
        return self.topology.n_edges

    @property
    def face_degree(self) -> np.ndarray:
        return self.topology.face_degree

    def face(self, f: int) -> np.ndarray:
        """Vertex ids of face `f` (for inspection and tests, not for kernels)."""
        return self.corner_vertex[self.face_offsets[f] : self.face_offsets[f + 1]]

    def faces(self) -> list[list[int]]:
        """All faces as lists of vertex ids (for inspection and tests, not for kernels)."""
        return [seg.tolist() for seg in np.split(self.corner_vertex, self.face_offsets[1:-1])]

    # -- derived topology and geometry ---------------------------------------------------
    @cached_property
    def topology(self) -> Topology:
        return Topology(self.face_offsets, self.corner_vertex, self.n_vertices)

    @cached_property
    def corner_positions(self) -> np.ndarray:
        """(3, C) corner coordinates, one coordinate per contiguous row."""
        return _readonly(geometry.corner_positions(self.vertices, self.corner_vertex))

    @cached_property
    def corner_edge_vectors(self) -> np.ndarray:
        """(3, C) vector along each corner's outgoing edge."""
        return _readonly(geometry.edge_vectors(self.corner_positions, self.topology.next_corner))

    @cached_property
    def face_measures(self) -> geometry.FaceMeasures:
        """Centroids, Newell vectors, perimeters: computed in blocks, so no per-corner array
        is kept for them."""
        return geometry.measure_faces(self.vertices, self.face_offsets, self.corner_vertex)

    @cached_property
    def solid_measures(self) -> geometry.SolidMeasures:
        """Volume, shortest edge and flattest face, reduced block by block: no per-face array
        is written (what a validator needs of the geometry), and the used vertices' bounds.
        The volume is taken about the first corner: on a closed surface any origin gives the
        same volume, and one on the mesh keeps the coordinates it multiplies within the
        mesh's size, without the vertex counts that its bounding box would wait for."""
        origin = self.vertices[self.corner_vertex[0]] if self.n_corners else np.zeros(3)
        return geometry.measure_solid(self.vertices, self.face_offsets, self.corner_vertex, origin)

    @cached_property
    def face_centroids(self) -> np.ndarray:
        """(F, 3) mean of the corner positions."""
        return _readonly(self.face_measures.centroids)

    @cached_property
    def face_newell(self) -> np.ndarray:
        """(F, 3) Newell vectors (twice the vector area)."""
        return _readonly(self.face_measures.newell)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) unit Newell normals (zero for faces without area)."""
        return _readonly(geometry.unit_normals(self.face_newell))

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(F,) area (of the centroid fan for non-planar faces)."""
        return _readonly(0.5 * geometry.row_norms(self.face_newell))

    @cached_property
    def corner_edge_lengths(self) -> np.ndarray:
        """(C,) length of each corner's outgoing edge."""
        return _readonly(geometry.edge_lengths(self.corner_edge_vectors))

    @cached_property
    def face_sizes(self) -> np.ndarray:
        """(F,) mean edge length: the `size` that rule expressions scale by."""
        return _readonly(self.face_measures.perimeters / self.face_degree)

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the axis-aligned bounding box of used vertices."""
        used = self.vertices if self.vertex_used.all() else self.vertices[self.vertex_used]
        if len(used) == 0:
            return np.zeros((2, 3))
        # Column by column: a strided 1-D reduction is 4x faster than an axis-0 one on (V, 3).
        columns = [used[:, k] for k in range(3)]
        return _readonly(np.array([[c.min() for c in columns], [c.max() for c in columns]]))

    @cached_property
    def vertex_used(self) -> np.ndarray:
        """(V,) True for vertices that some corner refers to."""
        return _readonly(self.topology.vertex_valence > 0)

    @property
    def volume(self) -> float:
        """Signed enclosed volume; positive for outward-facing normals."""
        return self.solid_measures.volume

    def label_counts(self) -> dict[str, int]:
        """Faces per label name (labels with no face are left out)."""
        counts = np.bincount(self.face_label, minlength=len(self.labels))
        return {self.labels.names[i]: int(n) for i, n in enumerate(counts) if n}

    def __repr__(self) -> str:
        return f"PolyMesh(V={self.n_vertices}, F={self.n_faces}, labels={len(self.labels)})"
