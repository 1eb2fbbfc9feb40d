"""Reading a rule file and the files it imports, imports first, each file once.

What is read as a rule file: a regular file (not a FIFO, device or folder; a symlink loop is
an error) of at most `MAX_RULE_FILE_BYTES`, checked before it is read, that is UTF-8 text
without NUL bytes. An import must also name a `.flsys` file, and so must the file a symlink
leads to: `import "/etc/shadow"` is refused by its name before it is opened, so no line of a
file that is not a rule file can appear in a syntax error. A file that cannot be read is
named with the reason, never with its content.
"""

from __future__ import annotations

import os
from pathlib import Path

from facelsys.base.files import InputFileError, open_input, read_limited
from facelsys.compiler import ast
from facelsys.compiler.diagnostics import CompileError, FlsysError, FlsysImportError, Span
from facelsys.compiler.parse import parse

LIBRARY_STATEMENTS = (ast.Import, ast.LabelDecl, ast.ParamDecl, ast.Rule, ast.Step)
# 1 MiB: a rule file is text someone wrote (or painted: ~60k painted faces). Parsing costs
# ~30 us a token here: 3.8 MB of paint terms took 28 s and 800 MB, 1 MiB takes ~7 s.
MAX_RULE_FILE_BYTES = 1 << 20
RULE_SUFFIX = ".flsys"


class UnreadableRuleFile(Exception):
    """Why a file cannot be read as a rule file (a message without the file's content)."""

    def __init__(self, reason: str, hint: str | None = None) -> None:
        super().__init__(reason)
        self.reason, self.hint = reason, hint


def read_rule_file(path: Path) -> str:
    """The text of a rule file, or `UnreadableRuleFile` (see the module docstring); an
    `OSError` (a missing file, no permission) passes through."""
    try:
        with open_input(path, "a rule file", MAX_RULE_FILE_BYTES) as (handle, size):
            data = read_limited(handle, path, size + 1, MAX_RULE_FILE_BYTES)
    except InputFileError as error:
        raise UnreadableRuleFile(error.reason) from None
    except ValueError as error:  # a path with a NUL byte in it
        raise UnreadableRuleFile(str(error)) from None
    nul = data.find(b"\0")
    if nul >= 0:
        raise UnreadableRuleFile(
            f"binary data (a NUL byte at byte {nul}): not a rule file", "rule files are text"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise UnreadableRuleFile(
            f"not UTF-8 text (byte {error.start})", "save the file as UTF-8"
        ) from None


def _not_a_rule_file(written: str, target: Path) -> str | None:
    """Why an import of `written` (found at `target`) is not a rule file by name, or None."""
    if not written.lower().endswith(RULE_SUFFIX):
        return f"not a {RULE_SUFFIX} file"
    real = os.path.realpath(target)
    if not real.lower().endswith(RULE_SUFFIX):
        return f"it leads to {real}, which is not a {RULE_SUFFIX} file"
    return None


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
                text = read_rule_file(file)
            except OSError as error:
                errors.append(FlsysImportError(f"cannot read {name}: {error.strerror}", via))
                return
            except UnreadableRuleFile as error:
                errors.append(
                    FlsysImportError(f"cannot read {name}: {error.reason}", via, error.hint)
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
            refused = _not_a_rule_file(statement.path, target)
            if refused:
                errors.append(
                    FlsysImportError(
                        f"cannot import {statement.path}: {refused}",
                        statement.span,
                        f"imports name {RULE_SUFFIX} rule files",
                    )
                )
                continue
            key = Path(os.path.realpath(target))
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

    visit(path, text, (Path(os.path.realpath(path)),), None)
    if errors:
        raise CompileError(errors, sources)
    return modules, sources
