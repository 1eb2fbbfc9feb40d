"""The seed: a shape from the catalogue with constant arguments, or a mesh file read now (so a
missing, malformed or open file is an error at its line), whose face labels are then matched
with the rules."""

from __future__ import annotations

import difflib
import re
from collections.abc import Sequence
from pathlib import Path

from facelsys.compiler import ast
from facelsys.compiler.check.expressions import Expressions
from facelsys.compiler.check.state import State
from facelsys.compiler.diagnostics import (
    FlsysImportError,
    FlsysNameError,
    FlsysTypeError,
    FlsysValueError,
    did_you_mean,
)
from facelsys.lang.catalogue import SeedFileError


class Seeds:
    def __init__(self, state: State, expressions: Expressions, read_seed_mesh: bool) -> None:
        self.state = state
        self.expressions = expressions
        self.read_seed_mesh = read_seed_mesh

    def seed(self, s: ast.SeedShape | ast.SeedMesh) -> None:
        state, symbols = self.state, self.state.symbols
        if symbols.seed is not None:
            state.error(
                FlsysNameError,
                "the program has two seed lines",
                s.span,
                f"the first is at {symbols.seed.span}",
            )
            return
        symbols.seed = s
        if isinstance(s, ast.SeedMesh):
            if self.read_seed_mesh:
                self._mesh(s)
            return
        values = [self.expressions.constant(a, "a seed argument") for a in s.args]  # in any case
        seeds = state.catalogue.seeds
        if s.name not in seeds:
            state.error(
                FlsysNameError,
                f"unknown seed '{s.name}'",
                s.span,
                did_you_mean(s.name, seeds) or f"seeds: {', '.join(seeds)}",
            )
            return
        params = seeds[s.name].params
        if len(s.args) > len(params):
            state.error(
                FlsysTypeError,
                f"seed {s.name} takes at most {len(params)} arguments "
                f"({', '.join(params) or 'none'}), got {len(s.args)}",
                s.span,
            )
            return
        if all(v is not None for v in values):
            args = tuple(float(v) for v in values)  # type: ignore[arg-type]
            problem = state.catalogue.check_seed(s.name, args)
            if problem:
                state.error(FlsysValueError, problem, s.span)
            symbols.seed_args = args

    def _mesh(self, s: ast.SeedMesh) -> None:
        """Read the seed mesh (relative to the rule file's folder) for its labels."""
        files = self.state.catalogue.seed_files
        folder = Path(s.span.file).parent
        path = folder / s.path
        try:
            self.state.seed_labels = files.labels(path)
        except OSError as error:
            formats = files.formats
            nearby = [
                p.name for p in _listing(path.parent) if p.suffix.lstrip(".").lower() in formats
            ]
            hint = did_you_mean(Path(s.path).name, nearby) or (
                f"the path is relative to the rule file's folder ({folder})"
            )
            reason = error.strerror or str(error)
            self.state.error(
                FlsysImportError, f"cannot read seed mesh {path}: {reason}", s.span, hint
            )
        except SeedFileError as error:
            what, _, details = str(error).partition("\n")
            self.state.error(FlsysValueError, f"seed mesh {what}", s.span, details.strip() or None)

    def labels_without_rules(self, statements: Sequence[ast.Statement]) -> set[str]:
        """The labels of rules that find no face, when the seed mesh's faces carry labels no
        rule rewrites: most likely the file and the program spell a label differently. Warns
        with both sets and the nearest seed label for each; returns the rules' labels."""
        state = self.state
        seed, seed_labels = state.symbols.seed, state.seed_labels
        if seed_labels is None or not isinstance(seed, ast.SeedMesh):
            return set()
        labels = state.symbols.labels
        ruled = [s.label for s in statements if isinstance(s, ast.Rule) and s.label in labels]
        # Labels some face can carry: the file's, painted ones, what global steps make, and
        # what rules of those labels make, and so on.
        reachable = set(seed_labels) | {n for n, info in labels.items() if info.painted}
        reachable |= state.makes.get(None, set())
        frontier = list(reachable)
        while frontier:
            for made in state.makes.get(frontier.pop(), set()) - reachable:
                reachable.add(made)
                frontier.append(made)
        idle = [name for name in dict.fromkeys(ruled) if name not in reachable]
        unruled = [name for name in seed_labels if name not in ruled]
        if not idle or not unruled:
            return set()
        # The likeliest intended name is one the program does not even declare.
        candidates = [name for name in unruled if name not in labels] or unruled
        guesses = [f"rule {_nearest(name, candidates)} for rule {name}" for name in idle]
        unnamed = all(re.fullmatch(r"L\d+", name) for name in unruled)
        hint = (
            f"the file names no labels (STL has none): paint the faces, e.g. paint {idle[0]}"
            if unnamed
            else f"did you mean {', '.join(guesses)}? (or paint the faces: paint {idle[0]} "
            "where ...)"
        )
        state.warn(
            f"seed mesh {seed.path}: its faces carry {', '.join(unruled)} (no rule), none "
            f"carries {', '.join(idle)}, and no paint line, global step or rule that can find a "
            "face makes them: the rules find no face",
            seed.span,
            hint,
        )
        return set(idle)


def _nearest(name: str, choices: list[str]) -> str:
    """The choice most like `name`, however unlike (case ignored)."""
    lowered = {choice.lower(): choice for choice in choices}
    return lowered[difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=0.0)[0]]


def _listing(folder: Path) -> list[Path]:
    try:
        return sorted(folder.iterdir())
    except OSError:
        return []
