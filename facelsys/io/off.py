"""OFF (Object File Format): polygons kept, face colours as labels.

Writing: `OFF`, counts, shortest round-trip coordinates, then one `k i0 .. ik-1 r g b` line
per face with the label colour as 0..255 integers (geomview's face colour; MeshLab shows it).
Reading: `OFF`, `COFF`, `NOFF`, `CNOFF` headers (extra vertex columns are ignored), counts on
the header line or the next, `#` comments; face colours become labels (one per distinct
colour; integers 0..255 or floats 0..1) when every face has one, and are ignored otherwise.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np

from facelsys.base.arrays import ranges
from facelsys.base.atomic import atomic_write
from facelsys.base.files import open_input, text_blocks
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.io import text
from facelsys.io._common import (
    PathLike,
    assemble,
    check_indices,
    format_error,
    gc_paused,
    labels_from_colors,
    parse_tokens,
)

_HEADERS = ("OFF", "COFF", "NOFF", "CNOFF")

Row = tuple[int, list[str]]  # (line number, tokens)


def save_off(mesh: PolyMesh, path: PathLike) -> None:
    """Write `mesh` as ascii OFF with per-face label colours."""
    with atomic_write(path, "wb") as out:
        out.write(f"OFF\n{mesh.n_vertices} {mesh.n_faces} 0\n".encode())
        out.writelines(text.coordinate_lines(mesh.vertices, b""))
        out.writelines(_face_lines(mesh))


def _face_lines(mesh: PolyMesh) -> Iterator[bytes]:
    """The `k i0 .. ik-1 r g b` lines, a block of faces at a time
    (`facelsys.io.text.integer_lines`)."""
    degree, offsets, corners = mesh.face_degree, mesh.face_offsets, mesh.corner_vertex
    colors = mesh.labels.color_array()[mesh.face_label]
    for first in range(0, mesh.n_faces, text.ROWS):
        last = min(first + text.ROWS, mesh.n_faces)
        count = degree[first:last]
        row_offsets = np.zeros(last - first + 1, dtype=np.int64)
        np.cumsum(count + 4, out=row_offsets[1:])
        start = row_offsets[:-1]
        values = np.empty(int(row_offsets[-1]), dtype=np.int64)
        values[start] = count
        values[ranges(start + 1, count)] = corners[offsets[first] : offsets[last]]
        values[(start + count + 1)[:, None] + np.arange(3)] = colors[first:last]
        none = np.zeros(last - first, dtype=np.int64)
        yield text.integer_lines(values, row_offsets, none, none + 1, [b"", b"\n", b" "], [2, 2])


def load_off(path: PathLike, validate: bool = True) -> PolyMesh:
    """Read an ascii OFF polygon mesh."""
    path = Path(path)
    with gc_paused():
        vertices, degree, corners, face_label, labels = _parse(path)
    return assemble(path, vertices, degree, corners, face_label, labels, validate)


class _Faces:
    """Face arrays of the blocks read so far."""

    def __init__(self) -> None:
        self.degree: list[np.ndarray] = []
        self.corners: list[np.ndarray] = []
        self.colors: list[np.ndarray] = []  # (faces, 3) as written, while every face has one
        self.all_colored = True
        self.float_colors = False  # a colour written with '.' or 'e': 0..1 floats


def _parse(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, LabelTable]:
    with open_input(path) as (handle, size):
        blocks = _row_blocks(handle, path)
        rows: list[Row] = next(blocks, [])
        n_vertices, n_faces, at, last = _counts(path, rows, blocks)
        # Each vertex row takes at least 6 bytes ("0 0 0\n"), each face row 8 ("3 0 1 2\n").
        if 6 * n_vertices + 8 * n_faces > size:
            raise format_error(
                path,
                f"the file ends before all vertices and faces: {size} bytes cannot hold the "
                f"{n_vertices} vertices and {n_faces} faces its counts say",
                at,
            )
        vertices: list[np.ndarray] = []
        faces = _Faces()
        need_v, need_f = n_vertices, n_faces
        rows = _after_counts(rows, at)
        while need_v or need_f:
            if not rows:
                rows = next(blocks, [])
                if not rows:
                    raise format_error(path, "the file ends before all vertices and faces", last)
            last = rows[-1][0]
            take = rows[:need_v]
            if take:
                vertices.append(_vertices(path, take))
                need_v -= len(take)
            face_rows = rows[len(take) : len(take) + need_f]
            if face_rows:
                _face_block(path, face_rows, n_vertices, faces)
                need_f -= len(face_rows)
            rows = rows[len(take) + len(face_rows) :]
    if not n_faces:
        raise format_error(path, "no faces: the counts say 0 faces")
    degree = np.concatenate(faces.degree)
    corners = np.concatenate(faces.corners)
    if faces.all_colored:
        values = np.concatenate(faces.colors)
        if faces.float_colors:
            values = values * 255.0
        face_label, labels = labels_from_colors(
            np.clip(np.rint(values), 0, 255).astype(np.uint8).reshape(-1, 3)
        )
    else:
        face_label, labels = np.zeros(len(degree), dtype=np.int32), LabelTable.default(1)
    points = np.concatenate(vertices) if vertices else np.zeros((0, 3))
    return points, degree, corners, face_label, labels


def _row_blocks(handle: BinaryIO, path: Path) -> Iterator[list[Row]]:
    """Blocks of the file's non-blank rows, comments removed."""
    for first, lines in text_blocks(handle, path, "an OFF text file"):
        rows = [
            (number, parts)
            for number, line in enumerate(lines, first)
            if (parts := line.partition("#")[0].split())
        ]
        if rows:
            yield rows


def _counts(path: Path, rows: list[Row], blocks: Iterator[list[Row]]) -> tuple[int, int, int, int]:
    """Vertex count, face count, the line of the counts, and the last line read; `rows` is
    extended with the next block when the counts are on the row after a header row that
    ends a block."""
    if not rows or rows[0][1][0] not in _HEADERS:
        line = rows[0][0] if rows else 1
        raise format_error(path, f"not an OFF file (expected one of {', '.join(_HEADERS)})", line)
    if len(rows[0][1]) == 1 and len(rows) == 1:
        rows.extend(next(blocks, []))
    at = 0 if len(rows[0][1]) > 1 else 1
    if len(rows) <= at:
        raise format_error(path, "missing vertex and face counts", rows[-1][0])
    number, parts = rows[at]
    counts = parts[1:] if at == 0 else parts
    if len(counts) < 2 or not (counts[0].isdigit() and counts[1].isdigit()):
        raise format_error(path, "expected vertex and face counts", number)
    return int(counts[0]), int(counts[1]), number, rows[-1][0]


def _after_counts(rows: list[Row], counts_line: int) -> list[Row]:
    """The rows after the one holding the counts."""
    index = next(i for i, (number, _) in enumerate(rows) if number == counts_line)
    return rows[index + 1 :]


def _face_block(path: Path, face_rows: list[Row], n_vertices: int, faces: _Faces) -> None:
    lines = np.array([number for number, _ in face_rows], dtype=np.int64)
    degree = parse_tokens(
        path, [p[0] for _, p in face_rows], lines, np.ones(len(lines)), np.int64, "vertex count"
    )
    room = np.array([len(p) - 1 for _, p in face_rows], dtype=np.int64)
    bad = np.flatnonzero((degree < 3) | (degree > room))
    if len(bad):
        raise format_error(path, "bad face vertex count", int(lines[bad[0]]))
    spans = list(zip(face_rows, degree.tolist(), strict=True))
    tokens = [t for (_, p), d in spans for t in p[1 : d + 1]]
    corners = parse_tokens(path, tokens, lines, degree, np.int64, "vertex index")
    check_indices(path, corners, n_vertices, degree, lines)
    faces.degree.append(degree)
    faces.corners.append(corners)
    if not faces.all_colored:
        return
    colors = [p[d + 1 : d + 4] for (_, p), d in spans]
    if any(len(c) < 3 for c in colors):
        faces.all_colored = False
        faces.colors = []
        return
    color_tokens = [t for c in colors for t in c]
    faces.colors.append(
        parse_tokens(path, color_tokens, lines, [3] * len(colors), np.float64, "colour")
    )
    written = "".join(color_tokens)
    faces.float_colors |= "." in written or "e" in written or "E" in written


def _vertices(path: Path, rows: list[Row]) -> np.ndarray:
    short = [number for number, parts in rows if len(parts) < 3]
    if short:
        raise format_error(path, "a vertex needs three coordinates", short[0])
    tokens = [t for _, parts in rows for t in parts[:3]]
    lines = [number for number, _ in rows]
    return parse_tokens(path, tokens, lines, [3] * len(rows), np.float64, "coordinate").reshape(
        -1, 3
    )
