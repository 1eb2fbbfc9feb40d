"""What the commands that take a rule file share: its -D defines, compiling it with its
warnings shown, and the driver's `prepare` with the command's flags."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from facelsys.compiler import Compiled
from facelsys.compiler.diagnostics import render_all
from facelsys.driver import compile_program

if TYPE_CHECKING:
    from facelsys.driver import Run


def parse_assignment(text: str, what: str) -> tuple[str, str]:
    """NAME=VALUE as `what` (-D, a parameter, a role) takes it."""
    name, sep, value = text.partition("=")
    if not sep or not name or not value:
        raise ValueError(f"{what} {text!r} is not of the form NAME=VALUE")
    return name.strip(), value.strip()


def defines(items: list[str]) -> dict[str, float]:
    """The -D NAME=VALUE flags as param values."""
    out = {}
    for item in items:
        name, value = parse_assignment(item, "-D")
        try:
            out[name] = float(value)
        except ValueError:
            raise ValueError(f"-D {name}: {value!r} is not a number") from None
    return out


def _mesh_file(path: Path) -> bool:
    """Whether `path` is named as a mesh file facelsys reads."""
    if path.suffix.lower() == ".flsys":
        return False
    from facelsys.io import FORMATS  # lazy: start-up (a .flsys file needs no file formats)

    return path.suffix.lower().lstrip(".") in FORMATS


def compiled(args: argparse.Namespace) -> Compiled:
    """args.file compiled with its -D defines, its warnings on stderr (not with --json or
    --quiet); a mesh file where the rule file goes is refused with a pointer."""
    if _mesh_file(Path(args.file)):
        raise ValueError(
            f"{args.file} is a mesh; this command takes the .flsys rule file "
            "(`facelsys stats`, `validate` and `view` take meshes)"
        )
    result = compile_program(args.file, defines(args.define))
    if not args.json and result.warnings and not getattr(args, "quiet", False):
        print(render_all(result.warnings, result.sources), file=sys.stderr)
    return result


def prepared(args: argparse.Namespace, program: Compiled | None = None, trace: bool = False) -> Run:
    """The driver's run of args.file (`program` when it is compiled already) with the
    command's flags (-D, --seed, -n, --max-faces: none, no budget), its budget checked:
    nothing built yet."""
    from facelsys.driver import prepare  # lazy: start-up (check and compile build nothing)

    return prepare(
        args.file,
        seed=getattr(args, "seed", None),
        generations=args.generations,
        max_faces=getattr(args, "max_faces", None),
        knob="--max-faces",
        trace=trace,
        compiled=compiled(args) if program is None else program,
    )
