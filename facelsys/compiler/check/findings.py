"""What only the whole program shows: a missing seed line, labels never painted or produced,
end labels, `at N` blocks past the last generation, rules after an unguarded one."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from facelsys.compiler import ast
from facelsys.compiler.check.seeds import Seeds
from facelsys.compiler.check.state import LabelInfo, State
from facelsys.compiler.diagnostics import FlsysNameError, Span


def finish(state: State, seeds: Seeds, statements: Sequence[ast.Statement]) -> None:
    symbols = state.symbols
    if symbols.seed is None:
        state.error(
            FlsysNameError,
            "the program has no seed line",
            Span(statements[0].span.file if statements else "<string>", 1, 1, 1, 2),
            "start with e.g. seed cube",
        )
    _labels(state, seeds, statements)
    _late_steps(state, statements)
    _unreachable_rules(state, statements)


def _labels(state: State, seeds: Seeds, statements: Sequence[ast.Statement]) -> None:
    symbols = state.symbols
    painted_any = any(info.painted for info in symbols.labels.values())
    from_file = isinstance(symbols.seed, ast.SeedMesh)  # the file may carry labels
    final: list[LabelInfo] = []
    # Global schemes rewrite every face: a label without a rule is still remeshed.
    remeshed = any(isinstance(s, ast.Step) and s.when != "finally" and s.items for s in statements)
    stranded = seeds.labels_without_rules(statements)
    for info in symbols.labels.values():
        if from_file and not info.painted and not info.produced:
            if state.seed_labels is None or info.name in state.seed_labels:
                continue
            if info.name in stranded:
                continue  # named in the seed mesh warning
        if not info.painted and not info.produced and (painted_any or info.index > 0):
            state.warn(f"label '{info.name}' is never painted or produced", info.span)
        elif not info.has_rule and info.produced and not remeshed:
            final.append(info)
    if final:  # one line for all end labels: having some is normal design
        names = ", ".join(info.name for info in final)
        state.warn(f"labels with no rule, kept as they are: {names}", final[0].span)


def _late_steps(state: State, statements: Sequence[ast.Statement]) -> None:
    generations = state.symbols.generations
    late: dict[float, ast.Step] = {}
    for statement in statements:  # one warning per generation, however many blocks
        if (
            isinstance(statement, ast.Step)
            and statement.when == "at"
            and statement.generation is not None
            and statement.generation > generations
        ):
            late.setdefault(statement.generation, statement)
    for generation, statement in late.items():
        state.warn(
            f"at {generation:g} never runs: the program has {generations} generations",
            statement.span,
            "facelsys run -n N runs more",
        )


def _unreachable_rules(state: State, statements: Sequence[ast.Statement]) -> None:
    by_label: dict[str, list[ast.Rule]] = {}
    for statement in statements:
        if isinstance(statement, ast.Rule):
            by_label.setdefault(statement.label, []).append(statement)
    for rules in by_label.values():
        for earlier, later in itertools.pairwise(rules):
            if earlier.guard is None:
                state.warn(
                    f"rule for '{later.label}' can never apply: the rule before it has no guard",
                    later.span,
                    f"see {earlier.span}",
                )
                break
