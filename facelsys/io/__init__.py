"""Mesh files: readers, writers and the triangulation the triangle-only formats need.

`save_mesh` and `load_mesh` pick the format from the file extension (or `format=`). Polygon
formats (OBJ, PLY, OFF) keep n-gons and read back exactly; STL, GLB and 3MF are triangulated
on export. Every writer replaces its file atomically (`facelsys.base.atomic`); every reader
opens regular files only, within a size limit, and reads in bounded steps
(`facelsys.base.files`); malformed files raise `MeshFormatError` with the file and, where there
is one, the line or byte; every reader validates by default, so a mesh that is open or
non-manifold is reported, never silently repaired.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from facelsys.base.atomic import atomic_files, atomic_write, check_target
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.io._common import PathLike, format_error
from facelsys.io.glb import save_glb
from facelsys.io.obj import check_mtl_target, load_obj, save_obj
from facelsys.io.off import load_off, save_off
from facelsys.io.ply import load_ply, save_ply
from facelsys.io.stl import save_stl
from facelsys.io.threemf import load_3mf, save_3mf
from facelsys.io.triangles import load_glb, load_stl

FORMATS: dict[str, str] = {
    "obj": "Wavefront OBJ + MTL: polygons, one material per label (read/write)",
    "ply": "Stanford PLY: polygons, face colours and labels (read/write)",
    "off": "OFF: polygons, face colours (read/write)",
    "stl": "binary STL: triangles, geometry only (read/write)",
    "glb": "binary glTF 2.0: triangles, one material per label (read/write)",
    "3mf": "3MF: triangles, one base material per label (read/write)",
}

_WRITERS: dict[str, Callable[[PolyMesh, PathLike], None]] = {
    "obj": save_obj,
    "ply": save_ply,
    "off": save_off,
    "stl": save_stl,
    "glb": save_glb,
    "3mf": save_3mf,
}
_READERS: dict[str, Callable[[PathLike, bool], PolyMesh]] = {
    "obj": load_obj,
    "ply": load_ply,
    "off": load_off,
    "stl": load_stl,
    "glb": load_glb,
    "3mf": load_3mf,
}


def _format_of(path: Path, format: str | None, known: dict[str, object], action: str) -> str:
    name = (format or path.suffix.lstrip(".")).lower()
    if name not in known:
        choices = ", ".join(sorted(known))
        hint = (
            " (a rule file: `facelsys run` grows it into a mesh, `facelsys check --predict` "
            "counts its faces)"
            if name == "flsys"
            else ""
        )
        raise format_error(
            path, f"cannot {action} format {name or '(none)'!r}; use {choices}{hint}"
        )
    return name


def check_writable(path: PathLike, format: str | None = None) -> None:
    """Raise before any work when `path` could not be written: an unknown format, a folder
    that does not exist, a path that is (or links to) something other than a regular file,
    or, for OBJ, an MTL beside it that facelsys did not write."""
    path = Path(path)
    name = _format_of(path, format, _WRITERS, "write")
    folder = path.parent
    if not folder.is_dir():
        raise format_error(path, f"the folder {str(folder)!r} does not exist")
    check_target(path)
    if name == "obj":
        check_target(check_mtl_target(path))


def save_mesh(mesh: PolyMesh, path: PathLike, format: str | None = None, units: str = "mm") -> None:
    """Write `mesh` to `path` in `format` (default: from the extension). `units` is what one
    model unit is; of the formats only 3MF records it."""
    path = Path(path)
    name = _format_of(path, format, _WRITERS, "write")
    if name == "3mf":
        save_3mf(mesh, path, units)
    else:
        _WRITERS[name](mesh, path)


def load_mesh(path: PathLike, validate: bool = True, format: str | None = None) -> PolyMesh:
    """Read a mesh; with `validate`, raise `MeshValidityError` unless it is a closed,
    oriented 2-manifold (malformed files raise `MeshFormatError`)."""
    path = Path(path)
    return _READERS[_format_of(path, format, _READERS, "read")](path, validate)


__all__ = [
    "FORMATS",
    "atomic_files",
    "atomic_write",
    "check_writable",
    "load_mesh",
    "save_mesh",
    "triangulate",
]
