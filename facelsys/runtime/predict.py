"""Face-count prediction before any geometry, from the rules and the painted seed.

Faces are tracked as groups (label, label arguments, degree) -> count. A generation sends each
group through the first rule whose guard holds; the operator's recipe says exactly which faces
of which degree each role makes, and the role's output says their labels. Deterministic
programs get exact face, edge and vertex counts; stochastic alternatives give the expected
count and a bound (every alternative taken at once, which no run can exceed). Guards that read
geometry or neighbours, and schemes whose counts are not known yet, make the prediction
inexact: it says so and why.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from facelsys.compiler import ir
from facelsys.runtime.mesh import PolyMesh
from facelsys.runtime.ops import get_operator
from facelsys.runtime.paint import LABEL_ARGS
from facelsys.runtime.remesh import COUNTS

Group = tuple[int, tuple[float, ...], int]  # label, label args, degree


@dataclass
class Counts:
    """Faces per group, with vertex and face totals."""

    groups: dict[Group, float] = field(default_factory=lambda: defaultdict(float))
    vertices: float = 0.0

    @property
    def faces(self) -> float:
        return sum(self.groups.values())


@dataclass(frozen=True)
class GenerationCounts:
    generation: int
    faces: float
    vertices: float
    edges: float
    faces_max: float
    per_label: dict[str, float]


@dataclass(frozen=True)
class Prediction:
    rows: tuple[GenerationCounts, ...]
    exact: bool
    notes: tuple[str, ...]
    after_finally: bool = False  # the last row counts the output, after `finally`
    expected_known: bool = True  # False: a guard could not be decided; only max faces holds

    def to_dict(self) -> dict:
        return {
            "exact": self.exact,
            "notes": list(self.notes),
            "last_row_after_finally": self.after_finally,
            "expected_known": self.expected_known,
            "generations": [row.__dict__ for row in self.rows],
        }

    def table(self) -> str:
        lines = [f"{'gen':>4} {'faces':>14} {'max faces':>14} {'vertices':>14} {'edges':>14}"]
        for row in self.rows:
            faces, vertices, edges = (
                (_count(row.faces), _count(row.vertices), _count(row.edges))
                if self.expected_known or row.generation == 0
                else ("?", "?", "?")
            )
            lines.append(
                f"{row.generation:>4} {faces:>14} {_count(row.faces_max):>14} "
                f"{vertices:>14} {edges:>14}"
            )
        if self.after_finally:
            lines.append(f"(generation {self.rows[-1].generation}: after the finally steps)")
        lines.append("exact" if self.exact else "inexact: " + "; ".join(self.notes))
        return "\n".join(lines)


def _count(value: float) -> str:
    return f"{value:,.0f}" if abs(value - round(value)) < 1e-6 else f"{value:,.1f}"


class _Predictor:
    def __init__(self, program: ir.Program):
        self.program = program
        self.notes: list[str] = []
        self.guessed = False

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def static(self, e: ir.Expr, env: dict) -> float | None:
        """Value of `e` from label args, gen, i, n and degree alone; None if it needs more."""
        if isinstance(e, ir.Const):
            return e.value
        if isinstance(e, ir.LabelArg):
            return env["args"][e.index]
        if isinstance(e, ir.Query):
            return env.get(e.name)
        if isinstance(e, ir.Unary):
            v = self.static(e.operand, env)
            return None if v is None else (-v if e.op == "-" else float(not v))
        if isinstance(e, ir.Binary):
            a, b = self.static(e.left, env), self.static(e.right, env)
            if a is None or b is None:
                return None
            return _binary(e.op, a, b)
        if isinstance(e, ir.Func):
            values = [self.static(a, env) for a in e.args]
            if any(v is None for v in values):
                return None
            functions = {"min": min, "max": max, "abs": abs}
            try:
                if e.name in functions:
                    return float(functions[e.name](values) if len(values) > 1 else abs(values[0]))
                return float(getattr(math, e.name)(values[0]))
            except ValueError:
                return math.nan
        return None  # rand(), neighbours

    def rules_pass(self, counts: Counts, generation: int, bound: bool) -> Counts:
        out = Counts(vertices=counts.vertices)
        for (label, args, degree), count in counts.groups.items():
            env = {"args": args, "gen": float(generation), "degree": float(degree)}
            rule = self.choose(label, env)
            if rule is None:
                out.groups[(label, args, degree)] += count
                continue
            for alternative in rule.alternatives:
                share = 1.0 if bound else alternative.weight / 100.0
                self.apply(alternative.apply, (label, args, degree), count * share, env, out)
        return out

    def scheme(self, counts: Counts, step: ir.Scheme, euler: int) -> Counts:
        """A global scheme, `times` times: per-face counts from its table, roles labelled."""
        faces_of, vertices_of = COUNTS[step.name]
        outputs = dict(step.outputs)
        constants = {name: e.value for name, e in step.args if isinstance(e, ir.Const)}
        for _ in range(step.times):
            faces = counts.faces
            edges = counts.vertices + faces - euler
            out = Counts(
                vertices=0.0 if vertices_of is None else vertices_of(counts.vertices, edges, faces)
            )
            for (label, args, n), count in counts.groups.items():
                made_of = faces_of(n, constants)
                if vertices_of is None:  # kis on some faces: one apex per face it rewrites
                    out.vertices += count * ("child" in made_of)
                for role, by_degree in made_of.items():
                    for degree, made in by_degree.items():
                        indices = range(n) if made == n else (0,) * made
                        for i in indices:
                            env = {"args": args, "i": float(i), "n": float(n)}
                            choices = self.labels_of(
                                outputs.get(role), (label, args, n), degree, i, env
                            )
                            for group, share in choices:
                                out.groups[group] += count * share
            if vertices_of is None:
                out.vertices += counts.vertices
            counts = out
        return counts

    def choose(self, label: int, env: dict) -> ir.Rule | None:
        for rule in self.program.rules_for(label):
            if rule.guard is None:
                return rule
            verdict = self.static(rule.guard, env)
            if verdict is None:
                self.note(f"the guard of the rule at {rule.source} reads geometry or neighbours")
                self.guessed = True  # counts as if it held: only the bound stays sound
                return rule
            if verdict:
                return rule
        return None

    def apply(self, apply: ir.Apply, parent: Group, count: float, env: dict, out: Counts):
        label, args, n = parent
        spec = get_operator(apply.operator)
        constants = {
            name: expr.value
            for name, expr in apply.args
            if isinstance(expr, ir.Const) and not spec.param(name).per_face
        }
        recipe = spec.recipe_for(constants)
        out.vertices += count * recipe.new_vertices(n)
        outputs = dict(apply.outputs)
        for template in recipe.faces:
            degree = len(template.corners) if template.per_corner else n
            indices = range(n) if template.per_corner else (0,)
            output = outputs.get(template.role)
            for i in indices:
                role_env = {**env, "i": float(i), "n": float(n)}
                for group, share in self.labels_of(output, parent, degree, i, role_env):
                    if isinstance(group, ir.Apply):
                        self.apply(group, (label, args, degree), count * share, role_env, out)
                    else:
                        out.groups[group] += count * share

    def labels_of(self, output, parent: Group, degree: int, i: int, env: dict):
        """[(group or nested Apply, share)] for one role face."""
        label, args, _ = parent
        if output is None:
            return [((label, args, degree), 1.0)]
        if isinstance(output, ir.Apply):
            return [(output, 1.0)]
        if isinstance(output, ir.LabelOut):
            return [(self.label_group(output, degree, env), 1.0)]
        m = len(output.labels)
        if output.start is not None:
            return [(self.label_group(output.labels[(i + output.start) % m], degree, env), 1.0)]
        return [(self.label_group(choice, degree, env), 1.0 / m) for choice in output.labels]

    def label_group(self, out: ir.LabelOut, degree: int, env: dict) -> Group:
        values = []
        for e in out.args:
            v = self.static(e, env)
            if v is None:
                self.note("a label argument reads geometry; its value is taken as 0")
                v = 0.0
            values.append(v)
        arity = max((lab.arity for lab in self.program.labels), default=0)
        values += [0.0] * (arity - len(values))
        return (out.label, tuple(values), degree)


_ARITHMETIC = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": lambda a, b: a / b,
    "^": lambda a, b: a**b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    "and": lambda a, b: bool(a) and bool(b),
    "or": lambda a, b: bool(a) or bool(b),
}


def _binary(op: str, a: float, b: float) -> float:
    try:
        return float(_ARITHMETIC[op](a, b))
    except (ZeroDivisionError, OverflowError, ValueError):
        return math.nan


def initial_counts(mesh: PolyMesh) -> Counts:
    """Groups of the painted seed."""
    counts = Counts(vertices=float(mesh.n_vertices))
    args = mesh.face_attrs.get(LABEL_ARGS, np.zeros((mesh.n_faces, 0)))
    keys = np.column_stack([mesh.face_label, mesh.face_degree, args]) if mesh.n_faces else []
    rows, tally = np.unique(np.asarray(keys, dtype=np.float64), axis=0, return_counts=True)
    for row, count in zip(rows, tally, strict=True):
        counts.groups[(int(row[0]), tuple(float(v) for v in row[2:]), int(row[1]))] += count
    return counts


def predict(program: ir.Program, seed: PolyMesh, generations: int | None = None) -> Prediction:
    """Predicted counts for generations 0..N of `program` started from the painted `seed`."""
    generations = program.generations if generations is None else generations
    predictor = _Predictor(program)
    euler = seed.n_vertices - seed.n_edges + seed.n_faces
    expected = initial_counts(seed)
    bound = initial_counts(seed)
    names = [label.name for label in program.labels]
    rows = [_row(0, expected, bound, euler, names, seed)]
    stopped = False
    for generation in range(1, generations + 1):
        for step in program.steps_of(generation):
            if isinstance(step, ir.RulesPass):
                expected = predictor.rules_pass(expected, generation, bound=False)
                bound = predictor.rules_pass(bound, generation, bound=True)
            elif step.name in COUNTS and COUNTS[step.name][0] is not None:
                expected = predictor.scheme(expected, step, euler)
                bound = predictor.scheme(bound, step, euler)
            else:
                predictor.note(
                    f"scheme '{step.name}' makes faces whose degrees the table does not track "
                    f"(generation {generation}); the table stops there"
                )
                stopped = True
                break
        if stopped:
            break
        rows.append(_row(generation, expected, bound, euler, names, seed))
    after_finally = False
    if not stopped and program.final:
        for step in program.final:
            if step.name not in COUNTS or COUNTS[step.name][0] is None:
                predictor.note(f"scheme '{step.name}' has no face counts yet (finally)")
                break
            expected = predictor.scheme(expected, step, euler)
            bound = predictor.scheme(bound, step, euler)
        else:
            last = rows[-1].generation
            rows[-1] = _row(last, expected, bound, euler, names, seed)  # the output, smoothed
            after_finally = True
    if any(len(rule.alternatives) > 1 for rule in program.rules):
        predictor.note("stochastic alternatives: faces are expected counts, max faces a bound")
    return Prediction(
        tuple(rows),
        not predictor.notes,
        tuple(predictor.notes),
        after_finally,
        expected_known=not predictor.guessed,
    )


def _row(generation, expected: Counts, bound: Counts, euler, names, seed) -> GenerationCounts:
    per_label: dict[str, float] = defaultdict(float)
    for (label, _, _), count in expected.groups.items():
        name = names[label] if label < len(names) else seed.labels.names[label]
        per_label[name] += count
    faces = expected.faces
    return GenerationCounts(
        generation,
        faces,
        expected.vertices,
        expected.vertices + faces - euler,
        bound.faces,
        dict(per_label),
    )
