"""The printability report on the command line: the shared flags of `run`, `validate` and
`stats`, and how findings reach the user (warnings on stderr, or errors with `--strict`).

Shared by the command modules (facelsys/cli/running.py and meshes.py) and their parser.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import numpy as np

from facelsys.base.memory import available_bytes
from facelsys.core.mesh import PolyMesh
from facelsys.core.printability import UNITS_MM, PrintabilityReport, printability

# Peak memory of the report per triangle, measured: bounded (a verdict, or stopped at
# AUTO_PAIRS) about 210 B (10.2M clean triangles, 2.1 GB) and 176 B (3M triangles, walls
# touching); finding every pair grows with the pairs: 466 B at 3M triangles with 10.8M face
# pairs, 450 B at bench_run's 10M.
BYTES_PER_TRIANGLE = 300
BYTES_PER_TRIANGLE_EVERY_PAIR = 700

# Above this many triangles `run` and `stats` skip the report unless asked (--printability or
# --strict): every result of the default face budget (20M faces) in quads or triangles is
# checked, at about 1.2 s per million triangles (the bounded report: see AUTO_PAIRS).
# `validate` always checks.
AUTO_TRIANGLES = 40_000_000
SECONDS_PER_TRIANGLE = 1.2e-6  # what the notes say a report takes: 1.2 s per M measured (README)

# Unasked (no --printability or --strict), the search stops once it has this many touching
# triangle pairs: where walls meet flat a mesh of 2M triangles has 15M of them, and finding
# them all took 100 s of a 105 s run; the report then says "at least".
AUTO_PAIRS = 200_000


def add_printability_options(
    p: argparse.ArgumentParser, strict: bool = True, always: bool = False
) -> None:
    """--min-feature, --units and (with `strict`) --strict and --no-printability; unless the
    command `always` checks, also --printability (check above AUTO_TRIANGLES too)."""
    p.add_argument(
        "--min-feature",
        type=float,
        metavar="X",
        help="smallest edge and wall the printer can make, in model units (checks them)",
    )
    p.add_argument(
        "--units",
        choices=sorted(UNITS_MM),
        help="what one model unit is (default: the unit a 3MF file records, else mm; 3MF "
        "files written record it)",
    )
    if strict:  # commands that report (fuzz always checks, and always strictly)
        p.add_argument(
            "--strict", action="store_true", help="any printability finding is an error (exit 1)"
        )
        which = p.add_mutually_exclusive_group()
        which.add_argument(
            "--no-printability",
            action="store_true",
            help="skip the printability report (about 1.2 s per million triangles)",
        )
        if always:
            p.set_defaults(printability=True)
        else:
            which.add_argument(
                "--printability",
                action="store_true",
                help=f"find every touching pair (unasked, the report stops at {AUTO_PAIRS:,} "
                f"and says 'at least'), and report above {AUTO_TRIANGLES:,} triangles too",
            )


def report_bytes(triangles: int, every_pair: bool) -> int:
    """What the report of `triangles` is expected to take at its peak: more when it must find
    every touching pair (--printability, validate) than when it is bounded."""
    return triangles * (BYTES_PER_TRIANGLE_EVERY_PAIR if every_pair else BYTES_PER_TRIANGLE)


def report_printability(
    mesh: PolyMesh,
    args: argparse.Namespace,
    rule_sources: Sequence[str] | None = None,
    phase: Callable[[str], None] | None = None,
) -> tuple[PrintabilityReport | None, bool]:
    """The report for a valid mesh (None with --no-printability), its findings printed on
    stderr as warnings (or errors with --strict); True when --strict refuses the mesh.
    `phase` hears when the check starts (a progress line)."""
    if args.no_printability:
        return None, False
    triangles = int(np.maximum(mesh.face_degree - 2, 0).sum())
    if triangles > AUTO_TRIANGLES and not (args.strict or args.printability):
        print(
            f"facelsys: note: printability not checked: {triangles:,} triangles, over "
            f"{AUTO_TRIANGLES:,} (about {SECONDS_PER_TRIANGLE * triangles:.0f} s or more); "
            "--printability or --strict checks",
            file=sys.stderr,
        )
        return None, False
    # --strict asks for a verdict: the self-intersection search stops at its first pair;
    # unasked, at AUTO_PAIRS pairs
    most = None if args.strict or args.printability else AUTO_PAIRS
    every_pair = most is None and not args.strict
    needed = report_bytes(triangles, every_pair)
    available = available_bytes()
    if available is not None and needed > 0.8 * available:
        kind = "error" if args.strict else "warning"
        print(
            f"facelsys: {kind}: printability report skipped: {triangles:,} triangles need "
            f"about {needed / 2**30:.1f} GiB, more than this machine has free "
            "(--no-printability silences this)",
            file=sys.stderr,
        )
        return None, bool(args.strict)
    if args.min_feature is not None and not args.min_feature > 0:
        raise ValueError(f"--min-feature must be positive, got {args.min_feature:g}")
    if phase is not None:
        phase(f"checking printability of {triangles:,} triangles")
    report = printability(
        mesh, args.min_feature, args.units or "mm", rule_sources, args.strict, most
    )
    for finding in report.findings:
        # Advisory findings (bent faces) are notes outside --strict, not warnings.
        if args.strict:
            kind, what = "error", "not printable: "
        elif finding.advisory:
            kind, what = "note", ""
        else:
            kind, what = "warning", "not printable: "
        print(f"facelsys: {kind}: {what}{finding.message}", file=sys.stderr)
    return report, bool(args.strict and not report.flawless)
