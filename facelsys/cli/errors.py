"""How the command line answers an error: the one place a raised error becomes an exit code
and a message (with `--json`, also a JSON answer on stdout).

    0  success
    1  an invalid result: the mesh is not a closed 2-manifold (InvalidResult), or not
       printable with --strict (NotPrintable); nothing is written
    2  bad input or usage: an unreadable or malformed file, a rule file with errors
       (CompileError), a run over its face budget (BudgetError), a bad flag or value
  130  interrupted (Ctrl-C); nothing is written

Commands return 0, or 1 for a verdict they were asked for (`validate` of an invalid mesh,
`fuzz` finding a failure); everything else they raise. The error types of the heavy layers
are imported only when an error is answered, so start-up pays nothing for them.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any

from facelsys.base.errors import BudgetError, FacelsysError
from facelsys.progress import EXIT_INTERRUPTED, interrupted

if TYPE_CHECKING:
    from facelsys.compiler.diagnostics import CompileError
    from facelsys.driver import InvalidResult

EXIT_OK, EXIT_INVALID, EXIT_BAD_INPUT = 0, 1, 2

# What a command raises that `main` answers (anything else is a bug: its traceback shows).
ANSWERED = (KeyboardInterrupt, OSError, FacelsysError, ValueError)


class NotPrintable(FacelsysError):
    """`--strict` refuses a valid mesh the printability report has findings on (exit 1);
    `printability` is the report's JSON, which `--json` answers with."""

    def __init__(self, message: str, printability: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.printability = printability


def answer(args: argparse.Namespace | None, error: BaseException) -> int:
    """Print what went wrong (stderr; with --json also stdout) and return the exit code."""
    if isinstance(error, KeyboardInterrupt):
        interrupted()
        return EXIT_INTERRUPTED
    if isinstance(error, BrokenPipeError):  # output piped into `head` and the like
        sys.stderr.close()
        return EXIT_OK
    if isinstance(error, OSError):  # "name: No such file or directory", not "[Errno 2] ..."
        where = f"{error.filename}: " if error.filename else ""
        return _bad_input(args, f"{where}{error.strerror or error}")
    if isinstance(error, NotPrintable):
        found = {"error": str(error), "printability": error.printability}
        return _result_refused(args, str(error), found if error.printability else {})
    if not isinstance(error, FacelsysError) or isinstance(error, BudgetError):
        return _bad_input(args, str(error))
    from facelsys.compiler.diagnostics import CompileError  # lazy: start-up

    if isinstance(error, CompileError):
        return _compile_errors(args, error)
    from facelsys.driver import InvalidResult  # lazy: start-up

    if isinstance(error, InvalidResult):
        return _invalid(args, error)
    return _bad_input(args, str(error))


def _json_answer(args: argparse.Namespace | None, answer: dict[str, Any]) -> None:
    if getattr(args, "json", False):
        where = {"file": str(args.file)} if hasattr(args, "file") else {}
        print(json.dumps({**where, "ok": False, **answer}, indent=2))


def _bad_input(args: argparse.Namespace | None, message: str) -> int:
    """Exit 2: the message on stderr, and with --json also as JSON on stdout."""
    print(f"facelsys: error: {message}", file=sys.stderr)
    _json_answer(args, {"error": message})
    return EXIT_BAD_INPUT


def _compile_errors(args: argparse.Namespace | None, error: CompileError) -> int:
    """Exit 2: every located error, or with --json the diagnostics as JSON (only)."""
    from facelsys.compiler.diagnostics import to_dict  # lazy: start-up

    if getattr(args, "json", False):
        _json_answer(args, {"diagnostics": [to_dict(e) for e in error.errors]})
    else:
        count = len(error.errors)
        print(f"{error}\n{count} error{'s' if count != 1 else ''}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _invalid(args: argparse.Namespace | None, error: InvalidResult) -> int:
    """Exit 1: which mesh is invalid, why (the diagnosis), and the validator's report."""
    diagnosis = error.diagnosis
    subject = "the result" if error.whole else f"generation {error.generation}"
    debugged = getattr(args, "debug", True)  # `run` without --debug: say what finds it
    tip = "" if debugged else " (run with --debug to find the generation)"
    text = f"{subject} is not a valid mesh{diagnosis.suffix}{error.hint}"
    found = {**diagnosis.report.to_dict(), "diagnosis": diagnosis.to_dict()}
    return _result_refused(args, text, found, f"{tip}\n{diagnosis.report}")


def _result_refused(
    args: argparse.Namespace | None, text: str, found: dict[str, Any], after: str = ""
) -> int:
    """Exit 1: nothing was written; with --json what was found as JSON too."""
    _json_answer(args, found or {"error": text})
    print(f"facelsys: error: {text}; nothing written{after}", file=sys.stderr)
    return EXIT_INVALID
