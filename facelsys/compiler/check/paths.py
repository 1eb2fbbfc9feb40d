"""Paint lines that name faces by path (`paint Roof at 2 on 3/top/sides.1`): the generation
they apply after, the shape of each path, their roles (against what the program's operators
and schemes can make by then) and how many faces they name, before any is expanded.

The checker knows every operator and scheme a program applies, so a role none of them has is
an error; whether a face with a known role's path exists at that generation only a run can
tell, so the run warns, located at the line, when a path names no face.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from facelsys.base.limits import MAX_GENERATIONS
from facelsys.compiler import ast
from facelsys.compiler.check.expressions import Scope
from facelsys.compiler.check.labels import Labels
from facelsys.compiler.check.state import State
from facelsys.compiler.diagnostics import FlsysNameError, FlsysValueError, did_you_mean
from facelsys.compiler.paths import (
    MAX_PAINT_PATHS,
    MAX_PATH_CHARACTERS,
    MAX_PATH_SEGMENTS,
    PathList,
    atoms,
    canonical,
    check_shape,
    expand,
    measure,
)
from facelsys.lang.semantics import Context

# A path paint's label arguments see the faces at that generation (geometry, gen, rand()).
AT_GENERATION = Scope(contexts=frozenset((Context.FACE, Context.GENERATION)))


class PathPaints:
    def __init__(self, state: State, labels: Labels) -> None:
        self.state = state
        self.labels = labels
        self.count = 0  # paths named so far, over all lines

    def check(self, statements: Sequence[ast.Statement]) -> None:
        """Every path paint line, once the generation count and the steps are known."""
        paints = [s for s in statements if isinstance(s, ast.PathPaint)]
        if not paints:
            return
        roles = _roles(self.state, statements)
        for s in paints:
            self._paint(s, roles)

    def _paint(self, s: ast.PathPaint, roles: dict[int | str, set[str]] | None) -> None:
        state = self.state
        info = self.labels.reference(s.label, AT_GENERATION)
        if info is not None:
            info.painted = True
        generations = state.symbols.generations
        at: int | str = "final"
        late = False  # after the file's last generation: applies only if a run goes on
        if s.at != "final":
            assert isinstance(s.at, float)
            at = state.whole(
                s.at,
                s.at_span,
                "at",
                0,
                MAX_GENERATIONS,
                f"no run has more than {MAX_GENERATIONS:,} generations",
            )
            if at != s.at:
                return
            late = at > generations
            if late:  # like an `at N` block past the end (e.g. `generations` lowered later)
                state.warn(
                    f"paint at {at} never applies: the program has {generations} generations",
                    s.at_span,
                    f"facelsys run -n {at + 1} (or more) applies it",
                )
        paths = s.paths
        assert isinstance(paths, PathList)  # the parser read it
        shape = check_shape(paths)
        if shape:
            state.symbols.errors.extend(shape)
            return
        if roles is not None and not late and self._unknown_roles(paths, roles, at):
            return
        count, characters, segments = measure(paths)
        self.count += count
        if segments > MAX_PATH_SEGMENTS:
            state.error(
                FlsysValueError,
                f"a path of more than {MAX_PATH_SEGMENTS:,} segments",
                s.span,
                "no run makes faces that deep (each segment is one rewrite of the face)",
            )
            return
        if self.count > MAX_PAINT_PATHS or characters > MAX_PATH_CHARACTERS:
            state.error(
                FlsysValueError,
                f"the paint lines name more than {MAX_PAINT_PATHS:,} faces, or paths of more "
                f"than {MAX_PATH_CHARACTERS >> 20} MiB",
                s.span,
                "name fewer faces, or give them a label with a rule",
            )
            return
        state.symbols.paint_paths[id(s)] = (at, canonical(expand(paths)))

    def _unknown_roles(
        self, paths: PathList, roles: dict[int | str, set[str]], at: int | str
    ) -> bool:
        known = roles[at]
        unknown = [a for a in atoms(paths) if a.role is not None and a.role not in known]
        for atom in unknown[:10]:
            assert atom.role is not None
            when = "by the end" if at == "final" else f"by generation {at}"
            hint = did_you_mean(atom.role, known) or (
                f"roles made {when}: {', '.join(sorted(known))}" if known else None
            )
            self.state.error(
                FlsysNameError,
                f"no operator or scheme of the program makes faces of role '{atom.role}' {when}",
                paths.where.span(atom.offset, len(atom.role)),
                hint,
            )
        return bool(unknown)


def _roles(state: State, statements: Sequence[ast.Statement]) -> dict[int | str, set[str]] | None:
    """The roles whose faces can exist after each generation (and "final"); None when the
    program names an operator or scheme the catalogue has not (that is an error already)."""
    catalogue = state.catalogue
    generations = state.symbols.generations
    from_rules: set[str] = set()
    actions: list[ast.Action] = [
        a.action for s in statements if isinstance(s, ast.Rule) for a in s.alternatives
    ]
    while actions:
        action = actions.pop()
        spec = catalogue.operators.get(action.operator)
        if spec is None:
            return None
        from_rules |= {role.name for role in spec.roles if not role.gathers}
        actions += [out.target for out in action.outputs if isinstance(out.target, ast.Action)]
    by_step: dict[int | str, set[str]] = {}
    for s in statements:
        if not isinstance(s, ast.Step):
            continue
        when: int | str = "final" if s.when == "finally" else 1 if s.when == "each" else 0
        if s.when == "at":
            generation = s.generation
            if generation is None or not math.isfinite(generation):
                continue  # `at 1e310`: an error of the step's own (`Steps.step`)
            when = int(generation)
        for item in s.items:
            if isinstance(item, ast.SchemeCall):
                spec = catalogue.schemes.get(item.name)
                if spec is None:
                    return None
                by_step.setdefault(when, set()).update(role.name for role in spec.roles)
    roles: dict[int | str, set[str]] = {0: set()}
    made = set(from_rules) if generations else set()
    for generation in range(1, generations + 1):
        made |= by_step.get(generation, set()) | by_step.get(1, set())
        roles[generation] = set(made)
    roles["final"] = made | by_step.get("final", set())
    if generations:
        roles["final"] |= from_rules
    return roles
