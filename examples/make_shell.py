"""Write examples/shell.obj (+ shell.mtl): the painted seed of examples/nautilus.flsys.

A shell in the spirit of the paper's Appendix A (the nautilus of Figure 1): a tube of quads
swept along a logarithmic spiral, its radius growing with the spiral's, closed at both ends,
every face painted (as an OBJ material) by the stripe it lies on:

- Blue: the central stripe, on the outer rim of the spiral;
- Green, Purple, Red: a stripe of each on both sides of it, in that order;
- Base: the rest of the tube, its inner side facing the previous whorl (the paper does not
  say what colour that is; its faces are left alone, which also keeps the growth off the
  neighbouring whorl);
- White: the lip: a flared rim around the aperture, and the small cap closing the apex;
- Yellow: the inside: the aperture goes back into the tube as an inner wall, parallel to the
  outer one, closed at the bottom (a closed surface cannot have a real opening).

The tube stays clear of the previous whorl: with a growth factor g per turn the tube radius
may be at most (g - 1) / (g + 1) of the spiral radius; it uses 0.4 against 0.5 for g = 3.

Quads run (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1) for ring i and ring segment j, so a
face's edge 0 runs along the spiral: modulus-2 side labels alternate between the walls along
the spiral (sides 0, 2) and those across it (sides 1, 3).

Run from the repository: python examples/make_shell.py (deterministic: same file every time).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from facelsys import PolyMesh, require_valid, save_mesh
from facelsys.core.labels import LabelTable

TURNS = 2.0  # whorls of the spiral
RINGS = 72  # rings of the tube along the spiral, apex to aperture
SEGMENTS = 18  # quads around each ring
GROWTH = 3.0  # radius factor per turn (a nautilus is about 3)
TUBE = 0.4  # tube radius / spiral radius
FLATTEN = 0.8  # lateral / radial semi-axis of the elliptical cross-section
INNER = 0.7  # inner wall radius / outer radius at the aperture (shell thickness 0.3)
DEPTH = 3  # rings the inner wall goes back into the tube

# Stripes by ring segment, counted from the outer rim, which lies between segments -1 and 0:
# Blue holds those two, then on either side two segments of Green, one of Purple (so that the
# side faces it extrudes outward lean over the Green and Red pits, not into a neighbouring
# Purple block) and two of Red; the remaining six, on the inner side of the tube, are Base.
STRIPES = ["Blue", "Green", "Green", "Purple", "Red", "Red"]  # by distance from the rim
COLORS = {
    "Blue": (40, 90, 200),
    "Green": (50, 160, 70),
    "Purple": (130, 60, 170),
    "Red": (200, 50, 40),
    "White": (245, 242, 235),
    "Yellow": (235, 195, 60),
    "Base": (215, 200, 170),
}


def stripe(j: int) -> str:
    """The label of ring segment j (0 .. SEGMENTS-1), mirrored about the outer rim."""
    k = j if j < SEGMENTS // 2 else SEGMENTS - 1 - j  # segments 0 and -1 both give 0
    return STRIPES[k] if k < len(STRIPES) else "Base"


def spiral(theta: np.ndarray):
    """Centre, tangent, outward normal and tube radius of the spiral at angles `theta`."""
    b = np.log(GROWTH) / (2 * np.pi)
    r = np.exp(b * theta)
    radial = np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], 1)
    around = np.stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)], 1)
    centre = r[:, None] * radial
    tangent = b * radial + around
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.cross(tangent, [0.0, 0.0, 1.0])  # in the plane, away from the spiral centre
    return centre, tangent, normal, TUBE * r


def ring(centre, normal, radius, scale=1.0):
    """SEGMENTS points around a cross-section (outward normal, z), point 0 on the outer rim,
    so segment j runs from angle 2 pi j / SEGMENTS to 2 pi (j + 1) / SEGMENTS."""
    phi = 2 * np.pi * np.arange(SEGMENTS) / SEGMENTS
    c, s = np.cos(phi), np.sin(phi)
    z = np.array([0.0, 0.0, 1.0])
    return centre + scale * radius * (c[:, None] * normal + FLATTEN * s[:, None] * z)


def build() -> PolyMesh:
    theta = np.linspace(0.0, 2 * np.pi * TURNS, RINGS)
    centre, tangent, normal, radius = spiral(theta)
    rings = [ring(centre[i], normal[i], radius[i]) for i in range(RINGS)]  # outer wall
    labels: list[str] = []
    faces: list[list[int]] = []

    def band(a: int, b: int, name) -> None:
        """Quads between ring a and ring b (vertex blocks), labelled name(j)."""
        for j in range(SEGMENTS):
            k = (j + 1) % SEGMENTS
            faces.append([a + j, b + j, b + k, a + k])
            labels.append(name(j))

    # The lip: a flared ring just ahead of the last one, then the rim folding inward.
    last = RINGS - 1
    ahead = centre[last] + 0.15 * radius[last] * tangent[last]
    rings.append(ring(ahead, normal[last], radius[last], 1.08))
    rings.append(ring(ahead, normal[last], radius[last], INNER - 0.02))
    # The inside: the inner wall, back along the spiral, parallel to the outer one.
    for d in range(DEPTH + 1):
        i = last - d
        rings.append(ring(centre[i], normal[i], radius[i], INNER))
    vertices = np.concatenate(rings)
    start = [SEGMENTS * k for k in range(len(rings))]

    for i in range(RINGS - 1):
        band(start[i], start[i + 1], stripe)
    band(start[last], start[last + 1], lambda j: "White")  # outer lip, flaring out
    band(start[last + 1], start[last + 2], lambda j: "White")  # the rim, facing forward
    for k in range(last + 2, len(rings) - 1):
        band(start[k], start[k + 1], lambda j: "Yellow")  # inner wall, going back
    # The caps, each running its boundary edges the other way round from the band next to it:
    # the apex (ring order) and the bottom of the inside (reversed).
    faces.append([start[0] + j for j in range(SEGMENTS)])
    labels.append("White")
    faces.append([start[-1] + j for j in reversed(range(SEGMENTS))])
    labels.append("Yellow")

    names = list(COLORS)
    table = LabelTable(tuple(names), tuple(COLORS[n] for n in names))
    v = vertices - (vertices.min(0) + vertices.max(0)) / 2
    v /= np.ptp(v, axis=0).max()  # unit-sized, centred, as the built-in seeds
    mesh = PolyMesh.from_faces(v, faces, np.array([names.index(n) for n in labels]), table)
    require_valid(mesh, "the shell seed")
    return mesh


if __name__ == "__main__":
    out = Path(__file__).with_name("shell.obj")
    mesh = build()
    save_mesh(mesh, out)
    print(f"wrote {out}: {mesh.n_faces} faces, {mesh.label_counts()}")
