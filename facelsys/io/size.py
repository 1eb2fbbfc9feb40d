"""Physical size: a model scaled so that its longest side measures a length (`--size 80mm`).

Rule files grow unit-sized meshes (a seed cube is 1 wide), which a slicer, reading millimetres,
shows 1-5 mm wide. A size is a positive number and a unit, mm, cm, m or in; the scale is
uniform about the origin (a positive factor keeps the mesh valid and its orientation), and the
result is in the output's model unit (`units`, the unit a 3MF records).
"""

from __future__ import annotations

import math
import re

import numpy as np

from facelsys.core.mesh import PolyMesh
from facelsys.core.printability import UNITS_MM

# Sizes outside this range are mistakes, not models: no printer makes a part under a tenth of
# a millimetre, and a longest side past 10 m is a building.
SMALLEST_MM = 0.1
LARGEST_MM = 10_000.0

_SIZE = re.compile(r"\s*(\d+(?:\.\d*)?|\.\d+)\s*([A-Za-z]*)\s*")


def parse_size(text: str) -> float:
    """The length `text` says ('80mm', '8 cm', '3.5in', '0.2m'), in millimetres; ValueError
    for anything else, or a length outside 0.1 mm .. 10 m."""
    match = _SIZE.fullmatch(text)
    if match is None:
        raise ValueError(f"size {text!r}: write a length and its unit, e.g. 80mm, 8cm or 3in")
    number, unit = match.groups()
    units = ", ".join(UNITS_MM)
    if not unit:
        raise ValueError(f"size {text!r}: which unit? e.g. {number}mm ({units})")
    if unit.lower() not in UNITS_MM:
        raise ValueError(f"size {text!r}: unknown unit {unit!r}; use {units}")
    return checked_size(float(number) * UNITS_MM[unit.lower()], repr(text))


def checked_size(millimetres: float, shown: str | None = None) -> float:
    """`millimetres` when it is a printable longest side, else ValueError."""
    if not SMALLEST_MM <= millimetres <= LARGEST_MM:  # also NaN
        raise ValueError(
            f"size {shown or f'{millimetres:g}mm'} is {millimetres:g} mm; a longest side from "
            f"{SMALLEST_MM:g} mm to {LARGEST_MM / 1000:g} m can be printed"
        )
    return millimetres


def size_factor(mesh: PolyMesh, size_mm: float, units: str = "mm") -> float:
    """The factor that makes the longest side of `mesh`'s bounding box `size_mm`, measured in
    model units of `units`."""
    extent = float(np.max(mesh.bounds[1] - mesh.bounds[0])) if mesh.n_vertices else 0.0
    if not (math.isfinite(extent) and extent > 0):
        raise ValueError("the mesh has no extent to scale to a size")
    return size_mm / UNITS_MM[units] / extent


def scaled_to(mesh: PolyMesh, size: str | float, units: str = "mm") -> PolyMesh:
    """`mesh` scaled about the origin so its longest side is `size` (text such as '80mm', or
    millimetres), in model units of `units` (mm, cm, m or in)."""
    size_mm = parse_size(size) if isinstance(size, str) else checked_size(float(size))
    factor = size_factor(mesh, size_mm, units)
    return mesh.replace(vertices=mesh.vertices * factor)
