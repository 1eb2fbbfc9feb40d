"""The one sequence every front end runs: compile -> budget -> run -> validate.

`prepare` compiles a rule file, paints its seed and checks the face budget against the
prediction, building nothing: a `Run`. `Run.built` runs it (the generations, then the
`finally` steps), `validated` checks a mesh (`Run.result` does both), `Run.members` gives each
generation's mesh of one run; printability (facelsys.core.printability) and writing
(facelsys.io.save_mesh, atomic) follow where a front end wants them. Every failure is a typed
`FacelsysError` (CompileError, BudgetError, ExpressionError, ProgramRunError, InvalidResult,
MeshFormatError) or, for a bad count or value, a ValueError.

`generate` and `family` (`api`) are the Python API (`facelsys.generate`, `facelsys.family`);
the command line, `watch`, `view`, `render` and `fuzz` call `prepare` too, so a notebook gets
the command line's face budget and validation, and all of them check a generation count in
one place (`facelsys.base.limits.generation_count`).

The parts: `compiling` (the compiler call), `run` (prepare, Run, validated), `api`. Names are
loaded on first use (PEP 562), so `facelsys check` imports `compiling` alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from facelsys.base.lazy import lazy_attributes

# public name -> the module that defines it
_EXPORTS = {
    "compile_program": "facelsys.driver.compiling",
    "InvalidResult": "facelsys.driver.run",
    "Member": "facelsys.driver.run",
    "Run": "facelsys.driver.run",
    "prepare": "facelsys.driver.run",
    "validated": "facelsys.driver.run",
    "family": "facelsys.driver.api",
    "generate": "facelsys.driver.api",
}
__all__ = [
    "InvalidResult",
    "Member",
    "Run",
    "compile_program",
    "family",
    "generate",
    "prepare",
    "validated",
]

if TYPE_CHECKING:
    from facelsys.driver.api import family, generate
    from facelsys.driver.compiling import compile_program
    from facelsys.driver.run import InvalidResult, Member, Run, prepare, validated


__getattr__ = lazy_attributes(__name__, _EXPORTS, globals())


def __dir__() -> list[str]:
    return sorted(__all__)
