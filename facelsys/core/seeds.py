"""Seed shapes that rule files start from.

Every seed is a closed, oriented polygon mesh with faces counter-clockwise seen from outside,
centred (bounding-box centre at the origin) and unit-sized (largest bounding-box extent 1), so a
rule's `size`-relative heights mean the same on every seed. All faces carry label 0 until a
program paints them.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from facelsys.base.limits import MAX_SEED_FACES
from facelsys.core.mesh import PolyMesh

PHI = (1.0 + math.sqrt(5.0)) / 2.0


def _normalized(vertices: np.ndarray, faces: list[list[int]] | np.ndarray) -> PolyMesh:
    """Centre on the bounding box, scale the largest extent to 1, and orient faces outward."""
    vertices = np.asarray(vertices, dtype=np.float64)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    vertices = (vertices - (low + high) / 2.0) / float((high - low).max())
    mesh = PolyMesh.from_faces(vertices, faces)
    if mesh.volume < 0:  # construction tables below are outward already; this guards them
        raise AssertionError("seed built inside-out")
    return mesh


def _ring(n: int, radius: float, z: float, phase: float = 0.0) -> np.ndarray:
    angle = phase + 2.0 * math.pi * np.arange(n) / n
    return np.stack([radius * np.cos(angle), radius * np.sin(angle), np.full(n, z)], axis=1)


def tetrahedron() -> PolyMesh:
    """Regular tetrahedron on alternate corners of a cube: 4 triangles."""
    v = [(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]
    return _normalized(np.array(v), [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])


def cube() -> PolyMesh:
    """Unit cube: 6 quads, faces in the order -x, +x, -y, +y, -z, +z."""
    v = np.array([(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    faces = [
        [0, 1, 3, 2],  # -x
        [4, 6, 7, 5],  # +x
        [0, 4, 5, 1],  # -y
        [2, 3, 7, 6],  # +y
        [0, 2, 6, 4],  # -z
        [1, 5, 7, 3],  # +z
    ]
    return _normalized(v, faces)


def octahedron() -> PolyMesh:
    """Regular octahedron: 8 triangles."""
    v = np.array([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)], float)
    faces = [
        [0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
        [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5],
    ]  # fmt: skip
    return _normalized(v, faces)


def icosahedron() -> PolyMesh:
    """Regular icosahedron: 20 triangles."""
    v = np.array(
        [
            (-1, PHI, 0), (1, PHI, 0), (-1, -PHI, 0), (1, -PHI, 0),
            (0, -1, PHI), (0, 1, PHI), (0, -1, -PHI), (0, 1, -PHI),
            (PHI, 0, -1), (PHI, 0, 1), (-PHI, 0, -1), (-PHI, 0, 1),
        ]
    )  # fmt: skip
    faces = [
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ]  # fmt: skip
    return _normalized(v, faces)


def dodecahedron() -> PolyMesh:
    """Regular dodecahedron: 12 pentagons, built as the dual of the icosahedron."""
    ico = icosahedron()
    topo = ico.topology
    # Dual: a vertex at each icosahedron face centre, a face per icosahedron vertex, its corners
    # taken counter-clockwise around that vertex (the fan order).
    centres = ico.face_centroids
    ordered_faces = topo.corner_face[topo.vertex_corners].reshape(12, 5)
    return _normalized(centres, ordered_faces)


def prism(n: int = 6, height: float | None = None) -> PolyMesh:
    """n-gon prism; default height = edge length (a uniform prism, square sides)."""
    _check_sides("prism", n)
    edge = 2.0 * math.sin(math.pi / n)
    h = edge if height is None else _check_positive("prism", "height", height)
    v = np.concatenate([_ring(n, 1.0, -h / 2), _ring(n, 1.0, h / 2)])
    i = np.arange(n)
    sides = np.stack([i, (i + 1) % n, n + (i + 1) % n, n + i], axis=1)
    faces = [list(range(n - 1, -1, -1)), list(range(n, 2 * n)), *sides.tolist()]
    return _normalized(v, faces)


def antiprism(n: int = 6, height: float | None = None) -> PolyMesh:
    """n-gon antiprism; default height makes the side triangles equilateral (uniform)."""
    _check_sides("antiprism", n)
    edge = 2.0 * math.sin(math.pi / n)
    if height is None:
        h = edge * math.sqrt(1.0 - 1.0 / (4.0 * math.cos(math.pi / (2 * n)) ** 2))
    else:
        h = _check_positive("antiprism", "height", height)
    v = np.concatenate([_ring(n, 1.0, -h / 2), _ring(n, 1.0, h / 2, math.pi / n)])
    i = np.arange(n)
    up = np.stack([i, (i + 1) % n, n + i], axis=1)
    down = np.stack([(i + 1) % n, n + (i + 1) % n, n + i], axis=1)
    tris = np.stack([up, down], axis=1).reshape(-1, 3)
    faces = [list(range(n - 1, -1, -1)), list(range(n, 2 * n)), *tris.tolist()]
    return _normalized(v, faces)


def pyramid(n: int = 4, height: float | None = None) -> PolyMesh:
    """n-gon pyramid; default height makes lateral edges equal base edges where possible
    (n < 6: the Johnson solids) and equals the base radius otherwise."""
    _check_sides("pyramid", n)
    edge = 2.0 * math.sin(math.pi / n)
    if height is not None:
        h = _check_positive("pyramid", "height", height)
    elif n < 6:
        h = math.sqrt(edge * edge - 1.0)
    else:
        h = 1.0
    v = np.concatenate([_ring(n, 1.0, 0.0), [(0.0, 0.0, h)]])
    i = np.arange(n)
    sides = np.stack([i, (i + 1) % n, np.full(n, n)], axis=1)
    return _normalized(v, [list(range(n - 1, -1, -1)), *sides.tolist()])


def torus(ring: int = 24, sides: int = 12, thickness: float = 0.4) -> PolyMesh:
    """Genus-1 quad torus: `ring` segments around the axis, `sides` around the tube;
    `thickness` is tube radius over ring radius (0 < thickness < 1)."""
    if ring < 3 or sides < 3:
        raise ValueError(f"torus: ring and sides must be >= 3, got ring={ring}, sides={sides}")
    if not 0.0 < thickness < 1.0:
        raise ValueError(f"torus: thickness must lie in (0, 1), got {thickness}")
    u = 2.0 * math.pi * np.arange(ring) / ring
    w = 2.0 * math.pi * np.arange(sides) / sides
    uu, ww = np.meshgrid(u, w, indexing="ij")
    r = 1.0 + thickness * np.cos(ww)
    v = np.stack([r * np.cos(uu), r * np.sin(uu), thickness * np.sin(ww)], axis=-1).reshape(-1, 3)
    a = np.arange(ring)[:, None]
    b = np.arange(sides)[None, :]
    a1, b1 = (a + 1) % ring, (b + 1) % sides
    quads = np.stack(
        np.broadcast_arrays(a * sides + b, a1 * sides + b, a1 * sides + b1, a * sides + b1),
        axis=-1,
    ).reshape(-1, 4)
    return _normalized(v, quads)


def _check_sides(name: str, n: int) -> None:
    if not isinstance(n, int | np.integer) or n < 3:
        raise ValueError(f"{name}: the polygon needs n >= 3 sides, got {n!r}")


def _check_positive(name: str, param: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: {param} must be a positive number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class SeedParam:
    """One positional parameter of a seed shape and the values it takes."""

    name: str
    kind: str  # "sides": a whole number >= 3; "positive"; "fraction": strictly between 0 and 1

    def problem(self, seed: str, value: float) -> str | None:
        """What is wrong with `value` for this parameter, or None."""
        if self.kind == "sides" and (value != int(value) or value < 3):
            return f"seed {seed}: {self.name} must be a whole number >= 3, got {value:g}"
        if self.kind == "positive" and not value > 0:
            return f"seed {seed}: {self.name} must be positive, got {value:g}"
        if self.kind == "fraction" and not 0.0 < value < 1.0:
            return f"seed {seed}: {self.name} must lie in (0, 1), got {value:g}"
        return None

    def converted(self, value: float) -> float | int:
        """The value the constructor takes: sides as an int."""
        return int(value) if self.kind == "sides" and float(value).is_integer() else value


SIDES = SeedParam("n", "sides")
HEIGHT = SeedParam("height", "positive")


@dataclass(frozen=True)
class SeedShape:
    """A named seed constructor with its parameters, for the CLI and the language, and its
    face count from the parameters alone (checked against budgets before building). Adding a
    seed is one entry in `SEEDS`."""

    name: str
    build: Callable[..., PolyMesh]
    parameters: tuple[SeedParam, ...]
    summary: str
    faces: Callable[..., float]

    @property
    def params(self) -> tuple[str, ...]:
        """The parameters' names, in order."""
        return tuple(p.name for p in self.parameters)


SEEDS: dict[str, SeedShape] = {
    s.name: s
    for s in (
        SeedShape("tetrahedron", tetrahedron, (), "regular tetrahedron, 4 triangles", lambda: 4),
        SeedShape("cube", cube, (), "cube, 6 quads", lambda: 6),
        SeedShape("octahedron", octahedron, (), "regular octahedron, 8 triangles", lambda: 8),
        SeedShape(
            "dodecahedron", dodecahedron, (), "regular dodecahedron, 12 pentagons", lambda: 12
        ),
        SeedShape("icosahedron", icosahedron, (), "regular icosahedron, 20 triangles", lambda: 20),
        SeedShape(
            "prism",
            prism,
            (SIDES, HEIGHT),
            "n-gon prism: 2 n-gons + n quads",
            lambda n=6, height=None: n + 2,
        ),
        SeedShape(
            "antiprism",
            antiprism,
            (SIDES, HEIGHT),
            "n-gon antiprism: 2 n-gons + 2n tris",
            lambda n=6, height=None: 2 * n + 2,
        ),
        SeedShape(
            "pyramid",
            pyramid,
            (SIDES, HEIGHT),
            "n-gon pyramid: 1 n-gon + n triangles",
            lambda n=4, height=None: n + 1,
        ),
        SeedShape(
            "torus",
            torus,
            (
                SeedParam("ring", "sides"),
                SeedParam("sides", "sides"),
                SeedParam("thickness", "fraction"),
            ),
            "genus-1 torus of ring*sides quads",
            lambda ring=24, sides=12, thickness=0.4: ring * sides,
        ),
    )
}


def check_seed_args(name: str, args: tuple[float, ...]) -> str | None:
    """What is wrong with `args` for seed `name` (without building it), or None."""
    shape = SEEDS[name]
    if len(args) > len(shape.parameters):
        return f"seed {name} takes at most {len(shape.parameters)} parameters, got {len(args)}"
    for param, value in zip(shape.parameters, args, strict=False):
        problem = param.problem(name, value)
        if problem:
            return problem
    return _too_big(name, args)


def _too_big(name: str, args: tuple[float, ...]) -> str | None:
    faces = seed_faces(name, args)
    if faces > MAX_SEED_FACES:
        return (
            f"seed {seed_text(name, args)} would have {faces:,.0f} faces, more than a seed "
            f"may have ({MAX_SEED_FACES:,})"
        )
    return None


def seed_text(name: str, args: tuple[float, ...] = ()) -> str:
    """`torus(100, 50)`, as a rule file writes it."""
    return f"{name}({', '.join(f'{a:g}' for a in args)})" if args else name


def seed_faces(name: str, args: tuple[float, ...] = ()) -> float:
    """How many faces seed `name` with `args` has, without building it."""
    shape = SEEDS[name]
    return float(shape.faces(*(float(a) for a in args[: len(shape.parameters)])))


def make_seed(name: str, *args: float) -> PolyMesh:
    """Build seed `name` with positional parameters (e.g. `make_seed("prism", 5)`)."""
    try:
        shape = SEEDS[name]
    except KeyError:
        close = difflib.get_close_matches(str(name), list(SEEDS), n=1, cutoff=0.6)
        meant = f"did you mean {close[0]!r}? " if close else ""
        raise ValueError(f"unknown seed {name!r}; {meant}seeds are: {', '.join(SEEDS)}") from None
    if len(args) > len(shape.params):
        raise ValueError(
            f"seed {name} takes at most {len(shape.params)} parameters "
            f"({', '.join(shape.params) or 'none'}), got {len(args)}"
        )
    problem = _too_big(name, tuple(float(a) for a in args))
    if problem:
        raise ValueError(problem)
    converted = [p.converted(a) for p, a in zip(shape.parameters, args, strict=False)]
    return shape.build(*converted)
