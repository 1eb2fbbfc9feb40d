"""The prediction of generations 0..N: the census walk (`counting`) generation by generation,
and where it cannot be exact, for a deterministic program, again on the real connectivity
(`simulation.RealRun`) while the next step's exactly known size stays within `SIMULATE_FACES`
(and the face budget), the census taking over from the last real mesh.

Paint lines `at K` apply after generation K's steps: on the real mesh while it is being built
(exact), else the census cannot tell which faces their paths name, and max faces counts each
path as one more face of its label at the largest degree there is (a bound: a relabelled face
is counted under both labels), the expected counts leaving them out (not exact, said so).

A generation whose counts equal the one before, in a program that reads no `gen` and has no
`at` steps or paint lines left, repeats for ever: its row is copied to the end. With a face
budget, the prediction stops after the first generation over it. Counting past `MAX_PREDICTION_WORK`
stops it at that generation (`Prediction.unpredicted`), which a budget check refuses as over
the budget; so is a run of more than `MAX_SCHEME_STEPS` global scheme applications, not
counted at all.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from facelsys.base.limits import MAX_PREDICTION_WORK, MAX_SCHEME_STEPS, generation_count
from facelsys.core.mesh import PolyMesh
from facelsys.lang import ir
from facelsys.lang.semantics import per_generation
from facelsys.runtime.path_identity import paint_warnings
from facelsys.runtime.predict.counting import Predictor, TooMuchWork, _Site, deterministic
from facelsys.runtime.predict.counts import Counts, Prediction, generation_row, initial_counts
from facelsys.runtime.predict.simulation import RealRun

# Largest mesh the prediction builds to count on real connectivity (faces after a step).
SIMULATE_FACES = 200_000


def predict(
    program: ir.Program,
    seed: PolyMesh,
    generations: int | None = None,
    max_faces: float | None = None,
) -> Prediction:
    """Predicted counts for generations 0..N of `program` started from the painted `seed`
    (N at most `MAX_GENERATIONS`; a `ValueError` past it).

    The census alone first; when it cannot follow a scheme exactly and the program is
    deterministic, again counting on the real connectivity while it stays small: never a
    step past `SIMULATE_FACES` faces or `max_faces`, so a budget check allocates no more.
    With `max_faces`, the rows end at the first generation whose max faces is over it (what
    comes after is refused anyway). A generation too much work to count ends the rows
    before it, named by `unpredicted`."""
    if generations is not None:
        generation_count(generations)
    steps = scheme_steps(program, program.generations if generations is None else generations)
    if steps > MAX_SCHEME_STEPS:
        reason = (
            f"the run would apply global schemes {steps:,} times, more than the "
            f"{MAX_SCHEME_STEPS:,} a run may (each generation's scheme steps, times their "
            "'times', and the finally steps)"
        )
        counts = initial_counts(seed)
        names = [label.name for label in program.labels]
        euler = seed.n_vertices - seed.n_edges + seed.n_faces
        row = generation_row(0, counts, counts, euler, names, seed)
        return Prediction((row,), False, (reason,), unpredicted=reason)
    prediction, needs_topology = predict_once(program, seed, generations, None, max_faces)
    if prediction.exact or not needs_topology or not deterministic(program):
        return prediction
    cap = SIMULATE_FACES if max_faces is None else min(SIMULATE_FACES, max_faces)
    return predict_once(program, seed, generations, cap, max_faces)[0]


def predict_once(
    program: ir.Program,
    seed: PolyMesh,
    generations: int | None,
    cap: float | None,
    max_faces: float | None = None,
) -> tuple[Prediction, bool]:
    generations = program.generations if generations is None else generations
    predictor = Predictor(program)
    real_run = RealRun(program, seed, cap) if cap is not None else None
    euler = seed.n_vertices - seed.n_edges + seed.n_faces
    expected = initial_counts(seed)
    bound = initial_counts(seed)
    names = [label.name for label in program.labels]
    rows = [generation_row(0, expected, bound, euler, names, seed)]
    topology_until = 0
    # From which generation on every generation does the same to the same counts.
    painted = [p.at for p in program.path_paints if isinstance(p.at, int)]
    last = max([g for g, _ in program.at] + painted, default=0)
    repeats_from = None if _reads_gen(program) else last + 1
    warnings: list[str] = []

    def paint(at: int | str, generation: int) -> None:
        """Counts through the paint lines `at` (after generation `at`, or the finally steps)."""
        nonlocal expected, bound
        lines = program.paints_at(at)
        if not lines:
            return
        if real_run is not None and real_run.mesh is not None:
            counts = real_run.paint(at, generation)
            if counts is not None:
                expected = bound = counts
                found = real_run.interpreter.misses.get(at, ())
                warnings.extend(f"{w.span}: {w.message}" for w in paint_warnings(program, found))
                return
        predictor.needs_topology = True  # the real mesh would know which faces they name
        predictor.note(
            f"paint lines at {at} name faces by path, which the census cannot follow: max "
            "faces counts each path as a face more of its label"
        )
        degree = max((d for _, _, d in bound.groups), default=3)
        site = _Site(f"paint at {at}", generation, 0.0)
        env = {"args": (), "gen": float(generation), "degree": float(degree)}
        for line in lines:
            group = predictor.label_group(line.label, degree, env, site)
            bound.groups[group] += len(line.paths)

    def run(step, generation: int) -> None:
        """Counts through one step (schemes once per `times`)."""
        nonlocal expected, bound
        repeats = 1 if isinstance(step, ir.RulesPass) else step.times
        for _ in range(repeats):
            one = step if isinstance(step, ir.RulesPass) else dataclasses.replace(step, times=1)
            if real_run is not None and real_run.mesh is not None:
                counts = real_run.step(one, generation)
                if counts is not None:
                    expected = bound = counts
                    continue  # else the census carries on from the last real mesh's counts
            if isinstance(one, ir.RulesPass):
                expected = predictor.rules_pass(expected, generation, bound=False)
                bound = predictor.rules_pass(bound, generation, bound=True)
                continue
            expected = predictor.scheme(expected, one, generation=generation)
            bound = predictor.scheme(bound, one, bound=True, generation=generation)

    stopped = False  # before the last generation: past 1.8e308, over max_faces, or work
    # Generations up to this one were counted exactly: a later guard that reads geometry
    # leaves the counts before it as they are.
    certain = deterministic(program) and not any(len(r.alternatives) > 1 for r in program.rules)
    exact_until = 0
    unpredicted = ""
    for generation in range(1, generations + 1):
        before = (expected, bound)
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # counts past 1.8e308: below
                for step in program.steps_of(generation):
                    run(step, generation)
                paint(generation, generation)
        except TooMuchWork:
            unpredicted = (
                f"generation {generation} is more than the prediction can count (over "
                f"{MAX_PREDICTION_WORK:,} steps of counting, each a group of faces of one "
                "label, label arguments and degree through a rule or scheme, or a role face "
                "labelled), so the face budget cannot be checked"
            )
            predictor.note(unpredicted)
            stopped = True
            break
        if real_run is not None and real_run.mesh is not None:
            topology_until = generation
        rows.append(generation_row(generation, expected, bound, euler, names, seed))
        if certain and not predictor.notes and not predictor.guessed:
            exact_until = generation
        if not math.isfinite(rows[-1].faces_max):
            predictor.note(
                f"generation {generation} has more faces than a number can count (beyond "
                "1.8e308): the prediction stops there"
            )
            stopped = True
            break
        if max_faces is not None and rows[-1].faces_max > max_faces:
            stopped = generation < generations
            break
        if (
            repeats_from is not None
            and generation >= repeats_from
            and (real_run is None or real_run.mesh is None)
            and _same(before, (expected, bound))
        ):
            # Nothing changed, and the next generation does the same as this one did.
            rows += [
                dataclasses.replace(rows[-1], generation=g)
                for g in range(generation + 1, generations + 1)
            ]
            if exact_until == generation:
                exact_until = generations
            break
    after_finally = bool(program.final or program.paints_at(ir.FINAL)) and not stopped
    if after_finally:
        try:
            for step in program.final:
                run(step, generations + 1)
            paint(ir.FINAL, generations + 1)
        except TooMuchWork:
            unpredicted = (
                f"the finally steps are more than the prediction can count (over "
                f"{MAX_PREDICTION_WORK:,} steps of counting), so the face budget cannot be "
                "checked"
            )
            predictor.note(unpredicted)
            after_finally = False
        else:
            last = rows[-1].generation
            if predictor.notes and exact_until >= last:
                exact_until = last - 1  # the finally steps were not counted exactly
            rows[-1] = generation_row(
                last, expected, bound, euler, names, seed
            )  # the output, smoothed
            if topology_until and (real_run is None or real_run.mesh is None):
                topology_until = min(topology_until, last - 1)  # finally ran on the census
    if any(len(rule.alternatives) > 1 for rule in program.rules):
        predictor.note(
            "stochastic alternatives: faces are expected counts"
            + ("" if predictor.estimated else ", max faces a bound")
        )
    prediction = Prediction(
        tuple(rows),
        not predictor.notes,
        tuple(predictor.notes),
        after_finally,
        expected_known=not predictor.guessed,
        topology_until=topology_until,
        exact_until=exact_until,
        bounded=not predictor.estimated,
        unpredicted=unpredicted,
        warnings=tuple(warnings),
    )
    return prediction, predictor.needs_topology


def scheme_steps(program: ir.Program, generations: int) -> int:
    """How many global scheme applications a run of `generations` does (each `times`)."""
    each = sum(s.times for s in program.each if isinstance(s, ir.Scheme))
    at = sum(
        s.times
        for g, items in program.at
        if g <= generations
        for s in items
        if isinstance(s, ir.Scheme)
    )
    return generations * each + at + sum(s.times for s in program.final)


def _same(a: tuple[Counts, Counts], b: tuple[Counts, Counts]) -> bool:
    return all(
        x.vertices == y.vertices and x.valence == y.valence and dict(x.groups) == dict(y.groups)
        for x, y in zip(a, b, strict=True)
    )


def _reads_gen(program: ir.Program) -> bool:
    """Whether any expression of the rules or steps reads `gen` (so a generation may do
    other than the one before it did)."""
    stack: list = []
    applies = [a.apply for rule in program.rules for a in rule.alternatives]
    stack += [rule.guard for rule in program.rules if rule.guard is not None]
    steps = [*program.each, *(s for _, items in program.at for s in items), *program.final]
    schemes = [s for s in steps if isinstance(s, ir.Scheme)]
    stack += [e for s in schemes for _, e in s.args]
    outputs = [o for s in schemes for _, o in s.outputs]
    while applies:
        apply = applies.pop()
        stack += [e for _, e in apply.args]
        outputs += [o for _, o in apply.outputs]
        applies += [o for _, o in apply.outputs if isinstance(o, ir.Apply)]
    for output in outputs:
        labels = output.labels if isinstance(output, ir.Modulus) else (output,)
        stack += [e for label in labels if isinstance(label, ir.LabelOut) for e in label.args]
    while stack:
        e = stack.pop()
        if isinstance(e, ir.Query) and per_generation(e.name):
            return True
        stack += ir.children(e)
    return False
