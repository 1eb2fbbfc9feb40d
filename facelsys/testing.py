"""Hypothesis strategies and test shapes for facelsys and for users testing their own code.

`closed_meshes()` draws valid closed oriented 2-manifolds: a seed shape (with random
parameters), a random orientation-preserving affine transform, and random face labels.
`polycube()` builds the surface of a set of unit cubes, which gives controls of any genus.
`operated_meshes()` applies random operator sequences to them; `operator_params()` and
`scheme_args()` draw parameters from the ranges their specs call safe (`ParamSpec.safe`).
`registered()` adds operators and schemes for a `with` block only.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
from hypothesis import strategies as st

from facelsys.core import seeds
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.ops import (
    OPERATORS,
    OperatorSpec,
    ParamSpec,
    apply_operator,
    get_operator,
    register_operator,
    unregister_operator,
)
from facelsys.schemes import SchemeSpec, get_scheme, register_scheme, unregister_scheme

# Outward quads of a unit cell, per axis and side: corner offsets (dx, dy, dz), CCW from outside.
_CELL_FACES = {
    (0, +1): [(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)],
    (0, -1): [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)],
    (1, +1): [(0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)],
    (1, -1): [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)],
    (2, +1): [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
    (2, -1): [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)],
}


def polycube(occupancy: np.ndarray) -> PolyMesh:
    """The quad surface of the filled cells of a boolean (X, Y, Z) grid, unused grid points
    dropped. It is a 2-manifold when no two filled cells touch only along an edge or a corner."""
    occ = np.pad(np.asarray(occupancy, dtype=bool), 1)
    shape = np.array(occ.shape) + 1
    quads = []
    for (axis, side), corners in _CELL_FACES.items():
        neighbour = np.roll(occ, -side, axis=axis)
        cells = np.argwhere(occ & ~neighbour)
        points = cells[:, None, :] + np.array(corners)[None, :, :]
        quads.append(np.ravel_multi_index(points.reshape(-1, 3).T, shape).reshape(-1, 4))
    faces = np.concatenate(quads)
    used, faces = np.unique(faces, return_inverse=True)
    grid = np.stack(np.unravel_index(used, shape), axis=1).astype(np.float64)
    return PolyMesh.from_faces(grid, faces.reshape(-1, 4))


# Six colours far apart, so a picture's pixels tell which label they show.
PAINTED_CUBE_COLORS = (
    (230, 40, 40),
    (40, 200, 60),
    (40, 80, 230),
    (240, 200, 20),
    (160, 60, 200),
    (20, 200, 200),
)


def painted_cube() -> PolyMesh:
    """The unit cube with each face its own label, in PAINTED_CUBE_COLORS (for pictures)."""
    table = LabelTable.from_names([f"L{k}" for k in range(6)], list(PAINTED_CUBE_COLORS))
    return seeds.cube().replace(face_label=np.arange(6, dtype=np.int32), labels=table)


def genus_two() -> PolyMesh:
    """A 5 x 3 x 1 slab of cubes with two square holes through it: a genus-2 surface."""
    occupancy = np.ones((5, 3, 1), dtype=bool)
    occupancy[1, 1, 0] = occupancy[3, 1, 0] = False
    return polycube(occupancy)


@st.composite
def seed_meshes(draw: st.DrawFn) -> PolyMesh:
    """A seed shape with random parameters."""
    name = draw(st.sampled_from(sorted(seeds.SEEDS)))
    if name in ("prism", "antiprism", "pyramid"):
        return seeds.make_seed(name, draw(st.integers(3, 12)))
    if name == "torus":
        return seeds.torus(
            draw(st.integers(3, 12)),
            draw(st.integers(3, 8)),
            draw(st.floats(0.1, 0.8)),
        )
    return seeds.make_seed(name)


@st.composite
def rigid_affine(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """An orientation-preserving affine map (3x3 matrix with det > 0, translation)."""
    q = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
    norm = np.linalg.norm(q)
    q = np.array([1.0, 0.0, 0.0, 0.0]) if norm < 1e-3 else q / norm
    w, x, y, z = q
    rotation = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    scale = np.diag([draw(st.floats(0.25, 4.0)) for _ in range(3)])
    shift = np.array([draw(st.floats(-10.0, 10.0)) for _ in range(3)])
    return rotation @ scale, shift


@st.composite
def labelled(draw: st.DrawFn, mesh: PolyMesh, max_labels: int = 4) -> PolyMesh:
    """`mesh` with random face labels from a table of 1..`max_labels` labels."""
    count = draw(st.integers(1, max_labels))
    labels = draw(st.lists(st.integers(0, count - 1), min_size=mesh.n_faces, max_size=mesh.n_faces))
    table = LabelTable.from_names([f"L{i}" for i in range(count)])
    return mesh.replace(face_label=np.array(labels, dtype=np.int32), labels=table)


@st.composite
def closed_meshes(draw: st.DrawFn, max_labels: int = 4) -> PolyMesh:
    """A valid closed oriented 2-manifold: a transformed seed or polycube with random labels."""
    kind = draw(st.sampled_from(["seed", "seed", "seed", "polycube"]))
    if kind == "seed":
        mesh = draw(seed_meshes())
    else:
        mesh = genus_two() if draw(st.booleans()) else polycube(np.ones((2, 1, 1), bool))
    matrix, shift = draw(rigid_affine())
    mesh = mesh.replace(vertices=mesh.vertices @ matrix.T + shift)
    return draw(labelled(mesh, max_labels))


@st.composite
def param_values(
    draw: st.DrawFn, params: Sequence[ParamSpec], sizes: np.ndarray | None = None
) -> dict[str, object]:
    """Random values for the parameters that declare a `safe` range (some left at their
    defaults, switches such as `clamp` always); lengths (`per_size`) are per-face arrays,
    multiples of `sizes` (the faces' sizes) of either sign."""
    values: dict[str, object] = {}
    for param in params:
        safe = param.safe
        if safe is None or param.kind == "bool" or not draw(st.booleans()):
            continue
        if safe.per_size:
            if sizes is None:
                raise ValueError(f"parameter '{param.name}' is a length: give the face sizes")
            magnitude = draw(st.floats(safe.low, safe.high))
            sign = draw(st.sampled_from([1.0, -1.0]))
            values[param.name] = sign * magnitude * sizes
        elif param.integer:
            values[param.name] = draw(st.integers(int(safe.low), int(safe.high)))
        else:
            low = max(safe.low, param.low + 0.05 if param.low_open else param.low)
            high = min(safe.high, param.high - 0.05 if param.high_open else param.high)
            values[param.name] = draw(st.floats(low, high))
    return values


def operator_params(operator: str, mesh: PolyMesh, faces: np.ndarray) -> st.SearchStrategy:
    """Random valid parameters for `operator` on `faces` of `mesh`, from its specs' safe
    ranges."""
    return param_values(get_operator(operator).params, mesh.face_sizes[faces])


def scheme_args(name: str) -> st.SearchStrategy:
    """Random valid constant arguments for scheme `name`, from its specs' safe ranges."""
    return param_values(get_scheme(name).params)


@st.composite
def operated_meshes(draw: st.DrawFn, max_steps: int = 3, max_faces: int = 2000) -> PolyMesh:
    """A closed mesh after a random sequence of operators on random selections with random
    valid parameters: still a closed oriented 2-manifold, with richer shapes than seeds."""
    mesh = draw(closed_meshes())
    for _ in range(draw(st.integers(1, max_steps))):
        if mesh.n_faces >= max_faces:
            break
        name = draw(st.sampled_from(sorted(OPERATORS)))
        mask = np.array(draw(st.lists(st.booleans(), min_size=mesh.n_faces, max_size=mesh.n_faces)))
        faces = np.flatnonzero(mask)
        if len(faces) == 0:
            continue
        params = draw(operator_params(name, mesh, faces))
        mesh = apply_operator(mesh, name, faces, **params).mesh
    return mesh


@contextmanager
def registered(*specs: OperatorSpec | SchemeSpec) -> Iterator[None]:
    """Operators and schemes registered for the `with` block only (through the public
    registration API), so that other tests never see them."""
    added: list[OperatorSpec | SchemeSpec] = []
    try:
        for spec in specs:
            if isinstance(spec, SchemeSpec):
                register_scheme(spec)
            else:
                register_operator(spec)
            added.append(spec)
        yield
    finally:
        for spec in reversed(added):
            if isinstance(spec, SchemeSpec):
                unregister_scheme(spec.name)
            else:
                unregister_operator(spec.name)
