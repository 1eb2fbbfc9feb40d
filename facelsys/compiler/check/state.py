"""What the checker's parts share: the catalogue, the symbols resolved so far, and the findings."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from facelsys.base.colours import Shades
from facelsys.compiler import ast
from facelsys.compiler.diagnostics import (
    FlsysError,
    FlsysNameError,
    FlsysValueError,
    FlsysWarning,
    Span,
    did_you_mean,
)
from facelsys.lang.catalogue import Catalogue

# The largest whole number every smaller one is exact below (2^53): `random` and `start`.
EXACT_WHOLE = 2**53


@dataclass
class LabelInfo:
    index: int
    name: str
    arity: int
    color: tuple[int, int, int] | None
    span: Span
    shades: Shades | None = None  # its palette or ramp, once checked
    painted: bool = False
    produced: bool = False
    has_rule: bool = False


@dataclass
class Symbols:
    """What the checker resolved: declarations, folded constants, and findings."""

    labels: dict[str, LabelInfo] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    param_ranges: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)
    seed: ast.SeedShape | ast.SeedMesh | None = None
    seed_args: tuple[float, ...] = ()
    generations: int = 1
    random_seed: int = 0
    # Per path paint statement (by id): when it applies and its paths, expanded, canonical.
    paint_paths: dict[int, tuple[int | str, tuple[str, ...]]] = field(default_factory=dict)
    errors: list[FlsysError] = field(default_factory=list)
    warnings: list[FlsysWarning] = field(default_factory=list)


class State:
    """The symbols, the findings, and what the parts learn of the program for one another."""

    def __init__(self, catalogue: Catalogue, defines: Mapping[str, float] | None) -> None:
        self.catalogue = catalogue
        self.symbols = Symbols()
        self.defines = dict(defines or {})
        self.unvalued: set[str] = set()  # params declared with a value that has an error
        self.seed_labels: Mapping[str, int] | None = None  # faces per label of a seed mesh
        # Labels each rule's label makes (None: made by a global step, whatever the seed):
        # which rules can ever find a face of a seed mesh.
        self.makes: dict[str | None, set[str]] = {}

    def error(
        self, kind: type[FlsysError], message: str, span: Span, hint: str | None = None
    ) -> None:
        self.symbols.errors.append(kind(message, span, hint))

    def warn(self, message: str, span: Span | None, hint: str | None = None) -> None:
        self.symbols.warnings.append(FlsysWarning(message, span, hint))

    def label(self, name: str, span: Span) -> LabelInfo | None:
        """The declared label `name`, or None after an error at `span`."""
        info = self.symbols.labels.get(name)
        if info is None:
            if name in self.catalogue.operators:
                hint = f"'{name}' is an operator: write {name}() {{ ... }} to apply it here"
            else:
                hint = (
                    did_you_mean(name, self.symbols.labels) or f"declare it: label {name} #rrggbb"
                )
            self.error(FlsysNameError, f"unknown label '{name}'", span, hint)
        return info

    def whole(
        self,
        value: float,
        span: Span,
        what: str,
        low: int,
        high: int | None = None,
        hint: str | None = None,
    ) -> int:
        """`value` as a whole number from `low` (to `high`), or `low` after an error."""
        if not math.isfinite(value) or value != round(value) or value < low:
            self.error(
                FlsysValueError, f"{what} needs a whole number >= {low}, got {value:g}", span
            )
            return low
        if high is not None and value > high:
            self.error(
                FlsysValueError,
                f"{what} needs a whole number from {low} to {high}, got {value:g}",
                span,
                hint,
            )
            return low
        return int(value)
