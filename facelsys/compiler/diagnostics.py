"""Diagnostics: every error and warning carries a source span, and prints as

    file:line:col: error: message
        rule Body -> extrud(height: 1)
                     ^^^^^^
    hint: did you mean 'extrude'?

Errors are typed (`FlsysSyntaxError`, `FlsysNameError`, ...) so callers and tests can ask for
exactly one kind; several found in one pass travel together in a `CompileError`.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from facelsys.base.errors import FacelsysError


@dataclass(frozen=True)
class Span:
    """A region of a source file: 1-based line and column of its first and last character."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "end_line": self.end_line,
            "end_column": self.end_column,
        }


class FlsysError(FacelsysError):
    """A problem with a rule file, located in it."""

    kind = "error"

    def __init__(self, message: str, span: Span | None, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.span = span
        self.hint = hint


class FlsysSyntaxError(FlsysError):
    """The text does not follow the grammar."""


class FlsysNameError(FlsysError):
    """An unknown or duplicated name: label, operator, parameter, role, param, seed."""


class FlsysTypeError(FlsysError):
    """A value of the wrong kind: a number where a truth value is needed, and so on."""


class FlsysValueError(FlsysError):
    """A value of the right kind out of its range, or a set of values that does not add up."""


class FlsysImportError(FlsysError):
    """An import that cannot be read or that imports itself."""


class FlsysDepthError(FlsysError):
    """Nesting deeper than `facelsys.base.limits` allows (expressions, nested operators): found
    by the parser, before any pass walks the tree."""


@dataclass(frozen=True)
class FlsysWarning:
    """A warning: legal, probably not what was meant."""

    message: str
    span: Span | None
    hint: str | None = None


class CompileError(FacelsysError):
    """One or more errors found in a rule file; `errors` lists them in source order."""

    def __init__(self, errors: Sequence[FlsysError], sources: dict[str, str]) -> None:
        self.errors = list(errors)
        self.sources = sources
        super().__init__(render_all(self.errors, sources))


def did_you_mean(name: str, choices: Iterable[str]) -> str | None:
    """'did you mean 'x'?' for the nearest choice, or None."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else None


def render(
    item: FlsysError | FlsysWarning,
    sources: dict[str, str],
    lines_of: dict[str, list[str]] | None = None,
) -> str:
    """The file:line:col line, the source line with a caret under the span, and the hint
    (`lines_of`: the sources split in lines, when rendering many items of one file)."""
    kind = "warning" if isinstance(item, FlsysWarning) else "error"
    message = item.message
    span = item.span
    if span is None:
        lines = [f"{kind}: {message}"]
    else:
        lines = [f"{span}: {kind}: {message}"]
        source_lines = _lines(span.file, sources, {} if lines_of is None else lines_of)
        if source_lines is not None and 1 <= span.line <= len(source_lines):
            line = source_lines[span.line - 1]
            end = span.end_column if span.end_line == span.line else len(line) + 1
            shown, column, width = _window(line, span.column, max(1, end - span.column))
            lines.append(f"    {shown}")
            lines.append("    " + " " * (column - 1) + "^" * width)
    if item.hint:
        lines.append(f"hint: {item.hint}")
    return "\n".join(lines)


def _lines(file: str, sources: dict[str, str], split: dict[str, list[str]]) -> list[str] | None:
    if file not in split:
        text = sources.get(file)
        if text is None:
            return None
        split[file] = text.split("\n")
    return split[file]


# A source line longer than this is shown as a window around the span (a 2 MB line is not
# echoed whole).
WIDEST_LINE = 160


def _window(line: str, column: int, width: int) -> tuple[str, int, int]:
    """(the text shown of `line`, the span's column in it, the caret's width)."""
    if len(line) <= WIDEST_LINE:
        return line, column, width
    first = max(0, column - 1 - WIDEST_LINE // 3)
    last = min(len(line), first + WIDEST_LINE)
    before = "..." if first > 0 else ""
    shown = before + line[first:last] + ("..." if last < len(line) else "")
    column = column - first + len(before)
    return shown, column, max(1, min(width, last - first - (column - 1 - len(before))))


def render_all(items: Sequence[FlsysError | FlsysWarning], sources: dict[str, str]) -> str:
    lines_of: dict[str, list[str]] = {}  # each file split once, however many items
    return "\n".join(render(item, sources, lines_of) for item in items)


def to_dict(item: FlsysError | FlsysWarning) -> dict[str, Any]:
    """A diagnostic as JSON-ready data (for `--json`)."""
    return {
        "severity": "warning" if isinstance(item, FlsysWarning) else "error",
        "type": type(item).__name__,
        "message": item.message,
        "hint": item.hint,
        "span": item.span.to_dict() if item.span else None,
    }
