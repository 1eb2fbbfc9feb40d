"""The compiled quad test of `facelsys.core.triangulate` (numba): which quads are convex by a
clear margin, in one pass over their corners.

Why: on a mesh of quads the fan is almost always the triangulation, and proving it in numpy
(`_fan_safe`: Newell normals, projected turns, arctan2) takes a dozen whole-array passes over
every corner, about 0.4 s of a 5M-quad STL or GLB. Here a quad is clear when its Newell vector
N (the cross product of its diagonals) is non-zero and every corner turns left by a margin:
N . (in x out) > 2e-6 |N| |in| |out| (squared, no roots). The projected turn's sine is then
above 2e-6, so its angle lies between 2e-6 and pi - 2e-6, well inside `_fan_safe`'s
[STRAIGHT_TURN = 1e-6, pi], and four left turns of a closed quad add up to one revolution:
`_fan_safe` says True of every clear quad, whatever its rounding. The others (few) are judged
by `_fan_safe` itself, so the triangulation is the same, quad for quad.

Importing this module imports numba: `triangulate` imports it only for meshes of
QUAD_KERNEL_FACES quads or more. The compiled code is cached on disk where numba can write.
"""

from __future__ import annotations

import numpy as np

from facelsys.core.compiled import jit

_MARGIN = (2e-6) ** 2  # of the turn's sine, squared


@jit()
def clearly_convex_quads(vertices, quads):  # pragma: no cover - compiled
    """(F,) True where quad f of `quads` (F, 4) vertex ids is convex by the margin above."""
    count = quads.shape[0]
    clear = np.empty(count, dtype=np.bool_)
    p = np.empty((4, 3))
    for f in range(count):
        for k in range(4):
            for a in range(3):
                p[k, a] = vertices[quads[f, k], a]
        u0, u1, u2 = p[2, 0] - p[0, 0], p[2, 1] - p[0, 1], p[2, 2] - p[0, 2]
        w0, w1, w2 = p[3, 0] - p[1, 0], p[3, 1] - p[1, 1], p[3, 2] - p[1, 2]
        n0, n1, n2 = u1 * w2 - u2 * w1, u2 * w0 - u0 * w2, u0 * w1 - u1 * w0
        normal = n0 * n0 + n1 * n1 + n2 * n2
        ok = normal > 0.0
        for k in range(4):
            if not ok:
                break
            b, c = (k + 3) % 4, (k + 1) % 4
            i0, i1, i2 = p[k, 0] - p[b, 0], p[k, 1] - p[b, 1], p[k, 2] - p[b, 2]
            o0, o1, o2 = p[c, 0] - p[k, 0], p[c, 1] - p[k, 1], p[c, 2] - p[k, 2]
            s = n0 * (i1 * o2 - i2 * o1) + n1 * (i2 * o0 - i0 * o2) + n2 * (i0 * o1 - i1 * o0)
            into = i0 * i0 + i1 * i1 + i2 * i2
            out = o0 * o0 + o1 * o1 + o2 * o2
            ok = s > 0.0 and s * s > _MARGIN * normal * into * out
        clear[f] = ok
    return clear
