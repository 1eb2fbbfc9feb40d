"""Stanford PLY: polygon faces with their label id and label colour.

Writing: binary little-endian, double coordinates (bit-exact round trip), faces as
`list uchar int vertex_indices` (`list int int` past 255 corners), face `red green blue` for
viewers such as MeshLab, a face `label` int, and one `comment label <id> <name> #rrggbb` header
line per label so names and colours survive a round trip. Face records are packed by one
numpy scatter, whatever the mix of degrees.

Reading: ascii and binary (either endianness), any element layout. Elements whose records all
have one layout (no lists, or lists of one length, as in an all-quad mesh) are decoded as one
structured array; otherwise a walk over the records finds each record's extent (one Python
step per record) and numpy gathers the values. Face labels come from a `label` property
(names from our comment lines), else from face colours (one label per distinct colour).
"""

from __future__ import annotations

import itertools
import re
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from facelsys.io._common import (
    PathLike,
    assemble,
    check_indices,
    format_error,
    gc_paused,
    labels_from_colors,
    parse_tokens,
    ranges,
)
from facelsys.io.atomic import atomic_write
from facelsys.runtime.labels import LabelTable, default_color, parse_hex_color
from facelsys.runtime.mesh import PolyMesh

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_ENDIAN = {"binary_little_endian": "<", "binary_big_endian": ">", "ascii": "="}
_MAX_LABELS = 1 << 16  # label ids index a table; ids past this are not labels
# Faces per structured block when writing (a few MB), and the most runs of one degree
# written block by block; a mesh whose degree changes more often is packed by one scatter.
_BLOCK_FACES = 1 << 18
_MAX_DEGREE_RUNS = 4096
_LABEL_COMMENT = re.compile(r"label\s+(\d+)\s+(\S+)\s+(#[0-9a-fA-F]{6})\s*$")


# -- writing ------------------------------------------------------------------------------
def save_ply(mesh: PolyMesh, path: PathLike) -> None:
    """Write `mesh` as binary little-endian PLY with face colours and labels."""
    degree = mesh.face_degree
    count_type = "uchar" if degree.max(initial=0) <= 255 else "int"
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment facelsys polygon mesh",
        *(
            f"comment label {i} {name} #{r:02x}{g:02x}{b:02x}"
            for i, (name, (r, g, b)) in enumerate(
                zip(mesh.labels.names, mesh.labels.colors, strict=True)
            )
        ),
        f"element vertex {mesh.n_vertices}",
        "property double x",
        "property double y",
        "property double z",
        f"element face {mesh.n_faces}",
        f"property list {count_type} int vertex_indices",
        "property uchar red",
        "property uchar green",
        "property uchar blue",
        "property int label",
        "end_header",
    ]
    color = mesh.labels.color_array()[mesh.face_label]
    count_dtype = "<u1" if count_type == "uchar" else "<i4"
    with atomic_write(path, "wb") as out:
        out.write(("\n".join(header) + "\n").encode("utf-8"))
        out.write(np.ascontiguousarray(mesh.vertices, dtype="<f8"))
        for records in _face_records(mesh, count_dtype, color):
            out.write(records)


def _face_records(mesh: PolyMesh, count_dtype: str, color: np.ndarray) -> Iterator[np.ndarray]:
    """The face records `count | corner ints | red green blue | label`, as bytes in face
    order: a block of faces of one degree at a time, as one structured array (a few
    contiguous copies); meshes whose degree changes at very many faces use one scatter."""
    degree = mesh.face_degree
    cuts = np.flatnonzero(degree[1:] != degree[:-1]) + 1
    if len(cuts) > _MAX_DEGREE_RUNS:
        tail = np.concatenate([color, mesh.face_label.astype("<i4")[:, None].view(np.uint8)], 1)
        count_bytes = degree.astype(count_dtype)[:, None].view(np.uint8)
        yield _pack_faces(count_bytes, mesh.corner_vertex.astype("<i4"), degree, tail)
        return
    offsets, corner_vertex = mesh.face_offsets, mesh.corner_vertex
    runs = [0, *cuts.tolist(), mesh.n_faces] if mesh.n_faces else []
    for run_start, run_stop in itertools.pairwise(runs):
        d = int(degree[run_start])
        fields = [("count", count_dtype), ("corners", "<i4", (d,)), ("rgb", "u1", (3,))]
        record = np.dtype([*fields, ("label", "<i4")])
        for f0 in range(run_start, run_stop, _BLOCK_FACES):
            f1 = min(f0 + _BLOCK_FACES, run_stop)
            block = np.empty(f1 - f0, dtype=record)
            block["count"] = d
            block["corners"] = corner_vertex[offsets[f0] : offsets[f1]].reshape(-1, d)
            block["rgb"] = color[f0:f1]
            block["label"] = mesh.face_label[f0:f1]
            yield block.view(np.uint8)


def _pack_faces(
    head: np.ndarray, corners: np.ndarray, degree: np.ndarray, tail: np.ndarray
) -> np.ndarray:
    """Face records `head bytes | corner ints | tail bytes`, laid out with one scatter each."""
    n_faces = len(degree)
    head_size, tail_size = head.shape[1], tail.shape[1]
    record = head_size + 4 * degree + tail_size
    start = np.zeros(n_faces, dtype=np.int64)
    np.cumsum(record[:-1], out=start[1:])
    out = np.empty(int(record.sum()), dtype=np.uint8)
    out[start[:, None] + np.arange(head_size)] = head
    corner_start = np.repeat(start + head_size, degree) + 4 * ranges(np.zeros_like(degree), degree)
    out[corner_start[:, None] + np.arange(4)] = corners.view(np.uint8).reshape(-1, 4)
    out[(start + record - tail_size)[:, None] + np.arange(tail_size)] = tail
    return out


# -- reading ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Property:
    name: str
    dtype: np.dtype  # value type, with the file's byte order
    count: np.dtype | None  # list length type; None for a scalar property


@dataclass(frozen=True)
class _Element:
    name: str
    size: int
    properties: tuple[_Property, ...]


@dataclass
class _Values:
    """One property of one element: flat values and, for lists, each record's length."""

    data: np.ndarray
    lengths: np.ndarray | None = None


def load_ply(path: PathLike, validate: bool = True) -> PolyMesh:
    """Read an ascii or binary PLY polygon mesh."""
    path = Path(path)
    raw = path.read_bytes()
    endian, elements, comments, body_start, header_lines = _parse_header(path, raw)
    if endian == "=":
        with gc_paused():
            decoded = _decode_ascii(path, raw, body_start, elements, header_lines)
    else:
        decoded = _decode_binary(path, raw, body_start, elements, endian)

    vertex, face = decoded.get("vertex"), decoded.get("face")
    if vertex is None or not all(axis in vertex for axis in "xyz"):
        raise format_error(path, "no vertex element with x, y, z")
    vertices = np.stack([vertex[axis].data for axis in "xyz"], axis=1).astype(np.float64)
    index_name = next((n for n in ("vertex_indices", "vertex_index") if face and n in face), None)
    if face is None or index_name is None or face[index_name].lengths is None:
        raise format_error(path, "no face element with a vertex_indices list")
    indices = face[index_name]
    degree = indices.lengths.astype(np.int64)
    corners = indices.data.astype(np.int64)
    if np.any(degree < 3):
        raise format_error(path, f"face {int(np.argmax(degree < 3))} has fewer than 3 vertices")
    check_indices(path, corners, len(vertices), degree)
    face_label, labels = _face_labels(path, face, comments, len(degree))
    return assemble(path, vertices, degree, corners, face_label, labels, validate)


def _parse_header(path: Path, raw: bytes) -> tuple[str, list[_Element], list[str], int, int]:
    """(byte-order char or "=" for ascii, elements, comments, body offset, header lines)."""
    match = re.search(rb"end_header[ \t]*\r?\n", raw[: 1 << 20])
    if not raw.startswith(b"ply") or match is None:
        raise format_error(path, "not a PLY file (no 'ply' ... 'end_header' header)")
    lines = raw[: match.start()].decode("ascii", errors="replace").splitlines()
    endian = None
    comments: list[str] = []
    elements: list[tuple[str, int, list[_Property]]] = []
    for number, line in enumerate(lines[1:], 2):
        parts = line.split()
        if not parts or parts[0] == "obj_info":
            continue
        if parts[0] == "comment":
            comments.append(line.split(None, 1)[1] if len(parts) > 1 else "")
        elif parts[0] == "format" and len(parts) == 3 and parts[1] in _ENDIAN:
            endian = _ENDIAN[parts[1]]
        elif parts[0] == "element" and len(parts) == 3 and parts[2].isdigit():
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property" and elements:
            elements[-1][2].append(_parse_property(path, parts, number, endian or "<"))
        else:
            raise format_error(path, f"bad header line {line!r}", number)
    if endian is None:
        raise format_error(path, "the header has no valid 'format' line")
    found = [_Element(name, size, tuple(props)) for name, size, props in elements]
    return endian, found, comments, match.end(), len(lines) + 1


def _parse_property(path: Path, parts: list[str], number: int, endian: str) -> _Property:
    def dtype(name: str) -> np.dtype:
        if name not in _TYPES:
            raise format_error(path, f"unknown property type {name!r}", number)
        return np.dtype(_TYPES[name]).newbyteorder(endian)

    if len(parts) == 5 and parts[1] == "list":
        return _Property(parts[4], dtype(parts[3]), dtype(parts[2]))
    if len(parts) == 3:
        return _Property(parts[2], dtype(parts[1]), None)
    raise format_error(path, f"bad property line {' '.join(parts)!r}", number)


def _decode_binary(
    path: Path, raw: bytes, offset: int, elements: list[_Element], endian: str
) -> dict[str, dict[str, _Values]]:
    buffer = np.frombuffer(raw, dtype=np.uint8)
    decoded: dict[str, dict[str, _Values]] = {}
    for element in elements:
        try:
            decoded[element.name], offset = _binary_element(buffer, offset, element, endian)
        except (ValueError, struct.error, IndexError):
            raise format_error(path, f"truncated binary data in element {element.name!r}") from None
    return decoded


def _binary_element(
    buffer: np.ndarray, offset: int, element: _Element, endian: str
) -> tuple[dict[str, _Values], int]:
    """Decode one element starting at byte `offset`; returns the values and the next offset."""
    if element.size == 0:
        return {
            p.name: _Values(np.zeros(0, p.dtype), _empty_lengths(p)) for p in element.properties
        }, offset
    # Guess one layout from the first record; keep it if every record agrees.
    props = element.properties
    lengths = _first_record_lengths(buffer, offset, element)
    fields: list[tuple[str, np.dtype] | tuple[str, np.dtype, tuple[int]]] = []
    for i, prop in enumerate(props):
        if prop.count is None:
            fields.append((f"p{i}", prop.dtype))
        else:
            fields += [(f"n{i}", prop.count), (f"p{i}", prop.dtype, (lengths[i],))]
    layout = np.dtype(fields)
    end = offset + element.size * layout.itemsize
    if end <= len(buffer):
        records = np.frombuffer(buffer, layout, element.size, offset)
        listed = [i for i, prop in enumerate(props) if prop.count is not None]
        if all(np.all(records[f"n{i}"] == lengths[i]) for i in listed):
            return {
                prop.name: _Values(
                    records[f"p{i}"].reshape(-1),
                    None if prop.count is None else np.full(element.size, lengths[i]),
                )
                for i, prop in enumerate(props)
            }, end
    return _walk_binary(buffer, offset, element, endian)


def _first_record_lengths(buffer: np.ndarray, offset: int, element: _Element) -> list[int]:
    lengths = []
    for prop in element.properties:
        if prop.count is None:
            lengths.append(0)
            offset += prop.dtype.itemsize
        else:
            n = int(buffer[offset : offset + prop.count.itemsize].view(prop.count)[0])
            lengths.append(n)
            offset += prop.count.itemsize + n * prop.dtype.itemsize
    return lengths


def _walk_binary(
    buffer: np.ndarray, offset: int, element: _Element, endian: str
) -> tuple[dict[str, _Values], int]:
    """Records of varying layout: one Python step per record finds where each value sits."""
    steps = [
        (p.dtype.itemsize, None if p.count is None else struct.Struct(endian + p.count.char))
        for p in element.properties
    ]
    starts: list[list[int]] = [[] for _ in steps]
    lengths: list[list[int]] = [[] for _ in steps]
    for _ in range(element.size):
        for k, (size, count) in enumerate(steps):
            if count is None:
                starts[k].append(offset)
                offset += size
            else:
                (n,) = count.unpack_from(buffer, offset)
                offset += count.size
                starts[k].append(offset)
                lengths[k].append(n)
                offset += n * size
    if offset > len(buffer):
        raise ValueError("truncated")
    values = {}
    for k, prop in enumerate(element.properties):
        start = np.asarray(starts[k], dtype=np.int64)
        size = prop.dtype.itemsize
        if prop.count is None:
            positions = start
            n = None
        else:
            n = np.asarray(lengths[k], dtype=np.int64)
            positions = np.repeat(start, n) + size * ranges(np.zeros_like(n), n)
        picked = buffer[positions[:, None] + np.arange(size)]
        values[prop.name] = _Values(picked.view(prop.dtype).reshape(-1), n)
    return values, offset


def _empty_lengths(prop: _Property) -> np.ndarray | None:
    return None if prop.count is None else np.zeros(0, dtype=np.int64)


def _decode_ascii(
    path: Path, raw: bytes, offset: int, elements: list[_Element], header_lines: int
) -> dict[str, dict[str, _Values]]:
    """Ascii bodies: one record per (non-blank) line, tokens converted in bulk per element."""
    text = raw[offset:].decode("ascii", errors="replace")
    rows = [
        (number, parts)
        for number, line in enumerate(text.splitlines(), header_lines + 1)
        if (parts := line.split())
    ]
    decoded: dict[str, dict[str, _Values]] = {}
    row = 0
    for element in elements:
        block = rows[row : row + element.size]
        if len(block) < element.size:
            last = rows[-1][0] if rows else header_lines
            raise format_error(path, f"element {element.name!r} ends early", last)
        decoded[element.name] = _ascii_element(path, block, element)
        row += element.size
    return decoded


def _ascii_element(
    path: Path, rows: list[tuple[int, list[str]]], element: _Element
) -> dict[str, _Values]:
    lines = np.array([number for number, _ in rows], dtype=np.int64)
    widths = np.array([len(parts) for _, parts in rows], dtype=np.int64)
    tokens = [t for _, parts in rows for t in parts]
    flat = parse_tokens(path, tokens, lines, widths, np.float64, "number")
    row_end = np.cumsum(widths)
    position = row_end - widths  # token index of the next property, per row
    values = {}
    for prop in element.properties:
        if prop.count is None:
            take, n = position, None
            position = position + 1
        else:
            _require_tokens(path, element, position < row_end, lines)
            n = flat[position].astype(np.int64)
            _require_tokens(path, element, n >= 0, lines)
            take = ranges(position + 1, n)
            position = position + 1 + n
        _require_tokens(path, element, position <= row_end, lines)
        values[prop.name] = _Values(flat[take].astype(prop.dtype), n)
    return values


def _require_tokens(path: Path, element: _Element, ok: np.ndarray, lines: np.ndarray) -> None:
    """Raise at the first ascii record whose tokens do not fit the element's properties."""
    if not ok.all():
        line = int(lines[int(np.argmin(ok))])
        raise format_error(path, f"wrong number of values for {element.name!r}", line)


def _face_labels(
    path: Path, face: dict[str, _Values], comments: list[str], n_faces: int
) -> tuple[np.ndarray, LabelTable]:
    """Labels from the `label` property with names from our comments, else from face colours,
    else a single label."""
    rgb = [face[c].data for c in ("red", "green", "blue") if c in face and face[c].lengths is None]
    colors = np.stack(rgb, axis=1).astype(np.uint8) if len(rgb) == 3 else None
    if "label" not in face:
        if colors is not None:
            return labels_from_colors(colors)
        return np.zeros(n_faces, np.int32), LabelTable.default(1)
    label = face["label"].data.astype(np.int64)
    if len(label) and not 0 <= label.min() <= label.max() < _MAX_LABELS:
        raise format_error(path, f"face labels must lie in 0..{_MAX_LABELS - 1}")
    named = {}
    for comment in comments:
        match = _LABEL_COMMENT.match(comment)
        if match:
            named[int(match[1])] = (match[2], parse_hex_color(match[3]))
    size = max(int(label.max(initial=-1)) + 1, max(named, default=-1) + 1, 1)
    face_color: dict[int, tuple[int, int, int]] = {}
    if colors is not None:
        used, first = np.unique(label, return_index=True)
        face_color = dict(zip(used.tolist(), map(tuple, colors[first].tolist()), strict=True))
    names: list[str] = []
    table_colors = []
    for i in range(size):
        name, color = named.get(i, (f"L{i}", face_color.get(i)))
        names.append(name if name not in names else f"{name}_{i}")
        table_colors.append(color or default_color(i))
    return label.astype(np.int32), LabelTable.from_names(names, table_colors)
