"""Pass 2: names and types. Finds every semantic error it can in one walk, with spans.

Labels, params, operators, schemes, roles and parameters are resolved against the declarations
and the registries; expressions are typed (number or truth value) in the scope they appear in;
constant values (params, topology-shaping operator arguments, seed arguments) are folded and
range-checked. The result, `Symbols`, is what lowering needs; warnings ride along.
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from facelsys.base.colours import parse_hex_color
from facelsys.base.errors import MeshFormatError
from facelsys.base.limits import MAX_GENERATIONS, MAX_TIMES
from facelsys.compiler import ast
from facelsys.compiler.diagnostics import (
    FlsysError,
    FlsysImportError,
    FlsysNameError,
    FlsysTypeError,
    FlsysValueError,
    FlsysWarning,
    Span,
    did_you_mean,
)
from facelsys.core.seeds import SEEDS, check_seed_args
from facelsys.core.validate import MeshValidityError
from facelsys.io import FORMATS, load_mesh
from facelsys.lang import semantics
from facelsys.ops import OPERATORS
from facelsys.ops.registry import ParamSpec
from facelsys.schemes.specs import SCHEMES

NUMBER, BOOL = "number", "truth value"
FACE_QUERIES = {"size", "area", "degree"}
VECTOR_QUERIES = {"normal", "center"}
# name: (fewest, most arguments); what they compute is `facelsys.runtime.evaluate`'s
FUNCTIONS: dict[str, tuple[int, int | None]] = {
    "min": (2, None),
    "max": (2, None),
    "abs": (1, 1),
    "sqrt": (1, 1),
    "sin": (1, 1),
    "cos": (1, 1),
}
# The largest whole number every smaller one is exact below (2^53): `random` and `start`.
EXACT_WHOLE = 2**53
COMPARISONS = {"<", "<=", ">", ">=", "==", "!="}


@dataclass
class LabelInfo:
    index: int
    name: str
    arity: int
    color: tuple[int, int, int] | None
    span: Span
    painted: bool = False
    produced: bool = False
    has_rule: bool = False


@dataclass
class Symbols:
    """What the checker resolved: declarations, folded constants, and findings."""

    labels: dict[str, LabelInfo] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    param_ranges: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)
    seed: ast.SeedShape | ast.SeedMesh | None = None
    seed_args: tuple[float, ...] = ()
    generations: int = 1
    random_seed: int = 0
    errors: list[FlsysError] = field(default_factory=list)
    warnings: list[FlsysWarning] = field(default_factory=list)


@dataclass(frozen=True)
class Scope:
    """Which names an expression may use where it stands."""

    formals: tuple[str, ...] = ()
    per_face: bool = True  # size, area, normal, ... (False: constants only)
    roles: bool = False  # i, n: inside a role's output
    paint: bool = False  # face: the seed face index, in paint lines
    neighbours: bool = True
    generation: bool = True


CONSTANT = Scope(per_face=False, neighbours=False, generation=False)


class Checker:
    """Walks the modules (imports first, the main file last) and fills `Symbols`."""

    def __init__(
        self, defines: dict[str, float] | None = None, read_seed_mesh: bool = True
    ) -> None:
        self.symbols = Symbols()
        self.defines = dict(defines or {})
        self.read_seed_mesh = read_seed_mesh
        self.seed_labels: dict[str, int] | None = None  # faces per label of a seed mesh file
        self.rules_placed: set[float | None] = set()  # `at` generations (None: `each`)
        self.unvalued: set[str] = set()  # params declared with a value that has an error
        # Folded values by (formals, node id), so each node is folded once, bottom-up:
        # checking a node checks (and folds) its parts first. Cleared when a param is added.
        self.folded: dict[tuple[str, ...], dict[int, float | None]] = {}
        self.visible: dict[tuple[str, ...], dict[str, float]] = {}  # params not shadowed
        # Labels each rule's label makes (None: made by a global step, whatever the seed):
        # which rules can ever find a face of a seed mesh.
        self.makes: dict[str | None, set[str]] = {}
        self.producer: str | None = None  # the label of the rule being checked

    # -- reporting ---------------------------------------------------------------------
    def error(self, kind: type[FlsysError], message: str, span: Span, hint: str | None = None):
        self.symbols.errors.append(kind(message, span, hint))

    def warn(self, message: str, span: Span | None, hint: str | None = None) -> None:
        self.symbols.warnings.append(FlsysWarning(message, span, hint))

    # -- entry -------------------------------------------------------------------------
    def check(self, modules: Sequence[ast.Module]) -> Symbols:
        statements = [s for m in modules for s in m.statements]
        for module in modules:
            self.symbols.warnings.extend(module.warnings)
        # Declarations first, so rules may use labels declared below them.
        for statement in statements:
            if isinstance(statement, ast.LabelDecl):
                self._label_decl(statement)
        for statement in statements:
            if isinstance(statement, ast.ParamDecl):
                self._param_decl(statement)
        self._check_defines(modules)
        for statement in statements:
            self._statement(statement)
        self._finish(statements)
        return self.symbols

    def _check_defines(self, modules: Sequence[ast.Module]) -> None:
        """Every -D must name a declared param (its value was taken at the declaration)."""
        for name in self.defines:
            if name not in self.symbols.params and name not in self.unvalued:
                declared = ", ".join(sorted(self.symbols.params))
                hint = did_you_mean(name, self.symbols.params) or (
                    f"its params: {declared}" if declared else "it declares no params"
                )
                # The mistake is on the command line, not at any line of the file.
                span = Span("<command line>", 1, 1, 1, 1)
                self.error(
                    FlsysNameError, f"-D {name}: the program has no param '{name}'", span, hint
                )

    def _statement(self, s: ast.Statement) -> None:
        if isinstance(s, ast.SeedShape | ast.SeedMesh):
            self._seed(s)
        elif isinstance(s, ast.Generations):
            self.symbols.generations = self._whole(
                s.count,
                s.span,
                "generations",
                0,
                MAX_GENERATIONS,
                f"at most {MAX_GENERATIONS:,}: a program that grows meets the face budget "
                "long before, one that does not gains nothing from more",
            )
        elif isinstance(s, ast.RandomSeed):
            self.symbols.random_seed = self._whole(
                s.value, s.span, "random", 0, EXACT_WHOLE, "whole numbers are exact up to 2^53"
            )
        elif isinstance(s, ast.Paint):
            info = self._label_ref(s.label, Scope(paint=True, neighbours=False, generation=False))
            if info is not None:
                info.painted = True
            if s.where is not None:
                self._expect(
                    s.where,
                    BOOL,
                    Scope(paint=True, neighbours=False, generation=False),
                    "a paint condition",
                )
        elif isinstance(s, ast.Rule):
            self._rule(s)
        elif isinstance(s, ast.Step):
            self._step(s)

    # -- declarations ------------------------------------------------------------------
    def _label_decl(self, s: ast.LabelDecl) -> None:
        labels = self.symbols.labels
        twice = s.name in labels
        if twice:
            first = labels[s.name].span
            self.error(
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
                self.error(
                    FlsysValueError,
                    f"colour {s.color} is not of the form #rrggbb",
                    s.span,
                    "a comment after a label starts with '# ' (a space)",
                )
        if len(set(s.params)) != len(s.params):
            self.error(FlsysNameError, f"label '{s.name}' repeats a parameter name", s.span)
        if not twice:  # the first declaration stands
            labels[s.name] = LabelInfo(len(labels), s.name, len(s.params), color, s.span)

    def _param_decl(self, s: ast.ParamDecl) -> None:
        self.folded.clear()  # values folded so far saw fewer params
        self.visible.clear()
        # The value and range are checked even when the name is wrong: mistakes of their own.
        value = self._constant(s.value, "a param value")
        low = self._constant(s.low, "a range bound") if s.low is not None else None
        high = self._constant(s.high, "a range bound") if s.high is not None else None
        if s.name in self.symbols.params or s.name in self.unvalued:
            self.error(FlsysNameError, f"param '{s.name}' is declared twice", s.span)
            return
        if s.name in FACE_QUERIES | VECTOR_QUERIES | {"gen", "i", "n", "face"}:
            self.error(
                FlsysNameError, f"'{s.name}' is a per-face query and cannot be a param", s.span
            )
            return
        if s.name in self.defines:  # -D overrides here, so params derived from it follow
            override = float(self.defines[s.name])
            if not math.isfinite(override):
                self.error(
                    FlsysValueError, f"-D {s.name}={override} is not a finite number", s.span
                )
            elif (low is not None and override < low) or (high is not None and override > high):
                self.error(
                    FlsysValueError,
                    f"-D {s.name}={override:g} is outside the param's range {low:g}..{high:g}",
                    s.span,
                )
            else:
                value = override
        if value is None:  # its error is reported; its uses are not errors of their own
            self.unvalued.add(s.name)
            return
        if low is not None and high is not None:
            if low > high:
                self.error(
                    FlsysValueError, f"param '{s.name}': range {low:g}..{high:g} is empty", s.span
                )
            elif not low <= value <= high:
                self.error(
                    FlsysValueError,
                    f"param '{s.name}' = {value:g} is outside its range {low:g}..{high:g}",
                    s.span,
                )
        self.symbols.params[s.name] = value
        self.symbols.param_ranges[s.name] = (low, high)

    def _seed(self, s: ast.SeedShape | ast.SeedMesh) -> None:
        if self.symbols.seed is not None:
            self.error(
                FlsysNameError,
                "the program has two seed lines",
                s.span,
                f"the first is at {self.symbols.seed.span}",
            )
            return
        self.symbols.seed = s
        if isinstance(s, ast.SeedMesh):
            if self.read_seed_mesh:
                self._seed_mesh(s)
            return
        values = [self._constant(a, "a seed argument") for a in s.args]  # in any case
        if s.name not in SEEDS:
            self.error(
                FlsysNameError,
                f"unknown seed '{s.name}'",
                s.span,
                did_you_mean(s.name, SEEDS) or f"seeds: {', '.join(SEEDS)}",
            )
            return
        spec = SEEDS[s.name]
        if len(s.args) > len(spec.params):
            self.error(
                FlsysTypeError,
                f"seed {s.name} takes at most {len(spec.params)} arguments "
                f"({', '.join(spec.params) or 'none'}), got {len(s.args)}",
                s.span,
            )
            return
        if all(v is not None for v in values):
            args = tuple(float(v) for v in values)  # type: ignore[arg-type]
            problem = check_seed_args(s.name, args)
            if problem:
                self.error(FlsysValueError, problem, s.span)
            self.symbols.seed_args = args

    def _seed_mesh(self, s: ast.SeedMesh) -> None:
        """Read the seed mesh (relative to the rule file's folder) now, so a missing, malformed
        or open file is an error at its line, and its labels can be matched with the rules."""
        folder = Path(s.span.file).parent
        path = folder / s.path
        try:
            mesh = load_mesh(path)
        except OSError as error:
            nearby = [
                p.name for p in _listing(path.parent) if p.suffix.lstrip(".").lower() in FORMATS
            ]
            hint = did_you_mean(Path(s.path).name, nearby) or (
                f"the path is relative to the rule file's folder ({folder})"
            )
            reason = error.strerror or str(error)
            self.error(FlsysImportError, f"cannot read seed mesh {path}: {reason}", s.span, hint)
        except (MeshFormatError, MeshValidityError) as error:
            what, _, details = str(error).partition("\n")
            self.error(
                FlsysValueError,
                f"seed mesh {what}",
                s.span,
                details.strip() or None,
            )
        else:
            self.seed_labels = mesh.label_counts()

    # -- rules -------------------------------------------------------------------------
    def _rule(self, s: ast.Rule) -> None:
        info = self._label_name(s.label, s.label_span)
        if info is not None:
            info.has_rule = True
            if s.params and len(s.params) != info.arity:
                self.error(
                    FlsysTypeError,
                    f"label '{s.label}' has {info.arity} parameter"
                    f"{'s' if info.arity != 1 else ''}, the rule names {len(s.params)}",
                    s.label_span,
                )
            elif info.arity and not s.params:
                self.error(
                    FlsysTypeError,
                    f"label '{s.label}' has parameters: write rule {s.label}("
                    + ", ".join(f"p{k}" for k in range(info.arity))
                    + ") -> ...",
                    s.label_span,
                )
        scope = Scope(formals=s.params)
        checked = s.guard is not None and self._expect(s.guard, BOOL, scope, "a rule guard")
        if checked and s.guard is not None and "gen" not in s.params:
            self._gen_never_holds(s.guard)
        weights = [a.weight for a in s.alternatives]
        if len(s.alternatives) > 1 or weights[0] is not None:
            if any(w is None for w in weights):
                self.error(
                    FlsysValueError,
                    "every alternative of a stochastic rule needs a weight like 30%",
                    s.span,
                )
            else:
                total = sum(w for w in weights if w is not None)
                if abs(total - 100.0) > 1e-9:
                    self.error(
                        FlsysValueError,
                        f"the alternatives' weights add up to {total:g}%, not 100%",
                        s.span,
                        "make the percentages sum to 100",
                    )
        self.producer = s.label
        try:
            for alternative in s.alternatives:
                self._action(alternative.action, scope)
        finally:
            self.producer = None

    def _seed_labels_without_rules(self, statements: Sequence[ast.Statement]) -> set[str]:
        """The labels of rules that find no face, when the seed mesh's faces carry labels no
        rule rewrites: most likely the file and the program spell a label differently. Warns
        with both sets and the nearest seed label for each; returns the rules' labels."""
        if self.seed_labels is None or not isinstance(self.symbols.seed, ast.SeedMesh):
            return set()
        labels = self.symbols.labels
        ruled = [s.label for s in statements if isinstance(s, ast.Rule) and s.label in labels]
        # Labels some face can carry: the file's, painted ones, what global steps make, and
        # what rules of those labels make, and so on.
        reachable = set(self.seed_labels) | {n for n, info in labels.items() if info.painted}
        reachable |= self.makes.get(None, set())
        frontier = list(reachable)
        while frontier:
            for made in self.makes.get(frontier.pop(), set()) - reachable:
                reachable.add(made)
                frontier.append(made)
        idle = [name for name in dict.fromkeys(ruled) if name not in reachable]
        unruled = [name for name in self.seed_labels if name not in ruled]
        if not idle or not unruled:
            return set()
        # The likeliest intended name is one the program does not even declare.
        candidates = [name for name in unruled if name not in labels] or unruled
        guesses = [f"rule {_nearest(name, candidates)} for rule {name}" for name in idle]
        seed = self.symbols.seed
        unnamed = all(re.fullmatch(r"L\d+", name) for name in unruled)
        hint = (
            f"the file names no labels (STL has none): paint the faces, e.g. paint {idle[0]}"
            if unnamed
            else f"did you mean {', '.join(guesses)}? (or paint the faces: paint {idle[0]} "
            "where ...)"
        )
        self.warn(
            f"seed mesh {seed.path}: its faces carry {', '.join(unruled)} (no rule), none "
            f"carries {', '.join(idle)}, and no paint line, global step or rule that can find a "
            "face makes them: the rules find no face",
            seed.span,
            hint,
        )
        return set(idle)

    def _gen_never_holds(self, e: ast.Expr) -> None:
        """Warn at each comparison of `gen` with a constant that no generation satisfies:
        rules run in generations 1, 2, ..., so `gen == 0` or `gen < 1` silently never apply."""
        if isinstance(e, ast.Unary):
            self._gen_never_holds(e.operand)
        if isinstance(e, ast.Chain):
            for operand in e.operands:
                self._gen_never_holds(operand)
        if not isinstance(e, ast.Binary):
            return
        if e.op not in COMPARISONS:
            self._gen_never_holds(e.left)
            self._gen_never_holds(e.right)
            return
        if _is_gen(e.left):
            op, other, text = e.op, e.right, "gen {} {:g}"
        elif _is_gen(e.right):
            op, other, text = _MIRRORED[e.op], e.left, "{1:g} {0} gen"
        else:
            return
        try:
            value = fold(other, self.symbols.params)
        except FoldError:
            return
        if value is None:
            return
        if (op == "==" and value < 1) or (op == "<" and value <= 1) or (op == "<=" and value < 1):
            self.warn(
                f"{text.format(e.op, value)} never holds: gen is 1 in the first generation",
                e.span,
                "gen counts the generations from 1 (the first generation's rules see gen == 1)",
            )

    def _action(self, a: ast.Action, scope: Scope) -> None:
        spec = OPERATORS.get(a.operator)
        if spec is None:
            hint = did_you_mean(a.operator, OPERATORS) or (
                f"'{a.operator}' is a global scheme: use it in each/at/finally"
                if a.operator in SCHEMES
                else f"operators: {', '.join(OPERATORS)}"
            )
            self.error(FlsysNameError, f"unknown operator '{a.operator}'", a.name_span, hint)
            # Its parameters and roles are unknown, but not what they are given: a mistake
            # there is a mistake of its own.
            self._args(a.operator, a.args, None, scope)
            self._outputs(a.operator, a.outputs, None, scope)
            return
        self._args(a.operator, a.args, {p.name: p for p in spec.params}, scope)
        self._outputs(a.operator, a.outputs, [r.name for r in spec.roles], scope)

    def _args(
        self,
        owner: str,
        args: Sequence[ast.NamedArg],
        params: dict[str, ParamSpec] | None,
        scope: Scope,
    ) -> None:
        """Check named arguments against `params` (None: the owner is unknown, so only the
        values are checked)."""
        seen: set[str] = set()
        for arg in args:
            spec = None if params is None else params.get(arg.name)
            if params is not None and arg.name in seen:
                self.error(FlsysNameError, f"{owner}: parameter '{arg.name}' given twice", arg.span)
            elif params is not None and spec is None:
                self.error(
                    FlsysNameError,
                    f"{owner} has no parameter '{arg.name}'",
                    arg.span,
                    did_you_mean(arg.name, params) or f"parameters: {', '.join(params) or 'none'}",
                )
            seen.add(arg.name)
            if spec is None:  # no parameter to check it by: the value on its own
                self._any_value(arg.value, scope)
                continue
            wanted = BOOL if spec.kind == "bool" else NUMBER
            arg_scope = (
                scope
                if spec.per_face
                else Scope(
                    formals=scope.formals, per_face=False, neighbours=False, generation=False
                )
            )
            if self._expect(arg.value, wanted, arg_scope, f"parameter '{arg.name}'") is None:
                continue
            value = self._try_constant(arg.value, arg_scope)
            if value is not None and wanted == NUMBER:
                self._in_range(owner, spec, value, arg.span)

    def _in_range(self, owner: str, spec: ParamSpec, value: float, span: Span) -> None:
        below = value <= spec.low if spec.low_open else value < spec.low
        above = value >= spec.high if spec.high_open else value > spec.high
        if below or above or not math.isfinite(value):
            self.error(
                FlsysValueError,
                f"{owner}: parameter '{spec.name}' = {value:g} is outside its range "
                f"{spec.range_text()}",
                span,
            )
        elif spec.integer and value != round(value):
            self.error(
                FlsysValueError, f"{owner}: parameter '{spec.name}' must be a whole number", span
            )

    def _outputs(
        self, owner: str, outputs: Sequence[ast.Output], roles: list[str] | None, scope: Scope
    ) -> None:
        """Check role outputs against `roles` (None: the owner is unknown, so only what the
        roles are given is checked). A role given twice or unknown still has its output
        checked: a misspelt label there is a mistake of its own."""
        seen: set[str] = set()
        role_scope = Scope(formals=scope.formals, roles=True)
        for out in outputs:
            if roles is not None and out.role in seen:
                self.error(FlsysNameError, f"{owner}: role '{out.role}' given twice", out.span)
            elif roles is not None and out.role not in roles:
                self.error(
                    FlsysNameError,
                    f"{owner} has no role '{out.role}'",
                    out.span,
                    did_you_mean(out.role, roles) or f"roles: {', '.join(roles) or 'none'}",
                )
            seen.add(out.role)
            target = out.target
            if isinstance(target, ast.Action):
                self._action(target, role_scope)
            elif isinstance(target, ast.LabelList):
                if not target.labels:
                    self.error(
                        FlsysValueError,
                        "a modulus list needs at least one label",
                        target.span,
                        "write [A] or just A for a single label",
                    )
                for ref in target.labels:
                    self._produced(ref, role_scope)
                if isinstance(target.start, float) and (
                    not math.isfinite(target.start)
                    or target.start != round(target.start)
                    or target.start > EXACT_WHOLE
                ):
                    self.error(
                        FlsysValueError,
                        "start must be a whole number or random",
                        target.span,
                        f"a whole number from 0 to {EXACT_WHOLE} (2^53)",
                    )
            else:
                self._produced(target, role_scope)

    def _produced(self, ref: ast.LabelRef, scope: Scope) -> None:
        info = self._label_ref(ref, scope)
        if info is not None:
            info.produced = True
            self.makes.setdefault(self.producer, set()).add(info.name)

    def _label_name(self, name: str, span: Span) -> LabelInfo | None:
        info = self.symbols.labels.get(name)
        if info is None:
            if name in OPERATORS:
                hint = f"'{name}' is an operator: write {name}() {{ ... }} to apply it here"
            else:
                hint = (
                    did_you_mean(name, self.symbols.labels) or f"declare it: label {name} #rrggbb"
                )
            self.error(FlsysNameError, f"unknown label '{name}'", span, hint)
        return info

    def _label_ref(self, ref: ast.LabelRef, scope: Scope) -> LabelInfo | None:
        info = self._label_name(ref.name, ref.span)
        if info is None:
            for arg in ref.args:  # its arity is unknown, its arguments' mistakes are not
                self._expect(arg, NUMBER, scope, "a label argument")
            return None
        if len(ref.args) != info.arity:
            self.error(
                FlsysTypeError,
                f"label '{ref.name}' takes {info.arity} argument"
                f"{'s' if info.arity != 1 else ''}, got {len(ref.args)}",
                ref.span,
            )
        for arg in ref.args:
            self._expect(arg, NUMBER, scope, "a label argument")
        return info

    # -- steps -------------------------------------------------------------------------
    def _step(self, s: ast.Step) -> None:
        if s.when == "at":
            assert s.generation is not None
            self._whole(s.generation, s.span, "at", 1)
        placed = False
        for item in s.items:
            if isinstance(item, ast.RulesMarker):
                if s.when == "finally":
                    self.error(FlsysNameError, "'rules' cannot run in finally", item.span)
                elif placed or s.generation in self.rules_placed:  # blocks of one kind merge
                    self.error(
                        FlsysValueError,
                        "'rules' placed twice for one generation",
                        item.span,
                        "the face rules run once a generation: keep one 'rules'",
                    )
                placed = True
                self.rules_placed.add(s.generation)
                continue
            spec = SCHEMES.get(item.name)
            if spec is None:
                hint = did_you_mean(item.name, SCHEMES) or (
                    f"'{item.name}' is a face operator: use it in a rule"
                    if item.name in OPERATORS
                    else f"schemes: {', '.join(SCHEMES)}"
                )
                self.error(FlsysNameError, f"unknown scheme '{item.name}'", item.name_span, hint)
            params = None if spec is None else {p.name: p for p in spec.params}
            self._args(item.name, item.args, params, CONSTANT)
            for out in item.outputs:
                if isinstance(out.target, ast.Action):
                    self.error(
                        FlsysTypeError,
                        "a scheme's role takes labels, not an operator",
                        out.target.span,
                        "give the faces a label and write a rule for it",
                    )
                    # What the operator is given is checked still, not the operator.
                    self._args(out.target.operator, out.target.args, None, Scope())
                    self._outputs(out.target.operator, out.target.outputs, None, Scope())
            self._outputs(
                item.name,
                [o for o in item.outputs if not isinstance(o.target, ast.Action)],
                None if spec is None else [r.name for r in spec.roles],
                Scope(neighbours=False),
            )
            self._whole(
                item.times,
                item.span,
                "times",
                1,
                MAX_TIMES,
                f"a step repeats at most {MAX_TIMES:,} times in one generation",
            )

    # -- expressions -------------------------------------------------------------------
    def _expect(self, e: ast.Expr, wanted: str, scope: Scope, what: str) -> str | None:
        got = self._type(e, scope)
        if got is not None:
            reported = len(self.symbols.errors)
            self._try_constant(e, scope)  # finds 1/0, sqrt(-1), 10^1000 in any part
            if len(self.symbols.errors) > reported:
                return None
        if got is not None and got != wanted:
            self.error(
                FlsysTypeError,
                f"{what} must be a {wanted}, got a {got}",
                e.span,
                "compare it, e.g. x > 0" if wanted == BOOL else None,
            )
            return None
        return got

    def _any_value(self, e: ast.Expr, scope: Scope) -> None:
        """Check an expression whose wanted type is not known (the value of an unknown
        operator's or parameter's argument): its names, functions and constants."""
        if self._type(e, scope) is not None:
            self._try_constant(e, scope)

    def _type(self, e: ast.Expr, scope: Scope) -> str | None:
        if isinstance(e, ast.Number):
            return NUMBER
        if isinstance(e, ast.Bool):
            return BOOL
        if isinstance(e, ast.Name):
            return self._name_type(e, scope)
        if isinstance(e, ast.Member):
            if e.base not in VECTOR_QUERIES or e.field not in ("x", "y", "z"):
                self.error(
                    FlsysNameError,
                    f"unknown query '{e.base}.{e.field}'",
                    e.span,
                    "queries: normal.x/y/z, center.x/y/z",
                )
                return None
            if not scope.per_face:
                self.error(
                    FlsysTypeError,
                    f"'{e.base}.{e.field}' is per face; a constant is needed here",
                    e.span,
                )
                return None
            return NUMBER
        if isinstance(e, ast.AnyNeighbour):
            known = self._label_name(e.label, e.span)
            if not scope.neighbours:
                self.error(FlsysTypeError, "neighbour context is not available here", e.span)
                return None
            return BOOL if known else None
        if isinstance(e, ast.Call):
            return self._call_type(e, scope)
        if isinstance(e, ast.Unary):
            wanted = BOOL if e.op == "not" else NUMBER
            return (
                wanted if self._expect(e.operand, wanted, scope, f"the operand of {e.op}") else None
            )
        if isinstance(e, ast.Binary):
            if e.op in ("and", "or"):
                left = self._expect(e.left, BOOL, scope, f"the left side of {e.op}")
                right = self._expect(e.right, BOOL, scope, f"the right side of {e.op}")
                return BOOL if left and right else None
            left = self._expect(e.left, NUMBER, scope, f"the left side of {e.op}")
            right = self._expect(e.right, NUMBER, scope, f"the right side of {e.op}")
            if not (left and right):
                return None
            return BOOL if e.op in COMPARISONS else NUMBER
        if isinstance(e, ast.Chain):
            logical = e.ops[0] in ("and", "or")
            wanted = BOOL if logical else NUMBER
            ok = True
            for k, operand in enumerate(e.operands):
                side = (
                    f"the left side of {e.ops[0]}"
                    if k == 0
                    else f"the right side of {e.ops[k - 1]}"
                )
                ok = self._expect(operand, wanted, scope, side) is not None and ok
            return wanted if ok else None
        raise AssertionError(e)  # pragma: no cover

    def _name_type(self, e: ast.Name, scope: Scope) -> str | None:
        name = e.id
        if name in scope.formals:
            if scope.per_face:
                return NUMBER
            self.error(
                FlsysTypeError,
                f"rule parameter '{name}' varies per face; a constant is needed here",
                e.span,
            )
            return None
        if name in self.symbols.params or name in self.unvalued:
            return NUMBER
        if (
            (name in FACE_QUERIES and scope.per_face)
            or (name == "gen" and scope.generation)
            or (name in ("i", "n") and scope.roles)
            or (name == "face" and scope.paint)
        ):
            return NUMBER
        available = set(self.symbols.params) | set(scope.formals)
        if scope.per_face:
            available |= FACE_QUERIES
        if scope.generation:
            available.add("gen")
        if scope.roles:
            available |= {"i", "n"}
        if scope.paint:
            available.add("face")
        if name in available:
            return NUMBER
        where = {
            "i": "i and n are the role index and count, inside a role's output",
            "n": "i and n are the role index and count, inside a role's output",
            "face": "face (the seed face index) is for paint lines",
            "gen": "gen is not defined here",
        }
        if name in self.symbols.labels:
            hint = f"'{name}' is a label, not a number"
        elif name in FACE_QUERIES and not scope.per_face:
            hint = f"'{name}' is per face; a constant is needed here"
        else:
            hint = where.get(name) or did_you_mean(name, available | set(FUNCTIONS))
        self.error(FlsysNameError, f"unknown name '{name}'", e.span, hint)
        return None

    def _call_type(self, e: ast.Call, scope: Scope) -> str | None:
        if e.function == "rand":
            if e.args:
                self.error(FlsysTypeError, "rand() takes no arguments", e.span)
                for a in e.args:
                    self._any_value(a, scope)
            if not scope.per_face:
                self.error(FlsysTypeError, "rand() is per face; a constant is needed here", e.span)
                return None
            return NUMBER
        if e.function == "count":
            if not scope.neighbours:
                self.error(FlsysTypeError, "neighbour context is not available here", e.span)
                if len(e.args) == 2 and isinstance(e.args[1], ast.Name):
                    self._label_name(e.args[1].id, e.args[1].span)
                return None
            if (
                len(e.args) != 2
                or not isinstance(e.args[0], ast.Name)
                or e.args[0].id != "neighbours"
                or not isinstance(e.args[1], ast.Name)
            ):
                misspelt = (
                    e.args
                    and isinstance(e.args[0], ast.Name)
                    and e.args[0].id != "neighbours"
                    and did_you_mean(e.args[0].id, ["neighbours"])
                )
                self.error(
                    FlsysTypeError, "count takes (neighbours, LABEL)", e.span, misspelt or None
                )
                return None
            return NUMBER if self._label_name(e.args[1].id, e.args[1].span) else None
        spec = FUNCTIONS.get(e.function)
        if spec is None:
            self.error(
                FlsysNameError,
                f"unknown function '{e.function}'",
                e.span,
                did_you_mean(e.function, [*FUNCTIONS, "rand", "count"]),
            )
            for a in e.args:  # a mistake inside is a mistake of its own
                self._any_value(a, scope)
            return None
        low, high = spec
        if len(e.args) < low or (high is not None and len(e.args) > high):
            count = f"{low}" if low == high else f"at least {low}"
            noun = "argument" if low == high == 1 else "arguments"
            self.error(
                FlsysTypeError, f"{e.function} takes {count} {noun}, got {len(e.args)}", e.span
            )
            for a in e.args:
                self._expect(a, NUMBER, scope, f"an argument of {e.function}")
            return None
        ok = all(self._expect(a, NUMBER, scope, f"an argument of {e.function}") for a in e.args)
        return NUMBER if ok else None

    # -- constants ---------------------------------------------------------------------
    def _constant(self, e: ast.Expr, what: str) -> float | None:
        if self._expect(e, NUMBER, CONSTANT, what) is None:
            return None
        return self._try_constant(e)

    def _try_constant(self, e: ast.Expr, scope: Scope = CONSTANT) -> float | None:
        """The value of a constant expression, None when it depends on the face (rule
        parameters shadow params of the same name)."""
        params = self.symbols.params
        if scope.formals:
            if scope.formals not in self.visible:
                self.visible[scope.formals] = {
                    k: v for k, v in params.items() if k not in scope.formals
                }
            params = self.visible[scope.formals]
        try:
            return fold(e, params, self.folded.setdefault(scope.formals, {}))
        except FoldError as error:
            self.error(
                FlsysValueError, f"cannot compute this value: {error}", error.expr.span, error.hint
            )
            return None

    def _whole(
        self,
        value: float,
        span: Span,
        what: str,
        low: int,
        high: int | None = None,
        hint: str | None = None,
    ) -> int:
        if not math.isfinite(value) or value != round(value) or value < low:
            self.error(
                FlsysValueError, f"{what} needs a whole number >= {low}, got {value:g}", span
            )
            return low
        if high is not None and value > high:
            self.error(
                FlsysValueError,
                f"{what} needs a whole number from {low} to {high}, got {value:g}",
                span,
                hint,
            )
            return low
        return int(value)

    # -- warnings ----------------------------------------------------------------------
    def _finish(self, statements: Sequence[ast.Statement]) -> None:
        if self.symbols.seed is None:
            self.error(
                FlsysNameError,
                "the program has no seed line",
                Span(statements[0].span.file if statements else "<string>", 1, 1, 1, 2),
                "start with e.g. seed cube",
            )
        painted_any = any(info.painted for info in self.symbols.labels.values())
        from_file = isinstance(self.symbols.seed, ast.SeedMesh)  # the file may carry labels
        final: list[LabelInfo] = []
        # Global schemes rewrite every face: a label without a rule is still remeshed.
        remeshed = any(
            isinstance(s, ast.Step) and s.when != "finally" and s.items for s in statements
        )
        stranded = self._seed_labels_without_rules(statements)
        for info in self.symbols.labels.values():
            if from_file and not info.painted and not info.produced:
                if self.seed_labels is None or info.name in self.seed_labels:
                    continue
                if info.name in stranded:
                    continue  # named in the seed mesh warning
            if not info.painted and not info.produced and (painted_any or info.index > 0):
                self.warn(f"label '{info.name}' is never painted or produced", info.span)
            elif not info.has_rule and info.produced and not remeshed:
                final.append(info)
        if final:  # one line for all end labels: having some is normal design
            names = ", ".join(info.name for info in final)
            self.warn(f"labels with no rule, kept as they are: {names}", final[0].span)
        late = {}
        for statement in statements:  # one warning per generation, however many blocks
            if (
                isinstance(statement, ast.Step)
                and statement.when == "at"
                and statement.generation is not None
                and statement.generation > self.symbols.generations
            ):
                late.setdefault(statement.generation, statement)
        for statement in late.values():
            if statement.generation is not None:
                self.warn(
                    f"at {statement.generation:g} never runs: the program has "
                    f"{self.symbols.generations} generations",
                    statement.span,
                    "facelsys run -n N runs more",
                )
        by_label: dict[str, list[ast.Rule]] = {}
        for statement in statements:
            if isinstance(statement, ast.Rule):
                by_label.setdefault(statement.label, []).append(statement)
        for rules in by_label.values():
            for earlier, later in itertools.pairwise(rules):
                if earlier.guard is None:
                    self.warn(
                        f"rule for '{later.label}' can never apply: the rule before it "
                        "has no guard",
                        later.span,
                        f"see {earlier.span}",
                    )
                    break


def _nearest(name: str, choices: list[str]) -> str:
    """The choice most like `name`, however unlike (case ignored)."""
    lowered = {choice.lower(): choice for choice in choices}
    return lowered[difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=0.0)[0]]


def _listing(folder: Path) -> list[Path]:
    try:
        return sorted(folder.iterdir())
    except OSError:
        return []


def _is_gen(e: ast.Expr) -> bool:
    return isinstance(e, ast.Name) and e.id == "gen"


_MIRRORED = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}


class FoldError(ValueError):
    """A constant expression with no finite real value (1/0, sqrt(-1), (-8)^0.5, 10^1000):
    the message names the operation and its operands, `hint` how to avoid it."""

    def __init__(self, message: str, expr: ast.Expr, hint: str | None = None) -> None:
        super().__init__(message)
        self.expr = expr
        self.hint = hint


def fold(
    e: ast.Expr, params: dict[str, float], memo: dict[int, float | None] | None = None
) -> float | None:
    """Evaluate a constant expression (numbers, params, arithmetic, functions); None when it
    involves a per-face value; `FoldError` at the innermost part with no finite real value.
    Every part is evaluated, so an uncomputable part is found even beside a per-face one.
    What an operation means on one number is `facelsys.runtime.evaluate`'s, the same that
    runs and predicts per-face values, so all three agree. With `memo` (values by node id,
    for these params), a part folded before is not folded again."""
    if memo is None:
        return _fold(e, params, None)
    key = id(e)
    if key not in memo:
        memo[key] = _fold(e, params, memo)
    return memo[key]


def _fold(e: ast.Expr, params: dict[str, float], memo: dict[int, float | None] | None):
    if isinstance(e, ast.Number):
        return _computed(e, "literal", e.value)
    if isinstance(e, ast.Bool):
        return 1.0 if e.value else 0.0
    if isinstance(e, ast.Name):
        return params.get(e.id)
    if isinstance(e, ast.Unary):
        inner = fold(e.operand, params, memo)
        return None if inner is None else _computed(e, "unary", e.op, inner)
    if isinstance(e, ast.Binary):
        left = fold(e.left, params, memo)
        return _fold_step(e, e.op, left, fold(e.right, params, memo))
    if isinstance(e, ast.Chain):  # left to right, as ((a op b) op c) ... would fold
        value = fold(e.operands[0], params, memo)
        for op, operand in zip(e.ops, e.operands[1:], strict=True):
            value = _fold_step(e, op, value, fold(operand, params, memo))
        return value
    if isinstance(e, ast.Call):
        values = [fold(a, params, memo) for a in e.args]
        if e.function not in FUNCTIONS or any(v is None for v in values):
            return None
        return _computed(e, "function", e.function, values)
    return None


def _fold_step(e: ast.Expr, op: str, left: float | None, right: float | None) -> float | None:
    """`left op right` folded, for `e` (a Binary, or a step of a Chain)."""
    if op == "/" and right == 0 and left is None:  # whatever the left side is
        raise FoldError(
            "this divides by zero (its divisor is 0 for every face)",
            e,
            "keep the divisor away from 0, e.g. x / max(d, 0.001)",
        )
    if left is None or right is None:
        return None
    return _computed(e, "binary", op, left, right)


def _computed(e: ast.Expr, operation: str, *operands: object) -> float:
    try:
        return getattr(semantics, operation)(*operands)
    except semantics.ExpressionError as error:
        raise FoldError(error.reason, e, error.hint) from None
