"""The Python API: `facelsys.generate` and `facelsys.family`, what `facelsys run` and
`facelsys family` do, with their face budget and validation."""

from __future__ import annotations

from pathlib import Path

from facelsys.base.limits import DEFAULT_MAX_FACES
from facelsys.core.mesh import PolyMesh
from facelsys.driver.run import prepare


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
    run = prepare(path, params, seed, generations, max_faces)
    return [member.mesh for member in run.members(validate=validate)]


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
        generations: how many generations to run (default: the file's `generations`), a
            whole number from 0 to 1,000 (a ValueError otherwise).
        params: values for the file's `param`s, as `-D name=value` gives them.
        seed: the random seed (default: the file's `random`).
        max_faces: refuse, before anything is built, a run the face-count prediction says
            could exceed this many faces: the command line's default (20M, about 20 GB of
            peak memory); None turns the budget off.
        validate: check that the result is a closed, oriented, connected 2-manifold.

    Returns the final mesh (with the `finally` steps applied), its faces labelled, with the
    provenance attributes `rule`, `generation`, `lineage`, `path` (the hash of the face's
    path, which `paint L at K on ...` lines name) and `label_args`.

    Raises:
        CompileError: the rule file has errors (each located, as `facelsys check` prints).
        BudgetError: the prediction is over `max_faces`.
        MeshValidityError: `validate` is on and the result is not a valid mesh (the
            diagnosis names the rules that made the faces at fault, as the CLI does).
        ExpressionError: a per-face value is not a finite real number (naming the rule,
            its role or parameter, the generation and how many faces).
        ProgramRunError: an operator cannot do what a rule asks of its faces (naming
            the rule).
    All are `facelsys.FacelsysError`s; a rule file that cannot be read is a CompileError
    naming it.
    """
    return prepare(path, params, seed, generations, max_faces).result(validate=validate)
