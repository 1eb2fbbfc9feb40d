"""What the language says of an operator's or scheme's parameters and roles: plain data, no
numpy. The operator and scheme registries declare their entries with these, and the compiler
checks a rule file against them through its catalogue (`facelsys.lang.catalogue`); checking
per-face value arrays against a `ParamSpec` is the operators' business
(`facelsys.ops.registry.check_values`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SafeRange:
    """Values a property test may draw for a parameter without making degenerate faces:
    uniform in [low, high]; with `per_size`, that many face sizes (drawn per face) of either
    sign, for lengths."""

    low: float
    high: float
    per_size: bool = False


@dataclass(frozen=True)
class ParamSpec:
    """One operator or scheme parameter. `default` is a number or a function of the selection
    giving one value per face (e.g. proportional to the face size); `default_doc` says which.
    `per_face` False: one value per rule (it shapes the topology), so a rule file must give a
    constant. `per_vertex`: a global step's parameter read at every vertex (`displace`'s
    amount), which may read the per-face queries as the vertex's own (see
    `facelsys.schemes.displace.VertexView`) and `gen`. `safe`: the values property tests draw
    (None: tests leave it at its default)."""

    name: str
    doc: str
    default: float | Callable[[Any], Any]
    default_doc: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    per_face: bool = True
    kind: str = "number"  # or "bool" (true / false, stored as 1.0 / 0.0)
    safe: SafeRange | None = None
    per_vertex: bool = False

    def range_text(self) -> str:
        if self.kind == "bool":
            return "true or false"
        if math.isinf(self.low) and math.isinf(self.high):
            return "any value"
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        fmt = "{:g}".format
        return f"{lo}{fmt(self.low)}, {fmt(self.high)}{hi}"

    def outside(self, value: float) -> bool:
        """Whether one value lies outside the range (or is not finite)."""
        below = value <= self.low if self.low_open else value < self.low
        above = value >= self.high if self.high_open else value > self.high
        return below or above or not math.isfinite(value)


@dataclass(frozen=True)
class RoleSpec:
    """An output role: which of the new faces it names, for labelling. `gathers`: a role
    that names faces of other roles as one (an operator's `ring`), so no face's path has it."""

    name: str
    doc: str
    gathers: bool = False
