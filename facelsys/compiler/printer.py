"""The IR back to canonical `.flsys` source: `facelsys compile FILE --ir` prints this, and
compiling it gives the same IR (params appear folded into the rules that use them)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from facelsys.base.colours import Shades
from facelsys.compiler.paths import compact, wrapped
from facelsys.lang import ir
from facelsys.lang.semantics import BINARY, UNARY


def to_source(program: ir.Program) -> str:
    labels = program.labels
    lines = [_seed(program.seed), f"generations {program.generations}"]
    lines.append(f"random {program.random_seed}")
    for label in labels:
        formals = f"({', '.join(f'p{k}' for k in range(label.arity))})" if label.arity else ""
        color = " #{:02x}{:02x}{:02x}".format(*label.color) if label.color else ""
        if label.shades is not None:
            color = " " + _shades(label.shades)
        lines.append(f"label {label.name}{formals}{color}")
    for param in program.params:
        bounds = ""
        if param.low is not None and param.high is not None:
            bounds = f" in {_number(param.low)} .. {_number(param.high)}"
        lines.append(f"param {param.name} = {_number(param.value)}{bounds}")
    for paint in program.paints:
        where = f" where {_expr(paint.where, labels)}" if paint.where is not None else ""
        lines.append(f"paint {_label(paint.label, labels)}{where}")
    for paint in program.path_paints:
        head = f"paint {_label(paint.label, labels)} at {paint.at} on"
        lines += wrapped(head, compact(paint.paths))
    for rule in program.rules:
        head = labels[rule.label].name + (f"({', '.join(rule.params)})" if rule.params else "")
        guard = f" when {_expr(rule.guard, labels)}" if rule.guard is not None else ""
        if len(rule.alternatives) == 1 and rule.alternatives[0].weight == 100.0:
            body = _apply(rule.alternatives[0].apply, labels, nested=False)
        else:
            body = " | ".join(
                f"{_number(a.weight)}%: {_apply(a.apply, labels, nested=False)}"
                for a in rule.alternatives
            )
        lines.append(f"rule {head}{guard} -> {body}")
    if program.each:
        lines.append(f"each {{ {_items(program.each, labels)} }}")
    for generation, items in program.at:
        lines.append(f"at {generation} {{ {_items(items, labels)} }}")
    if program.final:
        lines.append(f"finally {{ {_items(program.final, labels)} }}")
    return "\n".join(lines) + "\n"


def _shades(shades: Shades) -> str:
    """`[#a, #b]` or `#a .. #b in 0 .. 5`."""
    colors = ["#{:02x}{:02x}{:02x}".format(*c) for c in shades.colors]
    if not shades.ramp:
        return f"[{', '.join(colors)}]"
    bounds = ""
    if shades.low is not None and shades.high is not None:
        bounds = f" in {_number(shades.low)} .. {_number(shades.high)}"
    return " .. ".join(colors) + bounds


def _seed(seed: ir.SeedShape | ir.SeedMesh) -> str:
    if isinstance(seed, ir.SeedMesh):
        return f'seed mesh "{seed.path}"'
    args = f"({', '.join(_number(a) for a in seed.args)})" if seed.args else ""
    return f"seed {seed.name}{args}"


def _items(items, labels) -> str:
    out = []
    for item in items:
        if isinstance(item, ir.RulesPass):
            out.append("rules")
            continue
        text = item.name
        if item.args:
            text += "(" + ", ".join(f"{k}: {_expr(v, labels)}" for k, v in item.args) + ")"
        if item.outputs:
            text += " " + _outputs(item.outputs, labels)
        if item.times != 1:
            text += f" times {item.times}"
        out.append(text)
    return " ".join(out)


def _apply(apply: ir.Apply, labels, nested: bool) -> str:
    text = apply.operator
    if apply.args or nested:
        text += "(" + ", ".join(f"{k}: {_expr(v, labels)}" for k, v in apply.args) + ")"
    if apply.outputs:
        text += " " + _outputs(apply.outputs, labels)
    return text


def _outputs(outputs, labels) -> str:
    return "{ " + ", ".join(f"{role}: {_output(o, labels)}" for role, o in outputs) + " }"


def _output(output: ir.Output, labels) -> str:
    if isinstance(output, ir.Apply):
        return _apply(output, labels, nested=True)
    if isinstance(output, ir.Modulus):
        items = ", ".join(_label(o, labels) for o in output.labels)
        start = (
            ""
            if output.start == 0
            else (" start random" if output.start is None else f" start {output.start}")
        )
        return f"[{items}]{start}"
    return _label(output, labels)


def _label(out: ir.LabelOut, labels) -> str:
    name = labels[out.label].name
    if not out.args:
        return name
    return f"{name}({', '.join(_expr(a, labels) for a in out.args)})"


def _number(value: float) -> str:
    """Shortest text that reads back as the same float: whole numbers without '.0' (a
    `degree: 4` is a count), others (and -0.0, and magnitudes from 2^53 on) as `repr`."""
    value = float(value)
    negative_zero = value == 0 and math.copysign(1.0, value) < 0
    if value.is_integer() and abs(value) < _EXACT_INTEGERS and not negative_zero:
        return str(int(value))
    return repr(value)


_EXACT_INTEGERS = 2.0**53  # every whole float below this is an integer Python prints short


def _expr(e: ir.Expr, labels) -> str:
    if isinstance(e, ir.Const):
        if e.boolean:
            return "true" if e.value else "false"
        return _number(e.value) if e.value >= 0 else f"(-{_number(-e.value)})"
    if isinstance(e, ir.Query):
        return e.name
    if isinstance(e, ir.LabelArg):
        return e.name
    if isinstance(e, ir.Rand):
        return "rand()"
    if isinstance(e, ir.Neighbours):
        name = labels[e.label].name
        return f"(any neighbour is {name})" if e.kind == "any" else f"count(neighbours, {name})"
    if isinstance(e, ir.Func):
        return f"{e.name}({', '.join(_expr(a, labels) for a in e.args)})"
    if isinstance(e, ir.Unary):
        return (
            f"(not {_expr(e.operand, labels)})"
            if e.op == "not"
            else f"(-{_expr(e.operand, labels)})"
        )
    if isinstance(e, ir.Binary):
        return f"({_expr(e.left, labels)} {e.op} {_expr(e.right, labels)})"
    if isinstance(e, ir.Chain):  # flat, so it reads back as one chain
        parts = [_expr(e.operands[0], labels)]
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            parts += [op, _expr(operand, labels)]
        return f"({' '.join(parts)})"
    raise AssertionError(e)  # pragma: no cover


# -- one expression as a person writes it, for messages ------------------------------------

# The grammar's binding strengths (`facelsys.lang.semantics`); a name, number or call binds
# tighter than any operator.
_UNARY = UNARY["-"].precedence
_ATOM = max(op.precedence for op in (*BINARY.values(), *UNARY.values())) + 1


def expression_text(e: ir.Expr, labels: Sequence[ir.Label] = ()) -> str:
    """`e` as a rule file would write it, parenthesised only where the grammar needs it
    ('-0.6 * size', not the IR printer's '((-0.6) * size)')."""
    return _text(e, labels)[0]


def _text(e: ir.Expr, labels: Sequence[ir.Label]) -> tuple[str, int]:
    """(text, precedence of its outermost operator)."""
    if isinstance(e, ir.Const):
        if e.boolean:
            return ("true" if e.value else "false"), _ATOM
        return (f"-{_number(-e.value)}", _UNARY) if e.value < 0 else (_number(e.value), _ATOM)
    if isinstance(e, ir.Query | ir.LabelArg):
        return e.name, _ATOM
    if isinstance(e, ir.Rand):
        return "rand()", _ATOM
    if isinstance(e, ir.Neighbours):
        name = labels[e.label].name if e.label < len(labels) else str(e.label)
        if e.kind == "any":
            return f"any neighbour is {name}", _ATOM
        return f"count(neighbours, {name})", _ATOM
    if isinstance(e, ir.Func):
        return f"{e.name}({', '.join(_text(a, labels)[0] for a in e.args)})", _ATOM
    if isinstance(e, ir.Unary):  # `not not x`, `- -x`: the operand is of the same level
        level = UNARY[e.op].precedence
        space = " " if e.op.isalpha() else ""
        return f"{e.op}{space}{_wrap(e.operand, labels, level)}", level
    if isinstance(e, ir.Chain):  # left-associative: each right operand binds tighter
        level = BINARY[e.ops[0]].precedence
        parts = [_wrap(e.operands[0], labels, level)]
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            parts.append(f"{op} {_wrap(operand, labels, level + 1)}")
        return " ".join(parts), level
    if isinstance(e, ir.Binary):
        op = BINARY[e.op]
        if e.op == "^":  # atom ^ unary
            left, right = _wrap(e.left, labels, _ATOM), _wrap(e.right, labels, _UNARY)
        elif op.chains:  # left-associative: the right operand binds tighter
            left, right = (
                _wrap(e.left, labels, op.precedence),
                _wrap(e.right, labels, op.precedence + 1),
            )
        else:  # sum COMPARE sum, not chained
            left, right = (
                _wrap(e.left, labels, op.precedence + 1),
                _wrap(e.right, labels, op.precedence + 1),
            )
        return f"{left} {e.op} {right}", op.precedence
    raise AssertionError(e)  # pragma: no cover


def _wrap(e: ir.Expr, labels: Sequence[ir.Label], least: int) -> str:
    text, level = _text(e, labels)
    return text if level >= least else f"({text})"
