"""Pass 2: names and types. Finds every semantic error it can in one walk, with spans.

Labels, params, operators, schemes, roles and parameters are resolved against the declarations
and the catalogue the compiler is given; expressions are typed (number or truth value) in the
scope they appear in; constant values (params, topology-shaping operator arguments, seed
arguments) are folded and range-checked. The result, `Symbols`, is what lowering needs;
warnings ride along. One part per concern: `expressions` (typing and folding), `labels`
(declarations, references, paint lines), `params` (params, -D, generations, random),
`operators` (rules and the operators they apply), `steps` (global steps and schemes), `paths`
(paint lines that name faces by path), `seeds`
(the seed line and a seed mesh's labels), `findings` (what only the whole program shows);
`state` holds what they share.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from facelsys.compiler import ast
from facelsys.compiler.check.expressions import Expressions
from facelsys.compiler.check.findings import finish
from facelsys.compiler.check.labels import Labels
from facelsys.compiler.check.operators import Operators
from facelsys.compiler.check.params import Params
from facelsys.compiler.check.paths import PathPaints
from facelsys.compiler.check.seeds import Seeds
from facelsys.compiler.check.state import LabelInfo, State, Symbols
from facelsys.compiler.check.steps import Steps
from facelsys.lang.catalogue import Catalogue


class Checker:
    """Walks the modules (imports first, the main file last) and fills `Symbols`."""

    def __init__(
        self,
        catalogue: Catalogue,
        defines: Mapping[str, float] | None = None,
        read_seed_mesh: bool = True,
    ) -> None:
        self.state = State(catalogue, defines)
        self.expressions = Expressions(self.state)
        self.labels = Labels(self.state, self.expressions)
        self.params = Params(self.state, self.expressions)
        self.operators = Operators(self.state, self.expressions, self.labels)
        self.steps = Steps(self.state, self.operators)
        self.seeds = Seeds(self.state, self.expressions, read_seed_mesh)
        self.path_paints = PathPaints(self.state, self.labels)

    def check(self, modules: Sequence[ast.Module]) -> Symbols:
        statements = [s for m in modules for s in m.statements]
        for module in modules:
            self.state.symbols.warnings.extend(module.warnings)
        # Declarations first, so rules may use labels declared below them.
        for statement in statements:
            if isinstance(statement, ast.LabelDecl):
                self.labels.declare(statement)
        for statement in statements:
            if isinstance(statement, ast.ParamDecl):
                self.params.declare(statement)
        self.params.check_defines()
        for statement in statements:
            self._statement(statement)
        self.path_paints.check(statements)
        finish(self.state, self.seeds, statements)
        return self.state.symbols

    def _statement(self, s: ast.Statement) -> None:
        if isinstance(s, ast.SeedShape | ast.SeedMesh):
            self.seeds.seed(s)
        elif isinstance(s, ast.Generations):
            self.params.generations(s)
        elif isinstance(s, ast.RandomSeed):
            self.params.random(s)
        elif isinstance(s, ast.LabelDecl) and s.shades is not None:
            self.labels.shades(s, s.shades)  # after the params: a ramp's range may name them
        elif isinstance(s, ast.Paint):
            self.labels.paint(s)
        elif isinstance(s, ast.Rule):
            self.operators.rule(s)
        elif isinstance(s, ast.Step):
            self.steps.step(s)


__all__ = ["Checker", "LabelInfo", "Symbols"]
