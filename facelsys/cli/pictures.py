"""The commands that show a mesh: `render` (a PNG) and `view` (a self-contained HTML page),
of a rule file's result (through the driver: its face budget) or of a mesh file."""

from __future__ import annotations

import argparse

from facelsys.cli.common import prepared
from facelsys.cli.errors import EXIT_OK
from facelsys.core.mesh import PolyMesh
from facelsys.io import load_mesh
from facelsys.progress import ProgressLine
from facelsys.render import render as render_png
from facelsys.viewer import write_view


def _size(text: str) -> tuple[int, int]:
    width, sep, height = text.lower().partition("x")
    try:
        size = (int(width), int(height))
    except ValueError:
        raise ValueError(f"--size {text!r}: write WIDTHxHEIGHT, e.g. 1024x768") from None
    if not sep or min(size) < 16 or max(size) > 8192:
        raise ValueError(f"--size {text!r}: each side must lie in 16..8192")
    return size


def _shown(args: argparse.Namespace) -> PolyMesh:
    """What `render` and `view` show: a `.flsys` file's result (not validated: an invalid
    one is worth a look), or any mesh file facelsys reads."""
    if args.file.suffix == ".flsys":
        with ProgressLine(getattr(args, "quiet", False)) as progress:
            return prepared(args).built(progress)
    return load_mesh(args.file)


def render(args: argparse.Namespace) -> int:
    if args.output.suffix.lower() != ".png":
        raise ValueError(f"render writes PNG: name the output *.png, not {args.output.name}")
    size = _size(args.size)
    mesh = _shown(args)
    render_png(mesh, args.output, size, args.view, args.edges)
    if not args.quiet:
        print(f"wrote {args.output}: {mesh.n_faces:,} faces, view {args.view}")
    return EXIT_OK


def view(args: argparse.Namespace) -> int:
    if args.output.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"view writes HTML: name the output *.html, not {args.output.name}")
    mesh = _shown(args)
    size = write_view(mesh, args.output, args.file.name)
    if not args.quiet:
        print(f"wrote {args.output}: {mesh.n_faces:,} faces, {size / 1e6:.1f} MB")
    return EXIT_OK
