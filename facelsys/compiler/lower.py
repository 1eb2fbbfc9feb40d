"""Pass 3: the checked AST -> the operation IR (names resolved, params folded)."""

from __future__ import annotations

from collections.abc import Sequence

from facelsys.compiler import ast, ir
from facelsys.compiler.check import Symbols, fold


class Lowering:
    def __init__(self, symbols: Symbols) -> None:
        self.symbols = symbols
        self.draws = 0

    def program(self, modules: Sequence[ast.Module]) -> ir.Program:
        statements = [s for m in modules for s in m.statements]
        symbols = self.symbols
        labels = tuple(
            ir.Label(info.name, info.color, info.arity)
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
            ir.Paint(self.label_out(s.label, ()), self.expr(s.where, ()) if s.where else None)
            for s in statements
            if isinstance(s, ast.Paint)
        )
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
        return ir.Apply(a.operator, args, outputs)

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
        constant = fold(e, self.symbols.params) if not _mentions(e, formals) else None
        if constant is not None:
            return ir.Const(constant, _is_boolean(e))
        if isinstance(e, ast.Name):
            if e.id in formals:
                return ir.LabelArg(formals.index(e.id), e.id)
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
            return ir.Func(e.function, tuple(self.expr(a, formals) for a in e.args))
        if isinstance(e, ast.Unary):
            return ir.Unary(e.op, self.expr(e.operand, formals))
        if isinstance(e, ast.Binary):
            return ir.Binary(e.op, self.expr(e.left, formals), self.expr(e.right, formals))
        raise AssertionError(e)  # pragma: no cover


def _mentions(e: ast.Expr, names: tuple[str, ...]) -> bool:
    """Whether `e` uses any of `names` (rule formals shadow params of the same name)."""
    if isinstance(e, ast.Name):
        return e.id in names
    if isinstance(e, ast.Unary):
        return _mentions(e.operand, names)
    if isinstance(e, ast.Binary):
        return _mentions(e.left, names) or _mentions(e.right, names)
    if isinstance(e, ast.Call):
        return any(_mentions(a, names) for a in e.args)
    return False


def _is_boolean(e: ast.Expr) -> bool:
    """Whether `e` is a truth value (the checker has typed it; this reads its shape)."""
    if isinstance(e, ast.Bool | ast.AnyNeighbour):
        return True
    if isinstance(e, ast.Unary):
        return e.op == "not"
    if isinstance(e, ast.Binary):
        return e.op in ("and", "or", "<", "<=", ">", ">=", "==", "!=")
    return False
