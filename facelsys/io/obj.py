"""Wavefront OBJ + MTL: polygon faces kept as n-gons, labels as materials.

Writing: one material per label, named after it, with `Kd` its sRGB colour scaled to 0..1;
faces in the mesh's own order (so face K of the file is face K of the run, the number
`facelsys explain --face K` takes), a `usemtl` line wherever the label changes; coordinates
written as shortest round-trip decimals, so reading back gives the same bits. The OBJ and its
MTL are committed together (nested atomic writes: a failure leaves neither).

Reading: `v`, `f` (with `v/vt/vn`, `v//vn` and negative, relative indices), `usemtl`, `g`,
`o`, `mtllib`. Labels come from `usemtl` names when there are any, else `g` names, else `o`
names; colours from the MTL's `Kd` when it is readable, else the palette. Materials the MTL
defines with a `Kd` become labels even when no face uses them, so a label table round-trips.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from facelsys.io._common import (
    PathLike,
    assemble,
    check_indices,
    float_text,
    format_error,
    gc_paused,
    parse_tokens,
)
from facelsys.io.atomic import atomic_write
from facelsys.runtime.labels import LabelTable, default_color, sanitize_label_name
from facelsys.runtime.mesh import PolyMesh

_DEFAULT_LABEL = "default"
_NAME_KEYS = ("usemtl", "g", "o")  # label sources, in order of preference


def save_obj(mesh: PolyMesh, path: PathLike) -> None:
    """Write `path` and the MTL beside it (same stem, `.mtl`), faces in the mesh's order."""
    path = Path(path)
    mtl_path = path.with_suffix(".mtl")
    with atomic_write(mtl_path, "w") as mtl, atomic_write(path, "w") as obj:
        mtl.write(_mtl_text(mesh.labels))
        obj.write(f"# facelsys polygon mesh\nmtllib {mtl_path.name}\n")
        obj.write(("v %r %r %r\n" * mesh.n_vertices) % tuple(float_text(mesh.vertices)))
        obj.writelines(_face_lines(mesh))


_BLOCK = 1 << 18  # faces formatted per `%` call: bounds the temporary int tuples' memory


def _face_lines(mesh: PolyMesh) -> Iterator[str]:
    """The `f` lines in face order, with a `usemtl` line wherever the label changes, in blocks
    of faces: the per-face templates are laid out by numpy, the label switches prefixed only
    to the faces that start a run, and each block filled by one `%` call."""
    if mesh.n_faces == 0:
        return
    degree = mesh.face_degree
    kinds = np.unique(degree)
    by_degree = np.full(int(kinds.max()) + 1, "", dtype=object)
    by_degree[kinds] = [_face_template(int(d)) for d in kinds]
    templates = by_degree[degree]
    label = mesh.face_label
    starts = np.flatnonzero(np.r_[True, label[1:] != label[:-1]])
    switch = np.array([f"usemtl {name}\n".replace("%", "%%") for name in mesh.labels.names])
    templates[starts] = switch.astype(object)[label[starts]] + templates[starts]
    corners, offsets = mesh.corner_vertex + 1, mesh.face_offsets
    for first in range(0, mesh.n_faces, _BLOCK):
        last = min(first + _BLOCK, mesh.n_faces)
        fields = corners[offsets[first] : offsets[last]].tolist()
        yield "".join(templates[first:last].tolist()) % tuple(fields)


def _face_template(degree: int) -> str:
    return "f" + " %d" * degree + "\n"


def _mtl_text(labels: LabelTable) -> str:
    lines = ["# facelsys labels: Kd is the label's sRGB colour / 255"]
    for name, color in zip(labels.names, labels.colors, strict=True):
        r, g, b = (c / 255.0 for c in color)
        lines += [f"newmtl {name}", f"Kd {r!r} {g!r} {b!r}", "Ka 0 0 0", "Ks 0 0 0", "illum 1"]
    return "\n".join(lines) + "\n"


def load_obj(path: PathLike, validate: bool = True) -> PolyMesh:
    """Read a polygon OBJ; see the module docstring for what is understood."""
    path = Path(path)
    with gc_paused():
        vertices, degree, corners, face_label, labels = _parse(path)
    return assemble(path, vertices, degree, corners, face_label, labels, validate)


def _parse(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, LabelTable]:
    text = path.read_text(encoding="utf-8", errors="replace")
    vertex_rows: list[list[str]] = []
    vertex_lines: list[int] = []
    face_rows: list[list[str]] = []
    face_lines: list[int] = []
    face_seen: list[int] = []  # vertices defined before each face (for relative indices)
    face_names: list[tuple[int, int, int]] = []  # current usemtl, g, o name ids per face
    names: dict[str, dict[str, int]] = {key: {} for key in _NAME_KEYS}
    current = dict.fromkeys(_NAME_KEYS, -1)
    mtllibs: list[str] = []

    for number, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        key = parts[0]
        if key == "v":
            vertex_rows.append(parts[1:4])
            vertex_lines.append(number)
        elif key == "f":
            face_rows.append(parts[1:])
            face_lines.append(number)
            face_seen.append(len(vertex_rows))
            face_names.append((current["usemtl"], current["g"], current["o"]))
        elif key in current:
            name = line.split(None, 1)[1].strip() if len(parts) > 1 else _DEFAULT_LABEL
            current[key] = names[key].setdefault(name, len(names[key]))
        elif key == "mtllib":
            mtllibs.extend(parts[1:])

    vertices = _parse_vertices(path, vertex_rows, vertex_lines)
    if not face_rows:  # also what any non-OBJ text reads as: unreadable, not an empty mesh
        raise format_error(path, "no faces: an OBJ mesh needs 'f' lines")
    degree, corners = _parse_faces(path, face_rows, face_lines, face_seen, len(vertices))
    column = next((i for i, k in enumerate(_NAME_KEYS) if names[k]), 0)
    key = _NAME_KEYS[column]
    colors = _read_mtl_colors(path.parent, mtllibs) if key == "usemtl" else {}
    name_ids = np.array(face_names, dtype=np.int64).reshape(-1, 3)[:, column]
    face_label, labels = _labels(name_ids, names[key], colors)
    return vertices, degree, corners, face_label, labels


def _parse_vertices(path: Path, rows: list[list[str]], lines: list[int]) -> np.ndarray:
    short = [i for i, row in enumerate(rows) if len(row) < 3]
    if short:
        raise format_error(path, "a vertex needs three coordinates", lines[short[0]])
    tokens = [token for row in rows for token in row]
    values = parse_tokens(path, tokens, lines, [3] * len(rows), np.float64, "coordinate")
    return values.reshape(-1, 3)


def _parse_faces(
    path: Path, rows: list[list[str]], lines: list[int], seen: list[int], n_vertices: int
) -> tuple[np.ndarray, np.ndarray]:
    degree = np.array([len(row) for row in rows], dtype=np.int64)
    if np.any(degree < 3):
        raise format_error(
            path, "a face needs at least three vertices", lines[int(np.argmin(degree))]
        )
    tokens = [token.partition("/")[0] for row in rows for token in row]
    written = parse_tokens(path, tokens, lines, degree, np.int64, "vertex index")
    relative = np.repeat(np.asarray(seen, dtype=np.int64), degree)
    corners = np.where(written < 0, relative + written, written - 1)
    corners[written == 0] = -1  # index 0 does not exist in OBJ
    check_indices(path, corners, n_vertices, degree, np.asarray(lines), shown=written)
    return degree, corners


def _read_mtl_colors(folder: Path, mtllibs: list[str]) -> dict[str, tuple[int, int, int]]:
    """Material name -> sRGB colour from `Kd`, over every readable MTL (unreadable ones are
    skipped: the mesh is still usable with palette colours)."""
    colors: dict[str, tuple[int, int, int]] = {}
    for name in mtllibs:
        try:
            text = (folder / name).read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        material = None
        for line in text.splitlines():
            parts = line.split()
            if len(parts) >= 2 and parts[0] == "newmtl":
                material = line.split(None, 1)[1].strip()
            elif len(parts) >= 4 and parts[0] == "Kd" and material is not None:
                try:
                    kd = np.clip(np.array(parts[1:4], dtype=np.float64), 0.0, 1.0)
                except ValueError:
                    continue
                colors[material] = tuple(int(c) for c in np.rint(kd * 255.0))
    return colors


def _labels(
    raw_ids: np.ndarray, raw_names: dict[str, int], colors: dict[str, tuple[int, int, int]]
) -> tuple[np.ndarray, LabelTable]:
    """Face labels and the table from per-face name ids (-1 before the first name): names
    sanitised and merged; MTL materials first, in file order, then names the MTL lacks, then
    `default` for faces before the first name."""
    ordered: dict[str, tuple[int, int, int] | None] = {}
    for name in [*colors, *raw_names]:
        ordered.setdefault(sanitize_label_name(name), colors.get(name))
    if np.any(raw_ids < 0) or not ordered:
        ordered.setdefault(_DEFAULT_LABEL, None)
    label_names = list(ordered)
    # One entry per raw name id, plus a last one that raw id -1 (no name yet) picks up.
    lookup = np.array(
        [label_names.index(sanitize_label_name(n)) for n in raw_names]
        + [label_names.index(_DEFAULT_LABEL) if _DEFAULT_LABEL in ordered else 0],
        dtype=np.int32,
    )
    table = LabelTable.from_names(
        label_names,
        [c if c is not None else default_color(i) for i, c in enumerate(ordered.values())],
    )
    return lookup[raw_ids], table
