"""Compiling a rule file for the front ends: the compiler and what it checks against.

Kept apart from the run (facelsys/driver/run.py) so `facelsys check` and `compile` import the
compiler only, not the interpreter and what it runs on.
"""

from __future__ import annotations

from pathlib import Path

from facelsys.catalogue import default_catalogue
from facelsys.compiler import Compiled, compile_file


def compile_program(path: str | Path, params: dict[str, float] | None = None) -> Compiled:
    """The rule file compiled (its `param` values from `params`), or a CompileError with every
    error located: the one place the front ends call the compiler."""
    return compile_file(path, params, catalogue=default_catalogue())
