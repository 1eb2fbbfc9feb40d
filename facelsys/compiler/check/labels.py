"""Labels: their declarations, the references to them (`Spike`, `Spike(k + 1)`), and the paint
lines that give seed faces a label."""

from __future__ import annotations

from facelsys.base.colours import parse_hex_color
from facelsys.compiler import ast
from facelsys.compiler.check.expressions import PAINT, Expressions, Scope
from facelsys.compiler.check.state import LabelInfo, State
from facelsys.compiler.diagnostics import FlsysNameError, FlsysTypeError, FlsysValueError
from facelsys.lang.semantics import NUMBER, TRUTH


class Labels:
    def __init__(self, state: State, expressions: Expressions) -> None:
        self.state = state
        self.expressions = expressions

    def declare(self, s: ast.LabelDecl) -> None:
        state, labels = self.state, self.state.symbols.labels
        twice = s.name in labels
        if twice:
            first = labels[s.name].span
            state.error(
                FlsysNameError,
                f"label '{s.name}' is declared twice",
                s.span,
                f"first declared at {first}",
            )
        color = None
        if s.color is not None:
            try:
                color = parse_hex_color(s.color)
            except ValueError:
                state.error(
                    FlsysValueError,
                    f"colour {s.color} is not of the form #rrggbb",
                    s.span,
                    "a comment after a label starts with '# ' (a space)",
                )
        if len(set(s.params)) != len(s.params):
            state.error(FlsysNameError, f"label '{s.name}' repeats a parameter name", s.span)
        if not twice:  # the first declaration stands
            labels[s.name] = LabelInfo(len(labels), s.name, len(s.params), color, s.span)

    def reference(self, ref: ast.LabelRef, scope: Scope) -> LabelInfo | None:
        """The label `ref` names, its arguments checked (numbers, in `scope`)."""
        info = self.state.label(ref.name, ref.span)
        if info is not None and len(ref.args) != info.arity:
            self.state.error(
                FlsysTypeError,
                f"label '{ref.name}' takes {info.arity} argument"
                f"{'s' if info.arity != 1 else ''}, got {len(ref.args)}",
                ref.span,
            )
        for arg in ref.args:  # checked even when the label is unknown: mistakes of their own
            self.expressions.expect(arg, NUMBER, scope, "a label argument")
        return info

    def paint(self, s: ast.Paint) -> None:
        info = self.reference(s.label, PAINT)
        if info is not None:
            info.painted = True
        if s.where is not None:
            self.expressions.expect(s.where, TRUTH, PAINT, "a paint condition")
