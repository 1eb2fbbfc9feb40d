"""The commands on mesh files and the registries: `seed`, `seeds`, `validate`, `stats`,
`apply` (one operator on a mesh file's faces) and `ops`."""

from __future__ import annotations

import argparse
import difflib
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from facelsys.base.wording import plural
from facelsys.catalogue import (
    operator_text,
    operators_markdown,
    operators_text,
    scheme_text,
    schemes_text,
)
from facelsys.cli.common import parse_assignment
from facelsys.cli.errors import EXIT_INVALID, EXIT_OK
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import SEEDS, make_seed
from facelsys.core.validate import validate
from facelsys.driver import InvalidResult, validated
from facelsys.io import load_mesh, save_mesh
from facelsys.io.size import scaled_to
from facelsys.io.threemf import model_units
from facelsys.ops import apply_operator, get_operator
from facelsys.ops.recipe import lineage_of
from facelsys.ops.registry import OPERATOR_ALIASES, OPERATORS, ParamSpec, operator_names
from facelsys.printable import report_printability
from facelsys.runtime.diagnose import diagnose
from facelsys.runtime.labelling import RoleLabels, label_roles
from facelsys.schemes import SCHEMES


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


def seed(args: argparse.Namespace) -> int:
    name, params = _seed_call(args.name, args.params)
    mesh = make_seed(name, *params)
    if args.size is not None:
        mesh = scaled_to(mesh, args.size)
    save_mesh(mesh, args.output)
    if not args.quiet:
        print(f"wrote {args.output}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    return EXIT_OK


def seeds(args: argparse.Namespace) -> int:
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


def validate_file(args: argparse.Namespace) -> int:
    """`facelsys validate`: the report, exit 1 when invalid (or not printable with --strict)."""
    mesh = _mesh_with_units(args)
    report = validate(mesh)
    printable, refused = report_printability(mesh, args) if report.ok else (None, False)
    if args.quiet:
        return EXIT_OK if report.ok and not refused else EXIT_INVALID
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


def stats(args: argparse.Namespace) -> int:
    mesh = _mesh_with_units(args)
    numbers = mesh_stats(mesh)
    printable, refused = report_printability(mesh, args) if numbers["valid"] else (None, False)
    if printable:
        numbers["printability"] = printable.to_dict()
    if args.quiet:
        return EXIT_INVALID if refused else EXIT_OK
    if args.json:
        print(json.dumps({"file": str(args.file), **numbers}, indent=2))
        return EXIT_INVALID if refused else EXIT_OK
    lo, hi = numbers["bounding_box"]["min"], numbers["bounding_box"]["max"]
    lines = [
        f"file        {args.file}",
        f"V E F       {numbers['vertices']} {numbers['edges']} {numbers['faces']}",
        f"euler       {numbers['euler_characteristic']}"
        + (f" (genus {numbers['genus']})" if numbers["genus"] is not None else ""),
        f"components  {numbers['components']}",
        "valid       " + ("yes" if numbers["valid"] else "no (run facelsys validate for details)"),
        "labels      "
        + ", ".join(f"{name}: {n}" for name, n in numbers["faces_per_label"].items()),
        "degrees     "
        + ", ".join(f"{d}-gons: {n}" for d, n in numbers["faces_per_degree"].items()),
        "bbox        "
        + " .. ".join("(" + ", ".join(f"{x:.6g}" for x in p) + ")" for p in (lo, hi)),
        "volume      " + (f"{numbers['volume']:.6g}" if numbers["volume"] is not None else "-"),
        "area        " + (f"{numbers['area']:.6g}" if numbers["area"] is not None else "-"),
    ]
    if printable:
        notes = len(printable.findings) - len(printable.defects)
        noted = f" ({plural(notes, 'note')}: see above)" if notes else ""
        lines.append("printable   " + ("yes" + noted if printable.ok else "no (see the warnings)"))
    print("\n".join(lines))
    return EXIT_INVALID if refused else EXIT_OK


def apply(args: argparse.Namespace) -> int:
    """`facelsys apply`: one operator on a mesh file's faces, the result validated (an
    InvalidResult, with a hint when a clamp would keep the extrusions apart) and written."""
    mesh = load_mesh(args.mesh)
    operator = get_operator(args.operator)
    params = {}
    for item in args.param:
        name, value = parse_assignment(item, "parameter")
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
        role, value = parse_assignment(item, "role")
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
    try:
        validated(out, None)
    except InvalidResult as error:
        clampable = any(spec.name == "clamp" for spec in operator.params)
        if error.diagnosis.cause == "crossing" and clampable and not params.get("clamp"):
            error.hint = "; -p clamp=true limits each extrusion to the room it has"
        raise
    if args.size is not None:
        out = scaled_to(out, args.size)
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


def ops(args: argparse.Namespace) -> int:
    if args.name is not None:
        print(_one_entry(args.name), end="")
        return EXIT_OK
    if args.markdown:
        print(operators_markdown(), end="")
    else:
        print(operators_text() + "\n" + schemes_text(), end="")
    return EXIT_OK


def _one_entry(name: str) -> str:
    """`facelsys ops NAME`: the operator or scheme `name` names (or an alias of), else a
    ValueError with the nearest name or alias of either."""
    if name in OPERATORS or name in OPERATOR_ALIASES:
        spec = get_operator(name)
        other = "" if spec.name == name else f"{name} is another name for {spec.name}\n"
        return other + operator_text(spec)
    if name in SCHEMES:
        scheme = SCHEMES[name]
        other = f"{name} is another name for {scheme.alias_of}\n" if scheme.alias_of else ""
        return other + "global scheme (in each / at N / finally steps):\n" + scheme_text(scheme)
    close = difflib.get_close_matches(name, [*operator_names(), *SCHEMES], n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else " (`facelsys ops` lists them all)"
    raise ValueError(f"no operator or scheme is called {name!r}{hint}")
