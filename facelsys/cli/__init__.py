"""The `facelsys` command line: flags (`parser`), one module per group of commands (`meshes`:
seed, seeds, validate, stats, apply, ops; `checking`: check, compile; `running`: run, family,
explain; `pictures`: render, view; `live`: watch, fuzz), each calling the driver
(facelsys/driver/), and `errors`: how a raised error becomes an exit code.

Exit codes: 0 success, 1 an invalid result (the mesh is not a closed 2-manifold, or not
printable with --strict), 2 bad input or usage (unreadable file, unknown seed, bad flag, over
the face budget), 130 interrupted.

Importing this package costs argparse only; a command's own imports come when it runs.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from facelsys.base.limits import DEFAULT_MAX_FACES
from facelsys.cli.errors import ANSWERED, EXIT_BAD_INPUT, EXIT_INVALID, EXIT_OK, answer
from facelsys.cli.parser import EXPLAIN_MAX_FACES, PAGE_MAX_FACES, build_parser, command_of

__all__ = [
    "DEFAULT_MAX_FACES",
    "EXIT_BAD_INPUT",
    "EXIT_INVALID",
    "EXIT_OK",
    "EXPLAIN_MAX_FACES",
    "PAGE_MAX_FACES",
    "build_parser",
    "main",
]


def main(argv: Sequence[str] | None = None) -> int:
    """The command line on `argv` (default: the process's arguments): its exit code."""
    words = list(sys.argv[1:] if argv is None else argv)
    args = None
    try:
        command = command_of(words)
        args = build_parser([command] if command else []).parse_args(words)
        if args.builds_meshes:
            from facelsys.base.memory import run_memory_policy  # lazy: start-up

            run_memory_policy()
        return int(args.run(args))
    except ANSWERED as error:
        return answer(args, error)
