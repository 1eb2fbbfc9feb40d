"""What each global scheme makes, in closed form, from a mesh's census: faces by degree and
vertices by valence (edges follow from Euler's formula). Face-count prediction reads it.

A scheme's new faces and vertices come in *parts*, each made at one kind of old element:
`face` (one per old face, size from its degree n), `corner` (one per corner of each old face,
index i = the corner), `side` (one per edge side, in the face on that side), `vertex` (one per
old vertex, size from its valence k), `vcorner` (one per corner around each old vertex, size
from k) or `edge` (`count` per old edge, index 0..count-1). The parent face of a part made at a
face, corner or side is known; one made at a vertex, vcorner or edge takes the label of one
of the faces around it, so its label is known only when the program maps the role to a label
that does not read its parent, or when every face carries the same label. `dual_X` is d X d,
read off X's parts on the dual census. A scheme's vertex parts are listed in the order its
kernel lays its vertices out: the `dual_X` kernels read their faces' roles from them
(`remesh.compose.vertex_layout`). The tests check every part against the kernels.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass

Hist = dict[int, float]


@dataclass(frozen=True)
class Part:
    """Faces (role) or vertices (kind) a scheme makes at one kind of old element."""

    role: str
    at: str  # face | corner | side | vertex | vcorner | edge
    size: Callable[[int], int]  # degree (faces) or valence (vertices), from n or k
    count: int = 1  # per edge, for parts made at edges


def _same(n: int) -> int:
    return n


def _twice(n: int) -> int:
    return 2 * n


def _fixed(size: int) -> Callable[[int], int]:
    return lambda _: size


SHAPES: dict[str, tuple[tuple[Part, ...], tuple[Part, ...]]] = {
    "loop_style": (
        (Part("face", "face", _same), Part("corner", "corner", _fixed(3))),
        (Part("vertex", "vertex", _same), Part("edge", "edge", _fixed(6))),
    ),
    "catmull_clark": (
        (Part("child", "corner", _fixed(4)),),
        (
            Part("vertex", "vertex", _same),
            Part("edge", "edge", _fixed(4)),
            Part("face", "face", _same),
        ),
    ),
    "checkerboard": (
        (
            Part("face", "face", _same),
            Part("edge", "corner", _fixed(4)),
            Part("corner", "corner", _fixed(4)),
        ),
        (
            Part("vertex", "vertex", _same),
            Part("edge", "edge", _fixed(4), 2),
            Part("corner", "corner", _fixed(4)),
        ),
    ),
    "dual": ((Part("vertex", "vertex", _same),), (Part("face", "face", _same),)),
    "kis": (
        (Part("child", "corner", _fixed(3)),),
        (Part("vertex", "vertex", _twice), Part("face", "face", _same)),
    ),
    "ambo": (
        (Part("face", "face", _same), Part("vertex", "vertex", _same)),
        (Part("edge", "edge", _fixed(4)),),
    ),
    "corner_cutting": (
        (
            Part("face", "face", _same),
            Part("edge", "edge", _fixed(4)),
            Part("vertex", "vertex", _same),
        ),
        (Part("corner", "corner", _fixed(4)),),
    ),
    "sqrt3": (
        (Part("edge", "side", _fixed(3)),),
        (Part("vertex", "vertex", _same), Part("face", "face", _twice)),
    ),
    "honeycomb": (
        (Part("vertex", "vertex", _twice), Part("face", "face", _same)),
        (Part("corner", "corner", _fixed(3)),),
    ),
    "hexagonal": (
        (Part("face", "face", _same), Part("edge", "edge", _fixed(6))),
        (Part("vertex", "vertex", _same), Part("corner", "corner", _fixed(3))),
    ),
    "pentagonal": (
        (Part("child", "corner", _fixed(5)),),
        (
            Part("vertex", "vertex", _same),
            Part("edge", "edge", _fixed(3), 2),
            Part("face", "face", _same),
        ),
    ),
    "dual_pentagonal": (
        (
            Part("vertex", "vertex", _same),
            Part("edge", "edge", _fixed(3), 2),
            Part("face", "face", _same),
        ),
        (Part("corner", "edge", _fixed(5), 2),),
    ),
    "pentagon_preserving": (
        (Part("face", "face", _same), Part("child", "corner", _fixed(5))),
        (
            Part("vertex", "vertex", _same),
            Part("edge", "edge", _fixed(4)),
            Part("corner", "corner", _fixed(3)),
        ),
    ),
    "truncate": (
        (Part("face", "face", _twice), Part("vertex", "vertex", _same)),
        (Part("edge", "edge", _fixed(3), 2),),
    ),
    "join": (
        (Part("edge", "edge", _fixed(4)),),
        (Part("vertex", "vertex", _same), Part("face", "face", _same)),
    ),
    "smooth": ((Part("face", "face", _same),), (Part("vertex", "vertex", _same),)),
    "bevel": (
        (
            Part("face", "face", _twice),
            Part("vertex", "vertex", _twice),
            Part("edge", "edge", _fixed(4)),
        ),
        (Part("edge", "edge", _fixed(3), 4),),
    ),
    "meta": (
        (Part("edge", "edge", _fixed(3), 4),),
        (
            Part("vertex", "vertex", _twice),
            Part("face", "face", _twice),
            Part("edge", "edge", _fixed(4)),
        ),
    ),
    "loft": (
        (Part("face", "face", _same), Part("edge", "corner", _fixed(4))),
        (Part("vertex", "vertex", _twice), Part("corner", "corner", _fixed(3))),
    ),
    "propeller": (
        (Part("face", "face", _same), Part("child", "corner", _fixed(4))),
        (Part("vertex", "vertex", _same), Part("edge", "edge", _fixed(4), 2)),
    ),
    "whirl": (
        (Part("face", "face", _same), Part("child", "corner", _fixed(6))),
        (
            Part("vertex", "vertex", _same),
            Part("edge", "edge", _fixed(3), 2),
            Part("corner", "corner", _fixed(3)),
        ),
    ),
}
ALIASES = {
    "simplest": "ambo",
    "expand": "corner_cutting",
    "ortho": "catmull_clark",
    "needle": "sqrt3",
    "zip": "honeycomb",
    "chamfer": "hexagonal",
    "gyro": "pentagonal",
    "snub": "dual_pentagonal",
    "quinto": "pentagon_preserving",
}
# In the dual, old faces are vertices and the other way round; corners stay corners but are
# counted around the vertex instead of the face.
_DUAL_AT = {
    "face": "vertex",
    "vertex": "face",
    "corner": "vcorner",
    "vcorner": "corner",
    "edge": "edge",
}
_DUAL_ROLE = {"vertex": "face", "face": "vertex", "edge": "edge", "corner": "corner"}


@dataclass
class Made:
    """One scheme step's new faces and vertices, before labelling.

    `per_face[n]`: (role, degree, count, index) for each old face of degree n (parent known);
    `shared`: (role, degree, count, index) faces whose parent is one of the faces around an
    old vertex or edge; `kinds`: new vertices as (kind, valence or None if unknown, count);
    `exact_degrees` / `exact_valence`: False when face degrees / valences are estimates
    (the counts stay exact).
    """

    per_face: dict[int, list[tuple[str, int, float, int]]]
    shared: list[tuple[str, int, float, int]]
    kinds: list[tuple[str, int | None, float]]
    exact_degrees: bool = True
    exact_valence: bool = True

    @property
    def vertices(self) -> float:
        return sum(count for _, _, count in self.kinds)

    @property
    def valence(self) -> Hist | None:
        hist: Hist = defaultdict(float)
        for _, k, count in self.kinds:
            if k is None or not self.exact_valence:
                return None
            hist[k] += count
        return dict(hist)


def made(
    name: str, args: dict[str, float], faces: Hist, valence: Hist | None, vertices: float
) -> Made | None:
    """What scheme `name` makes of a mesh with `faces` (degree -> count), `vertices` vertices
    and `valence` (valence -> count, None if unknown); None when it needs the valences and
    they are not known."""
    base = ALIASES.get(name, name)
    # dual_X is d X d, also where X's dual has a kernel of its own (dual_pentagonal): the
    # registry's dual_X kernels are the compositions (dual_expand, dual_snub: of the alias's
    # target); only the Conway alias snub itself is not.
    if (
        name not in ALIASES
        and base.startswith("dual_")
        and ALIASES.get(base[5:], base[5:]) in SHAPES
    ):
        if valence is None:
            return None
        # X on the dual: faces <-> vertices
        inner = made(base[5:], args, valence, faces, sum(faces.values()))
        assert inner is not None
        return _dualized(inner, valence)
    degree = int(args.get("degree", 0.0))
    if degree and base in ("kis", "loft"):
        return _face_selective(base, degree, faces, valence, vertices)
    if degree and base == "truncate":
        return None if valence is None else _truncate_at(degree, faces, valence)
    face_parts, vertex_parts = SHAPES[base]
    if valence is None and any(p.at in ("vertex", "vcorner") for p in face_parts):
        return None
    out = Made(defaultdict(list), [], [])
    edges = sum(n * c for n, c in faces.items()) / 2.0
    for part in face_parts:
        for n in faces:
            if part.at == "face":
                out.per_face[n].append((part.role, part.size(n), 1.0, 0))
            elif part.at == "corner":
                out.per_face[n] += [(part.role, part.size(n), 1.0, i) for i in range(n)]
            elif part.at == "side":  # one face per edge side: index 0 on one side, 1 on the other
                out.per_face[n] += [(part.role, part.size(n), n / 2.0, i) for i in (0, 1)]
        if part.at == "edge":
            out.shared += [(part.role, part.size(0), edges, i) for i in range(part.count)]
        elif part.at in ("vertex", "vcorner"):
            for k, c in (valence or {}).items():
                out.shared.append((part.role, part.size(k), c if part.at == "vertex" else k * c, 0))
    for part in vertex_parts:
        if part.at in ("face", "corner"):
            for n, c in faces.items():
                out.kinds.append((part.role, part.size(n), c if part.at == "face" else n * c))
        elif part.at == "edge":
            out.kinds.append((part.role, part.size(0), part.count * edges))
        elif valence is None:  # their number is known, their valences not
            corners = sum(n * c for n, c in faces.items())
            out.kinds.append((part.role, None, corners if part.at == "vcorner" else vertices))
        else:
            for k, c in valence.items():
                out.kinds.append((part.role, part.size(k), c if part.at == "vertex" else k * c))
    return out


def _dualized(inner: Made, valence: Hist) -> Made:
    """d X d from X's parts on the dual (whose faces are the old vertices, by valence): X's
    vertices become faces, X's faces vertices."""
    shared = [(_DUAL_ROLE[kind], k, count, 0) for kind, k, count in inner.kinds]
    kinds = [
        ("face", degree, count * valence[k])
        for k, items in inner.per_face.items()
        for _, degree, count, _ in items
    ]
    kinds += [("face", degree, count) for _, degree, count, _ in inner.shared]
    return Made({}, shared, kinds, inner.exact_valence, inner.exact_degrees)


def _face_selective(
    base: str, degree: int, faces: Hist, valence: Hist | None, vertices: float
) -> Made:
    """kis or loft on the `degree`-gons only; the other faces stay (role `face`). An old
    vertex gains an edge per selected face around it: known only when all faces or none are
    selected."""
    out = Made(defaultdict(list), [], [])
    for n in faces:
        if n != degree:
            out.per_face[n].append(("face", n, 1.0, 0))
        elif base == "kis":
            out.per_face[n] += [("child", 3, 1.0, i) for i in range(n)]
        else:
            out.per_face[n] += [("face", n, 1.0, 0)] + [("edge", 4, 1.0, i) for i in range(n)]
    selected = faces.get(degree, 0.0)
    corners = sum(n * c for n, c in faces.items())
    gain = degree * selected / corners if corners else 0.0  # of the corners, the selected
    out.exact_valence = gain in (0.0, 1.0)
    if valence is not None:  # k + the selected faces around: exact when all or none
        out.kinds += [("vertex", k + round(k * gain), c) for k, c in valence.items()]
    else:
        out.kinds.append(("vertex", None, vertices))
    if base == "kis":
        out.kinds.append(("face", degree, selected))
    else:
        out.kinds.append(("corner", 3, degree * selected))
    return out


def _truncate_at(degree: int, faces: Hist, valence: Hist) -> Made:
    """Truncate at the `degree`-valent vertices only: a vertex face each (degree `degree`),
    every face one corner more per cut corner, `degree` points per cut vertex. Which faces
    have cut corners is known only when all vertices or none are cut."""
    cut = valence.get(degree, 0.0)
    total = sum(valence.values())
    corners = sum(n * c for n, c in faces.items())
    share = degree * cut / corners if corners else 0.0  # of the corners, those at cut vertices
    out = Made(defaultdict(list), [], [], exact_degrees=cut in (0.0, total))
    for n in faces:
        out.per_face[n].append(("face", n + round(n * share), 1.0, 0))
    out.shared.append(("vertex", degree, cut, 0))
    out.kinds = [("vertex", k, c) for k, c in valence.items() if k != degree]
    out.kinds.append(("edge", 3, degree * cut))
    return out
