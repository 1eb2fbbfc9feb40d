"""Coloured 3MF through lib3mf: one base material per label, assigned per triangle.

Why lib3mf, and why its C entry points: lib3mf is the 3MF consortium's reference
implementation, so package parts, relationships and namespaces are right without hand-written
XML. But the Python binding's `SetGeometry` / `SetAllTriangleProperties` copy their input into
ctypes arrays one Python object per element (measured here: 0.7 s for 82k triangles, so ~9 s
per million). The same C functions, fed pointers to numpy arrays laid out as lib3mf's
`Position`, `Triangle` and `TriangleProperties` structs, take 0.1 s for 1M triangles; lib3mf's
own serialisation then takes about 1 s. The binding's `_handle` and `_wrapper.lib` are internal
to it, but they are exactly what each binding method passes to these calls.

Coordinates are float32 (the 3MF data model), printed with enough decimals to keep every
float32 digit relative to the mesh's extent. The model unit is millimetre unless `units` says
what one model unit is (the CLI's `--units`), so a slicer shows the size the report measured.

Same mesh, same bytes: lib3mf gives the object, the build and its item fresh random
`p:UUID`s (the production extension wants them), so they are set here from a SHA-256 of what
is written (positions, triangles, their materials, label names and colours, unit). lib3mf's
zip entries already carry a fixed 1980 timestamp and no other varying field, so the package
needs no post-processing.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import uuid
from typing import IO

import lib3mf
import numpy as np

from facelsys.io._common import PathLike, format_error
from facelsys.io.atomic import atomic_write
from facelsys.io.triangulate import triangulate
from facelsys.runtime.mesh import PolyMesh

# float32 carries 24 bits: 9 significant decimal digits always give the same float back.
_FLOAT32_DIGITS = 9
_MAX_DECIMALS = 16  # lib3mf's limit


UNITS = {
    "mm": lib3mf.ModelUnit.MilliMeter,
    "cm": lib3mf.ModelUnit.CentiMeter,
    "m": lib3mf.ModelUnit.Meter,
    "in": lib3mf.ModelUnit.Inch,
}


def save_3mf(mesh: PolyMesh, path: PathLike, units: str = "mm") -> None:
    """Write the triangulated `mesh` as a 3MF with a base material per label, one model unit
    being `units` (mm, cm, m or in)."""
    tris, tri_face = triangulate(mesh)
    if len(tris) == 0:
        raise format_error(path, "a 3MF needs at least one triangle")
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.SetUnit(UNITS[units])
    materials = model.AddBaseMaterialGroup()
    property_ids = np.array(
        [
            materials.AddMaterial(name, wrapper.RGBAToColor(r, g, b, 255))
            for name, (r, g, b) in zip(mesh.labels.names, mesh.labels.colors, strict=True)
        ],
        dtype=np.uint32,
    )
    group = materials.GetUniqueResourceID()

    part = model.AddMeshObject()
    part.SetName("facelsys")
    positions = np.ascontiguousarray(mesh.vertices, dtype=np.float32)
    triangles = np.ascontiguousarray(tris, dtype=np.uint32)
    properties = np.empty((len(tris), 4), dtype=np.uint32)
    properties[:, 0] = group
    properties[:, 1:] = property_ids[mesh.face_label[tri_face]][:, None]
    lib = wrapper.lib
    wrapper.checkError(
        part,
        lib.lib3mf_meshobject_setgeometry(
            part._handle,
            len(positions),
            positions.ctypes.data_as(ctypes.POINTER(lib3mf.Position)),
            len(triangles),
            triangles.ctypes.data_as(ctypes.POINTER(lib3mf.Triangle)),
        ),
    )
    wrapper.checkError(
        part,
        lib.lib3mf_meshobject_setalltriangleproperties(
            part._handle,
            len(properties),
            properties.ctypes.data_as(ctypes.POINTER(lib3mf.TriangleProperties)),
        ),
    )
    part.SetObjectLevelProperty(group, int(property_ids[mesh.face_label[tri_face[0]]]))
    item = model.AddBuildItem(part, wrapper.GetIdentityTransform())
    object_id, build_id, item_id = _content_uuids(mesh, units, positions, triangles, properties)
    part.SetUUID(object_id)
    model.SetBuildUUID(build_id)
    item.SetUUID(item_id)

    writer = model.QueryWriter("3mf")
    writer.SetDecimalPrecision(_decimals(positions))
    with atomic_write(path, "wb") as out:
        _write_through_callbacks(writer, out)


def _content_uuids(mesh: PolyMesh, units: str, *arrays: np.ndarray) -> list[str]:
    """UUIDs for the object, the build and its item that depend only on the written content
    (name-based UUIDs, RFC 4122 version 5, in a namespace hashed from it), so writing the
    same mesh twice gives the same file."""
    digest = hashlib.sha256(repr((units, mesh.labels.names, mesh.labels.colors)).encode())
    for array in arrays:
        digest.update(np.ascontiguousarray(array).data)
    namespace = uuid.UUID(bytes=digest.digest()[:16])
    return [str(uuid.uuid5(namespace, part)) for part in ("object", "build", "item")]


def _decimals(positions: np.ndarray) -> int:
    """Decimals (lib3mf prints fixed-point) keeping 9 significant digits of the largest
    coordinate, hence of the extent."""
    largest = float(np.abs(positions).max()) if len(positions) else 1.0
    if not math.isfinite(largest) or largest == 0.0:
        return _FLOAT32_DIGITS
    exponent = math.floor(math.log10(largest))
    return int(np.clip(_FLOAT32_DIGITS - 1 - exponent, 1, _MAX_DECIMALS))


def _write_through_callbacks(writer: lib3mf.Writer, out: IO[bytes]) -> None:
    """Stream the package into an open file. ctypes swallows exceptions raised inside a
    callback, so they are kept and re-raised once lib3mf returns."""
    failures: list[BaseException] = []

    @lib3mf.WriteCallback
    def write(data: int, size: int, _user: int) -> None:
        try:
            out.write(ctypes.string_at(data, size))
        except BaseException as error:
            failures.append(error)

    @lib3mf.SeekCallback
    def seek(position: int, _user: int) -> None:
        try:
            out.seek(position)
        except BaseException as error:
            failures.append(error)

    writer.WriteToCallback(write, seek, None)
    if failures:
        raise failures[0]
