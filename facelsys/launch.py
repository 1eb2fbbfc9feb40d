"""The `facelsys` console script: answers `--version` and a Ctrl-C during start-up before the
command line's heavy imports (numpy, lark, the mesh libraries: most of a second) are done.

Python's own handling would print the import's traceback and die by the signal (exit -2 as a
subprocess sees it); a shell expects 130.
"""

from __future__ import annotations

import sys

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report it


def main() -> int:
    return run_command(sys.argv[1:])


def run_command(argv: list[str]) -> int:
    """The command line on `argv`, in this process: its exit code."""
    try:
        if argv in (["--version"], ["-V"]):
            from facelsys import __version__

            print(f"facelsys {__version__}")
            return 0
        from facelsys.cli import main as cli_main

        return cli_main(argv)
    except KeyboardInterrupt:
        interrupted()
        return EXIT_INTERRUPTED


def interrupted() -> None:
    """One line; on a terminal first off the line the ^C was echoed on."""
    step_off = "\n" if sys.stderr.isatty() else ""
    print(f"{step_off}facelsys: interrupted; nothing written", file=sys.stderr)
