"""The `facelsys` console script (pyproject's entry point) and `run_command` for tools that
run the command line in their own process (tools/example_hashes.py).

Importing the command line costs argparse only (facelsys/cli/parser.py builds the chosen
command's options and imports its module when it runs), so `--version`, `--help` and a Ctrl-C
during start-up (exit 130, one line) are answered before any numpy or lark import.
"""

from __future__ import annotations

import sys

from facelsys.cli import main as cli_main


def main() -> int:
    return run_command(sys.argv[1:])


def run_command(argv: list[str]) -> int:
    """The command line on `argv`, in this process: its exit code, also where argparse
    ends the process (--help, --version, a usage error)."""
    try:
        return cli_main(argv)
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else int(stop.code is not None)
