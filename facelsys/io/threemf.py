"""Coloured 3MF, for slicers and every other 3MF reader; read by facelsys's own streaming
reader (`load_3mf`: zipfile + expat, no DTDs, bounded).

Written: one mesh object, the triangulated surface (one closed solid, as it prints), and per
triangle its label twice over:
- the label's base material (3MF core `basematerials`: name and display colour), which
  lib3mf, trimesh and most viewers read;
- PrusaSlicer's multi-material painting (`slic3rpe:mmu_segmentation`, the attribute its
  painting tool saves): the labels that have triangles, in label order, painted with
  extruders 1, 2, ... for the first `PAINTED_LABELS` of them (later ones are left unpainted:
  they print with the object's extruder, 1); a label no face has takes no extruder;
and `Metadata/Slic3r_PE.config`, the settings PrusaSlicer takes from a project: one extruder
per painted label (the length of `nozzle_diameter` is its extruder count) and those labels'
colours as extruder and filament colours, so the model shows and slices in them.

Why painting and not a volume per label: PrusaSlicer 2.5 reads neither base materials nor
colour groups (its re-export drops them). Its volumes (triangle ranges named in
`Metadata/Slic3r_PE_model.config`) are solids, but a label is a patch of the surface: a volume
per label is a model with open edges (spiky-cube: `prusa-slicer --info` says manifold = no,
732 open edges) that slices to empty layers. A painted surface is how PrusaSlicer itself keeps
colours on one solid, and it slices into one tool per label. 16 labels at most: painted
states up to 16 read the same in every PrusaSlicer version (a state is 2 bits, 3 meaning 4
more bits follow; 2.5 reads them as 3 + those bits, up to 18, but later versions take the
largest of them as the start of a longer form).

Why written here and not through lib3mf: lib3mf cannot put another namespace's attribute on a
triangle. The package has four parts (content types, relationships, the model, the
PrusaSlicer config); the model is formatted a block of rows at a time (`facelsys.io.text`:
compiled, no Python call per number, the bytes `%` printed) and streamed into the zip
(`facelsys.io.package`), deflated in a second thread meanwhile. Coordinates are
float32 (the 3MF data model), printed with enough decimals to keep every float32 digit
relative to the mesh's extent. The model unit is millimetre unless `units` says what one
model unit is (the CLI's `--units`), so a slicer shows the size the report measured.

Same mesh, same bytes: zip entries carry a fixed 1980 timestamp and attributes, nothing else
varies (no UUIDs: the production extension is not used), and the same deflater deflates the
same bytes the same way: zlib's level 6 up to FAST_DEFLATE_BYTES of model (about 1M
triangles), ISA-L's level 1 past it (the model part's own bytes are the same either way).
"""

from __future__ import annotations

import contextlib
import math
import re
import struct
import zipfile
import zlib
from collections.abc import Iterator
from typing import IO, Any
from xml.parsers import expat
from xml.sax.saxutils import quoteattr

import numpy as np

from facelsys.base.atomic import atomic_write
from facelsys.base.errors import MeshFormatError
from facelsys.base.files import max_input_bytes, open_input
from facelsys.core.labels import LabelTable, sanitize_label_name
from facelsys.core.mesh import PolyMesh
from facelsys.core.triangulate import triangulate
from facelsys.io._common import PathLike, format_error
from facelsys.io.package import Package
from facelsys.io.text import ROWS, fixed_lines, integer_lines
from facelsys.io.triangles import weld

# float32 carries 24 bits: 9 significant decimal digits always give the same float back.
_FLOAT32_DIGITS = 9
_MAX_DECIMALS = 16

# The 3MF spec's unit names.
UNITS = {"mm": "millimeter", "cm": "centimeter", "m": "meter", "in": "inch"}

# Labels painted for PrusaSlicer, one extruder each (see the module docstring).
PAINTED_LABELS = 16
# PrusaSlicer's default nozzle, one per extruder: the length is what sets the extruder count.
_NOZZLE_MM = "0.4"
_SLIC3RPE = "http://schemas.slic3r.org/3mf/2017/06"
_ZIP64_BYTES = 1 << 30  # a model part that may pass 2 GiB is written with ZIP64 sizes
_ROW_BYTES = 120  # a generous bound on one formatted vertex or triangle row
# A model part whose bound passes this (about 1M triangles) is deflated by ISA-L's level 1,
# not zlib's level 6: 14x the speed (over 1 GB/s), the part 14 % larger (`package`). Below
# it, zlib as ever: at most about a second, the smaller file, and the same bytes.
FAST_DEFLATE_BYTES = 1 << 27


def save_3mf(mesh: PolyMesh, path: PathLike, units: str = "mm") -> None:
    """Write the triangulated `mesh` as a 3MF with a base material and PrusaSlicer's painting
    per label (see the module docstring), one model unit being `units` (mm, cm, m or in)."""
    tris, tri_face = triangulate(mesh)
    if len(tris) == 0:
        raise format_error(path, "a 3MF needs at least one triangle")
    positions = np.asarray(mesh.vertices, dtype=np.float32)
    tri_label = mesh.face_label[tri_face]
    painted = painted_labels(mesh.labels, tri_label)
    estimate = (len(positions) + len(tris)) * _ROW_BYTES
    with atomic_write(path, "wb") as out:
        package = Package(out)
        package.add("[Content_Types].xml", _CONTENT_TYPES.encode())
        package.add("_rels/.rels", _RELATIONSHIPS.encode())
        fast, zip64 = estimate > FAST_DEFLATE_BYTES, estimate > _ZIP64_BYTES
        with package.stream("3D/3dmodel.model", fast, zip64) as write:
            for text in _model_text(mesh.labels, painted, positions, tris, tri_label, units):
                write(text)
        package.add("Metadata/Slic3r_PE.config", _prusaslicer_config(mesh.labels, painted).encode())
        package.close()


def painted_labels(labels: LabelTable, tri_label: np.ndarray) -> list[int]:
    """The label ids painted for PrusaSlicer, extruder k + 1 for the k-th: those that have
    triangles, in label order, the first `PAINTED_LABELS` of them."""
    used = np.bincount(tri_label, minlength=len(labels.names)) > 0
    return np.flatnonzero(used)[:PAINTED_LABELS].tolist()


_CONTENT_TYPES = """<?xml version="1.0" encoding="utf-8"?>
<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">
<Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>
<Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>
<Default Extension="config" ContentType="text/plain"/>
</Types>
"""

_RELATIONSHIPS = """<?xml version="1.0" encoding="utf-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">
<Relationship Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel" \
Target="/3D/3dmodel.model" Id="rel0"/>
</Relationships>
"""


def paint_code(extruder: int) -> str:
    """PrusaSlicer's `mmu_segmentation` text of a whole triangle painted with `extruder`
    (1-16): the bit stream of one unsplit leaf in hex, last nibble first; 2 bits of state
    after 2 zero bits, state 3 meaning the state less 3 follows in 4 more bits."""
    if not 1 <= extruder <= PAINTED_LABELS:
        raise ValueError(f"extruder {extruder}: PrusaSlicer's painting here takes 1 to 16")
    return f"{extruder << 2:X}" if extruder < 3 else f"{extruder - 3:X}C"


def _model_text(
    labels: LabelTable,
    painted: list[int],
    positions: np.ndarray,
    tris: np.ndarray,
    tri_label: np.ndarray,
    units: str,
) -> Iterator[bytes]:
    """The model part, in pieces: header and materials, blocks of vertex rows and of
    triangle rows (laid out by `facelsys.io.text`; a row with a value the fast path cannot
    format goes by `%`)."""
    bases = "".join(
        f'<base name={quoteattr(name)} displaycolor="#{r:02X}{g:02X}{b:02X}FF"/>\n'
        for name, (r, g, b) in zip(labels.names, labels.colors, strict=True)
    )
    yield (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f'<model unit="{UNITS[units]}" xml:lang="en-US" '
        f'xmlns="{_CORE}" xmlns:slic3rpe="{_SLIC3RPE}">\n'
        '<metadata name="slic3rpe:MmPaintingVersion">1</metadata>\n'
        f'<resources>\n<basematerials id="1">\n{bases}</basematerials>\n'
        f'<object id="2" name="facelsys" type="model" pid="1" pindex="{int(tri_label[0])}">\n'
        "<mesh>\n<vertices>\n"
    ).encode()
    decimals = _decimals(positions)
    yield from fixed_lines(positions, decimals, [b'<vertex x="', b'" y="', b'" z="', b'"/>\n'])
    yield b"</vertices>\n<triangles>\n"
    paint = [""] * len(labels.names)
    for extruder, label in enumerate(painted, start=1):
        paint[label] = f' slic3rpe:mmu_segmentation="{paint_code(extruder)}"'
    tails = [f'" pid="1" p1="{k}"{paint[k]}/>\n'.encode() for k in range(len(labels.names))]
    pieces = [b'<triangle v1="', b'" v2="', b'" v3="', *tails]
    for first in range(0, len(tris), ROWS):
        block = tris[first : first + ROWS]
        yield integer_lines(
            block.reshape(-1),
            np.arange(0, 3 * len(block) + 1, 3),
            np.zeros(len(block), dtype=np.int64),
            tri_label[first : first + ROWS] + 3,
            pieces,
            [0, 1, 2],
        )
    yield b'</triangles>\n</mesh>\n</object>\n</resources>\n<build>\n<item objectid="2"/>\n'
    yield b"</build>\n</model>\n"


def _prusaslicer_config(labels: LabelTable, painted: list[int]) -> str:
    """PrusaSlicer's project settings (its `; key = value` lines) for the painted labels:
    as many extruders, coloured as the labels."""
    colours = ";".join("#{:02X}{:02X}{:02X}".format(*labels.colors[k]) for k in painted)
    return (
        "; generated by facelsys\n"
        f"; extruder_colour = {colours}\n"
        f"; filament_colour = {colours}\n"
        f"; nozzle_diameter = {','.join([_NOZZLE_MM] * len(painted))}\n"
    )


def _decimals(positions: np.ndarray) -> int:
    """Decimals (fixed-point) keeping 9 significant digits of the largest coordinate, hence
    of the extent."""
    largest = float(np.abs(positions).max()) if len(positions) else 1.0
    if not math.isfinite(largest) or largest == 0.0:
        return _FLOAT32_DIGITS
    exponent = math.floor(math.log10(largest))
    return int(np.clip(_FLOAT32_DIGITS - 1 - exponent, 1, _MAX_DECIMALS))


# -- reading --------------------------------------------------------------------------------
_CORE = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
_MATERIAL = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02"
_PRODUCTION = "http://schemas.microsoft.com/3dmanufacturing/production/2015/06"
_MODEL_RELATION = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
_RELS = "http://schemas.openxmlformats.org/package/2006/relationships"
_RELS_BYTES = 1 << 20
_READ_BYTES = 1 << 20  # unpacked XML fed to the parser at a time
_FLUSH = 1 << 18  # attribute strings converted to numbers this many at a time
_MOST_NESTING = 32  # components inside components
# What zipfile raises on a damaged package (bad headers, CRC, compression, encryption).
_ZIP_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    zlib.error,
    RuntimeError,
    NotImplementedError,
    EOFError,
    OSError,
    ValueError,
    KeyError,
    struct.error,
)


def load_3mf(path: PathLike, validate: bool = True) -> PolyMesh:
    """A 3MF's build, triangles welded, with facelsys's own reader (zipfile + expat, no DTDs,
    the unpacked model at most `FACELSYS_MAX_INPUT_BYTES`): mesh objects, components and
    build items with their transforms; base materials (and colour groups of the materials
    extension) become labels, per triangle, with their colours."""
    limit = max_input_bytes()
    with open_input(path) as (handle, _size):
        try:
            with zipfile.ZipFile(handle) as package:
                part = _model_part(path, package)
                reader = _ModelReader(path, part)
                with package.open(part) as stream:
                    reader.read(stream, limit)
        except MeshFormatError:
            raise
        except _ZIP_ERRORS as error:
            raise format_error(path, f"not a readable 3MF (zip) package: {error}") from None
    return reader.mesh(validate)


# The 3MF spec's unit names, for the ones facelsys measures in.
_UNIT_NAMES = {name: unit for unit, name in UNITS.items()}


class _Found(Exception):
    """Stops the parse once the root element is read."""


def model_units(path: PathLike) -> str | None:
    """The unit a 3MF's model records (mm, cm, m or in; millimetre when it says none), read
    from its root element alone; None for a unit facelsys does not measure in."""
    found: list[str] = []
    with open_input(path) as (handle, _size):
        try:
            with zipfile.ZipFile(handle) as package:
                part = _model_part(path, package)
                parser = _xml_parser(path, part)

                def start(name: str, attrs: dict[str, str]) -> None:
                    found.append(attrs.get("unit", "millimeter"))
                    raise _Found

                parser.StartElementHandler = start
                with package.open(part) as stream, contextlib.suppress(_Found):
                    _feed(path, part, parser, stream, max_input_bytes())
        except _ZIP_ERRORS as error:
            raise format_error(path, f"not a readable 3MF (zip) package: {error}") from None
    return _UNIT_NAMES.get(found[0]) if found else None


def _xml_parser(path: PathLike, part: str) -> Any:
    """An expat parser with namespaces ('uri local' names) that refuses any DTD, so no
    entity can be declared (no entity expansion, no external entities)."""
    parser = expat.ParserCreate(namespace_separator=" ")

    def no_dtd(*_args: Any) -> None:
        raise format_error(
            path, f"{part} line {parser.CurrentLineNumber}: a DTD; 3MF parts have none"
        )

    parser.StartDoctypeDeclHandler = no_dtd
    parser.EntityDeclHandler = no_dtd
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    parser.buffer_text = True
    return parser


def _feed(path: PathLike, part: str, parser: Any, stream: IO[bytes], limit: int) -> None:
    total = 0
    try:
        while chunk := stream.read(_READ_BYTES):
            total += len(chunk)
            if total > limit:
                raise format_error(
                    path,
                    f"{part} unpacks to more than {limit} bytes (FACELSYS_MAX_INPUT_BYTES)",
                )
            parser.Parse(chunk, False)
        parser.Parse(b"", True)
    except expat.ExpatError as error:
        raise format_error(
            path,
            f"{part} line {error.lineno}, column {error.offset}: {expat.ErrorString(error.code)}",
        ) from None
    except (LookupError, ValueError) as error:  # an unknown encoding in the XML declaration
        raise format_error(path, f"{part}: {error}") from None


def _model_part(path: PathLike, package: zipfile.ZipFile) -> str:
    """The name of the package's 3D model part, from `_rels/.rels`."""
    names = set(package.namelist())
    target = None
    if "_rels/.rels" in names:
        parser = _xml_parser(path, "_rels/.rels")
        found: list[str] = []

        def start(name: str, attrs: dict[str, str]) -> None:
            if name == f"{_RELS} Relationship" and attrs.get("Type") == _MODEL_RELATION:
                found.append(attrs.get("Target", ""))

        parser.StartElementHandler = start
        with package.open("_rels/.rels") as stream:
            _feed(path, "_rels/.rels", parser, stream, _RELS_BYTES)
        target = found[0].lstrip("/") if found else None
    if target is None and "3D/3dmodel.model" in names:
        target = "3D/3dmodel.model"
    if target is None or target not in names:
        raise format_error(path, "not a 3MF file: no 3D model part in the package")
    return target


class _Object:
    """One `<object>`: its mesh (coordinates and indices as numbers, a block at a time) or
    its components."""

    def __init__(self, attrs: dict[str, str], line: int) -> None:
        self.id = attrs.get("id", "")
        self.name = attrs.get("name") or f"object{self.id}"
        self.pid = attrs.get("pid")
        self.pindex = attrs.get("pindex")
        self.line = line
        self.coords: list[np.ndarray] = []
        self.indices: list[np.ndarray] = []
        self.pending_coords: list[str] = []
        self.pending_indices: list[str] = []
        self.tri_pid: list[str | None] = []
        self.tri_p1: list[str | None] = []
        self.components: list[tuple[str, np.ndarray, int]] = []
        self.is_mesh = False
        self.points: np.ndarray | None = None
        self.triangles: np.ndarray | None = None


class _ModelReader:
    """Streams a model part through expat, keeping numbers, not strings."""

    def __init__(self, path: PathLike, part: str) -> None:
        self.path, self.part = path, part
        self.parser = _xml_parser(path, part)
        self.parser.StartElementHandler = self._start
        self.parser.EndElementHandler = self._end
        self.groups: dict[str, list[tuple[str, tuple[int, int, int]]]] = {}
        self.group: str | None = None
        self.objects: dict[str, _Object] = {}
        self.current: _Object | None = None
        self.items: list[tuple[str, np.ndarray, int]] = []
        self.root_seen = False
        self.strings: dict[str | None, str | None] = {}

    def read(self, stream: IO[bytes], limit: int) -> None:
        _feed(self.path, self.part, self.parser, stream, limit)
        if not self.root_seen:
            raise format_error(self.path, f"{self.part} has no 3MF <model> element")

    # -- parsing ---------------------------------------------------------------------------
    def _error(self, message: str) -> Exception:
        return format_error(
            self.path, f"{self.part} line {self.parser.CurrentLineNumber}: {message}"
        )

    def _start(self, name: str, attrs: dict[str, str]) -> None:
        obj = self.current
        if name == _VERTEX and obj is not None:
            try:
                obj.pending_coords += (attrs["x"], attrs["y"], attrs["z"])
            except KeyError as missing:
                raise self._error(f"a vertex without {missing.args[0]}") from None
            if len(obj.pending_coords) >= _FLUSH:
                self._flush(obj)
        elif name == _TRIANGLE and obj is not None:
            try:
                obj.pending_indices += (attrs["v1"], attrs["v2"], attrs["v3"])
            except KeyError as missing:
                raise self._error(f"a triangle without {missing.args[0]}") from None
            pid, p1 = attrs.get("pid"), attrs.get("p1")
            obj.tri_pid.append(self.strings.setdefault(pid, pid))  # one str per distinct value
            obj.tri_p1.append(self.strings.setdefault(p1, p1))
            if len(obj.pending_indices) >= _FLUSH:
                self._flush(obj)
        elif name == f"{_CORE} model":
            self.root_seen = True
        elif name == f"{_CORE} object":
            self.current = _Object(attrs, self.parser.CurrentLineNumber)
        elif name == f"{_CORE} mesh" and obj is not None:
            obj.is_mesh = True
        elif name == f"{_CORE} component" and obj is not None:
            self._same_part(attrs)
            obj.components.append(
                (attrs.get("objectid", ""), self._transform(attrs), self.parser.CurrentLineNumber)
            )
        elif name == f"{_CORE} item":
            self._same_part(attrs)
            self.items.append(
                (attrs.get("objectid", ""), self._transform(attrs), self.parser.CurrentLineNumber)
            )
        elif name in (f"{_CORE} basematerials", f"{_MATERIAL} colorgroup"):
            self.group = attrs.get("id", "")
            self.groups[self.group] = []
        elif name == f"{_CORE} base" and self.group is not None:
            color = self._color(attrs.get("displaycolor", ""))
            self.groups[self.group].append((attrs.get("name") or "", color))
        elif name == f"{_MATERIAL} color" and self.group is not None:
            color = self._color(attrs.get("color", ""))
            self.groups[self.group].append(("", color))

    def _end(self, name: str) -> None:
        if name == f"{_CORE} object" and self.current is not None:
            obj = self.current
            self._flush(obj)
            self._finish(obj)
            if obj.id in self.objects:
                raise self._error(f"a second object with id {obj.id!r}")
            self.objects[obj.id] = obj
            self.current = None
        elif name in (f"{_CORE} basematerials", f"{_MATERIAL} colorgroup"):
            self.group = None

    def _same_part(self, attrs: dict[str, str]) -> None:
        other = attrs.get(f"{_PRODUCTION} path")
        if other and other.lstrip("/") != self.part:
            raise self._error(
                f"refers to another model part ({other}); facelsys reads the objects of "
                "the root model part only"
            )

    def _transform(self, attrs: dict[str, str]) -> np.ndarray:
        text = attrs.get("transform")
        if text is None:
            return np.vstack([np.eye(3), np.zeros(3)])
        try:
            values = np.array(text.split(), dtype=np.float64)
        except ValueError:
            values = np.zeros(0)
        if values.shape != (12,) or not np.all(np.isfinite(values)):
            raise self._error("a transform needs 12 finite numbers")
        return values.reshape(4, 3)

    def _color(self, text: str) -> tuple[int, int, int] | None:
        if re.fullmatch(r"#[0-9A-Fa-f]{6}([0-9A-Fa-f]{2})?", text):
            return (int(text[1:3], 16), int(text[3:5], 16), int(text[5:7], 16))
        return None

    def _flush(self, obj: _Object) -> None:
        """Pending attribute strings to numbers (an error names the element's number)."""
        if obj.pending_coords:
            obj.coords.append(
                self._numbers(obj.pending_coords, np.float64, obj, "vertex", obj.coords, 3)
            )
            obj.pending_coords = []
        if obj.pending_indices:
            obj.indices.append(
                self._numbers(obj.pending_indices, np.int64, obj, "triangle", obj.indices, 3)
            )
            obj.pending_indices = []

    def _numbers(
        self,
        tokens: list[str],
        dtype: type[np.generic],
        obj: _Object,
        what: str,
        done: list[np.ndarray],
        width: int,
    ) -> np.ndarray:
        try:
            return np.array(tokens, dtype=dtype)
        except (ValueError, OverflowError):
            pass
        before = sum(len(block) for block in done) // width
        for i, token in enumerate(tokens):
            try:
                np.array([token], dtype=dtype)
            except (ValueError, OverflowError):
                raise format_error(
                    self.path,
                    f"{self.part}: object {obj.id}, {what} {before + i // width}: "
                    f"{token!r} is not a {'number' if dtype is np.float64 else 'vertex index'}",
                ) from None
        raise format_error(self.path, f"{self.part}: object {obj.id}: bad {what} values")

    def _finish(self, obj: _Object) -> None:
        """Check an object's mesh: finite coordinates, indices in range."""
        if not obj.is_mesh:
            return
        points = np.concatenate(obj.coords).reshape(-1, 3) if obj.coords else np.zeros((0, 3))
        triangles = (
            np.concatenate(obj.indices).reshape(-1, 3)
            if obj.indices
            else np.zeros((0, 3), dtype=np.int64)
        )
        bad = np.flatnonzero((triangles < 0).any(1) | (triangles >= len(points)).any(1))
        if len(bad):
            k = int(bad[0])
            index = triangles[k][(triangles[k] < 0) | (triangles[k] >= len(points))][0]
            raise format_error(
                self.path,
                f"{self.part}: object {obj.id}, triangle {k}: vertex index {int(index)} out "
                f"of range ({len(points)} vertices)",
            )
        if not np.all(np.isfinite(points)):
            k = int(np.argmin(np.isfinite(points).all(1)))
            raise format_error(
                self.path, f"{self.part}: object {obj.id}, vertex {k}: not a finite position"
            )
        obj.points, obj.triangles = points, triangles
        obj.coords = obj.indices = []

    # -- the build ---------------------------------------------------------------------------
    def mesh(self, validate: bool) -> PolyMesh:
        if not self.items:
            raise format_error(self.path, f"{self.part}: the build has no items")
        points: list[np.ndarray] = []
        triangles: list[np.ndarray] = []
        keys: list[np.ndarray] = []
        names: dict[tuple[str, ...], int] = {}
        base = 0
        for object_id, transform, line in self.items:
            for obj, placed in self._placed(object_id, transform, line, ()):
                assert obj.points is not None and obj.triangles is not None
                points.append(obj.points @ placed[:3] + placed[3])
                triangles.append(obj.triangles + base)
                keys.append(self._labels(obj, names))
                base += len(obj.points)
        label_names, colors = self._table(names)
        return weld(
            self.path,
            np.concatenate(points) if points else np.zeros((0, 3)),
            np.concatenate(triangles) if triangles else np.zeros((0, 3), dtype=np.int64),
            np.concatenate(keys) if keys else np.zeros(0, dtype=np.int32),
            LabelTable.from_names(label_names, colors),
            validate,
        )

    def _placed(
        self, object_id: str, transform: np.ndarray, line: int, chain: tuple[str, ...]
    ) -> Iterator[tuple[_Object, np.ndarray]]:
        """The mesh objects under `object_id`, each with its transform to the build."""
        obj = self.objects.get(object_id)
        if obj is None:
            raise format_error(
                self.path, f"{self.part} line {line}: no object with id {object_id!r}"
            )
        if object_id in chain or len(chain) > _MOST_NESTING:
            raise format_error(
                self.path,
                f"{self.part} line {line}: components nest in a loop or too deep "
                f"({' -> '.join((*chain, object_id))})",
            )
        if obj.is_mesh:
            yield obj, transform
            return
        for child, child_transform, child_line in obj.components:
            # Rows (x y z 1) times 4x3 matrices: the child's transform, then its parent's.
            rotation = child_transform[:3] @ transform[:3]
            shift = child_transform[3] @ transform[:3] + transform[3]
            combined = np.vstack([rotation, shift])
            yield from self._placed(child, combined, child_line, (*chain, object_id))

    def _labels(self, obj: _Object, names: dict[tuple[str, ...], int]) -> np.ndarray:
        """Per triangle, a label id from its material (`pid`/`p1`, else the object's)."""
        assert obj.triangles is not None
        pid = np.array([p if p is not None else obj.pid or "" for p in obj.tri_pid], dtype=object)
        p1 = np.array([p if p is not None else obj.pindex or "" for p in obj.tri_p1], dtype=object)
        if len(pid) != len(obj.triangles):  # pragma: no cover - one entry per triangle
            raise format_error(self.path, f"{self.part}: object {obj.id}: bad triangle count")
        pairs = np.char.add(np.char.add(pid.astype(str), "\x1f"), p1.astype(str))
        unique, inverse = np.unique(pairs, return_inverse=True)
        ids = np.empty(len(unique), dtype=np.int32)
        for k, pair in enumerate(unique.tolist()):
            group, _, index = pair.partition("\x1f")
            key = self._material_key(obj, group, index)
            ids[k] = names.setdefault(key, len(names))
        return ids[inverse].astype(np.int32)

    def _material_key(self, obj: _Object, group: str, index: str) -> tuple[str, ...]:
        entries = self.groups.get(group)
        if entries is not None and index.isdigit() and int(index) < len(entries):
            return ("material", group, index)
        return ("object", obj.name)

    def _table(
        self, names: dict[tuple[str, ...], int]
    ) -> tuple[list[str], list[tuple[int, int, int] | None]]:
        label_names: list[str] = []
        colors: list[tuple[int, int, int] | None] = []
        for key in names:  # in id order
            if key[0] == "material":
                name, color = self.groups[key[1]][int(key[2])]
                name = sanitize_label_name(name or f"m{key[1]}_{key[2]}")
            else:
                name, color = sanitize_label_name(key[1]), None
            if name in label_names:
                name = f"{name}_{len(label_names)}"
            label_names.append(name)
            colors.append(color)
        return label_names, colors


_VERTEX = f"{_CORE} vertex"
_TRIANGLE = f"{_CORE} triangle"
