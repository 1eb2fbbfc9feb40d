"""OFF (Object File Format): polygons kept, face colours as labels.

Writing: `OFF`, counts, shortest round-trip coordinates, then one `k i0 .. ik-1 r g b` line
per face with the label colour as 0..255 integers (geomview's face colour; MeshLab shows it).
Reading: `OFF`, `COFF`, `NOFF`, `CNOFF` headers (extra vertex columns are ignored), counts on
the header line or the next, `#` comments; face colours become labels (one per distinct
colour; integers 0..255 or floats 0..1) when every face has one, and are ignored otherwise.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from facelsys.io._common import (
    PathLike,
    assemble,
    check_indices,
    float_text,
    format_error,
    gc_paused,
    interleave_rows,
    labels_from_colors,
    parse_tokens,
    row_text,
)
from facelsys.io.atomic import atomic_write
from facelsys.runtime.labels import LabelTable
from facelsys.runtime.mesh import PolyMesh

_HEADERS = ("OFF", "COFF", "NOFF", "CNOFF")

Row = tuple[int, list[str]]  # (line number, tokens)


def save_off(mesh: PolyMesh, path: PathLike) -> None:
    """Write `mesh` as ascii OFF with per-face label colours."""
    degree = mesh.face_degree
    colors = mesh.labels.color_array()[mesh.face_label]
    fields = interleave_rows(degree, mesh.corner_vertex, colors).tolist()
    with atomic_write(path, "w") as out:
        out.write(f"OFF\n{mesh.n_vertices} {mesh.n_faces} 0\n")
        out.write(("%r %r %r\n" * mesh.n_vertices) % tuple(float_text(mesh.vertices)))
        out.write(row_text(degree, fields, lambda d: f"{d}" + " %d" * d + " %d %d %d\n"))


def load_off(path: PathLike, validate: bool = True) -> PolyMesh:
    """Read an ascii OFF polygon mesh."""
    path = Path(path)
    with gc_paused():
        vertices, degree, corners, face_label, labels = _parse(path)
    return assemble(path, vertices, degree, corners, face_label, labels, validate)


def _parse(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, LabelTable]:
    text = path.read_text(encoding="utf-8", errors="replace")
    rows: list[Row] = [
        (number, parts)
        for number, line in enumerate(text.splitlines(), 1)
        if (parts := line.partition("#")[0].split())
    ]
    n_vertices, n_faces, body = _counts(path, rows)
    if len(body) < n_vertices + n_faces:
        raise format_error(path, "the file ends before all vertices and faces", rows[-1][0])
    vertices = _vertices(path, body[:n_vertices])
    face_rows = body[n_vertices : n_vertices + n_faces]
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
    check_indices(path, corners, len(vertices), degree, lines)
    face_label, labels = _labels(path, [p[d + 1 : d + 4] for (_, p), d in spans], lines)
    return vertices, degree, corners, face_label, labels


def _counts(path: Path, rows: list[Row]) -> tuple[int, int, list[Row]]:
    """Vertex count, face count, and the rows after the counts."""
    if not rows or rows[0][1][0] not in _HEADERS:
        raise format_error(path, f"not an OFF file (expected one of {', '.join(_HEADERS)})", 1)
    at = 0 if len(rows[0][1]) > 1 else 1
    if len(rows) <= at:
        raise format_error(path, "missing vertex and face counts", rows[-1][0])
    number, parts = rows[at]
    counts = parts[1:] if at == 0 else parts
    if len(counts) < 2 or not (counts[0].isdigit() and counts[1].isdigit()):
        raise format_error(path, "expected vertex and face counts", number)
    return int(counts[0]), int(counts[1]), rows[at + 1 :]


def _vertices(path: Path, rows: list[Row]) -> np.ndarray:
    short = [number for number, parts in rows if len(parts) < 3]
    if short:
        raise format_error(path, "a vertex needs three coordinates", short[0])
    tokens = [t for _, parts in rows for t in parts[:3]]
    lines = [number for number, _ in rows]
    return parse_tokens(path, tokens, lines, [3] * len(rows), np.float64, "coordinate").reshape(
        -1, 3
    )


def _labels(
    path: Path, colors: list[list[str]], lines: np.ndarray
) -> tuple[np.ndarray, LabelTable]:
    """Labels from face colours when every face has three colour values, else one label."""
    if not colors or any(len(c) < 3 for c in colors):
        return np.zeros(len(colors), dtype=np.int32), LabelTable.default(1)
    tokens = [t for c in colors for t in c]
    values = parse_tokens(path, tokens, lines, [3] * len(colors), np.float64, "colour")
    written = "".join(tokens)
    if "." in written or "e" in written or "E" in written:  # floats 0..1
        values = values * 255.0
    rgb = np.clip(np.rint(values), 0, 255).astype(np.uint8).reshape(-1, 3)
    return labels_from_colors(rgb)
