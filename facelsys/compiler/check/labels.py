"""Labels: their declarations, the references to them (`Spike`, `Spike(k + 1)`), and the paint
lines that give seed faces a label."""

from __future__ import annotations

from facelsys.base.colours import MAX_SHADES, Shades, parse_hex_color
from facelsys.compiler import ast
from facelsys.compiler.check.expressions import PAINT, Expressions, Scope
from facelsys.compiler.check.state import LabelInfo, State
from facelsys.compiler.diagnostics import (
    FlsysNameError,
    FlsysTypeError,
    FlsysValueError,
    Span,
)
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

    def shades(self, s: ast.LabelDecl, shades: ast.Shades) -> None:
        """A label's palette or ramp: a parametric label's (it picks by the first argument),
        of well-formed colours, not too many, a ramp's range constant numbers low < high.
        Each mistake located where it is, with a hint."""
        state = self.state
        kind = "ramp" if shades.ramp else "palette"
        ok = True
        if not s.params:
            ok = False
            example = "#e03c28 .. #2878e0" if shades.ramp else "[#e03c28, #2878e0]"
            state.error(
                FlsysValueError,
                f"label '{s.name}' has no argument to pick its {kind}'s colours by",
                shades.span,
                f"a {kind} colours a parametric label's faces by its first argument: "
                f"label {s.name}(k) {example}; one colour: label {s.name} #e03c28",
            )
        colors = []
        for text, span in zip(shades.colors, shades.color_spans, strict=True):
            try:
                colors.append(parse_hex_color(text))
            except ValueError:
                ok = False
                state.error(
                    FlsysValueError,
                    f"colour {text} is not of the form #rrggbb",
                    span,
                    "each colour of a palette or ramp is '#' and six hex digits, e.g. #cc0000",
                )
        if len(shades.colors) > MAX_SHADES:
            ok = False
            state.error(
                FlsysValueError,
                f"a {kind} of {len(shades.colors)} colours: at most {MAX_SHADES}",
                shades.span,
                "each colour is a material (an extruder) in the files written; a ramp "
                f"blends any number of faces into {MAX_SHADES} or fewer",
            )
        low = high = None
        if shades.low is not None and shades.high is not None:
            low = self.expressions.constant(shades.low, "a ramp's range")
            high = self.expressions.constant(shades.high, "a ramp's range")
            if low is None or high is None:
                ok = False
            elif not low < high:
                ok = False
                state.error(
                    FlsysValueError,
                    f"the ramp's range {low:g} .. {high:g} is empty",
                    Span(
                        shades.span.file,
                        shades.low.span.line,
                        shades.low.span.column,
                        shades.high.span.end_line,
                        shades.high.span.end_column,
                    ),
                    "the first colour is at the low end, the last at the high end: "
                    f"in {min(low, high):g} .. {max(low, high):g}, with the colours reversed "
                    "for a falling ramp",
                )
        info = state.symbols.labels.get(s.name)
        if ok and info is not None and info.span == s.span:  # the first declaration's
            info.shades = Shades(tuple(colors), shades.ramp, low, high)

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
