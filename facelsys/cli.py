"""The `facelsys` command line: a thin layer that parses flags and calls the library.

Exit codes: 0 success, 1 an invalid result (the mesh is not a closed 2-manifold), 2 bad input
or usage (unreadable file, unknown seed, bad flag).
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from facelsys import __version__
from facelsys.base.errors import BudgetError, FacelsysError
from facelsys.base.limits import DEFAULT_MAX_FACES, MAX_GENERATIONS
from facelsys.base.memory import run_memory_policy
from facelsys.base.wording import plural
from facelsys.catalogue import operators_markdown, operators_text, schemes_text
from facelsys.compiler import Compiled, compile_file
from facelsys.compiler.diagnostics import CompileError, render_all
from facelsys.compiler.diagnostics import to_dict as diagnostic_dict
from facelsys.compiler.printer import to_source
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import SEEDS, make_seed
from facelsys.core.validate import validate
from facelsys.io import FORMATS, atomic_write, check_writable, load_mesh, save_mesh
from facelsys.io.threemf import model_units
from facelsys.lang import ir
from facelsys.launch import EXIT_INTERRUPTED, interrupted
from facelsys.ops import apply_operator, get_operator
from facelsys.ops.recipe import lineage_of
from facelsys.ops.registry import ParamSpec
from facelsys.printable import add_printability_options, report_printability
from facelsys.progress import ProgressLine
from facelsys.runtime.diagnose import diagnose
from facelsys.runtime.interpreter import Interpreter, explain
from facelsys.runtime.labelling import RoleLabels, label_roles
from facelsys.runtime.paint import painted_seed, seed_mesh
from facelsys.runtime.predict import check_budget, predict

EXIT_OK, EXIT_INVALID, EXIT_BAD_INPUT = 0, 1, 2
# The default face budget of commands that show the mesh in a browser page (view, watch): past a few
# million faces the page itself (base64 arrays, WebGL buffers) is what stalls.
PAGE_MAX_FACES = 2_000_000
# `explain` keeps every generation's mesh of its traced run.
EXPLAIN_MAX_FACES = 2_000_000


class InvalidResult(Exception):
    """A generation produced an invalid mesh (exit 1)."""


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 on usage errors (its default too) with our prefix."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"facelsys: error: {message}\n")


def _formats_help() -> str:
    return ", ".join(f"{ext} ({desc})" for ext, desc in FORMATS.items())


def _seed_call(name: str, params: list[str]) -> tuple[str, list[float]]:
    """`torus 8 4` or `torus(8, 4)` (as `facelsys seeds` and rule files write it)."""
    text = " ".join([name, *params])
    match = re.fullmatch(r"\s*([A-Za-z_]\w*)\s*(?:\((.*)\))?\s*", text) if "(" in text else None
    if match:
        name, inside = match.group(1), match.group(2) or ""
        params = [part for part in re.split(r"[,\s]+", inside) if part]
    if name not in SEEDS:
        hint = difflib.get_close_matches(name, list(SEEDS), n=1)
        extra = f"; did you mean '{hint[0]}'?" if hint else f" (seeds: {', '.join(SEEDS)})"
        raise ValueError(f"unknown seed {name!r}{extra}")
    try:
        return name, [float(p) for p in params]
    except ValueError:
        raise ValueError(f"seed {name}: parameters must be numbers, got {params}") from None


def _cmd_seed(args: argparse.Namespace) -> int:
    name, params = _seed_call(args.name, args.params)
    mesh = make_seed(name, *params)
    save_mesh(mesh, args.output)
    if not args.quiet:
        print(f"wrote {args.output}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    return EXIT_OK


def _cmd_seeds(args: argparse.Namespace) -> int:
    for shape in SEEDS.values():
        params = f"({', '.join(shape.params)})" if shape.params else ""
        print(f"{shape.name + params:<36} {shape.summary}")
    return EXIT_OK


def _mesh_with_units(args: argparse.Namespace) -> PolyMesh:
    """The mesh file, and --units from what a 3MF records when not given."""
    mesh = load_mesh(args.file, validate=False)
    if args.units is None and Path(args.file).suffix.lower() == ".3mf":
        args.units = model_units(args.file)
    return mesh


def _cmd_validate(args: argparse.Namespace) -> int:
    mesh = _mesh_with_units(args)
    report = validate(mesh)
    printable, refused = report_printability(mesh, args) if report.ok else (None, False)
    if not report.ok:  # a negative volume of a sound surface: crossing or inside-out?
        report = diagnose(None, mesh, report).report
    if args.json:
        extra = {"printability": printable.to_dict()} if printable else {}
        print(json.dumps({"file": str(args.file), **report.to_dict(), **extra}, indent=2))
    else:
        print(f"{args.file}: {report}")
        if printable and printable.ok:
            print(f"{args.file}: {printable.lines()[0]}")
    return EXIT_OK if report.ok and not refused else EXIT_INVALID


def mesh_stats(mesh: PolyMesh) -> dict[str, Any]:
    """The numbers `facelsys stats` prints, as a JSON-ready dict."""
    report = validate(mesh)
    per_degree = np.bincount(mesh.face_degree)
    degree_counts = {str(d): int(per_degree[d]) for d in np.flatnonzero(per_degree)}
    return {
        "vertices": report.n_vertices,
        "edges": report.n_edges,
        "faces": report.n_faces,
        "euler_characteristic": report.euler_characteristic,
        "genus": report.genus,
        "components": report.components,
        "valid": report.ok,
        "faces_per_label": mesh.label_counts(),
        "faces_per_degree": degree_counts,
        "bounding_box": {"min": mesh.bounds[0].tolist(), "max": mesh.bounds[1].tolist()},
        "volume": report.volume,
        "area": float(mesh.face_areas.sum()) if report.check("finite").ok else None,
    }


def _cmd_stats(args: argparse.Namespace) -> int:
    mesh = _mesh_with_units(args)
    stats = mesh_stats(mesh)
    printable, refused = report_printability(mesh, args) if stats["valid"] else (None, False)
    if printable:
        stats["printability"] = printable.to_dict()
    if args.json:
        print(json.dumps({"file": str(args.file), **stats}, indent=2))
        return EXIT_INVALID if refused else EXIT_OK
    lo, hi = stats["bounding_box"]["min"], stats["bounding_box"]["max"]
    lines = [
        f"file        {args.file}",
        f"V E F       {stats['vertices']} {stats['edges']} {stats['faces']}",
        f"euler       {stats['euler_characteristic']}"
        + (f" (genus {stats['genus']})" if stats["genus"] is not None else ""),
        f"components  {stats['components']}",
        "valid       " + ("yes" if stats["valid"] else "no (run facelsys validate for details)"),
        "labels      " + ", ".join(f"{name}: {n}" for name, n in stats["faces_per_label"].items()),
        "degrees     " + ", ".join(f"{d}-gons: {n}" for d, n in stats["faces_per_degree"].items()),
        "bbox        "
        + " .. ".join("(" + ", ".join(f"{x:.6g}" for x in p) + ")" for p in (lo, hi)),
        "volume      " + (f"{stats['volume']:.6g}" if stats["volume"] is not None else "-"),
        "area        " + (f"{stats['area']:.6g}" if stats["area"] is not None else "-"),
    ]
    if printable:
        notes = len(printable.findings) - len(printable.defects)
        noted = f" ({plural(notes, 'note')}: see above)" if notes else ""
        lines.append("printable   " + ("yes" + noted if printable.ok else "no (see the warnings)"))
    print("\n".join(lines))
    return EXIT_INVALID if refused else EXIT_OK


def _parse_assignment(text: str, what: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name or not value:
        raise ValueError(f"{what} {text!r} is not of the form NAME=VALUE")
    return name.strip(), value.strip()


def _cmd_apply(args: argparse.Namespace) -> int:
    mesh = load_mesh(args.mesh)
    operator = get_operator(args.operator)
    params = {}
    for item in args.param:
        name, value = _parse_assignment(item, "parameter")
        params[name] = _operator_value(operator.param(name), value)
    faces = None
    if args.label is not None:
        if args.label not in mesh.labels.names:
            known = ", ".join(mesh.labels.names)
            raise ValueError(f"{args.mesh} has no label {args.label!r} (labels: {known})")
        faces = mesh.face_label == mesh.labels.id(args.label)
    table = mesh.labels
    mapping: dict[str, RoleLabels] = {}
    for item in args.role:
        role, value = _parse_assignment(item, "role")
        names, sep, start = value.partition("@")
        for name in names.split(","):
            table = table.with_label(name.strip())
        ids = tuple(table.id(name.strip()) for name in names.split(","))
        if sep and start != "random" and not start.isdigit():
            raise ValueError(f"--role {item}: after @ comes a start, 0 or more, or random")
        mapping[role] = RoleLabels(ids, None if start == "random" else int(start or 0))
    mesh = mesh.replace(labels=table)
    result = apply_operator(mesh, args.operator, faces, **params)
    labels = label_roles(result, [mapping], lineage_of(mesh), seed=args.seed)
    out = result.mesh.replace(face_label=labels)
    report = validate(out)
    if not report.ok:
        diagnosis = diagnose(None, out, report)
        clampable = any(spec.name == "clamp" for spec in operator.params)
        hint = (
            "; -p clamp=true limits each extrusion to the room it has"
            if diagnosis.cause == "crossing" and clampable and not params.get("clamp")
            else ""
        )
        print(
            f"facelsys: error: the result is not a valid mesh{diagnosis.suffix}{hint}, nothing "
            f"written\n{diagnosis.report}",
            file=sys.stderr,
        )
        return EXIT_INVALID
    save_mesh(out, args.output)
    if not args.quiet:
        per_label = ", ".join(f"{name} {count:,}" for name, count in out.label_counts().items())
        print(f"wrote {args.output}: {out.n_faces:,} faces ({per_label})")
    return EXIT_OK


def _operator_value(spec: ParamSpec, text: str) -> float:
    """An operator parameter's value as `-p` gives it: true/false for a switch (as rule files
    write it), else a number."""
    if spec.kind == "bool":
        switch = {"true": 1.0, "false": 0.0}.get(text.lower())
        if switch is None:
            raise ValueError(f"parameter {spec.name}: {text!r} is not true or false")
        return switch
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"parameter {spec.name}: {text!r} is not a number") from None


def _defines(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, value = _parse_assignment(item, "-D")
        try:
            out[name] = float(value)
        except ValueError:
            raise ValueError(f"-D {name}: {value!r} is not a number") from None
    return out


def _compile(args: argparse.Namespace) -> Compiled | int:
    """Compile args.file, printing diagnostics; an exit code when it fails."""
    if Path(args.file).suffix.lower().lstrip(".") in FORMATS:
        print(
            f"facelsys: error: {args.file} is a mesh; this command takes the .flsys rule file "
            "(`facelsys stats`, `validate` and `view` take meshes)",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    try:
        compiled = compile_file(args.file, _defines(args.define))
    except CompileError as error:
        if args.json:
            print(
                json.dumps(
                    {
                        "file": str(args.file),
                        "ok": False,
                        "diagnostics": [diagnostic_dict(e) for e in error.errors],
                    },
                    indent=2,
                )
            )
        else:
            print(render_all(error.errors, error.sources), file=sys.stderr)
            count = len(error.errors)
            print(f"{count} error{'s' if count != 1 else ''}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.json and compiled.warnings and not getattr(args, "quiet", False):
        print(render_all(compiled.warnings, compiled.sources), file=sys.stderr)
    return compiled


def _cmd_check(args: argparse.Namespace) -> int:
    compiled = _compile(args)
    if isinstance(compiled, int):
        return compiled
    prediction = None
    if args.predict:
        program = compiled.program
        seed = painted_seed(program, seed_mesh(program, Path(args.file).parent))
        prediction = predict(program, seed, args.generations)
    if args.json:
        report: dict[str, Any] = {
            "file": str(args.file),
            "ok": True,
            "diagnostics": [diagnostic_dict(w) for w in compiled.warnings],
        }
        if prediction is not None:
            report["prediction"] = prediction.to_dict()
        print(json.dumps(report, indent=2))
        return EXIT_OK
    rules = len(compiled.program.rules)
    warnings = len(compiled.warnings)
    print(
        f"{args.file}: ok ({rules} rule{'s' if rules != 1 else ''}, "
        f"{warnings} warning{'s' if warnings != 1 else ''})"
    )
    if prediction is not None:
        print(prediction.table())
    return EXIT_OK


def _cmd_compile(args: argparse.Namespace) -> int:
    compiled = _compile(args)
    if isinstance(compiled, int):
        return compiled
    print(
        compiled.program.to_json() if args.json else to_source(compiled.program),
        end="\n" if args.json else "",
    )
    return EXIT_OK


def _check_budget(program: ir.Program, seed: PolyMesh, generations: int, max_faces: int) -> None:
    """BudgetError (exit 2) when the prediction is over `max_faces`."""
    error = check_budget(program, seed, generations, max_faces)
    if error:
        raise BudgetError(error)


def _run_program(
    args: argparse.Namespace, progress: ProgressLine | None = None
) -> tuple[Any, PolyMesh] | int:
    """Compile args.file, check the face budget, run it (validating each generation with
    --debug) and its finally steps: (program, mesh), or an exit code."""
    if progress is None:
        with ProgressLine(args.quiet) as own:
            return _run_program(args, own)
    compiled = _compile(args)
    if isinstance(compiled, int):
        return compiled
    program = compiled.program
    generations = program.generations if args.generations is None else args.generations
    interpreter = Interpreter(program, args.seed)
    mesh = interpreter.start(Path(args.file).parent, args.max_faces)
    _check_budget(program, mesh, generations, args.max_faces)

    def check_generation(generation: int, current: PolyMesh) -> None:
        report = validate(current)
        if not report.ok:
            diagnosis = diagnose(program, current, report)
            raise InvalidResult(
                f"generation {generation} is not a valid mesh{diagnosis.suffix}\n{diagnosis.report}"
            )

    debug = getattr(args, "debug", False)
    try:
        mesh = interpreter.run(
            mesh,
            generations,
            progress,
            check_generation if debug else None,
        )
        return program, interpreter.finish(mesh, generations)
    except InvalidResult as error:
        print(f"facelsys: error: {error}; nothing written", file=sys.stderr)
        return EXIT_INVALID


def _cmd_run(args: argparse.Namespace) -> int:
    check_writable(args.output)  # before the run, not after minutes of it
    with ProgressLine(args.quiet) as progress:
        return _run_and_write(args, progress)


def _run_and_write(args: argparse.Namespace, progress: ProgressLine) -> int:
    outcome = _run_program(args, progress)
    if isinstance(outcome, int):
        return outcome
    program, mesh = outcome
    progress.phase(f"validating {mesh.n_faces:,} faces")
    report = validate(mesh)
    if not report.ok:
        progress.phase("looking for the cause")
        diagnosis = diagnose(program, mesh, report)
        if args.json:
            found = {**diagnosis.report.to_dict(), "diagnosis": diagnosis.to_dict()}
            print(json.dumps({"file": str(args.file), "ok": False, **found}, indent=2))
        print(
            f"facelsys: error: the result is not a valid mesh{diagnosis.suffix}; "
            f"nothing written (run with "
            f"--debug to find the generation)\n{diagnosis.report}",
            file=sys.stderr,
        )
        return EXIT_INVALID
    sources = [r.source for r in program.rules]
    printable, refused = report_printability(mesh, args, sources, progress.phase)
    if refused:
        print("facelsys: error: not printable (--strict); nothing written", file=sys.stderr)
        return EXIT_INVALID
    progress.phase(f"writing {args.output}")
    save_mesh(mesh, args.output, units=args.units or "mm")
    if args.json:
        summary = {"file": str(args.file), "ok": True, "output": str(args.output)}
        extra = {"printability": printable.to_dict()} if printable else {}
        print(json.dumps({**summary, **mesh_stats(mesh), **extra}, indent=2))
    elif not args.quiet:
        print(
            f"wrote {args.output}: {mesh.n_faces:,} faces, {mesh.n_vertices:,} vertices, "
            f"genus {report.genus} ({plural(len(mesh.label_counts()), 'label')})"
        )
    return EXIT_OK


def _cmd_explain(args: argparse.Namespace) -> int:
    compiled = _compile(args)
    if isinstance(compiled, int):
        return compiled
    program = compiled.program
    generations = program.generations if args.generations is None else args.generations
    interpreter = Interpreter(program, args.seed, trace=True)
    start = interpreter.start(Path(args.file).parent, args.max_faces)
    _check_budget(program, start, generations, args.max_faces)
    mesh = interpreter.run(start, generations)
    mesh = interpreter.finish(mesh, generations)  # face K of the written file, as `run` writes it
    chain = explain(interpreter, mesh, args.face)
    if args.json:
        print(json.dumps({"file": str(args.file), "face": args.face, "chain": chain}, indent=2))
    else:
        print("\n".join(chain))
    return EXIT_OK


def _generation_count(text: str) -> int:
    """argparse type of -n: a whole number, 0 or more."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} generations: need 0 or more")
    if value > MAX_GENERATIONS:
        raise argparse.ArgumentTypeError(
            f"{value} generations: at most {MAX_GENERATIONS:,} (a growing program meets the face "
            "budget long before)"
        )
    return value


def _generation_range(text: str) -> tuple[int, int]:
    low, sep, high = text.partition("..")
    try:
        first, last = (int(low), int(high)) if sep else (0, int(low))
    except ValueError:
        raise ValueError(f"--gens {text!r}: write A..B, e.g. 0..5") from None
    if last > MAX_GENERATIONS:
        raise ValueError(f"--gens {text}: at most {MAX_GENERATIONS:,} generations")
    return first, last


def _cmd_family(args: argparse.Namespace) -> int:
    with ProgressLine(args.quiet) as progress:
        return _family(args, progress)


def _family(args: argparse.Namespace, progress: ProgressLine) -> int:
    compiled = _compile(args)
    if isinstance(compiled, int):
        return compiled
    program = compiled.program
    first, last = _generation_range(args.gens)
    if not 0 <= first <= last:
        raise ValueError(f"--gens {args.gens}: need 0 <= first <= last")
    interpreter = Interpreter(program, args.seed)
    mesh = interpreter.start(Path(args.file).parent, args.max_faces)
    _check_budget(program, mesh, last, args.max_faces)
    args.output.mkdir(parents=True, exist_ok=True)
    rows = []
    started = time.perf_counter()
    for generation in range(0, last + 1):
        if generation:
            mesh = interpreter.run(mesh, generation, first=generation)
        if generation < first:
            continue
        # Each member is what `run -n generation` writes: with the finally steps applied.
        member = interpreter.finish(mesh, generation) if program.final else mesh
        report = validate(member)
        if not report.ok:
            for row in rows:  # a failed family leaves nothing half-written behind
                (args.output / row["file"]).unlink(missing_ok=True)
            print(
                f"facelsys: error: generation {generation} is not a valid mesh; stopped, "
                f"nothing written\n{report}",
                file=sys.stderr,
            )
            return EXIT_INVALID
        target = args.output / f"gen-{generation:02d}.{args.format}"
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
                "volume": report.volume,
                "seconds": round(time.perf_counter() - started, 4),
            }
        )
        progress(generation, last, mesh)
    summary = {"program": str(args.file), "seed": interpreter.seed, "generations": rows}
    if args.sheet is not None:
        from facelsys.render import contact_sheet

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


def _size(text: str) -> tuple[int, int]:
    width, sep, height = text.lower().partition("x")
    try:
        size = (int(width), int(height))
    except ValueError:
        raise ValueError(f"--size {text!r}: write WIDTHxHEIGHT, e.g. 1024x768") from None
    if not sep or min(size) < 16 or max(size) > 8192:
        raise ValueError(f"--size {text!r}: each side must lie in 16..8192")
    return size


def _result_or_mesh_file(args: argparse.Namespace) -> PolyMesh | int:
    """What `render` and `view` show: a `.flsys` file's result (or an exit code when the
    run fails), or any mesh file facelsys reads."""
    if args.file.suffix == ".flsys":
        outcome = _run_program(args)
        return outcome if isinstance(outcome, int) else outcome[1]
    return load_mesh(args.file)


def _cmd_render(args: argparse.Namespace) -> int:
    from facelsys.render import render

    if args.output.suffix.lower() != ".png":
        raise ValueError(f"render writes PNG: name the output *.png, not {args.output.name}")
    mesh = _result_or_mesh_file(args)
    if isinstance(mesh, int):
        return mesh
    render(
        mesh, args.output, _size(args.size), args.view, None if args.edges is None else args.edges
    )
    if not args.quiet:
        print(f"wrote {args.output}: {mesh.n_faces:,} faces, view {args.view}")
    return EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    from facelsys.viewer import write_view

    if args.output.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"view writes HTML: name the output *.html, not {args.output.name}")
    mesh = _result_or_mesh_file(args)
    if isinstance(mesh, int):
        return mesh
    size = write_view(mesh, args.output, args.file.name)
    if not args.quiet:
        print(f"wrote {args.output}: {mesh.n_faces:,} faces, {size / 1e6:.1f} MB")
    return EXIT_OK


def _cmd_watch(args: argparse.Namespace) -> int:
    from facelsys.watch.session import serve

    if args.file.suffix != ".flsys":
        raise ValueError(f"watch runs a .flsys rule file, not {args.file.name}")
    if not args.file.is_file():
        raise ValueError(f"{args.file}: no such file")
    return serve(args, _defines(args.define))


def _cmd_fuzz(args: argparse.Namespace) -> int:
    from facelsys.fuzz import fuzz

    units = args.units or "mm"
    result = fuzz(args.file, args.examples, args.max_faces, args.min_feature, units)
    if result.case is None:
        print(f"no failure in {result.examples} examples")
        return EXIT_OK
    print(f"failure: {result.problem}")
    print("minimal failing case:")
    print(f"  {result.command(args.file, args.min_feature, units)}")
    return EXIT_INVALID


def _cmd_ops(args: argparse.Namespace) -> int:
    if args.markdown:
        print(operators_markdown(), end="")
    else:
        print(operators_text() + "\n" + schemes_text(), end="")
    return EXIT_OK


def _program_options(
    p: argparse.ArgumentParser,
    seed: bool = True,
    budget: bool | int = False,
    file_help: str = "the .flsys rule file",
) -> None:
    """The options every command that compiles a rule file shares; `budget` adds
    --max-faces (True: the default budget; a number: that default)."""
    p.add_argument("file", type=Path, help=file_help)
    p.add_argument(
        "-D",
        "--define",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a param (checked against its range)",
    )
    p.add_argument("--json", action="store_true", help="diagnostics (and results) as JSON")
    if seed:
        p.add_argument("--seed", type=int, help="override the file's random seed")
    if budget:
        limit = DEFAULT_MAX_FACES if budget is True else budget
        p.add_argument(
            "--max-faces",
            type=int,
            default=limit,
            help=f"refuse runs predicted to exceed this (default {limit:,})",
        )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="facelsys",
        description="Labelled face replacement: grow closed, printable 2-manifold meshes.",
    )
    parser.add_argument("-V", "--version", action="version", version=f"facelsys {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser(
        "seed",
        help="write a seed shape to a mesh file",
        description="Write a seed shape. Formats by extension: " + _formats_help(),
    )
    p.add_argument("name", metavar="NAME", help="seed name (see `seeds`), or NAME(ARGS)")
    p.add_argument("params", nargs="*", metavar="PARAM", help="e.g. 5 for prism 5")
    p.add_argument("-o", "--output", required=True, type=Path, help="output mesh file")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=_cmd_seed)

    p = sub.add_parser(
        "seeds",
        help="list the seed shapes and their parameters",
        description="The shapes a rule file's `seed` line (and `facelsys seed`) can name.",
    )
    p.set_defaults(run=_cmd_seeds)

    p = sub.add_parser(
        "validate",
        help="check that a mesh file is a closed, oriented, connected 2-manifold",
        description="Exit 0 when valid, 1 when invalid (or, with --strict, not printable), "
        "2 when the file cannot be read.",
    )
    p.add_argument("file", type=Path)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_printability_options(p, always=True)
    p.set_defaults(run=_cmd_validate)

    p = sub.add_parser(
        "apply",
        help="apply one operator to a mesh file's faces (all, or those of one label)",
        description="Apply a face-local operator and write the validated result. Roles get "
        "labels with --role ROLE=A,B (modulus 2; append @N or @random for the start).",
    )
    p.add_argument("operator", metavar="OPERATOR", help="operator name (see `facelsys ops`)")
    p.add_argument("mesh", type=Path, help="input mesh file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output mesh file")
    p.add_argument("-l", "--label", help="only the faces of this label")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("-r", "--role", action="append", default=[], metavar="ROLE=LABELS[@START]")
    p.add_argument("--seed", type=int, default=0, help="seed for @random starts")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=_cmd_apply)

    p = sub.add_parser(
        "check",
        help="check a rule file: located errors (exit 2) and warnings",
        description="Compile a .flsys file without running it.",
    )
    _program_options(p, seed=False)
    p.add_argument(
        "--predict",
        action="store_true",
        help="print face, vertex and edge counts per generation, before any geometry",
    )
    p.add_argument(
        "-n",
        "--generations",
        type=_generation_count,
        help="with --predict: this many generations (default: the file's)",
    )
    p.set_defaults(run=_cmd_check)

    p = sub.add_parser(
        "run",
        help="run a rule file for N generations and write the validated mesh",
        description="Formats by extension: " + _formats_help(),
    )
    _program_options(p, budget=True)
    p.add_argument("-o", "--output", required=True, type=Path, help="output mesh file")
    p.add_argument(
        "-n", "--generations", type=_generation_count, help="override the file's generations"
    )
    p.add_argument("--debug", action="store_true", help="validate every generation")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    add_printability_options(p)
    p.set_defaults(run=_cmd_run)

    p = sub.add_parser(
        "family",
        help="one mesh per generation of a rule file, plus family.json with their numbers",
        description="Writes DIR/gen-00.ply ... (each what `run -n K` writes, finally steps "
        "included) and DIR/family.json: per generation V, E, F, faces per label, bounding box, "
        "volume and seconds.",
    )
    _program_options(p, budget=True)
    p.add_argument("--gens", default="0..3", help="generations A..B, A >= 0 (default 0..3)")
    p.add_argument("-o", "--output", required=True, type=Path, help="output folder")
    p.add_argument(
        "--format", default="ply", choices=sorted(FORMATS), help="mesh format (default ply)"
    )
    p.add_argument("--sheet", type=Path, help="also a PNG contact sheet, a panel per generation")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    p.set_defaults(run=_cmd_family)

    p = sub.add_parser(
        "explain",
        help="why is this face this label? the chain of rules back to its seed face",
        description="Runs the rule file again, traced, and walks face K's ancestry (the trace "
        "keeps every generation's mesh: the face budget is 2M by default).",
    )
    _program_options(p, budget=EXPLAIN_MAX_FACES)
    p.add_argument("--face", type=int, required=True, help="face index in the final mesh")
    p.add_argument(
        "-n", "--generations", type=_generation_count, help="override the file's generations"
    )
    p.set_defaults(run=_cmd_explain)

    p = sub.add_parser(
        "render",
        help="render a rule file's result or a mesh file to PNG, in label colours",
        description="Offscreen rendering (no GPU or display needed). FILE is a .flsys rule "
        "file (run first) or a mesh file facelsys reads: " + ", ".join(FORMATS) + ".",
    )
    _program_options(p, budget=True, file_help="a .flsys rule file or a mesh file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output PNG")
    p.add_argument(
        "-n", "--generations", type=_generation_count, help="override the file's generations"
    )
    p.add_argument("--size", default="1024x768", help="WIDTHxHEIGHT (default 1024x768)")
    p.add_argument(
        "--view", default="iso", choices=["iso", "front", "back", "side", "top", "bottom"]
    )
    edges = p.add_mutually_exclusive_group()
    edges.add_argument(
        "--edges",
        dest="edges",
        action="store_true",
        default=None,
        help="draw face edges (default: when under 200k faces)",
    )
    edges.add_argument("--no-edges", dest="edges", action="store_false")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=_cmd_render)

    p = sub.add_parser(
        "view",
        help="one self-contained HTML page showing a rule file's result or a mesh file",
        description="A WebGL viewer page that works offline: label colours, orbit controls "
        "(drag turns, wheel zooms, right-drag pans), a legend with face counts, edges.",
    )
    _program_options(p, budget=PAGE_MAX_FACES, file_help="a .flsys rule file or a mesh file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output HTML page")
    p.add_argument(
        "-n", "--generations", type=_generation_count, help="override the file's generations"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=_cmd_view)

    p = sub.add_parser(
        "watch",
        help="serve a live page of a rule file on 127.0.0.1, re-run on every save",
        description="Re-runs the program whenever it (or a file it imports) is saved; the "
        "page shows the new mesh or the errors, has sliders for the params and paints seed "
        "faces into the file's paint lines. Ctrl-C stops.",
    )
    _program_options(p, budget=PAGE_MAX_FACES)
    p.add_argument(
        "-n", "--generations", type=_generation_count, help="override the file's generations"
    )
    p.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (0: any free)")
    p.add_argument("--png", type=Path, help="also rewrite this PNG after every good run")
    p.add_argument("-q", "--quiet", action="store_true", help="no line per run")
    p.set_defaults(run=_cmd_watch)

    p = sub.add_parser(
        "compile",
        help="print a rule file's operation IR (as canonical source, or --json)",
        description="The checked, lowered program: parameters folded, names resolved; the "
        "canonical source compiles back to the same IR.",
    )
    _program_options(p, seed=False)
    p.add_argument("--ir", action="store_true", help="print the IR (the default output)")
    p.set_defaults(run=_cmd_compile)

    p = sub.add_parser(
        "fuzz",
        help="search a rule file's params, seeds and generations for an unprintable result",
        description="Exit 0 when no failure is found, 1 with the minimal failing case as a "
        "ready-to-run command line, 2 when the file does not compile.",
    )
    p.add_argument("file", type=Path, help="the .flsys rule file")
    p.add_argument("--examples", type=int, default=100, help="cases to try (default 100)")
    p.add_argument(
        "--max-faces", type=int, default=200_000, help="face budget per case (default 200,000)"
    )
    add_printability_options(p, strict=False)
    p.set_defaults(run=_cmd_fuzz)

    p = sub.add_parser(
        "ops",
        help="list the operators: parameters, defaults, ranges, roles",
        description="The registry: face operators (rule targets) and global schemes.",
    )
    p.add_argument("--markdown", action="store_true", help="as the README's Markdown table")
    p.set_defaults(run=_cmd_ops)

    p = sub.add_parser(
        "stats",
        help="print V, E, F, genus, labels, bounding box, volume",
        description="Numbers of a mesh file (validity, faces per label and degree, bounds, "
        "volume, area) and its printability report. Formats: " + ", ".join(FORMATS) + ".",
    )
    p.add_argument("file", type=Path, help="a mesh file")
    p.add_argument("--json", action="store_true", help="print as JSON")
    add_printability_options(p)
    p.set_defaults(run=_cmd_stats)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    run_memory_policy()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return EXIT_OK
    except KeyboardInterrupt:
        interrupted()
        return EXIT_INTERRUPTED
    except OSError as error:  # "name: No such file or directory", not "[Errno 2] ..."
        where = f"{error.filename}: " if error.filename else ""
        return _bad_input(args, f"{where}{error.strerror or error}")
    except (FacelsysError, ValueError) as error:
        return _bad_input(args, str(error))


def _bad_input(args: argparse.Namespace, message: str) -> int:
    """Exit 2: the message on stderr, and with --json also as JSON on stdout."""
    print(f"facelsys: error: {message}", file=sys.stderr)
    if getattr(args, "json", False):
        where = {"file": str(args.file)} if hasattr(args, "file") else {}
        print(json.dumps({**where, "ok": False, "error": message}, indent=2))
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
