"""Pass 3: the checked AST -> the operation IR (names resolved, params folded)."""

from __future__ import annotations

from collections.abc import Sequence

from facelsys.compiler import ast
from facelsys.compiler.check import Symbols
from facelsys.compiler.paths import PathList
from facelsys.lang import ir, semantics
from facelsys.lang.catalogue import Catalogue
from facelsys.lang.semantics import BINARY, TRUTH, UNARY


class Lowering:
    def __init__(self, symbols: Symbols, catalogue: Catalogue) -> None:
        self.symbols = symbols
        self.catalogue = catalogue
        self.draws = 0

    def program(self, modules: Sequence[ast.Module]) -> ir.Program:
        statements = [s for m in modules for s in m.statements]
        symbols = self.symbols
        labels = tuple(
            ir.Label(info.name, info.color, info.arity, info.shades)
            for info in sorted(symbols.labels.values(), key=lambda i: i.index)
        )
        params = tuple(
            ir.Param(name, value, *symbols.param_ranges.get(name, (None, None)))
            for name, value in symbols.params.items()
        )
        seed = symbols.seed
        assert seed is not None
        ir_seed: ir.SeedShape | ir.SeedMesh = (
            ir.SeedMesh(seed.path)
            if isinstance(seed, ast.SeedMesh)
            else ir.SeedShape(seed.name, symbols.seed_args)
        )
        paints = tuple(
            ir.Paint(
                self.label_out(s.label, ()),
                self.expr(s.where, ()) if s.where else None,
                f"{s.span.file}:{s.span.line}",
            )
            for s in statements
            if isinstance(s, ast.Paint)
        )
        path_paints = tuple(self.path_paint(s) for s in statements if isinstance(s, ast.PathPaint))
        rules = tuple(self.rule(s) for s in statements if isinstance(s, ast.Rule))
        # Steps lower in the order the printer writes them (each, at N by N, finally), so
        # rand() draws are numbered the same after a round trip through the source.
        steps = [s for s in statements if isinstance(s, ast.Step)]
        each = [self.step_item(i) for s in steps if s.when == "each" for i in s.items]
        at: dict[int, list[ir.RulesPass | ir.Scheme]] = {}
        for generation in sorted({int(s.generation or 0) for s in steps if s.when == "at"}):
            at[generation] = [
                self.step_item(item)
                for s in steps
                if s.when == "at" and int(s.generation or 0) == generation
                for item in s.items
            ]
        final = [
            item
            for s in steps
            if s.when == "finally"
            for item in (self.step_item(i) for i in s.items)
            if isinstance(item, ir.Scheme)
        ]
        return ir.Program(
            ir_seed,
            symbols.generations,
            symbols.random_seed,
            labels,
            params,
            paints,
            rules,
            tuple(each),
            tuple((g, tuple(items)) for g, items in sorted(at.items())),
            tuple(final),
            path_paints,
        )

    def path_paint(self, s: ast.PathPaint) -> ir.PathPaint:
        at, paths = self.symbols.paint_paths[id(s)]
        assert isinstance(s.paths, PathList)
        where = s.paths.where
        first_line = where.text.split("\n", 1)[0]
        return ir.PathPaint(
            self.label_out(s.label, ()),
            at,
            paths,
            f"{s.span.file}:{where.line}",
            where.column,
            where.column + len(first_line),
        )

    def rule(self, s: ast.Rule) -> ir.Rule:
        formals = s.params
        guard = self.expr(s.guard, formals) if s.guard is not None else None
        alternatives = tuple(
            ir.Alternative(100.0 if a.weight is None else a.weight, self.apply(a.action, formals))
            for a in s.alternatives
        )
        label = self.symbols.labels[s.label].index
        return ir.Rule(label, formals, guard, alternatives, f"{s.span.file}:{s.span.line}")

    def apply(self, a: ast.Action, formals: tuple[str, ...]) -> ir.Apply:
        args = tuple((arg.name, self.expr(arg.value, formals)) for arg in a.args)
        outputs = tuple((out.role, self.output(out.target, formals)) for out in a.outputs)
        # An alias (`cubical`) is its operator in the IR (`extrude`): the run and the
        # prediction know operators by their names.
        return ir.Apply(self.catalogue.operators[a.operator].name, args, outputs)

    def output(self, target: ast.LabelRef | ast.LabelList | ast.Action, formals) -> ir.Output:
        if isinstance(target, ast.Action):
            return self.apply(target, formals)
        if isinstance(target, ast.LabelList):
            start = None if target.start == "random" else int(target.start or 0)
            return ir.Modulus(tuple(self.label_out(r, formals) for r in target.labels), start)
        return self.label_out(target, formals)

    def label_out(self, ref: ast.LabelRef, formals: tuple[str, ...]) -> ir.LabelOut:
        index = self.symbols.labels[ref.name].index
        return ir.LabelOut(index, tuple(self.expr(e, formals) for e in ref.args))

    def step_item(self, item: ast.RulesMarker | ast.SchemeCall) -> ir.RulesPass | ir.Scheme:
        if isinstance(item, ast.RulesMarker):
            return ir.RulesPass()
        args = tuple((arg.name, self.expr(arg.value, ())) for arg in item.args)
        outputs = tuple((out.role, self.output(out.target, ())) for out in item.outputs)
        source = f"{item.span.file}:{item.span.line}"
        return ir.Scheme(item.name, args, outputs, int(item.times), source)

    def expr(self, e: ast.Expr, formals: tuple[str, ...]) -> ir.Expr:
        """`e` in the IR, bottom-up: a part whose parts are all constants is folded into
        one (params are constants; rule formals, which shadow params, are not), each node
        once. The checker has computed every constant part already, so none fails here."""
        if isinstance(e, ast.Number):
            return ir.Const(e.value)
        if isinstance(e, ast.Bool):
            return ir.Const(1.0 if e.value else 0.0, True)
        if isinstance(e, ast.Name):
            if e.id in formals:
                return ir.LabelArg(formals.index(e.id), e.id)
            if e.id in self.symbols.params:
                return ir.Const(self.symbols.params[e.id])
            return ir.Query(e.id)
        if isinstance(e, ast.Member):
            return ir.Query(f"{e.base}.{e.field}")
        if isinstance(e, ast.AnyNeighbour):
            return ir.Neighbours("any", self.symbols.labels[e.label].index)
        if isinstance(e, ast.Call):
            if e.function == "rand":
                self.draws += 1
                return ir.Rand(self.draws)
            if e.function == "count":
                label = e.args[1]
                assert isinstance(label, ast.Name)
                return ir.Neighbours("count", self.symbols.labels[label.id].index)
            args = tuple(self.expr(a, formals) for a in e.args)
            if all(isinstance(a, ir.Const) for a in args):
                return ir.Const(semantics.function(e.function, [a.value for a in args]))
            return ir.Func(e.function, args)
        if isinstance(e, ast.Unary):
            operand = self.expr(e.operand, formals)
            if isinstance(operand, ir.Const):
                truth = UNARY[e.op].result == TRUTH
                return ir.Const(semantics.unary(e.op, operand.value), truth)
            return ir.Unary(e.op, operand)
        if isinstance(e, ast.Binary):
            return _joined([e.op], [self.expr(e.left, formals), self.expr(e.right, formals)])
        if isinstance(e, ast.Chain):
            return _joined(list(e.ops), [self.expr(o, formals) for o in e.operands])
        raise AssertionError(e)  # pragma: no cover


# Operators that chain, by precedence level: `(a - b) + c` is `a - b + c`.
_LEVEL = {symbol: op.precedence for symbol, op in BINARY.items() if op.chains}


def _joined(ops: list[str], operands: list[ir.Expr]) -> ir.Expr:
    """`operands[0] ops[0] operands[1] ...` (left to right) with its constant start folded,
    as a left-deep tree of the same operations would fold: a Const, a Binary or a Chain.
    A first operand that is itself a chain of the same level (`(a + b) + c`) is taken in,
    so both ways of writing a left-associative chain give the same IR."""
    first, level = operands[0], _LEVEL.get(ops[0])
    if isinstance(first, ir.Binary) and level is not None and _LEVEL.get(first.op) == level:
        ops, operands = [first.op, *ops], [first.left, first.right, *operands[1:]]
    elif isinstance(first, ir.Chain) and level is not None and _LEVEL[first.ops[0]] == level:
        ops, operands = [*first.ops, *ops], [*first.operands, *operands[1:]]
    value = operands[0]
    taken = 1
    while taken < len(operands) and isinstance(value, ir.Const):
        right = operands[taken]
        if not isinstance(right, ir.Const):
            break
        op = ops[taken - 1]
        truth = BINARY[op].result == TRUTH
        value = ir.Const(semantics.binary(op, value.value, right.value), truth)
        taken += 1
    if taken > 1:
        ops, operands = ops[taken - 1 :], [value, *operands[taken:]]
    if len(operands) == 1:
        return operands[0]
    if len(operands) == 2:
        return ir.Binary(ops[0], operands[0], operands[1])
    return ir.Chain(tuple(ops), tuple(operands))
