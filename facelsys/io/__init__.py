"""Mesh files: readers, writers and the triangulation the triangle-only formats need.

`save_mesh` and `load_mesh` pick the format from the file extension (or `format=`). Polygon
formats (OBJ, PLY, OFF) keep n-gons and read back exactly; STL, GLB and 3MF are triangulated
on export; `size=` scales a mesh to a physical size first (`facelsys.io.size`). A label with
a palette or ramp is written as one label per colour its faces take (`S.0`, `S.1`, ...: a
material, a PLY label, a 3MF base material and extruder each; `colored_by_shade`). Every writer
replaces its file atomically (`facelsys.base.atomic`); every reader opens regular files only,
within a size limit, and reads in bounded steps (`facelsys.base.files`); malformed files raise
`MeshFormatError` with the file and, where there is one, the line or byte; every reader
validates by default, so a mesh that is open or non-manifold is reported, never silently
repaired.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from facelsys.base.atomic import atomic_files, atomic_write, check_target
from facelsys.core.labels import first_argument, split_shades
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.io._common import PathLike, format_error
from facelsys.io.glb import save_glb
from facelsys.io.obj import check_mtl_target, load_obj, save_obj
from facelsys.io.off import load_off, save_off
from facelsys.io.ply import load_ply, save_ply
from facelsys.io.size import parse_size, scaled_to
from facelsys.io.stl import save_stl
from facelsys.io.threemf import load_3mf, save_3mf
from facelsys.io.triangles import load_glb, load_stl


@dataclass(frozen=True)
class MeshFormat:
    """One file format, declared once: everything else (the CLI's help and choices, the
    checker's hint listing seed files, `save_mesh`/`load_mesh`) reads this table."""

    name: str  # the file extension, lower case
    description: str
    save: Callable[..., None]  # (mesh, path) or, with `units`, (mesh, path, units)
    load: Callable[[PathLike, bool], PolyMesh]  # (path, validate)
    records_units: bool = False  # the writer takes `units` (what one model unit is)
    companion: Callable[[PathLike], Path] | None = None  # a second file written beside it


MESH_FORMATS: dict[str, MeshFormat] = {
    f.name: f
    for f in (
        MeshFormat(
            "obj",
            "Wavefront OBJ + MTL: polygons, one material per label (read/write)",
            save_obj,
            load_obj,
            companion=check_mtl_target,
        ),
        MeshFormat(
            "ply",
            "Stanford PLY: polygons, face colours and labels (read/write)",
            save_ply,
            load_ply,
        ),
        MeshFormat("off", "OFF: polygons, face colours (read/write)", save_off, load_off),
        MeshFormat("stl", "binary STL: triangles, geometry only (read/write)", save_stl, load_stl),
        MeshFormat(
            "glb",
            "binary glTF 2.0: triangles, one material per label (read/write)",
            save_glb,
            load_glb,
        ),
        MeshFormat(
            "3mf",
            "3MF: triangles, a base material and PrusaSlicer's painting per label (read/write)",
            save_3mf,
            load_3mf,
            records_units=True,
        ),
    )
}
# name -> description, derived from MESH_FORMATS (for help texts and hints)
FORMATS: dict[str, str] = {name: f.description for name, f in MESH_FORMATS.items()}


def _format_of(path: Path, format: str | None, action: str) -> MeshFormat:
    name = (format or path.suffix.lstrip(".")).lower()
    if name not in MESH_FORMATS:
        choices = ", ".join(sorted(MESH_FORMATS))
        hint = (
            " (a rule file: `facelsys run` grows it into a mesh, `facelsys check --predict` "
            "counts its faces)"
            if name == "flsys"
            else ""
        )
        raise format_error(
            path, f"cannot {action} format {name or '(none)'!r}; use {choices}{hint}"
        )
    return MESH_FORMATS[name]


def check_writable(path: PathLike, format: str | None = None) -> None:
    """Raise before any work when `path` could not be written: an unknown format, a folder
    that does not exist, a path that is (or links to) something other than a regular file,
    or, for OBJ, an MTL beside it that facelsys did not write."""
    path = Path(path)
    mesh_format = _format_of(path, format, "write")
    folder = path.parent
    if not folder.is_dir():
        raise format_error(path, f"the folder {str(folder)!r} does not exist")
    check_target(path)
    if mesh_format.companion is not None:
        check_target(mesh_format.companion(path))


def save_mesh(
    mesh: PolyMesh,
    path: PathLike,
    format: str | None = None,
    units: str = "mm",
    size: str | float | None = None,
) -> None:
    """Write `mesh` to `path` in `format` (default: from the extension). `units` is what one
    model unit is; of the formats only 3MF records it. `size` ('80mm', '3in', or millimetres)
    scales the mesh so its longest side measures that, in `units` (`scaled_to`)."""
    path = Path(path)
    mesh_format = _format_of(path, format, "write")
    if size is not None:
        mesh = scaled_to(mesh, size, units)
    mesh = colored_by_shade(mesh)
    if mesh_format.records_units:
        mesh_format.save(mesh, path, units)
    else:
        mesh_format.save(mesh, path)


def colored_by_shade(mesh: PolyMesh) -> PolyMesh:
    """`mesh` with every colour a shaded label's faces take (a palette's or a ramp's, by
    their first label argument) a label of its own, named `S.0`, `S.1`, ... (its shade's
    number), for the formats that colour by label; `mesh` itself when no label has shades,
    so such files are written as they always were."""
    if not mesh.labels.shades:
        return mesh
    first = first_argument(mesh.face_attrs, mesh.n_faces)
    face_label, table = split_shades(mesh.labels, mesh.face_label, first)
    return mesh.replace(face_label=face_label, labels=table)


def load_mesh(path: PathLike, validate: bool = True, format: str | None = None) -> PolyMesh:
    """Read a mesh; with `validate`, raise `MeshValidityError` unless it is a closed,
    oriented 2-manifold (malformed files raise `MeshFormatError`)."""
    path = Path(path)
    return _format_of(path, format, "read").load(path, validate)


__all__ = [
    "FORMATS",
    "MESH_FORMATS",
    "MeshFormat",
    "atomic_files",
    "atomic_write",
    "check_writable",
    "colored_by_shade",
    "load_mesh",
    "parse_size",
    "save_mesh",
    "scaled_to",
    "triangulate",
]
