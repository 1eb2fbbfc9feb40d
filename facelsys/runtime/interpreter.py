"""The interpreter: runs a compiled program's IR for N generations on a painted seed.

Parallel semantics: a generation rewrites every face from the label it had at the start of that
generation; faces whose label has no rule (or no rule whose guard holds) are kept. The faces of
each label are handled together: guards, alternative choices and operator arguments are
evaluated for all of them at once, and all the rules' operator applications of a generation go
into one rewrite pass. So the number of kernel calls per generation depends on the number of
rules, never on the number of faces. Nested outputs (`top: stellate(...) { ... }`) are further
passes within the same generation, one per nesting depth.

Every face records its provenance in face attributes: `rule` (index into the program's rules,
-1 for seed faces), `generation` (when it was made), `lineage` (its identity, which random
draws hash, so results do not depend on face order) and `path` (the hash of its path, seed face
and role segments, which `paint L at K on ...` lines name; `runtime.path_identity`). Paint
lines `at K` apply after generation K's steps, `at 0` on the painted seed, `at final` after
the `finally` steps.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from facelsys.base.errors import BudgetError, FacelsysError
from facelsys.base.hashing import uniform
from facelsys.base.provenance import GENERATION, RULE
from facelsys.core.mesh import PolyMesh, frozen
from facelsys.core.seeds import seed_faces, seed_text
from facelsys.lang import ir
from facelsys.lang.semantics import per_generation
from facelsys.ops import get_operator
from facelsys.ops.clamp import ClampError
from facelsys.ops.patch import rewrite
from facelsys.ops.recipe import LINEAGE, Rewrite, RewriteResult
from facelsys.ops.selection import Selection
from facelsys.runtime.diagnose import MEASURABLE
from facelsys.runtime.evaluate import FaceContext, evaluate
from facelsys.runtime.labelling import modulus_labels, random_phase, role_faces, roles_of
from facelsys.runtime.paint import LABEL_ARGS, painted_seed, seed_mesh
from facelsys.runtime.path_identity import (
    PATH,
    Miss,
    PathStep,
    apply_paints,
    paths_of,
    rewrite_paths,
    scheme_paths,
)
from facelsys.runtime.vertex_step import vertex_step
from facelsys.schemes import get_scheme
from facelsys.schemes.displace import VertexStep
from facelsys.schemes.result import SchemeResult

# The face attributes each rewrite pass sets anew (`_label`), so `rewrite` need not carry them.
_FRESH = (LABEL_ARGS, RULE, GENERATION, PATH)

# Faces from which a generation plans its rule applications on two threads.
PARALLEL_PLAN_FACES = 100_000

Progress = Callable[[int, int, PolyMesh], None]


class ProgramRunError(FacelsysError):
    """A program could not be run: an operator refused what a rule asked of its faces."""


@dataclass(frozen=True)
class _Pending:
    """Faces waiting for an operator in this pass, with what to evaluate their args with."""

    apply: ir.Apply
    rule: int
    faces: np.ndarray  # face ids in the current mesh
    label_args: np.ndarray  # (S, arity) of the rule's label (the parent's)
    role_index: np.ndarray  # (S,) i of each face in the role that made it (0 at top level)
    role_count: np.ndarray  # (S,) n


@dataclass(frozen=True)
class TracedPass:
    """One rewrite pass of a traced run: the mesh before, the rewrite, what asked for it."""

    generation: int
    before: PolyMesh
    result: RewriteResult
    pending: tuple[_Pending, ...]


@dataclass(frozen=True)
class TracedScheme:
    """One application of a global scheme in a traced run: the mesh before, the result, the
    step; `final` for the `finally` steps."""

    generation: int
    before: PolyMesh
    result: SchemeResult
    step: ir.Scheme
    final: bool


class Interpreter:
    def __init__(self, program: ir.Program, seed: int | None = None, trace: bool = False) -> None:
        self.program = program
        self.seed = program.random_seed if seed is None else seed
        self.arity = max((label.arity for label in program.labels), default=0)
        self.rules_by_label: dict[int, list[int]] = {}
        for k, rule in enumerate(program.rules):
            self.rules_by_label.setdefault(rule.label, []).append(k)
        # What a rule's random draws are keyed by: its label's name and its place among that
        # label's rules. Not its file or line, so moving or renaming the file, comments, blank
        # lines, param values and rules of other labels leave the draws alone.
        self.rule_keys = {
            k: zlib.crc32(f"{program.labels[label].name}/{place}".encode())
            for label, rules in self.rules_by_label.items()
            for place, k in enumerate(rules)
        }
        # With trace on, every rewrite pass and scheme step is kept, so `explain` can walk a
        # face's ancestry.
        self.passes: list[TracedPass | TracedScheme] | None = [] if trace else None
        # Set to a list to keep each pass's path segments (`runtime.paths.face_paths`).
        self.path_trace: list[PathStep] | None = None
        # The paths each `at` paint found no face for, by when they applied (the last run's).
        self.misses: dict[int | str, tuple[Miss, ...]] = {}

    def start(
        self, base: Path | None = None, max_faces: int | None = None, knob: str = "--max-faces"
    ) -> PolyMesh:
        """The painted seed, with provenance; a seed shape over `max_faces` is refused
        (BudgetError) before it is built."""
        seed = self.program.seed
        if max_faces is not None and isinstance(seed, ir.SeedShape):
            faces = seed_faces(seed.name, tuple(seed.args))
            if faces > max_faces:
                raise BudgetError(
                    f"the seed {seed_text(seed.name, tuple(seed.args))} has {faces:,.0f} faces, "
                    f"over the budget of {max_faces:,} ({knob} raises it)"
                )
        mesh = painted_seed(self.program, seed_mesh(self.program, base), self.seed)
        attrs = {
            **mesh.face_attrs,
            RULE: np.full(mesh.n_faces, -1, dtype=np.int32),
            GENERATION: np.zeros(mesh.n_faces, dtype=np.int32),
            PATH: paths_of(mesh),
        }
        return self.paint_at(mesh.replace(face_attrs=attrs), 0)

    def paint_at(self, mesh: PolyMesh, at: int | str, generation: int | None = None) -> PolyMesh:
        """`mesh` with the paint lines `at` K (or `ir.FINAL`) applied; the paths they found no
        face for are kept in `misses`. `generation` is what `gen` reads (default K)."""
        if not self.program.path_paints:
            return mesh
        gen = generation if generation is not None else at if isinstance(at, int) else 0
        mesh, misses = apply_paints(self.program, mesh, at, self.seed, gen)
        self.misses[at] = misses
        return mesh

    def run(
        self,
        mesh: PolyMesh,
        generations: int,
        progress: Progress | None = None,
        check: Callable[[int, PolyMesh], None] | None = None,
        first: int = 1,
        paint: bool = True,
    ) -> PolyMesh:
        """Generations `first`..`generations` (1-based) on `mesh` (the mesh after generation
        `first` - 1, its paint lines applied), each followed by its `at` paint lines (the
        last one's only with `paint`). A generation that rewrites nothing, where every later
        one must do the same (see `_repeats_from`), ends the run early: the rest would leave
        the mesh as it is."""
        repeats_from = _repeats_from(self.program)
        for generation in range(first, generations + 1):
            before = mesh
            for step in self.program.steps_of(generation):
                if isinstance(step, ir.RulesPass):
                    mesh = self.rules_pass(mesh, generation)
                else:
                    mesh = self.scheme(mesh, step, generation)
            if paint or generation < generations:
                mesh = self.paint_at(mesh, generation)
            if check is not None:
                check(generation, mesh)
            if progress is not None:
                progress(generation, generations, mesh)
            if repeats_from is not None and generation >= repeats_from and mesh is before:
                if progress is not None and generation < generations:
                    progress(generations, generations, mesh)
                break
        return mesh

    def finish(self, mesh: PolyMesh, generations: int | None = None) -> PolyMesh:
        """The `finally` steps, after the last of `generations` (default: the file's), so
        they see `gen` = generations + 1 also when a run asks for another count."""
        last = self.program.generations if generations is None else generations
        for step in self.program.final:
            mesh = self.scheme(mesh, step, last + 1, final=True)
        return self.paint_at(mesh, ir.FINAL, last + 1)

    def scheme(
        self, mesh: PolyMesh, step: ir.Scheme, generation: int, final: bool = False
    ) -> PolyMesh:
        """A global scheme, `times` times, its roles labelled as the step says."""
        spec = get_scheme(step.name)
        if isinstance(spec, VertexStep):  # moves vertices, rewrites no face
            return vertex_step(mesh, spec, step, generation, self.seed)
        kernel = spec.kernel
        ctx = FaceContext(mesh, np.zeros(1, dtype=np.int64), np.zeros(1, np.uint64), generation)
        args = {name: float(evaluate(expr, ctx)[0]) for name, expr in step.args}
        outputs = dict(step.outputs)
        for _ in range(step.times):
            result = kernel(mesh, **args)
            out = result.mesh
            labels = out.face_label.copy()
            label_args = out.face_attrs[LABEL_ARGS].copy()
            for role, output in outputs.items():
                faces = np.flatnonzero(result.role_mask(role))
                role_index = result.index[faces].astype(np.int64)

                def role_ctx(
                    faces: np.ndarray = faces,
                    role_index: np.ndarray = role_index,
                    before: PolyMesh = mesh,
                    out: PolyMesh = out,
                    labels: np.ndarray = labels,
                    label_args: np.ndarray = label_args,
                    result: SchemeResult = result,
                ) -> FaceContext:
                    return FaceContext(
                        out,
                        faces,
                        out.face_attrs[LINEAGE][faces],
                        generation,
                        self.seed,
                        label_args[faces],
                        role_index,
                        before.face_degree[result.parent[faces]],
                        labels,
                    )

                def parent_lineage(
                    faces: np.ndarray = faces,
                    before: PolyMesh = mesh,
                    result: SchemeResult = result,
                ) -> tuple[np.ndarray, np.ndarray | None]:
                    return before.face_attrs[LINEAGE][result.parent[faces]], None

                where = f"scheme {step.name} at {step.source}"
                self._assign(
                    output,
                    faces,
                    role_index,
                    role_ctx,
                    labels,
                    label_args,
                    parent_lineage,
                    role,
                    generation,
                    where,
                )
            attrs = {
                **out.face_attrs,
                PATH: frozen(scheme_paths(paths_of(mesh), result, self.path_trace)),
                LABEL_ARGS: frozen(label_args),
                RULE: frozen(np.full(out.n_faces, -1, dtype=np.int32)),  # a scheme's, no rule's
                GENERATION: frozen(np.full(out.n_faces, generation, dtype=np.int32)),
            }
            if self.passes is not None:
                self.passes.append(TracedScheme(generation, mesh, result, step, final))
            mesh = out.replace(face_label=frozen(labels), face_attrs=attrs)
        return mesh

    # -- one generation ----------------------------------------------------------------
    def rules_pass(self, mesh: PolyMesh, generation: int) -> PolyMesh:
        labels = mesh.face_label
        args = mesh.face_attrs[LABEL_ARGS]
        lineage = mesh.face_attrs[LINEAGE]
        pending: list[_Pending] = []
        for label, rules in self.rules_by_label.items():
            remaining = np.flatnonzero(labels == label)
            for k in rules:
                if len(remaining) == 0:
                    break
                rule = self.program.rules[k]
                ctx = FaceContext(
                    mesh,
                    remaining,
                    lineage[remaining],
                    generation,
                    self.seed,
                    args[remaining],
                    face_labels=labels,
                )
                if rule.guard is not None:
                    holds = evaluate(rule.guard, ctx, f"rule at {rule.source}: its guard") != 0
                    chosen, remaining = remaining[holds], remaining[~holds]
                else:
                    chosen, remaining = remaining, remaining[:0]
                pending.extend(self._alternatives(rule, k, chosen, args, lineage, generation))
        return self._apply_all(mesh, pending, generation)

    def _alternatives(self, rule, k, faces, args, lineage, generation) -> list[_Pending]:
        if len(faces) == 0:
            return []
        zeros = np.zeros(len(faces), dtype=np.int64)
        if len(rule.alternatives) == 1:
            choice = zeros
        else:
            # One reproducible draw per face picks the alternative by cumulative weight.
            draw = uniform(self.seed, lineage[faces], generation, self.rule_keys[k])
            edges = np.cumsum([a.weight for a in rule.alternatives]) / 100.0
            choice = np.minimum(np.searchsorted(edges, draw, side="right"), len(edges) - 1)
        out = []
        for a, alternative in enumerate(rule.alternatives):
            picked = faces[choice == a]
            if len(picked):
                out.append(
                    _Pending(
                        alternative.apply,
                        k,
                        picked,
                        args[picked],
                        zeros[: len(picked)],
                        zeros[: len(picked)],
                    )
                )
        return out

    def _apply_all(self, mesh: PolyMesh, pending: list[_Pending], generation: int) -> PolyMesh:
        """Apply every pending operator in one rewrite pass, label the results, then go on
        with the nested applications those outputs asked for."""
        while pending:
            pending = [
                p for p in pending if p.apply.operator not in ("keep", "relabel") or p.apply.outputs
            ]
            if not pending:
                break
            groups = self._plan_all(mesh, pending, generation)
            try:
                result = rewrite(mesh, groups, fresh=_FRESH)
            except ClampError as error:  # name the rules whose faces found no clear height
                rules = sorted({p.rule for p in pending if np.isin(p.faces, error.faces).any()})
                where = ", ".join(f"rule at {self.program.rules[k].source}" for k in rules)
                raise ProgramRunError(f"{where} (generation {generation}): {error}") from error
            del groups  # the plans' vertex positions and frames: before labelling adds arrays
            before = mesh
            mesh, next_pending = self._label(mesh, result, pending, generation)
            if self.passes is not None:
                self.passes.append(TracedPass(generation, before, result, tuple(pending)))
            pending = next_pending
        return mesh

    def _plan_all(self, mesh: PolyMesh, pending: list[_Pending], generation: int) -> list[Rewrite]:
        """Every pending application's rewrite plan, in order. On big meshes two threads
        plan at once (numpy releases the GIL; plans read the mesh and write nothing
        shared), after the per-face geometry they all read is computed once."""
        if len(pending) < 2 or mesh.n_faces < PARALLEL_PLAN_FACES:
            return [self._plan(mesh, p, generation) for p in pending]
        mesh.face_normals, mesh.face_sizes, mesh.face_centroids  # noqa: B018 (computed once)
        with ThreadPoolExecutor(max_workers=2) as pool:
            return list(pool.map(lambda p: self._plan(mesh, p, generation), pending))

    def _plan(self, mesh: PolyMesh, p: _Pending, generation: int) -> Rewrite:
        spec = get_operator(p.apply.operator)
        selection = Selection(mesh, p.faces)
        ctx = self._context(mesh, p, generation)
        values = {}
        for name, expr in p.apply.args:
            what = f"rule at {self.program.rules[p.rule].source}: {p.apply.operator}'s parameter"
            value = evaluate(expr, ctx, f"{what} '{name}'")
            values[name] = value[0] if not spec.param(name).per_face else value
        try:
            # a finite value can still place vertices where their products overflow: checked
            # below, named at the rule, not left to numpy's warnings in every later step
            with np.errstate(over="ignore", invalid="ignore"):
                plan = spec.plan_selection(selection, values)
        except FacelsysError as error:
            raise ProgramRunError(
                f"rule at {self.program.rules[p.rule].source}: {error}"
            ) from error
        finally:
            selection.drop_geometry()
        self._check_reach(plan, p, generation)
        return plan

    def _check_reach(self, plan: Rewrite, p: _Pending, generation: int) -> None:
        """A ProgramRunError naming the rule when it places a new vertex at or beyond
        MEASURABLE (or at no finite place): lengths and areas of such points overflow, so no
        later step (validation, a query, the next rule) could measure the mesh."""
        # max and -min, not abs: no temporary the size of the positions; NaN propagates
        ends = [
            value
            for positions in (plan.ring_positions, plan.apex_positions)
            if positions.size
            for value in (float(positions.max()), -float(positions.min()))
        ]
        if all(value < MEASURABLE for value in ends):
            return
        lost = any(value != value for value in ends)  # NaN: a place that is no number
        where = f"rule at {self.program.rules[p.rule].source} (generation {generation})"
        place = "at no finite place" if lost else f"at {max(ends):.3g}"
        raise ProgramRunError(
            f"{where}: {p.apply.operator} places new vertices {place}, too far out to "
            f"measure (beyond {MEASURABLE:.0e}); hint: keep heights and offsets near the "
            "shape's size, e.g. 0.2 * size"
        )

    def _context(self, mesh: PolyMesh, p: _Pending, generation: int) -> FaceContext:
        return FaceContext(
            mesh,
            p.faces,
            mesh.face_attrs[LINEAGE][p.faces],
            generation,
            self.seed,
            p.label_args,
            p.role_index,
            p.role_count,
            mesh.face_label,
        )

    def _label(
        self, before: PolyMesh, result: RewriteResult, pending: list[_Pending], generation: int
    ) -> tuple[PolyMesh, list[_Pending]]:
        """Labels (and label arguments, provenance) of the faces each group made; the nested
        applications their roles ask for, to run next."""
        mesh = result.mesh
        labels = mesh.face_label.copy()
        # The attributes `rewrite` left to this pass (`_FRESH`): the parents' values,
        # gathered once into arrays of our own, then overwritten where the pass says.
        args = before.face_attrs[LABEL_ARGS][result.parent]
        rule = before.face_attrs[RULE][result.parent]
        made = before.face_attrs[GENERATION][result.parent]
        nested: list[_Pending] = []
        for g, p in enumerate(pending):
            for block in result.group_blocks(g):
                rule[block.start : block.stop] = p.rule
                made[block.start : block.stop] = generation
            outputs = dict(p.apply.outputs)
            for role in roles_of(result, g):
                output = outputs.get(role)
                if output is None:
                    continue  # the role keeps its parent's label and arguments
                # (`ring`: the faces around the cap whose roles have no output of their own)
                faces, position, role_index = role_faces(result, g, role, taken=outputs)
                if isinstance(output, ir.Apply):
                    parent_degree = before.face_degree[p.faces[position]]
                    nested.append(
                        _Pending(
                            output, p.rule, faces, p.label_args[position], role_index, parent_degree
                        )
                    )
                    continue

                def ctx(
                    faces: np.ndarray = faces,
                    position: np.ndarray = position,
                    role_index: np.ndarray = role_index,
                    p: _Pending = p,
                ) -> FaceContext:
                    return FaceContext(
                        mesh,
                        faces,
                        mesh.face_attrs[LINEAGE][faces],
                        generation,
                        self.seed,
                        p.label_args[position],
                        role_index,
                        before.face_degree[p.faces[position]],
                        labels,
                    )

                def parent_lineage(
                    position: np.ndarray = position, p: _Pending = p
                ) -> tuple[np.ndarray, np.ndarray | None]:
                    lineage = before.face_attrs[LINEAGE]
                    if len(position) > len(p.faces):  # several faces a parent: each once
                        return lineage[p.faces], position
                    return lineage[p.faces[position]], None

                where = f"rule at {self.program.rules[p.rule].source}"
                self._assign(
                    output,
                    faces,
                    role_index,
                    ctx,
                    labels,
                    args,
                    parent_lineage,
                    role,
                    generation,
                    where,
                )
        made_here = {
            LABEL_ARGS: frozen(args),
            RULE: frozen(rule),
            GENERATION: frozen(made),
            PATH: frozen(rewrite_paths(paths_of(before), result, self.path_trace)),
        }
        carried = {**mesh.face_attrs, **made_here}
        # In the order the attributes had before the pass (a new one, such as a first
        # pass's lineage, after them).
        attrs = {name: carried[name] for name in {**before.face_attrs, **carried}}
        return mesh.replace(face_label=frozen(labels), face_attrs=attrs), nested

    def _assign(
        self,
        output,
        faces,
        role_index,
        context: Callable[[], FaceContext],
        labels,
        args,
        parent_lineage: Callable[[], tuple[np.ndarray, np.ndarray | None]],
        role,
        generation,
        where,
    ) -> None:
        """Write the labels (and label arguments) an output gives `faces` into the arrays;
        `where` names the rule or scheme, for errors. The faces' evaluation `context` and
        their parents' lineage are made only if asked for (label arguments, a random start):
        plain labels and modulus lists read neither. `parent_lineage()` is the lineage of
        the faces' parents, or of each parent once and each face's parent among them."""

        def what(out: ir.LabelOut, k: int) -> str:
            name = self.program.labels[out.label].name
            return f"{where}, role '{role}': argument {k + 1} of label {name}"

        if isinstance(output, ir.LabelOut):
            labels[faces] = output.label
            if output.args:
                ctx = context()
                for j, expr in enumerate(output.args):
                    args[faces, j] = evaluate(expr, ctx, what(output, j))
            return
        m = len(output.labels)
        if output.start is None:
            # A parent with several faces of the role (sides: one a corner) is drawn once.
            lineage, parent_of = parent_lineage()
            start = random_phase(lineage, m, seed=self.seed, generation=generation, role=role)
            if parent_of is not None:
                start = start[parent_of]
        else:
            start = output.start
        pick = modulus_labels(role_index, list(range(m)), start)
        ctx = context() if any(choice.args for choice in output.labels) else None
        for j, choice in enumerate(output.labels):
            chosen = pick == j
            labels[faces[chosen]] = choice.label
            for a, expr in enumerate(choice.args):  # for the faces that take this label
                assert ctx is not None
                args[faces[chosen], a] = evaluate(expr, ctx.subset(chosen), what(choice, a))


def _repeats_from(program: ir.Program) -> int | None:
    """The generation from which one that rewrites nothing (no rule applies, no scheme) is
    followed by more of the same: past the last `at` step, when no guard reads `gen` or
    `rand()` (whose draws differ by generation), and past the last `at K` paint line (which
    may give faces a label that has a rule); None when guards read them."""
    stack = [rule.guard for rule in program.rules if rule.guard is not None]
    while stack:
        e = stack.pop()
        if isinstance(e, ir.Rand) or (isinstance(e, ir.Query) and per_generation(e.name)):
            return None
        stack += ir.children(e)
    painted = [p.at for p in program.path_paints if isinstance(p.at, int)]
    return max([g for g, _ in program.at] + painted, default=0) + 1


def explain(interpreter: Interpreter, mesh: PolyMesh, face: int) -> list[str]:
    """Why face `face` of a traced run's final mesh is what it is: the chain of rules and
    scheme steps back to the seed face it came from, newest first."""
    if interpreter.passes is None:
        raise ValueError("explain needs an Interpreter(..., trace=True) run")
    if not 0 <= face < mesh.n_faces:
        raise ValueError(f"face {face} is not in the mesh (0..{mesh.n_faces - 1})")
    program = interpreter.program

    def describe(m: PolyMesh, f: int) -> str:
        label = int(m.face_label[f])
        name = m.labels.names[label]
        arity = program.labels[label].arity if label < len(program.labels) else 0
        if arity:
            values = ", ".join(f"{v:g}" for v in m.face_attrs[LABEL_ARGS][f, :arity])
            name += f"({values})"
        return f"face {f} ({name})"

    lines = [describe(mesh, face)]
    current = face
    for step in reversed(interpreter.passes):
        if isinstance(step, TracedScheme):
            scheme = step.result
            parent = int(scheme.parent[current])
            when = "in the finally steps" if step.final else f"in generation {step.generation}"
            role = scheme.roles[int(scheme.role[current])]
            lines.append(
                f"  <- made {when} by the scheme {step.step.name} at {step.step.source} "
                f"(role {role} i={int(scheme.index[current])}) from {describe(step.before, parent)}"
            )
            current = parent
            continue
        result = step.result
        group = int(result.group[current])
        parent = int(result.parent[current])
        if group < 0:
            current = parent  # kept through this pass
            continue
        pending = step.pending[group]
        rule = program.rules[pending.rule]
        recipe = result.recipes[group]
        role = recipe.faces[int(result.template[current])].role
        lines.append(
            f"  <- made in generation {step.generation} by the rule at {rule.source} "
            f"({pending.apply.operator}, role {role} i={int(result.index[current])}) "
            f"from {describe(step.before, parent)}"
        )
        current = parent
    lines.append(f"  <- seed face {current}")
    return lines
