"""The command line's flags, one function per command, and which module runs it.

Start-up: `build_parser([command])` builds the options of that command only (the others are
named with their help line, all that `facelsys --help` and a usage error show), and a
command's module is imported when it runs. So parsing needs argparse alone, and what a
command imports is what it uses: `--help` no numpy, no lark.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Collection
from pathlib import Path
from types import ModuleType

from facelsys import __version__
from facelsys.base.limits import DEFAULT_MAX_FACES, generation_count
from facelsys.cli.errors import EXIT_BAD_INPUT

# The default face budget of commands that show the mesh in a browser page (view, watch): past a few
# million faces the page itself (base64 arrays, WebGL buffers) is what stalls.
PAGE_MAX_FACES = 2_000_000
# `explain` keeps every generation's mesh of its traced run.
EXPLAIN_MAX_FACES = 2_000_000


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 on usage errors (its default too) with our prefix."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"facelsys: error: {message}\n")


# -- the modules that run the commands (imported when one runs) -------------------------------
def _meshes() -> ModuleType:
    from facelsys.cli import meshes  # lazy: start-up

    return meshes


def _checking() -> ModuleType:
    from facelsys.cli import checking  # lazy: start-up

    return checking


def _running() -> ModuleType:
    from facelsys.cli import running  # lazy: start-up

    return running


def _pictures() -> ModuleType:
    from facelsys.cli import pictures  # lazy: start-up

    return pictures


def _live() -> ModuleType:
    from facelsys.cli import live  # lazy: start-up

    return live


def _sweeping() -> ModuleType:
    from facelsys.cli import sweeping  # lazy: start-up

    return sweeping


# -- shared options -----------------------------------------------------------------------
def _formats_help() -> str:
    from facelsys.io import FORMATS  # lazy: start-up

    return ", ".join(f"{ext} ({desc})" for ext, desc in FORMATS.items())


def _format_names() -> list[str]:
    from facelsys.io import FORMATS  # lazy: start-up

    return list(FORMATS)


def _views() -> list[str]:
    from facelsys.render import VIEWS  # lazy: start-up

    return list(VIEWS)


def _printability_options(p: argparse.ArgumentParser, **kinds: bool) -> None:
    from facelsys.printable import add_printability_options  # lazy: start-up

    add_printability_options(p, **kinds)


def generations_flag(text: str) -> int:
    """argparse type of -n: a whole number, 0 or more, within the limit."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    try:
        return generation_count(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def size_flag(text: str) -> float:
    """argparse type of --size: a length with its unit, in millimetres."""
    from facelsys.io.size import parse_size  # lazy: start-up (numpy)

    try:
        return parse_size(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _size(p: argparse.ArgumentParser, each: str = "") -> None:
    p.add_argument(
        "--size",
        type=size_flag,
        metavar="LENGTH",
        help=f"scale {each}so its longest side measures LENGTH (80mm, 8cm, 3in, 0.2m)",
    )


def _generations(p: argparse.ArgumentParser, text: str = "override the file's generations") -> None:
    p.add_argument("-n", "--generations", type=generations_flag, help=text)


# -q of the commands whose answer is a mesh file's report (as `grep -q`, for scripts).
ANSWER_QUIET = (
    "print nothing: the exit code answers (1 when invalid or --strict refuses); errors and "
    "printability findings still on stderr"
)


def _quiet(p: argparse.ArgumentParser, text: str = "print nothing on success") -> None:
    """-q/--quiet, which every command that reads a file or writes one takes: no progress,
    no summary, no warnings of the rule file; what is wrong and what was asked for (a
    chain, the IR) still printed."""
    p.add_argument("-q", "--quiet", action="store_true", help=text)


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


# -- the commands ---------------------------------------------------------------------------
def _seed(p: argparse.ArgumentParser) -> None:
    p.description = "Write a seed shape. Formats by extension: " + _formats_help()
    p.add_argument("name", metavar="NAME", help="seed name (see `seeds`), or NAME(ARGS)")
    p.add_argument("params", nargs="*", metavar="PARAM", help="e.g. 5 for prism 5")
    p.add_argument("-o", "--output", required=True, type=Path, help="output mesh file")
    _size(p)
    _quiet(p)
    p.set_defaults(run=lambda args: _meshes().seed(args))


def _seeds(p: argparse.ArgumentParser) -> None:
    p.description = "The shapes a rule file's `seed` line (and `facelsys seed`) can name."
    p.set_defaults(run=lambda args: _meshes().seeds(args))


def _validate(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Exit 0 when valid, 1 when invalid (or, with --strict, not printable), 2 when the "
        "file cannot be read."
    )
    p.add_argument("file", type=Path)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    _printability_options(p, always=True)
    _quiet(p, ANSWER_QUIET)
    p.set_defaults(run=lambda args: _meshes().validate_file(args))


def _apply(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Apply a face-local operator and write the validated result. Roles get labels with "
        "--role ROLE=A,B (modulus 2; append @N or @random for the start)."
    )
    p.add_argument("operator", metavar="OPERATOR", help="operator name (see `facelsys ops`)")
    p.add_argument("mesh", type=Path, help="input mesh file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output mesh file")
    p.add_argument("-l", "--label", help="only the faces of this label")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("-r", "--role", action="append", default=[], metavar="ROLE=LABELS[@START]")
    p.add_argument("--seed", type=int, default=0, help="seed for @random starts")
    _size(p)
    _quiet(p)
    p.set_defaults(run=lambda args: _meshes().apply(args))


def _check(p: argparse.ArgumentParser) -> None:
    p.description = "Compile a .flsys file without running it."
    _program_options(p, seed=False)
    p.add_argument(
        "--predict",
        action="store_true",
        help="print face, vertex and edge counts per generation, before any geometry",
    )
    _generations(p, "with --predict: this many generations (default: the file's)")
    _quiet(p, "no warnings, no line when the file compiles (errors still; --predict's table)")
    p.set_defaults(run=lambda args: _checking().check(args), builds_meshes=False)


def _run(p: argparse.ArgumentParser) -> None:
    p.description = "Formats by extension: " + _formats_help()
    _program_options(p, budget=True)
    p.add_argument("-o", "--output", required=True, type=Path, help="output mesh file")
    _generations(p)
    p.add_argument("--debug", action="store_true", help="validate every generation")
    _size(p)
    _quiet(p, "no progress, no summary")
    _printability_options(p)
    p.set_defaults(run=lambda args: _running().run(args))


def _family(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Writes DIR/gen-00.ply ... (each what `run -n K` writes, finally steps included) and "
        "DIR/family.json: per generation V, E, F, faces per label, bounding box, volume and "
        "seconds."
    )
    _program_options(p, budget=True)
    p.add_argument("--gens", default="0..3", help="generations A..B, A >= 0 (default 0..3)")
    p.add_argument("-o", "--output", required=True, type=Path, help="output folder")
    p.add_argument(
        "--format", default="ply", choices=sorted(_format_names()), help="mesh format (default ply)"
    )
    p.add_argument("--sheet", type=Path, help="also a PNG contact sheet, a panel per generation")
    _size(p, "each generation ")
    _quiet(p, "no progress, no summary")
    p.set_defaults(run=lambda args: _running().family(args))


def _explain(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Runs the rule file again, traced, and walks face K's ancestry (the trace keeps every "
        "generation's mesh: the face budget is 2M by default)."
    )
    _program_options(p, budget=EXPLAIN_MAX_FACES)
    p.add_argument("--face", type=int, required=True, help="face index in the final mesh")
    _generations(p)
    _quiet(p, "no warnings (the chain still)")
    p.set_defaults(run=lambda args: _running().explain(args))


def _render(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Offscreen rendering (no GPU or display needed). FILE is a .flsys rule file (run "
        "first) or a mesh file facelsys reads: " + ", ".join(_format_names()) + "."
    )
    _program_options(p, budget=True, file_help="a .flsys rule file or a mesh file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output PNG")
    _generations(p)
    p.add_argument("--size", default="1024x768", help="WIDTHxHEIGHT (default 1024x768)")
    p.add_argument("--view", default="iso", choices=_views())
    edges = p.add_mutually_exclusive_group()
    edges.add_argument(
        "--edges",
        dest="edges",
        action="store_true",
        default=None,
        help="draw face edges (default: when under 200k faces)",
    )
    edges.add_argument("--no-edges", dest="edges", action="store_false")
    _quiet(p)
    p.set_defaults(run=lambda args: _pictures().render(args))


def _view(p: argparse.ArgumentParser) -> None:
    p.description = (
        "A WebGL viewer page that works offline: label colours, orbit controls (drag turns, "
        "wheel zooms, right-drag pans), a legend with face counts, edges."
    )
    _program_options(p, budget=PAGE_MAX_FACES, file_help="a .flsys rule file or a mesh file")
    p.add_argument("-o", "--output", required=True, type=Path, help="output HTML page")
    _generations(p)
    _quiet(p)
    p.set_defaults(run=lambda args: _pictures().view(args))


def _watch(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Re-runs the program whenever it (or a file it imports) is saved; the page shows the "
        "new mesh or the errors, has sliders for the params and a generation slider, and paints "
        "faces of any generation into the file's paint lines (by lineage path). Ctrl-C stops."
    )
    _program_options(p, budget=PAGE_MAX_FACES)
    _generations(p)
    _printability_options(p, strict=False)  # the page's printability report: thin walls too
    p.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (0: any free)")
    p.add_argument("--png", type=Path, help="also rewrite this PNG after every good run")
    _quiet(p, "no line per run")
    p.set_defaults(run=lambda args: _live().watch(args))


def _compile(p: argparse.ArgumentParser) -> None:
    p.description = (
        "The checked, lowered program: parameters folded, names resolved; the canonical "
        "source compiles back to the same IR."
    )
    _program_options(p, seed=False)
    p.add_argument("--ir", action="store_true", help="print the IR (the default output)")
    _quiet(p, "no warnings (the IR still)")
    p.set_defaults(run=lambda args: _checking().compile_ir(args), builds_meshes=False)


def _fuzz(p: argparse.ArgumentParser) -> None:
    from facelsys.fuzz import DEFAULT_MAX_FACES as FUZZ_MAX_FACES  # lazy: start-up

    p.description = (
        "Exit 0 when no failure is found, 1 with the minimal failing case as a ready-to-run "
        "command line, 2 when the file does not compile."
    )
    p.add_argument("file", type=Path, help="the .flsys rule file")
    p.add_argument("--examples", type=int, default=100, help="cases to try (default 100)")
    p.add_argument(
        "--max-faces",
        type=int,
        default=FUZZ_MAX_FACES,
        help=f"face budget per case (default {FUZZ_MAX_FACES:,})",
    )
    p.add_argument(
        "-j",
        "--jobs",
        type=int,
        default=1,
        help="independent searches at once, each trying a share of --examples (default 1: "
        "one derandomized search)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the searches on a Dask cluster")
    _printability_options(p, strict=False)
    _quiet(p, "no line when nothing fails (a failing case is still printed)")
    p.set_defaults(run=lambda args: _live().fuzz(args))


def _sweep(p: argparse.ArgumentParser) -> None:
    _sweeping().options(p)  # the options live beside the command: they are many


def _ops(p: argparse.ArgumentParser) -> None:
    p.description = "The registry: face operators (rule targets) and global schemes."
    p.add_argument(
        "name",
        nargs="?",
        metavar="NAME",
        help="only this operator or scheme (its name or an alias: the paper's, TopMod's)",
    )
    p.add_argument("--markdown", action="store_true", help="as the README's Markdown table")
    p.set_defaults(run=lambda args: _meshes().ops(args))


def _stats(p: argparse.ArgumentParser) -> None:
    p.description = (
        "Numbers of a mesh file (validity, faces per label and degree, bounds, volume, area) "
        "and its printability report. Formats: " + ", ".join(_format_names()) + "."
    )
    p.add_argument("file", type=Path, help="a mesh file")
    p.add_argument("--json", action="store_true", help="print as JSON")
    _printability_options(p)
    _quiet(p, ANSWER_QUIET)
    p.set_defaults(run=lambda args: _meshes().stats(args))


# name -> (the help line `facelsys --help` lists, the function that adds its options)
COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None]]] = {
    "seed": ("write a seed shape to a mesh file", _seed),
    "seeds": ("list the seed shapes and their parameters", _seeds),
    "validate": ("check that a mesh file is a closed, oriented, connected 2-manifold", _validate),
    "apply": ("apply one operator to a mesh file's faces (all, or those of one label)", _apply),
    "check": ("check a rule file: located errors (exit 2) and warnings", _check),
    "run": ("run a rule file for N generations and write the validated mesh", _run),
    "family": (
        "one mesh per generation of a rule file, plus family.json with their numbers",
        _family,
    ),
    "explain": (
        "why is this face this label? the chain of rules back to its seed face",
        _explain,
    ),
    "render": (
        "render a rule file's result or a mesh file to PNG, in label colours",
        _render,
    ),
    "view": (
        "one self-contained HTML page showing a rule file's result or a mesh file",
        _view,
    ),
    "watch": (
        "serve a live page of a rule file on 127.0.0.1, re-run on every save",
        _watch,
    ),
    "compile": ("print a rule file's operation IR (as canonical source, or --json)", _compile),
    "fuzz": (
        "search a rule file's params, seeds and generations for an unprintable result",
        _fuzz,
    ),
    "sweep": (
        "run a rule file over params, seeds and generations: meshes, a results table, a gallery",
        _sweep,
    ),
    "ops": ("list the operators and schemes (or one): parameters, defaults, roles", _ops),
    "stats": ("print V, E, F, genus, labels, bounding box, volume", _stats),
}


def command_of(argv: list[str]) -> str | None:
    """The command `argv` names: its first word that is not an option (the top level's
    options, -h and -V, take no value)."""
    return next((word for word in argv if not word.startswith("-")), None)


def build_parser(commands: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The command line's parser: the options of `commands` (default: every command); the
    others are named with their help line, all `facelsys --help` and a usage error show."""
    parser = _Parser(
        prog="facelsys",
        description="Labelled face replacement: grow closed, printable 2-manifold meshes.",
    )
    parser.add_argument("-V", "--version", action="version", version=f"facelsys {__version__}")
    parser.set_defaults(builds_meshes=True)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (help_line, options) in COMMANDS.items():
        p = sub.add_parser(name, help=help_line)
        if commands is None or name in commands:
            options(p)
    return parser
