"""The one sequence every front end runs: compile -> budget -> run -> validate.

`generate` and `family` are the Python API (`facelsys.generate`, `facelsys.family`); the
command line, `watch`, `view`, `render` and `fuzz` go through the same steps, so a notebook
gets the command line's face budget and validation.
"""

from __future__ import annotations

from pathlib import Path

from facelsys.base.errors import BudgetError
from facelsys.base.limits import DEFAULT_MAX_FACES, MAX_GENERATIONS
from facelsys.compiler import compile_file
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import MeshValidityError, failures_text
from facelsys.core.validate import validate as validated
from facelsys.lang import ir
from facelsys.runtime.diagnose import diagnose
from facelsys.runtime.interpreter import Interpreter
from facelsys.runtime.predict import check_budget


def prepared(
    path: str | Path,
    last: int | None,
    params: dict[str, float] | None,
    seed: int | None,
    max_faces: int | None,
) -> tuple[Interpreter, PolyMesh, int]:
    """Compile, paint the seed and check the budget: what every API run does first."""
    program = compile_file(path, params).program
    last = program.generations if last is None else last
    if isinstance(last, bool) or not isinstance(last, int) or not 0 <= last <= MAX_GENERATIONS:
        raise ValueError(
            f"generations must be a whole number from 0 to {MAX_GENERATIONS:,}, got {last!r}"
        )
    interpreter = Interpreter(program, seed)
    mesh = interpreter.start(Path(path).parent, max_faces, knob="max_faces=")
    if max_faces is not None:
        error = check_budget(program, mesh, last, max_faces, knob="max_faces=")
        if error:
            raise BudgetError(error)
    return interpreter, mesh, last


def checked(program: ir.Program, mesh: PolyMesh, generation: int, validate: bool) -> PolyMesh:
    """`mesh`, or MeshValidityError with the CLI's diagnosis (which rule, crossing faces)."""
    if validate:
        report = validated(mesh)
        if not report.ok:
            diagnosis = diagnose(program, mesh, report)
            raise MeshValidityError(
                f"generation {generation}: not a closed 2-manifold mesh{diagnosis.suffix}\n"
                f"{failures_text(diagnosis.report)}",
                diagnosis.report,
            )
    return mesh


def family(
    path: str | Path,
    generations: int | None = None,
    params: dict[str, float] | None = None,
    seed: int | None = None,
    *,
    max_faces: int | None = DEFAULT_MAX_FACES,
    validate: bool = True,
) -> list[PolyMesh]:
    """The meshes of generations 0..N of a rule file, in one run: the Python API behind
    `facelsys family`, each member what `generate(path, k)` returns (`finally` steps applied).

    Parameters and errors are `generate`'s; the budget applies to generation N.
    Returns N + 1 meshes, generation 0 (the painted seed) first.
    """
    interpreter, mesh, last = prepared(path, generations, params, seed, max_faces)
    members = []
    for generation in range(0, last + 1):
        if generation:
            mesh = interpreter.run(mesh, generation, first=generation)
        member = interpreter.finish(mesh, generation) if interpreter.program.final else mesh
        members.append(checked(interpreter.program, member, generation, validate))
    return members


def generate(
    path: str | Path,
    generations: int | None = None,
    params: dict[str, float] | None = None,
    seed: int | None = None,
    *,
    max_faces: int | None = DEFAULT_MAX_FACES,
    validate: bool = True,
) -> PolyMesh:
    """Compile and run a rule file: the Python API behind `facelsys run`, with its checks.

    Parameters:
        path: the `.flsys` rule file (its imports and `seed mesh` files are found beside it).
        generations: how many generations to run (default: the file's `generations`).
        params: values for the file's `param`s, as `-D name=value` gives them.
        seed: the random seed (default: the file's `random`).
        max_faces: refuse, before anything is built, a run the face-count prediction says
            could exceed this many faces: the command line's default (20M, about 20 GB of
            peak memory); None turns the budget off.
        validate: check that the result is a closed, oriented, connected 2-manifold.

    Returns the final mesh (with the `finally` steps applied), its faces labelled, with the
    provenance attributes `rule`, `generation`, `lineage` and `label_args`.

    Raises:
        CompileError: the rule file has errors (each located, as `facelsys check` prints).
        BudgetError: the prediction is over `max_faces`.
        MeshValidityError: `validate` is on and the result is not a valid mesh.
        ExpressionError: a per-face value is not a finite real number (naming the rule,
            its role or parameter, the generation and how many faces).
        ProgramRunError: an operator cannot do what a rule asks of its faces (naming
            the rule).
    All are `facelsys.FacelsysError`s; a rule file that cannot be read is a CompileError
    naming it.
    """
    interpreter, mesh, last = prepared(path, generations, params, seed, max_faces)
    mesh = interpreter.finish(interpreter.run(mesh, last), last)
    return checked(interpreter.program, mesh, last, validate)
