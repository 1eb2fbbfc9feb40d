"""`facelsys sweep`: a rule file over a grid of params, seeds and generation counts, each case
run as `facelsys run` runs it, on a local process pool or a Dask cluster (facelsys/sweep/).

This module's top imports argparse alone: the parser builds the command's options from it
(`options`) when the command line names `sweep`; what runs it is imported by `sweep`.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from facelsys.base.limits import DEFAULT_MAX_FACES, MAX_SWEEP_CASES

# Thumbnails are drawn for results up to this many faces (a picture of more takes seconds).
PICTURE_FACES = 200_000
# A word that is a value, not a flag, though it starts with '-': a negative number, range or
# list (`-3..2`, `-3,-1`, `-0.5..0.5:3`).
NEGATIVE_VALUE = re.compile(r"^-\.?\d[\d.,:eE+-]*$")


def options(p: argparse.ArgumentParser) -> None:
    """The command's flags (its help is the user's manual for combining them)."""
    from facelsys.io import FORMATS  # lazy: start-up (only `sweep --help` and a sweep list them)
    from facelsys.printable import add_printability_options  # lazy: start-up

    p.description = (
        "Runs FILE once per case and writes DIR/results.parquet and DIR/results.csv (a row per "
        "case), DIR/meshes/<case>.<format> and DIR/index.html (a contact sheet over the table, "
        "sortable by any column). The cases are the product of every -D param's values, the "
        "--samples random points (over the params with a declared range that no -D names), "
        "the --seeds and the --gens; params not given keep the file's value, and the seed and "
        f"generations default to the file's. At most {MAX_SWEEP_CASES:,} cases. Each case goes "
        "through the driver as `facelsys run` (face budget before anything is built, "
        "validation, printability); a failing case is a row with its error and the others go "
        "on. Re-running the same command skips the cases in the table (Ctrl-C keeps the table "
        "of the cases finished), so a larger grid reuses them."
    )
    # argparse takes a word after a flag for its value when it looks like a negative number
    # ('-3', '-0.5'), else for a flag: so `--seeds -3..2` and `-D` values such as `-1,2`
    # reach their checks (which name what is wrong) rather than 'expected one argument'.
    # The sweep has no flag that looks like such a value.
    p._negative_number_matcher = NEGATIVE_VALUE  # no public way to widen it
    p.add_argument("file", type=Path, help="the .flsys rule file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output folder")
    p.add_argument(
        "-D",
        "--define",
        action="append",
        default=[],
        metavar="NAME=VALUES",
        help="a declared param's values: a list (h=0.2,0.4,0.6), a grid of K even steps, both "
        "ends included (h=0.2..1.0:5), or one value; checked against its declared range",
    )
    p.add_argument(
        "--samples",
        type=int,
        metavar="K",
        help="K random points, uniform in the declared ranges of the params no -D names, "
        "crossed with the -D values, seeds and gens",
    )
    p.add_argument(
        "--sample-seed",
        type=int,
        default=0,
        metavar="S",
        help="the random samples' seed (default 0: the same K points every run)",
    )
    p.add_argument(
        "--seeds", metavar="A..B|LIST", help="random seeds, 0 or more (default: the file's)"
    )
    p.add_argument("--gens", metavar="A..B|LIST", help="generation counts (default: the file's)")
    p.add_argument(
        "--format", default="ply", choices=sorted(FORMATS), help="mesh format (default ply)"
    )
    p.add_argument("--stats-only", action="store_true", help="write the table only, no mesh files")
    p.add_argument(
        "--max-faces",
        type=int,
        help=f"refuse a case predicted to exceed this, before it is built (default "
        f"{DEFAULT_MAX_FACES:,} divided by --jobs, so the pool's cases together fit as one "
        f"run does; {DEFAULT_MAX_FACES:,} on a cluster)",
    )
    engine = p.add_mutually_exclusive_group()
    engine.add_argument(
        "-j", "--jobs", type=int, help="local worker processes (default: the cores)"
    )
    engine.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask distributed cluster at ADDRESS (tcp://host:8786); its workers "
        "need facelsys installed, not the rule file",
    )
    pictures = p.add_mutually_exclusive_group()
    pictures.add_argument("--no-pictures", action="store_true", help="no thumbnails in the gallery")
    pictures.add_argument(
        "--picture-faces",
        type=int,
        default=PICTURE_FACES,
        metavar="N",
        help=f"thumbnails of results up to N faces (default {PICTURE_FACES:,})",
    )
    p.add_argument(
        "--case-timeout",
        type=float,
        metavar="SECONDS",
        help="a case running longer is ended (its worker process killed, on a cluster "
        "restarted) and recorded with status 'timed out'; the others go on (default: none)",
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="also re-run the cases the table records as failed",
    )
    add_printability_options(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    p.set_defaults(run=sweep)


def sweep(args: argparse.Namespace) -> int:
    from facelsys.cli.errors import EXIT_OK  # lazy: start-up
    from facelsys.progress import EXIT_INTERRUPTED, ProgressLine  # lazy: start-up
    from facelsys.sweep.cases import Grid, parse_axis, parse_generations, parse_seeds  # lazy: idem
    from facelsys.sweep.engine import Engine, default_jobs, prestart  # lazy: start-up
    from facelsys.sweep.runner import plan_sweep, run_sweep  # lazy: start-up
    from facelsys.sweep.worker import Settings  # lazy: start-up

    grid = Grid(
        axes=tuple(parse_axis(item) for item in args.define),
        samples=args.samples,
        sample_seed=args.sample_seed,
        seeds=None if args.seeds is None else parse_seeds(args.seeds),
        generations=None if args.gens is None else parse_generations(args.gens),
    )
    jobs = default_jobs() if args.jobs is None else args.jobs
    engine = Engine(jobs, args.scheduler, args.case_timeout)
    if 1 <= jobs <= 1024:
        prestart(engine)  # the pool's server warms while the sweep is planned
    budget = args.max_faces
    if budget is None:
        budget = DEFAULT_MAX_FACES if args.scheduler else DEFAULT_MAX_FACES // max(jobs, 1)
    mode = "never" if args.no_printability else "always" if args.printability else "auto"
    settings = Settings(
        format=args.format,
        stats_only=args.stats_only,
        max_faces=budget,
        printability=mode,
        strict=args.strict,
        min_feature=args.min_feature,
        units=args.units or "mm",
        picture_faces=0 if args.no_pictures or args.stats_only else args.picture_faces,
    )
    plan = plan_sweep(args.file, args.output, grid, settings, engine, args.retry_failed)
    with ProgressLine(args.quiet) as progress:
        progress.phase(f"sweeping {args.file.name} on {engine.describe()}")
        tally = run_sweep(plan, progress)
    failed = ", ".join(f"{count:,} {status}" for status, count in sorted(tally.failed.items()))
    done = (
        f"{tally.run:,} cases run ({tally.run - tally.failures:,} ok"
        f"{', ' + failed if failed else ''}), {tally.skipped:,} skipped as done"
    )
    if tally.interrupted:
        print(
            f"\nfacelsys: interrupted; {done}: their rows are in {args.output / 'results.parquet'}"
            " (run the same command again to do the rest)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if not args.quiet:
        print(f"swept {tally.total:,} cases of {args.file} into {args.output}: {done}")
    return EXIT_OK
