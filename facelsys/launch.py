"""The `facelsys` console script (pyproject's entry point) and `run_command` for tools that
run the command line in their own process (tools/example_hashes.py).

The command line itself costs argparse to import (facelsys/cli/parser.py builds the chosen
command's options and imports its module when it runs), so `--version` and `--help` are
answered before any numpy or lark import. A Ctrl-C while it loads ends the way one during a
command does: one line and exit 130, not an import's traceback and death by the signal (-2,
as a subprocess sees it), where a shell expects 130.
"""

from __future__ import annotations

import sys

from facelsys.progress import EXIT_INTERRUPTED, interrupted


def main() -> int:
    return run_command(sys.argv[1:])


def run_command(argv: list[str]) -> int:
    """The command line on `argv`, in this process: its exit code, also where argparse
    ends the process (--help, --version, a usage error)."""
    try:
        from facelsys.cli import main as cli_main  # lazy: start-up (a Ctrl-C in it answered)
    except KeyboardInterrupt:
        interrupted()
        return EXIT_INTERRUPTED
    try:
        return cli_main(argv)
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else int(stop.code is not None)
