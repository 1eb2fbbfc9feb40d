"""Reading a rule file and the files it imports, imports first, each file once."""

from __future__ import annotations

import os
from pathlib import Path

from facelsys.compiler import ast
from facelsys.compiler.diagnostics import CompileError, FlsysError, FlsysImportError, Span
from facelsys.compiler.parse import parse

LIBRARY_STATEMENTS = (ast.Import, ast.LabelDecl, ast.ParamDecl, ast.Rule, ast.Step)


def load_modules(path: Path, text: str | None = None) -> tuple[list[ast.Module], dict[str, str]]:
    """The modules of `path` and everything it imports (depth first, imports before their
    importer), and the source text of each by file name; cycles and unreadable imports are
    located errors."""
    sources: dict[str, str] = {}
    modules: list[ast.Module] = []
    errors: list[FlsysError] = []
    done: set[Path] = set()

    def visit(file: Path, text: str | None, chain: tuple[Path, ...], via: Span | None) -> None:
        """`file` as the user would write it (for messages); `chain` of resolved paths."""
        name = os.path.normpath(file) if text is None else str(file)
        if text is None:
            try:
                text = file.read_text(encoding="utf-8")
            except OSError as error:
                errors.append(FlsysImportError(f"cannot read {name}: {error.strerror}", via))
                return
            except UnicodeDecodeError as error:
                errors.append(
                    FlsysImportError(
                        f"{name} is not UTF-8 text (byte {error.start})",
                        via,
                        "save the file as UTF-8",
                    )
                )
                return
        sources[name] = text
        try:
            module = parse(text, name)
        except CompileError as error:
            errors.extend(error.errors)
            return
        for statement in module.statements:
            if not isinstance(statement, ast.Import):
                continue
            target = file.parent / statement.path
            key = target.resolve()
            if key in chain:
                cycle = " -> ".join(p.name for p in (*chain, key))
                errors.append(FlsysImportError(f"import cycle: {cycle}", statement.span))
                continue
            if key not in done:
                visit(target, None, (*chain, key), statement.span)
        if len(chain) > 1:  # an imported file: declarations and rules only
            for statement in module.statements:
                if not isinstance(statement, LIBRARY_STATEMENTS):
                    errors.append(
                        FlsysImportError(
                            "an imported file may hold only import, label, param, rule and "
                            "step lines",
                            statement.span,
                            "set seed, generations and random in the main file",
                        )
                    )
        done.add(chain[-1])
        modules.append(module)

    visit(path, text, (path.resolve(),), None)
    if errors:
        raise CompileError(errors, sources)
    return modules, sources
