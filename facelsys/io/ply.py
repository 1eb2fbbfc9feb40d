"""Stanford PLY: polygon faces with their label id and label colour.

Writing: binary little-endian, double coordinates (bit-exact round trip), faces as
`list uchar int vertex_indices` (`list int int` past 255 corners), face `red green blue` for
viewers such as MeshLab, a face `label` int, and one `comment label <id> <name> #rrggbb` header
line per label so names and colours survive a round trip. Face records are packed by one
numpy scatter, whatever the mix of degrees.

Reading: ascii and binary (either endianness), any element layout. Declared counts are checked
against the file's size before anything is allocated. Elements whose records all have one
layout (no lists, or lists of one length, as in an all-quad mesh) are decoded as one
structured array; otherwise the record starts are found with whole-array steps (runs of one
record size checked at once, pointer doubling elsewhere; no Python step per record) and numpy
gathers the values. Ascii bodies are read a block of lines at a time; integer properties must
be whole numbers in their type's range. Face labels come from a `label` property (names from
our comment lines), else from face colours (one label per distinct colour).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from facelsys.base.arrays import ranges
from facelsys.base.atomic import atomic_write
from facelsys.base.colours import parse_hex_color
from facelsys.base.files import max_input_bytes, open_input, read_limited, text_blocks
from facelsys.core.labels import LabelTable, default_color, sanitize_label_name
from facelsys.core.mesh import PolyMesh
from facelsys.io._common import (
    PathLike,
    assemble,
    check_indices,
    format_error,
    gc_paused,
    labels_from_colors,
    parse_tokens,
)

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
_HEADER_BYTES = 1 << 20  # the most a header may take
# Variable-size records: a run of one record size is checked this many records at a time
# (growing while it holds), else record starts are found by pointer doubling over a window.
_FIRST_PROBE = 64  # records; x8 after each probe that holds
_MOST_PROBE = 1 << 20
_PROBE_BYTES = 1 << 22
_WINDOW_BYTES = 1 << 16


@dataclass(frozen=True)
class _Property:
    name: str
    dtype: np.dtype  # value type, with the file's byte order
    count: np.dtype | None  # list length type; None for a scalar property

    @property
    def least_bytes(self) -> int:
        """The fewest bytes a binary value takes (an empty list: its length)."""
        return self.dtype.itemsize if self.count is None else self.count.itemsize

    @property
    def most_bytes(self) -> int:
        """The most bytes a binary value can take."""
        if self.count is None:
            return self.dtype.itemsize
        return self.count.itemsize + int(np.iinfo(self.count).max) * self.dtype.itemsize


@dataclass(frozen=True)
class _Element:
    name: str
    size: int
    properties: tuple[_Property, ...]

    @property
    def fixed(self) -> bool:
        return all(p.count is None for p in self.properties)


@dataclass
class _Values:
    """One property of one element: flat values and, for lists, each record's length."""

    data: np.ndarray
    lengths: np.ndarray | None = None


def load_ply(path: PathLike, validate: bool = True) -> PolyMesh:
    """Read an ascii or binary PLY polygon mesh."""
    path = Path(path)
    with open_input(path) as (handle, size):
        head = handle.read(min(size, _HEADER_BYTES))
        endian, elements, comments, body_start, header_lines = _parse_header(path, head, size)
        _check_declared_sizes(path, elements, endian, size - body_start)
        handle.seek(body_start)
        if endian == "=":
            with gc_paused():
                decoded = _decode_ascii(path, handle, elements, header_lines)
        else:
            most = sum(e.size * sum(p.most_bytes for p in e.properties) for e in elements)
            body = read_limited(handle, path, min(size - body_start, most), max_input_bytes())
            decoded = _decode_binary(path, body, body_start, elements)

    vertex, face = decoded.get("vertex"), decoded.get("face")
    if vertex is None or not all(axis in vertex for axis in "xyz"):
        raise format_error(path, "no vertex element with x, y, z")
    if any(vertex[axis].lengths is not None for axis in "xyz"):
        raise format_error(path, "vertex x, y and z must be numbers, not lists")
    vertices = np.stack([vertex[axis].data for axis in "xyz"], axis=1).astype(np.float64)
    index_name = next((n for n in ("vertex_indices", "vertex_index") if face and n in face), None)
    if face is None or index_name is None or face[index_name].lengths is None:
        raise format_error(path, "no face element with a vertex_indices list")
    indices = face[index_name]
    if indices.data.dtype.kind not in "iu":
        raise format_error(path, f"{index_name} must be a list of integers")
    degree = indices.lengths.astype(np.int64)
    if not len(degree):
        raise format_error(path, "no faces: the face element is empty")
    corners = indices.data.astype(np.int64)
    if np.any(degree < 3):
        raise format_error(path, f"face {int(np.argmax(degree < 3))} has fewer than 3 vertices")
    check_indices(path, corners, len(vertices), degree)
    face_label, labels = _face_labels(path, face, comments, len(degree))
    return assemble(path, vertices, degree, corners, face_label, labels, validate)


def _parse_header(
    path: Path, head: bytes, size: int
) -> tuple[str, list[_Element], list[str], int, int]:
    """(byte-order char or "=" for ascii, elements, comments, body offset, header lines)."""
    match = re.search(rb"end_header[ \t]*\r?\n", head)
    if not head.startswith(b"ply") or match is None:
        if head.startswith(b"ply") and size > len(head):
            raise format_error(path, f"no 'end_header' in the first {_HEADER_BYTES} bytes")
        raise format_error(path, "not a PLY file (no 'ply' ... 'end_header' header)")
    lines = head[: match.start()].decode("ascii", errors="replace").splitlines()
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
        count = dtype(parts[2])
        if count.kind not in "iu":
            raise format_error(
                path, f"a list's length type must be an integer type, not {parts[2]!r}", number
            )
        return _Property(parts[4], dtype(parts[3]), count)
    if len(parts) == 3:
        return _Property(parts[2], dtype(parts[1]), None)
    raise format_error(path, f"bad property line {' '.join(parts)!r}", number)


def _check_declared_sizes(path: Path, elements: list[_Element], endian: str, body: int) -> None:
    """Refuse, before anything is allocated, counts the file cannot hold: every binary value
    takes at least its size (a list at least its length), every ascii value at least two
    characters (a digit and a separator)."""
    least = 0
    slack = 1 if endian == "=" else 0  # the file's last value needs no separator after it
    for element in elements:
        if endian == "=":
            per_record = 2 * len(element.properties)
        else:
            per_record = sum(p.least_bytes for p in element.properties)
        least += element.size * per_record
        if least > body + slack:
            raise format_error(
                path,
                f"truncated, or its counts are wrong: element {element.name!r} declares "
                f"{element.size} records of at least {per_record} bytes, so the elements up to "
                f"it need at least {least} bytes; the file has {body} after the header",
            )


# -- binary bodies --------------------------------------------------------------------------
def _decode_binary(
    path: Path, body: bytes, body_start: int, elements: list[_Element]
) -> dict[str, dict[str, _Values]]:
    buffer = np.frombuffer(body, dtype=np.uint8)
    decoded: dict[str, dict[str, _Values]] = {}
    offset = 0
    for element in elements:
        if element.size == 0 or not element.properties:
            decoded[element.name] = {
                p.name: _Values(np.zeros(0, p.dtype), _empty_lengths(p)) for p in element.properties
            }
            continue
        if element.fixed:
            layout = np.dtype([(f"p{i}", p.dtype) for i, p in enumerate(element.properties)])
            end = offset + element.size * layout.itemsize
            if end > len(buffer):
                raise format_error(
                    path,
                    f"truncated binary data in element {element.name!r}: it needs "
                    f"{end - offset} bytes from byte {body_start + offset}, the file has "
                    f"{len(buffer) - offset}",
                )
            records = np.frombuffer(buffer, layout, element.size, offset)
            decoded[element.name] = {
                p.name: _Values(records[f"p{i}"]) for i, p in enumerate(element.properties)
            }
            offset = end
            continue
        decoded[element.name], offset = _list_element(path, buffer, offset, body_start, element)
    return decoded


def _list_element(
    path: Path, buffer: np.ndarray, offset: int, body_start: int, element: _Element
) -> tuple[dict[str, _Values], int]:
    """An element with list properties: as one structured array when every record has the
    first record's list lengths (an all-quad mesh), else from the record starts."""
    props = element.properties
    first_end = int(_record_ends(buffer, np.array([offset]), props)[0])
    if first_end < 0:
        raise _truncated(path, element, 0, body_start + offset)
    lengths = _list_lengths(buffer, offset, props)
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
    starts = _record_starts(path, buffer, offset, body_start, element)
    return _gather(buffer, starts, props)


def _list_lengths(buffer: np.ndarray, offset: int, props: tuple[_Property, ...]) -> list[int]:
    """Each list's length in the record at `offset` (0 for scalars)."""
    lengths = []
    for prop in props:
        if prop.count is None:
            lengths.append(0)
            offset += prop.dtype.itemsize
        else:
            n = int(_read_at(buffer, np.array([offset]), prop.count)[0])
            lengths.append(n)
            offset += prop.count.itemsize + n * prop.dtype.itemsize
    return lengths


def _read_at(buffer: np.ndarray, positions: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """The `dtype` values starting at byte `positions` of `buffer` (all inside it): one
    gather per byte alignment present, from a view of the buffer at that alignment."""
    size = dtype.itemsize
    if size == 1:
        return buffer[positions].view(dtype)
    out = np.empty(len(positions), dtype=dtype)
    if not len(positions):
        return out
    shift = positions % size
    first = int(shift[0])
    groups = (
        [(first, slice(None))] if np.all(shift == first) else [(s, shift == s) for s in range(size)]
    )
    for s, chosen in groups:
        view = buffer[s : s + (len(buffer) - s) // size * size].view(dtype)
        out[chosen] = view[(positions[chosen] - s) // size]
    return out


def _record_ends(
    buffer: np.ndarray, starts: np.ndarray, props: tuple[_Property, ...], every: bool = False
) -> np.ndarray:
    """Where each record starting at `starts` ends, or -1 where it does not fit in the
    buffer or has a negative list length: a few whole-array steps per property. With
    `every`, `starts` are consecutive bytes, and the first list's lengths are read as an
    overlapping strided view instead of a gather."""
    limit = len(buffer)
    end = starts.astype(np.int64, copy=True)
    bad = np.zeros(len(end), dtype=bool)
    for prop in props:
        if prop.count is None:
            end += prop.dtype.itemsize
            continue
        size = prop.count.itemsize
        bad |= end + size > limit
        if every and len(end):
            first, fits = int(end[0]), int(np.count_nonzero(~bad))
            count = np.zeros(len(end), dtype=np.int64)
            count[:fits] = np.ndarray((fits,), prop.count, buffer, first, (1,))
            every = False
        else:
            count = _read_at(buffer, np.where(bad, 0, end), prop.count).astype(np.int64)
        bad |= count < 0
        end += size + np.where(bad, 0, count) * prop.dtype.itemsize
        bad |= end > limit
    bad |= end > limit
    end[bad] = -1
    return end


def _record_starts(
    path: Path, buffer: np.ndarray, offset: int, body_start: int, element: _Element
) -> np.ndarray:
    """The byte offset of every record of a variable-size element, with no Python step per
    record: runs of one record size are checked as whole arrays (probes that grow while they
    hold); elsewhere the starts in a window are found by pointer doubling."""
    props = element.properties
    found: list[np.ndarray] = []
    need, done, at = element.size, 0, offset
    probe = _FIRST_PROBE
    while need:
        end = int(_record_ends(buffer, np.array([at]), props)[0]) if at >= 0 else -1
        if end < 0:
            raise _truncated(path, element, done, body_start + max(at, 0))
        size = end - at
        count = min(need, probe, max(1, _PROBE_BYTES // size))
        guess = at + size * np.arange(count, dtype=np.int64)
        guess = guess[guess < len(buffer)]
        same = _record_ends(buffer, guess, props) == guess + size
        run = len(same) if same.all() else int(np.argmin(same))
        probe = min(probe * 8, _MOST_PROBE) if run == count else _FIRST_PROBE
        if run >= _FIRST_PROBE // 2 or run == need:
            starts = guess[:run]
            at = int(starts[-1]) + size
        else:
            starts = _starts_in_window(buffer, at, need, props)
            at = int(_record_ends(buffer, starts[-1:], props)[0])
        found.append(starts)
        need -= len(starts)
        done += len(starts)
    if at < 0:
        raise _truncated(path, element, done - 1, body_start + int(found[-1][-1]))
    return np.concatenate(found)


def _starts_in_window(
    buffer: np.ndarray, at: int, need: int, props: tuple[_Property, ...]
) -> np.ndarray:
    """Up to `need` record starts from byte `at` within the next `_WINDOW_BYTES`: every byte
    of the window gets the end of a record starting there (its jump); the jumps are then
    squared (J, J^2, J^4, ...) while the set reached from `at` doubles, J^(2^k) of each
    member added at step k. Records are at least a byte, so starts are in byte order."""
    stop = min(len(buffer), at + _WINDOW_BYTES)
    width = stop - at
    ends = _record_ends(buffer, np.arange(at, stop, dtype=np.int64), props, every=True) - at
    jump = np.where((ends > 0) & (ends < width), ends, width).astype(np.int32)
    jump = np.append(jump, np.int32(width))  # beyond the window: a fixed point
    reached = np.zeros(width + 1, dtype=bool)
    reached[0] = True
    steps = 1  # `reached` holds J^i(0) for every i < steps
    while steps < need and jump[0] != width:
        reached[jump[np.flatnonzero(reached)]] = True
        jump = jump[jump]
        steps *= 2
    return np.flatnonzero(reached[:width])[:need] + at


def _gather(
    buffer: np.ndarray, starts: np.ndarray, props: tuple[_Property, ...]
) -> tuple[dict[str, _Values], int]:
    """Every property's values from the record starts, as whole-array gathers; returns the
    values and the offset after the last record."""
    at = starts.astype(np.int64, copy=True)
    values = {}
    for prop in props:
        if prop.count is None:
            values[prop.name] = _Values(_read_at(buffer, at, prop.dtype))
            at += prop.dtype.itemsize
            continue
        n = _read_at(buffer, at, prop.count).astype(np.int64)
        at += prop.count.itemsize
        size = prop.dtype.itemsize
        positions = np.repeat(at, n) + size * ranges(np.zeros_like(n), n)
        values[prop.name] = _Values(_read_at(buffer, positions, prop.dtype), n)
        at += n * size
    return values, int(at[-1]) if len(at) else 0


def _truncated(path: Path, element: _Element, record: int, byte: int) -> Exception:
    return format_error(
        path,
        f"truncated binary data in element {element.name!r}: record {record} at byte {byte} "
        "runs past the end of the file (or has a negative list length)",
    )


def _empty_lengths(prop: _Property) -> np.ndarray | None:
    return None if prop.count is None else np.zeros(0, dtype=np.int64)


# -- ascii bodies ---------------------------------------------------------------------------
def _decode_ascii(
    path: Path, handle: BinaryIO, elements: list[_Element], header_lines: int
) -> dict[str, dict[str, _Values]]:
    """Ascii bodies: one record per (non-blank) line, read a block of lines at a time and
    converted in bulk per element and block."""
    blocks = text_blocks(handle, path, "a PLY text body", first_line=header_lines + 1)
    pending: list[tuple[int, list[str]]] = []
    last = header_lines
    decoded: dict[str, dict[str, _Values]] = {}
    for element in elements:
        parts: list[dict[str, _Values]] = []
        need = element.size if element.properties else 0
        while need:
            if not pending:
                block = next(blocks, None)
                if block is None:
                    raise format_error(path, f"element {element.name!r} ends early", last)
                first, lines = block
                pending = [(n, p) for n, line in enumerate(lines, first) if (p := line.split())]
                last = pending[-1][0] if pending else last
                continue
            rows, pending = pending[:need], pending[need:]
            parts.append(_ascii_element(path, rows, element))
            need -= len(rows)
        decoded[element.name] = {
            p.name: _Values(
                np.concatenate([part[p.name].data for part in parts])
                if parts
                else np.zeros(0, p.dtype),
                None
                if p.count is None
                else np.concatenate([part[p.name].lengths for part in parts])
                if parts
                else np.zeros(0, np.int64),
            )
            for p in element.properties
        }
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
        _require_tokens(path, element, position < row_end, lines)
        if prop.count is None:
            data, n = flat[position], None
            position = position + 1
        else:
            written = flat[position]
            _require_whole(path, written, prop.count, "a list length", lines)
            n = written.astype(np.int64)
            _require_tokens(path, element, n >= 0, lines)
            after = position + 1 + n
            _require_tokens(path, element, after <= row_end, lines)  # before any allocation
            data = flat[ranges(position + 1, n)]
            position = after
        if prop.dtype.kind in "iu":
            _require_whole(path, data, prop.dtype, f"{prop.name!r}", lines, n)
        values[prop.name] = _Values(data.astype(prop.dtype), n)
    return values


def _require_tokens(path: Path, element: _Element, ok: np.ndarray, lines: np.ndarray) -> None:
    """Raise at the first ascii record whose tokens do not fit the element's properties."""
    if not ok.all():
        line = int(lines[int(np.argmin(ok))])
        raise format_error(path, f"wrong number of values for {element.name!r}", line)


def _require_whole(
    path: Path,
    values: np.ndarray,
    dtype: np.dtype,
    what: str,
    lines: np.ndarray,
    lengths: np.ndarray | None = None,
) -> None:
    """Raise at the first value of an integer property (or list length) that is not a whole
    number in its type's range (ascii text such as `4.5` is not truncated to 4)."""
    info = np.iinfo(dtype)
    with np.errstate(invalid="ignore"):
        bad = (values != np.floor(values)) | (values < info.min) | (values > info.max)
    if not bad.any():
        return
    index = int(np.argmax(bad))
    row = index if lengths is None else int(np.searchsorted(np.cumsum(lengths), index, "right"))
    raise format_error(
        path,
        f"{what} must be a whole number from {info.min} to {info.max} ({dtype.name}), "
        f"not {values[index]:g}",
        int(lines[row]),
    )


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
            named[int(match[1])] = (sanitize_label_name(match[2]), parse_hex_color(match[3]))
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
