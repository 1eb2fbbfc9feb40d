"""The commands that run a rule file again and again: `watch` (a live page, re-run on every
save) and `fuzz` (a search of its params, seeds and generations for an unprintable result).
Each imports its own machinery when it runs: the page server, or Hypothesis."""

from __future__ import annotations

import argparse

from facelsys.cli.common import defines
from facelsys.cli.errors import EXIT_INVALID, EXIT_OK


def watch(args: argparse.Namespace) -> int:
    from facelsys.watch.routes import serve  # lazy: start-up (fuzz needs none of it)

    if args.file.suffix != ".flsys":
        raise ValueError(f"watch runs a .flsys rule file, not {args.file.name}")
    if not args.file.is_file():
        raise ValueError(f"{args.file}: no such file")
    return serve(args, defines(args.define))


def fuzz(args: argparse.Namespace) -> int:
    from facelsys.fuzz import fuzz as search  # lazy: start-up (Hypothesis, for fuzz alone)

    units = args.units or "mm"
    result = search(
        args.file, args.examples, args.max_faces, args.min_feature, units, args.jobs, args.scheduler
    )
    if result.case is None:
        if not args.quiet:
            print(f"no failure in {result.examples} examples")
        return EXIT_OK
    print(f"failure: {result.problem}")
    print("minimal failing case:")
    print(f"  {result.command(args.file, args.min_feature, units)}")
    return EXIT_INVALID
