"""`facelsys check` (located errors and warnings; with --predict the face counts per
generation) and `facelsys compile` (the IR, as canonical source or JSON)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from facelsys.cli.common import compiled, prepared
from facelsys.cli.errors import EXIT_OK
from facelsys.compiler.diagnostics import to_dict as diagnostic_dict
from facelsys.compiler.printer import to_source


def check(args: argparse.Namespace) -> int:
    program = compiled(args)
    prediction = prepared(args, program).prediction() if args.predict else None
    if args.json:
        report: dict[str, Any] = {
            "file": str(args.file),
            "ok": True,
            "diagnostics": [diagnostic_dict(w) for w in program.warnings],
        }
        if prediction is not None:
            report["prediction"] = prediction.to_dict()
        print(json.dumps(report, indent=2))
        return EXIT_OK
    if args.quiet:
        if prediction is not None:
            print(prediction.table())
        return EXIT_OK
    rules = len(program.program.rules)
    warnings = len(program.warnings)
    print(
        f"{args.file}: ok ({rules} rule{'s' if rules != 1 else ''}, "
        f"{warnings} warning{'s' if warnings != 1 else ''})"
    )
    if prediction is not None:
        print(prediction.table())
    return EXIT_OK


def compile_ir(args: argparse.Namespace) -> int:
    program = compiled(args).program
    print(program.to_json() if args.json else to_source(program), end="\n" if args.json else "")
    return EXIT_OK
