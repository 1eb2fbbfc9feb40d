"""A selection of faces with their corners and frames, gathered once for an operator call."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.core.topology import index_type


def exclusive_cumsum(values: np.ndarray) -> np.ndarray:
    """(N,) running totals before each element: [0, v0, v0+v1, ...]."""
    out = np.zeros(len(values), dtype=np.int64)
    np.cumsum(values[:-1], out=out[1:])
    return out


class Selection:
    """Faces `faces` of `mesh` (sorted, unique) and their corners laid end to end.

    Per selected corner `k`: `corner[k]` is the mesh corner, `owner[k]` the position of its
    face in `faces`, `index[k]` its position `i` in that face. Geometric frames are gathered
    from the mesh's cached per-face geometry.
    """

    def __init__(self, mesh: PolyMesh, faces: np.ndarray):
        self.mesh = mesh
        self.faces = faces
        self._shifted: dict[int, np.ndarray] = {}
        topo = mesh.topology
        # Every face (faces are sorted and unique): the mesh's own arrays, nothing gathered.
        self.everything = len(faces) == mesh.n_faces
        if self.everything:
            self.degree = topo.face_degree
            self.corner_start = mesh.face_offsets[:-1]
            self.owner = topo.corner_face
            self.index = topo.corner_index
            self.n_corners = mesh.n_corners
            return
        self.degree = topo.face_degree[faces]
        total = int(self.degree.sum())
        self.corner_start = exclusive_cumsum(self.degree)
        # Positions among the selected faces and within a face in int32 where they fit: a
        # plan keeps them until its rewrite is written, beside every other group's.
        self.owner = np.repeat(np.arange(len(faces), dtype=index_type(len(faces))), self.degree)
        index = np.arange(total, dtype=np.int64)
        index -= self.corner_start[self.owner]
        self.index = index.astype(index_type(int(self.degree.max(initial=1))))
        self.n_corners = total

    def __len__(self) -> int:
        return len(self.faces)

    @cached_property
    def corner(self) -> np.ndarray:
        """(Cs,) the mesh corner of each selected corner (0..C-1 when every face is), made
        only when asked for: the rewrite reads `corner_vertices`, not this."""
        return self._corners()

    def _corners(self) -> np.ndarray:
        if self.everything:
            return np.arange(self.n_corners, dtype=np.int64)
        corner = self.mesh.face_offsets[self.faces][self.owner]
        corner += self.index
        return corner

    @cached_property
    def corner_vertices(self) -> np.ndarray:
        """(Cs,) the vertex of each selected corner."""
        if self.everything:
            return self.mesh.corner_vertex
        corner = self.__dict__.get("corner")
        return self.mesh.corner_vertex[self._corners() if corner is None else corner]

    @cached_property
    def face_of_corner(self) -> np.ndarray:
        """(Cs,) the mesh face of each selected corner (`faces[owner]`)."""
        return self.owner if self.everything else self.faces[self.owner]

    def shifted(self, offset: int) -> np.ndarray:
        """(Cs,) selected-corner positions of corner `i + offset` (mod n) of the same face."""
        if offset not in self._shifted:
            here = np.arange(self.n_corners, dtype=np.int64)
            n = self.corner_degree
            if offset == 1:
                out = here + 1
                out[self.corner_start + self.degree - 1] = self.corner_start
            elif offset == -1:
                out = here - 1
                out[self.corner_start] = self.corner_start + self.degree - 1
            else:
                out = here - self.index + (self.index + offset) % n
            self._shifted[offset] = out
        return self._shifted[offset]

    @cached_property
    def corner_degree(self) -> np.ndarray:
        """(Cs,) degree of each selected corner's face."""
        return np.take(self.degree, self.owner)

    @cached_property
    def uniform_degree(self) -> int | None:
        """The degree shared by every selected face, or None: then per-face values broadcast
        over (S, n, ...) views instead of being gathered per corner."""
        if len(self.degree) == 0:
            return None
        n = int(self.degree[0])
        return (
            n if n * len(self.degree) == self.n_corners and bool(np.all(self.degree == n)) else None
        )

    def add_per_face(self, out: np.ndarray, values: np.ndarray) -> np.ndarray:
        """out (Cs, k) += per-face values (S, k) of each corner's face, in place."""
        n = self.uniform_degree
        if n is not None:
            out.reshape(len(self), n, -1)[...] += values[:, None, :]
        else:
            out += np.repeat(values, self.degree, axis=0)
        return out

    def offset_per_face(self, points: np.ndarray, values: np.ndarray, out: np.ndarray) -> None:
        """out (Cs, k) = points (Cs, k) + the per-face values (S, k) of each corner's face."""
        n = self.uniform_degree
        if n is not None:
            shape = (len(self), n, points.shape[1])
            np.add(points.reshape(shape), values[:, None, :], out=out.reshape(shape))
        else:
            np.add(points, np.repeat(values, self.degree, axis=0), out=out)

    def scale_per_face(self, values: np.ndarray, factors: np.ndarray) -> np.ndarray:
        """(Cs, k) per-corner `values` times the per-face `factors` (S,) of their faces."""
        n = self.uniform_degree
        if n is not None:
            return (values.reshape(len(self), n, -1) * factors[:, None, None]).reshape(values.shape)
        return values * np.repeat(factors, self.degree)[:, None]

    @cached_property
    def points(self) -> np.ndarray:
        """(Cs, 3) positions p_i of the selected corners."""
        return np.take(self.mesh.vertices, self.corner_vertices, axis=0)

    @cached_property
    def midpoints(self) -> np.ndarray:
        """(Cs, 3) midpoints of edges e_i = (p_i, p_{i+1})."""
        return 0.5 * (self.points + self.points[self.shifted(1)])

    def _of_faces(self, values: np.ndarray) -> np.ndarray:
        """The selected faces' rows of a per-face mesh array (the read-only array itself when
        every face is selected)."""
        return values if self.everything else values[self.faces]

    @cached_property
    def centroid(self) -> np.ndarray:
        """(S, 3) face centroids."""
        return self._of_faces(self.mesh.face_centroids)

    @cached_property
    def normal(self) -> np.ndarray:
        """(S, 3) unit Newell normals."""
        return self._of_faces(self.mesh.face_normals)

    @cached_property
    def size(self) -> np.ndarray:
        """(S,) mean edge lengths."""
        return self._of_faces(self.mesh.face_sizes)

    @cached_property
    def radial(self) -> np.ndarray:
        """(Cs, 3) p_i - c: from the centroid to each corner."""
        return self.add_per_face(self.points.copy(), -self.centroid)

    @cached_property
    def radius(self) -> np.ndarray:
        """(S,) mean distance of the corners from the centroid (circumradius when regular)."""
        d = np.linalg.norm(self.radial, axis=1)
        return np.add.reduceat(d, self.corner_start) / self.degree

    def drop_geometry(self) -> None:
        """Forget the cached frames once an operator has placed its patch: a rewrite needs
        only the corner arrays, and every group's frames at once would top the memory peak."""
        for name in ("points", "midpoints", "centroid", "normal", "size", "radial", "radius"):
            self.__dict__.pop(name, None)

    def per_corner(self, values: np.ndarray) -> np.ndarray:
        """Per-face values (S, ...) repeated for each selected corner (Cs, ...)."""
        return np.take(values, self.owner, axis=0)
