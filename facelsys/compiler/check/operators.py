"""Rules and the operators they apply: the rule's label and guard, stochastic weights, each
operator's named arguments (typed, constant where they shape the topology, in range) and role
outputs (labels, modulus lists, nested operators), checked against the catalogue."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from facelsys.compiler import ast
from facelsys.compiler.check.expressions import VERTEX, Expressions, GenTest, Scope, role_scope
from facelsys.compiler.check.labels import Labels
from facelsys.compiler.check.state import EXACT_WHOLE, State
from facelsys.compiler.diagnostics import (
    FlsysNameError,
    FlsysTypeError,
    FlsysValueError,
    Span,
    did_you_mean,
)
from facelsys.lang.semantics import NUMBER, TRUTH
from facelsys.lang.specs import ParamSpec


class Operators:
    def __init__(self, state: State, expressions: Expressions, labels: Labels) -> None:
        self.state = state
        self.expressions = expressions
        self.labels = labels
        self.producer: str | None = None  # the label of the rule being checked

    def rule(self, s: ast.Rule) -> None:
        state = self.state
        info = state.label(s.label, s.label_span)
        if info is not None:
            info.has_rule = True
            if s.params and len(s.params) != info.arity:
                state.error(
                    FlsysTypeError,
                    f"label '{s.label}' has {info.arity} parameter"
                    f"{'s' if info.arity != 1 else ''}, the rule names {len(s.params)}",
                    s.label_span,
                )
            elif info.arity and not s.params:
                state.error(
                    FlsysTypeError,
                    f"label '{s.label}' has parameters: write rule {s.label}("
                    + ", ".join(f"p{k}" for k in range(info.arity))
                    + ") -> ...",
                    s.label_span,
                )
        scope = Scope(formals=s.params)
        if s.guard is not None:
            self.expressions.gen_tests = []
            guard = self.expressions.expect(s.guard, TRUTH, scope, "a rule guard")
            tests, self.expressions.gen_tests = self.expressions.gen_tests, None
            if guard is not None:
                for test in tests:
                    self._gen_never_holds(test)
        self._weights(s)
        self.producer = s.label
        try:
            for alternative in s.alternatives:
                self.action(alternative.action, scope)
        finally:
            self.producer = None

    def _weights(self, s: ast.Rule) -> None:
        weights = [a.weight for a in s.alternatives]
        if len(s.alternatives) == 1 and weights[0] is None:
            return
        if any(w is None for w in weights):
            self.state.error(
                FlsysValueError,
                "every alternative of a stochastic rule needs a weight like 30%",
                s.span,
            )
            return
        total = sum(w for w in weights if w is not None)
        if abs(total - 100.0) > 1e-9:
            self.state.error(
                FlsysValueError,
                f"the alternatives' weights add up to {total:g}%, not 100%",
                s.span,
                "make the percentages sum to 100",
            )

    def _gen_never_holds(self, test: GenTest) -> None:
        """Warn at a comparison of `gen` with a constant that no generation satisfies: rules
        run in generations 1, 2, ..., so `gen == 0` or `gen < 1` silently never apply."""
        e, op, value, text = test
        if (op == "==" and value < 1) or (op == "<" and value <= 1) or (op == "<=" and value < 1):
            self.state.warn(
                f"{text.format(e.op, value)} never holds: gen is 1 in the first generation",
                e.span,
                "gen counts the generations from 1 (the first generation's rules see gen == 1)",
            )

    def action(self, a: ast.Action, scope: Scope) -> None:
        operators, schemes = self.state.catalogue.operators, self.state.catalogue.schemes
        spec = operators.get(a.operator)
        if spec is None:
            hint = did_you_mean(a.operator, operators) or (
                f"'{a.operator}' is a global scheme: use it in each/at/finally"
                if a.operator in schemes
                else f"operators: {', '.join(operators)}"
            )
            self.state.error(FlsysNameError, f"unknown operator '{a.operator}'", a.name_span, hint)
            # Its parameters and roles are unknown, but not what they are given: a mistake
            # there is a mistake of its own.
            self.args(a.operator, a.args, None, scope)
            self.outputs(a.operator, a.outputs, None, scope.formals)
            return
        self.args(a.operator, a.args, {p.name: p for p in spec.params}, scope)
        self.outputs(a.operator, a.outputs, [r.name for r in spec.roles], scope.formals)

    def args(
        self,
        owner: str,
        args: Sequence[ast.NamedArg],
        params: Mapping[str, ParamSpec] | None,
        scope: Scope,
    ) -> None:
        """Check named arguments against `params` (None: the owner is unknown, so only the
        values are checked)."""
        state = self.state
        seen: set[str] = set()
        for arg in args:
            spec = None if params is None else params.get(arg.name)
            if params is not None and arg.name in seen:
                state.error(
                    FlsysNameError, f"{owner}: parameter '{arg.name}' given twice", arg.span
                )
            elif params is not None and spec is None:
                state.error(
                    FlsysNameError,
                    f"{owner} has no parameter '{arg.name}'",
                    arg.span,
                    did_you_mean(arg.name, params) or f"parameters: {', '.join(params) or 'none'}",
                )
            seen.add(arg.name)
            if spec is None:  # no parameter to check it by: the value on its own
                self.expressions.any_value(arg.value, scope)
                continue
            wanted = TRUTH if spec.kind == "bool" else NUMBER
            # One value per rule: no per-face value, not even the rule's parameters.
            arg_scope = scope if spec.per_face else Scope(scope.formals, frozenset())
            if spec.per_vertex:  # a global step's, read at every vertex
                arg_scope = VERTEX
            typed = self.expressions.expect(arg.value, wanted, arg_scope, f"parameter '{arg.name}'")
            if typed is not None and typed.value is not None and wanted == NUMBER:
                self._in_range(owner, spec, typed.value, arg.span)

    def _in_range(self, owner: str, spec: ParamSpec, value: float, span: Span) -> None:
        if spec.outside(value):
            self.state.error(
                FlsysValueError,
                f"{owner}: parameter '{spec.name}' = {value:g} is outside its range "
                f"{spec.range_text()}",
                span,
            )
        elif spec.integer and value != round(value):
            self.state.error(
                FlsysValueError, f"{owner}: parameter '{spec.name}' must be a whole number", span
            )

    def outputs(
        self,
        owner: str,
        outputs: Sequence[ast.Output],
        roles: list[str] | None,
        formals: tuple[str, ...],
    ) -> None:
        """Check role outputs against `roles` (None: the owner is unknown, so only what the
        roles are given is checked), in the scope of a role's output (with the rule's
        `formals`). A role given twice or unknown still has its output checked: a misspelt
        label there is a mistake of its own."""
        state = self.state
        seen: set[str] = set()
        inside = role_scope(formals)
        for out in outputs:
            if roles is not None and out.role in seen:
                state.error(FlsysNameError, f"{owner}: role '{out.role}' given twice", out.span)
            elif roles is not None and out.role not in roles:
                state.error(
                    FlsysNameError,
                    f"{owner} has no role '{out.role}'",
                    out.span,
                    did_you_mean(out.role, roles) or f"roles: {', '.join(roles) or 'none'}",
                )
            seen.add(out.role)
            target = out.target
            if isinstance(target, ast.Action):
                self.action(target, inside)
            elif isinstance(target, ast.LabelList):
                self._modulus(target, inside)
            else:
                self._produced(target, inside)

    def _modulus(self, target: ast.LabelList, scope: Scope) -> None:
        if not target.labels:
            self.state.error(
                FlsysValueError,
                "a modulus list needs at least one label",
                target.span,
                "write [A] or just A for a single label",
            )
        for ref in target.labels:
            self._produced(ref, scope)
        if isinstance(target.start, float) and (
            not math.isfinite(target.start)
            or target.start != round(target.start)
            or target.start > EXACT_WHOLE
        ):
            self.state.error(
                FlsysValueError,
                "start must be a whole number or random",
                target.span,
                f"a whole number from 0 to {EXACT_WHOLE} (2^53)",
            )

    def _produced(self, ref: ast.LabelRef, scope: Scope) -> None:
        info = self.labels.reference(ref, scope)
        if info is not None:
            info.produced = True
            self.state.makes.setdefault(self.producer, set()).add(info.name)
