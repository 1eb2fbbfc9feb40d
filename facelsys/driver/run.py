"""A run, from its compiled rule file to a validated mesh: `prepare` (compile, paint the seed,
check the face budget against the prediction: nothing built), `Run.built` (the generations,
then the `finally` steps), `validated` (the validator, and the diagnosis of a failure).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from facelsys.base.errors import BudgetError
from facelsys.base.limits import DEFAULT_MAX_FACES, generation_count
from facelsys.compiler import Compiled
from facelsys.compiler.diagnostics import FlsysWarning
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import (
    MeshValidityError,
    ValidationReport,
    failures_text,
    validate,
    warm_up,
)
from facelsys.driver.compiling import compile_program
from facelsys.lang import ir
from facelsys.runtime.diagnose import Diagnosis, diagnose
from facelsys.runtime.interpreter import Interpreter, Progress
from facelsys.runtime.path_identity import paint_warnings
from facelsys.runtime.predict import Prediction, budget_error, predict

Phase = Callable[[str], None]


class InvalidResult(MeshValidityError):
    """A mesh a run (or an operator) made is not a closed 2-manifold: `generation` (None for
    an operator's result), `diagnosis` (which rules made the faces at fault; crossing or
    inside-out), and whether it is the run's `whole` result (else one generation of it, as
    `--debug` and `family` check). `hint` is what a front end adds on how to fix it."""

    def __init__(self, diagnosis: Diagnosis, generation: int | None, whole: bool) -> None:
        where = "the result" if generation is None else f"generation {generation}"
        super().__init__(
            f"{where}: not a closed 2-manifold mesh{diagnosis.suffix}\n"
            f"{failures_text(diagnosis.report)}",
            diagnosis.report,
        )
        self.diagnosis = diagnosis
        self.generation = generation
        self.whole = whole
        self.hint = ""


def validated(
    mesh: PolyMesh,
    program: ir.Program | None,
    generation: int | None = None,
    whole: bool = True,
    phase: Phase | None = None,
) -> ValidationReport:
    """`mesh`'s validation report when it is a closed, oriented, connected 2-manifold, else
    an InvalidResult with the diagnosis (traced to `program`'s rules when there is one).
    `phase` hears what the wait is for (a progress line)."""
    if phase is not None:
        phase(f"validating {mesh.n_faces:,} faces")
    report = validate(mesh)
    if report.ok:
        return report
    if phase is not None:
        phase("looking for the cause")
    raise InvalidResult(diagnose(program, mesh, report), generation, whole)


class Member(NamedTuple):
    """One generation of a family: its mesh and, when validated, its report."""

    generation: int
    mesh: PolyMesh
    report: ValidationReport | None


@dataclass(frozen=True)
class Run:
    """A rule file compiled, its seed painted (`start`, generation 0) and its face budget
    checked for `generations`: nothing built yet."""

    path: Path
    compiled: Compiled
    interpreter: Interpreter
    start: PolyMesh
    generations: int

    @property
    def program(self) -> ir.Program:
        return self.compiled.program

    def built(self, progress: Progress | None = None, every_generation: bool = False) -> PolyMesh:
        """The mesh `facelsys run` writes (the generations, then the `finally` steps), not yet
        validated; with `every_generation` each generation is validated as it is made."""

        def check(generation: int, mesh: PolyMesh) -> None:
            validated(mesh, self.program, generation, whole=False)

        mesh = self.interpreter.run(
            self.start, self.generations, progress, check if every_generation else None
        )
        return self.interpreter.finish(mesh, self.generations)

    def result(self, progress: Progress | None = None, validate: bool = True) -> PolyMesh:
        """`built`, validated (an InvalidResult when it is not a valid mesh)."""
        mesh = self.built(progress)
        if validate:
            validated(mesh, self.program, self.generations)
        return mesh

    def members(
        self, first: int = 0, progress: Progress | None = None, validate: bool = True
    ) -> Iterator[Member]:
        """Generations `first`..N in one run, each what `result` is for that many generations
        (`finally` steps applied), validated as it comes."""
        mesh = self.start
        for generation in range(self.generations + 1):
            if generation:
                mesh = self.interpreter.run(mesh, generation, first=generation)
            if generation < first:
                continue
            finishes = self.program.final or self.program.paints_at(ir.FINAL)
            member = self.interpreter.finish(mesh, generation) if finishes else mesh
            report = validated(member, self.program, generation, whole=False) if validate else None
            yield Member(generation, member, report)
            if progress is not None:
                progress(generation, self.generations, mesh)

    def warnings(self) -> list[FlsysWarning]:
        """Located warnings of the last run of this `Run`: its paint lines that named faces
        the run did not make (an edit removed that lineage), in file order."""
        misses = [miss for found in self.interpreter.misses.values() for miss in found]
        return paint_warnings(self.program, misses)

    def prediction(
        self, generations: int | None = None, max_faces: int | None = None
    ) -> Prediction:
        """The face-count prediction of generations 0..N (default: the run's), before any
        geometry; with `max_faces` its rows end at the first generation over it."""
        count = self.generations if generations is None else generation_count(generations)
        return predict(self.program, self.start, count, max_faces=max_faces)

    def with_start(self, start: PolyMesh) -> Run:
        """The same run from `start` (the seed with more face attributes, e.g. `watch`'s
        `seed_face`): the same faces, so the same budget."""
        return Run(self.path, self.compiled, self.interpreter, start, self.generations)


def prepare(
    path: str | Path,
    params: dict[str, float] | None = None,
    seed: int | None = None,
    generations: int | None = None,
    max_faces: int | None = DEFAULT_MAX_FACES,
    *,
    knob: str = "max_faces=",
    trace: bool = False,
    compiled: Compiled | None = None,
) -> Run:
    """Compile (unless `compiled` is the file already compiled), paint the seed and check the
    face budget, before anything is built: BudgetError when a seed shape or the prediction of
    `generations` (default: the file's) is over `max_faces` (None: no budget); `knob` is how
    the caller raises it. With `trace` every step is kept (`runtime.interpreter.explain`)."""
    path = Path(path)
    if compiled is None:
        compiled = compile_program(path, params)
    program = compiled.program
    count = generation_count(program.generations if generations is None else generations)
    interpreter = Interpreter(program, seed, trace=trace)
    start = interpreter.start(path.parent, max_faces, knob=knob)
    if max_faces is not None:
        prediction = predict(program, start, count, max_faces=max_faces)
        error = budget_error(prediction, max_faces, knob)
        if error:
            raise BudgetError(error)
        warm_up(prediction.rows[-1].faces)  # a big result: load the validator's kernels now
    return Run(path, compiled, interpreter, start, count)
