"""The program's numbers: params (and the `-D` values that override them), `generations` and
`random`."""

from __future__ import annotations

import math

from facelsys.base.limits import MAX_GENERATIONS
from facelsys.compiler import ast
from facelsys.compiler.check.expressions import Expressions
from facelsys.compiler.check.state import EXACT_WHOLE, State
from facelsys.compiler.diagnostics import FlsysNameError, FlsysValueError, Span, did_you_mean
from facelsys.lang.semantics import QUERIES


class Params:
    def __init__(self, state: State, expressions: Expressions) -> None:
        self.state = state
        self.expressions = expressions

    def declare(self, s: ast.ParamDecl) -> None:
        state, symbols = self.state, self.state.symbols
        # The value and range are checked even when the name is wrong: mistakes of their own.
        value = self.expressions.constant(s.value, "a param value")
        low = self.expressions.constant(s.low, "a range bound") if s.low is not None else None
        high = self.expressions.constant(s.high, "a range bound") if s.high is not None else None
        if s.name in symbols.params or s.name in state.unvalued:
            state.error(FlsysNameError, f"param '{s.name}' is declared twice", s.span)
            return
        if s.name in QUERIES:
            state.error(
                FlsysNameError, f"'{s.name}' is a per-face query and cannot be a param", s.span
            )
            return
        if s.name in state.defines:  # -D overrides here, so params derived from it follow
            override = float(state.defines[s.name])
            if not math.isfinite(override):
                state.error(
                    FlsysValueError, f"-D {s.name}={override} is not a finite number", s.span
                )
            elif (low is not None and override < low) or (high is not None and override > high):
                state.error(
                    FlsysValueError,
                    f"-D {s.name}={override:g} is outside the param's range {low:g}..{high:g}",
                    s.span,
                )
            else:
                value = override
        if value is None:  # its error is reported; its uses are not errors of their own
            state.unvalued.add(s.name)
            return
        if low is not None and high is not None:
            if low > high:
                state.error(
                    FlsysValueError, f"param '{s.name}': range {low:g}..{high:g} is empty", s.span
                )
            elif not low <= value <= high:
                state.error(
                    FlsysValueError,
                    f"param '{s.name}' = {value:g} is outside its range {low:g}..{high:g}",
                    s.span,
                )
        symbols.params[s.name] = value
        symbols.param_ranges[s.name] = (low, high)

    def check_defines(self) -> None:
        """Every -D must name a declared param (its value was taken at the declaration)."""
        symbols = self.state.symbols
        for name in self.state.defines:
            if name not in symbols.params and name not in self.state.unvalued:
                declared = ", ".join(sorted(symbols.params))
                hint = did_you_mean(name, symbols.params) or (
                    f"its params: {declared}" if declared else "it declares no params"
                )
                # The mistake is on the command line, not at any line of the file.
                span = Span("<command line>", 1, 1, 1, 1)
                self.state.error(
                    FlsysNameError, f"-D {name}: the program has no param '{name}'", span, hint
                )

    def generations(self, s: ast.Generations) -> None:
        self.state.symbols.generations = self.state.whole(
            s.count,
            s.span,
            "generations",
            0,
            MAX_GENERATIONS,
            f"at most {MAX_GENERATIONS:,}: a program that grows meets the face budget "
            "long before, one that does not gains nothing from more",
        )

    def random(self, s: ast.RandomSeed) -> None:
        self.state.symbols.random_seed = self.state.whole(
            s.value, s.span, "random", 0, EXACT_WHOLE, "whole numbers are exact up to 2^53"
        )
