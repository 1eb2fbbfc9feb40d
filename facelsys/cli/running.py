"""The commands that run a rule file and write what it makes: `run` (the mesh), `family`
(one mesh per generation and family.json) and `explain` (a face's chain of rules)."""

from __future__ import annotations

import argparse
import json
import sys
import time

from facelsys.base.atomic import atomic_write
from facelsys.base.limits import generation_count
from facelsys.base.wording import plural
from facelsys.cli.common import prepared
from facelsys.cli.errors import EXIT_OK, NotPrintable
from facelsys.cli.meshes import mesh_stats
from facelsys.compiler.diagnostics import render_all
from facelsys.compiler.diagnostics import to_dict as diagnostic_dict
from facelsys.driver import InvalidResult, validated
from facelsys.io import check_writable, load_mesh, save_mesh
from facelsys.io.size import size_factor
from facelsys.io.threemf import PAINTED_LABELS
from facelsys.printable import report_printability
from facelsys.progress import ProgressLine
from facelsys.runtime.interpreter import explain as explained


def run(args: argparse.Namespace) -> int:
    """`facelsys run`: prepare (compile, budget) -> run -> validate -> printability ->
    write, the output checked writable before any of it."""
    check_writable(args.output)  # before the run, not after minutes of it
    with ProgressLine(args.quiet) as progress:
        plan = prepared(args)
        mesh = plan.built(progress, every_generation=args.debug)
        report = validated(mesh, plan.program, plan.generations, phase=progress.phase)
        units = args.units or "mm"
        if args.size is not None:  # before the printability report: it measures what prints
            mesh = mesh.replace(vertices=mesh.vertices * size_factor(mesh, args.size, units))
        sources = [r.source for r in plan.program.rules]
        printable, refused = report_printability(mesh, args, sources, progress.phase)
        if refused:
            raise NotPrintable("not printable (--strict)", printable and printable.to_dict())
        progress.phase(f"writing {args.output}")
        save_mesh(mesh, args.output, units=units)
    used = len(mesh.label_counts())
    if args.output.suffix.lower() == ".3mf" and used > PAINTED_LABELS and not args.quiet:
        print(
            f"facelsys: note: {used} labels have faces; the 3MF paints the first "
            f"{PAINTED_LABELS} for PrusaSlicer, one extruder each (the others print with "
            "extruder 1)",
            file=sys.stderr,
        )
    warned = plan.warnings()  # paint lines whose paths named faces the run did not make
    if warned and not args.json and not args.quiet:
        print(render_all(warned, plan.compiled.sources), file=sys.stderr)
    if args.json:
        summary = {"file": str(args.file), "ok": True, "output": str(args.output)}
        extra = {"printability": printable.to_dict()} if printable else {}
        if warned:
            extra["warnings"] = [diagnostic_dict(w) for w in warned]
        print(json.dumps({**summary, **mesh_stats(mesh), **extra}, indent=2))
    elif not args.quiet:
        print(
            f"wrote {args.output}: {mesh.n_faces:,} faces, {mesh.n_vertices:,} vertices, "
            f"genus {report.genus} ({plural(len(mesh.label_counts()), 'label')})"
        )
    return EXIT_OK


def _generation_range(text: str) -> tuple[int, int]:
    """--gens A..B (or B: 0..B), each a generation count, A <= B."""
    low, sep, high = text.partition("..")
    try:
        first, last = (int(low), int(high)) if sep else (0, int(low))
    except ValueError:
        raise ValueError(f"--gens {text!r}: write A..B, e.g. 0..5") from None
    try:
        generation_count(last)
    except ValueError as error:
        raise ValueError(f"--gens {text}: {error}") from None
    if not 0 <= first <= last:
        raise ValueError(f"--gens {text}: need 0 <= first <= last")
    return first, last


def family(args: argparse.Namespace) -> int:
    """`facelsys family`: generations A..B of one run, each written as `run -n K` writes
    it, with family.json (and a contact sheet); a failed family leaves no file behind."""
    first, last = _generation_range(args.gens)
    args.generations = last
    with ProgressLine(args.quiet) as progress:
        plan = prepared(args)
        args.output.mkdir(parents=True, exist_ok=True)
        rows = []
        started = time.perf_counter()
        try:
            for generation, member, report in plan.members(first, progress):
                target = args.output / f"gen-{generation:02d}.{args.format}"
                factor = 1.0 if args.size is None else size_factor(member, args.size)
                if args.size is not None:
                    member = member.replace(vertices=member.vertices * factor)
                save_mesh(member, target)
                lo, hi = member.bounds
                rows.append(
                    {
                        "generation": generation,
                        "file": target.name,
                        "vertices": report.n_vertices,
                        "edges": report.n_edges,
                        "faces": report.n_faces,
                        "faces_per_label": member.label_counts(),
                        "bounding_box": {"min": lo.tolist(), "max": hi.tolist()},
                        "volume": None if report.volume is None else report.volume * factor**3,
                        "seconds": round(time.perf_counter() - started, 4),
                    }
                )
        except InvalidResult:
            for row in rows:  # a failed family leaves nothing half-written behind
                (args.output / row["file"]).unlink(missing_ok=True)
            raise
        summary = {"program": str(args.file), "seed": plan.interpreter.seed, "generations": rows}
        if args.sheet is not None:
            from facelsys.render import contact_sheet  # lazy: start-up (pyvista)

            progress.phase(f"rendering the contact sheet {args.sheet}")
            panels = [
                (
                    f"gen {row['generation']}: {row['faces']:,} faces",
                    load_mesh(args.output / row["file"]),
                )
                for row in rows
            ]
            contact_sheet(panels, args.sheet)
        with atomic_write(args.output / "family.json", "w") as handle:
            json.dump(summary, handle, indent=2)
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        print(f"wrote {plural(len(rows), 'mesh', 'meshes')} and family.json to {args.output}")
    return EXIT_OK


def explain(args: argparse.Namespace) -> int:
    """`facelsys explain`: the traced run's face K (of the mesh `run` writes), its chain of
    rules and scheme steps back to its seed face."""
    plan = prepared(args, trace=True)
    chain = explained(plan.interpreter, plan.built(), args.face)
    if args.json:
        print(json.dumps({"file": str(args.file), "face": args.face, "chain": chain}, indent=2))
    else:
        print("\n".join(chain))
    return EXIT_OK
