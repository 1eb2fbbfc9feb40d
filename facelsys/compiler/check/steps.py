"""Global steps: `each { ... }`, `at N { ... }` and `finally { ... }` blocks, where the face
rules' pass runs in them (`rules`), and the schemes they apply (checked against the catalogue;
a scheme's roles take labels, not operators)."""

from __future__ import annotations

from facelsys.base.limits import MAX_TIMES
from facelsys.compiler import ast
from facelsys.compiler.check.expressions import CONSTANT, Scope
from facelsys.compiler.check.operators import Operators
from facelsys.compiler.check.state import State
from facelsys.compiler.diagnostics import (
    FlsysNameError,
    FlsysTypeError,
    FlsysValueError,
    did_you_mean,
)


class Steps:
    def __init__(self, state: State, operators: Operators) -> None:
        self.state = state
        self.operators = operators
        self.rules_placed: set[float | None] = set()  # `at` generations (None: `each`)

    def step(self, s: ast.Step) -> None:
        if s.when == "at":
            assert s.generation is not None
            self.state.whole(s.generation, s.span, "at", 1)
        placed = False
        for item in s.items:
            if isinstance(item, ast.RulesMarker):
                self._rules_marker(s, item, placed)
                placed = True
            else:
                self._scheme(item)

    def _rules_marker(self, s: ast.Step, item: ast.RulesMarker, placed: bool) -> None:
        if s.when == "finally":
            self.state.error(FlsysNameError, "'rules' cannot run in finally", item.span)
        elif placed or s.generation in self.rules_placed:  # blocks of one kind merge
            self.state.error(
                FlsysValueError,
                "'rules' placed twice for one generation",
                item.span,
                "the face rules run once a generation: keep one 'rules'",
            )
        self.rules_placed.add(s.generation)

    def _scheme(self, item: ast.SchemeCall) -> None:
        state, operators = self.state, self.operators
        schemes = state.catalogue.schemes
        spec = schemes.get(item.name)
        if spec is None:
            hint = did_you_mean(item.name, schemes) or (
                f"'{item.name}' is a face operator: use it in a rule"
                if item.name in state.catalogue.operators
                else f"schemes: {', '.join(schemes)}"
            )
            state.error(FlsysNameError, f"unknown scheme '{item.name}'", item.name_span, hint)
        params = None if spec is None else {p.name: p for p in spec.params}
        operators.args(item.name, item.args, params, CONSTANT)
        for out in item.outputs:
            if isinstance(out.target, ast.Action):
                state.error(
                    FlsysTypeError,
                    "a scheme's role takes labels, not an operator",
                    out.target.span,
                    "give the faces a label and write a rule for it",
                )
                # What the operator is given is checked still, not the operator.
                operators.args(out.target.operator, out.target.args, None, Scope())
                operators.outputs(out.target.operator, out.target.outputs, None, ())
        operators.outputs(
            item.name,
            [o for o in item.outputs if not isinstance(o.target, ast.Action)],
            None if spec is None else [r.name for r in spec.roles],
            (),
        )
        state.whole(
            item.times,
            item.span,
            "times",
            1,
            MAX_TIMES,
            f"a step repeats at most {MAX_TIMES:,} times in one generation",
        )
