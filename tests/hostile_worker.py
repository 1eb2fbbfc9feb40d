"""Runs facelsys command lines one after another in this process, under a memory cap and a
per-case alarm, and prints one JSON line per case: its exit code, what it printed and any
exception that escaped the command line (what a user would see as a traceback).

Used by test_hostile.py: one process for many cases keeps the imports to one; the parent
restarts it past a case that kills or hangs it. Input on stdin: {"cases": [[name, argv], ...],
"timeout": seconds, "memory": bytes, "cwd": folder}.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import signal
import sys
import traceback


class Hang(BaseException):
    """The case ran past its alarm."""


def _alarm(signum, frame):
    raise Hang


def main() -> None:
    job = json.loads(sys.stdin.readline())
    soft = int(job["memory"])
    resource.setrlimit(resource.RLIMIT_AS, (soft, resource.getrlimit(resource.RLIMIT_AS)[1]))
    os.chdir(job["cwd"])
    from facelsys import cli

    signal.signal(signal.SIGALRM, _alarm)
    for name, argv in job["cases"]:
        print(json.dumps({"name": name, "started": True}), flush=True)
        out, err = io.StringIO(), io.StringIO()
        escaped = None
        code = None
        signal.alarm(int(job["timeout"]))
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = cli.main(argv)
                except SystemExit as stop:  # argparse's usage errors
                    code = stop.code if isinstance(stop.code, int) else 2
        except Hang:
            escaped = "hang: past the alarm"
        except BaseException:
            escaped = traceback.format_exc(limit=-6)
        finally:
            signal.alarm(0)
        result = {
            "name": name,
            "code": code,
            "stdout": out.getvalue()[-2000:],
            "stderr": err.getvalue()[-4000:],
            "escaped": escaped,
        }
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
