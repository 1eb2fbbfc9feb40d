"""The `.flsys` compiler: source text -> typed AST -> checked -> operation IR.

Passes, one module each: `parse` (grammar `grammar/flsys.lark`, Lark LALR) -> `ast`;
`imports` (files and their imports); `check` (names, types, folded constants, warnings);
`lower` (-> `ir`); `printer` (IR -> canonical source). `compile_file` runs them all.

The compiler knows operators, schemes and seeds only through the `Catalogue` it is given
(`facelsys.lang.catalogue`); the front ends give it the default one through the driver
(`facelsys.driver.compile_program`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from facelsys.compiler.check import Checker
from facelsys.compiler.diagnostics import CompileError, FlsysWarning
from facelsys.compiler.imports import load_modules
from facelsys.compiler.lower import Lowering
from facelsys.compiler.parse import paused_collection
from facelsys.lang import ir
from facelsys.lang.catalogue import Catalogue


@dataclass(frozen=True)
class Compiled:
    """A compiled program, the warnings found on the way, and the sources (for messages)."""

    program: ir.Program
    warnings: tuple[FlsysWarning, ...]
    sources: dict[str, str]


def compile_file(
    path: str | Path,
    defines: Mapping[str, float] | None = None,
    *,
    catalogue: Catalogue,
    text: str | None = None,
    read_seed_mesh: bool = True,
) -> Compiled:
    """Compile a rule file (or `text` under the name `path`) against `catalogue`; raise
    `CompileError` with every error found. With `read_seed_mesh` a `seed mesh` file is read
    too (it is checked, and its labels matched with the rules). The parser refuses nesting
    deeper than `facelsys.base.limits` allows, so no pass recurses deeper than that."""
    with paused_collection():
        modules, sources = load_modules(Path(path), text)
        symbols = Checker(catalogue, defines, read_seed_mesh).check(modules)
        if symbols.errors:
            errors = sorted(
                symbols.errors,
                key=lambda e: (e.span.file, e.span.line, e.span.column) if e.span else ("", 0, 0),
            )
            raise CompileError(errors, sources)
        program = Lowering(symbols, catalogue).program(modules)
    return Compiled(program, tuple(symbols.warnings), sources)


def compile_source(
    text: str, defines: Mapping[str, float] | None = None, *, catalogue: Catalogue
) -> Compiled:
    """Compile program text on its own (imports resolve relative to the current folder; a
    `seed mesh` file is not read: the text has no folder of its own to find it in)."""
    return compile_file("<string>", defines, catalogue=catalogue, text=text, read_seed_mesh=False)


__all__ = ["CompileError", "Compiled", "compile_file", "compile_source"]
