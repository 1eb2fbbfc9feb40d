"""Wavefront OBJ + MTL: polygon faces kept as n-gons, labels as materials.

Writing: one material per label, named after it, with `Kd` its sRGB colour scaled to 0..1;
faces in the mesh's own order (so face K of the file is face K of the run, the number
`facelsys explain --face K` takes), a `usemtl` line wherever the label changes; coordinates
written as shortest round-trip decimals, so reading back gives the same bits. The OBJ and its
MTL are committed together (`atomic_files`: both or neither, also when the second rename
fails). An existing MTL of that name that facelsys did not write (its first line is not
`# facelsys labels`) is someone's materials: the write is refused, nothing replaced.

Reading: `v`, `f` (with `v/vt/vn`, `v//vn` and negative, relative indices), `usemtl`, `g`,
`o`, `mtllib`, a block of lines at a time. Labels come from `usemtl` names when there are any,
else `g` names, else `o` names; colours from the MTL's `Kd` (a missing MTL: the palette; one
that is not a regular file, or a `Kd` that is not three finite numbers: an error at its line).
Materials the MTL defines with a `Kd` become labels even when no face uses them, so a label
table round-trips.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from facelsys.base.atomic import atomic_files
from facelsys.base.errors import MeshFormatError
from facelsys.base.files import open_input, text_blocks
from facelsys.core.labels import LabelTable, default_color, sanitize_label_name
from facelsys.core.mesh import PolyMesh
from facelsys.io._common import (
    PathLike,
    assemble,
    check_indices,
    format_error,
    gc_paused,
    parse_tokens,
)
from facelsys.io.text import ROWS, coordinate_lines, integer_lines

_DEFAULT_LABEL = "default"
_NAME_KEYS = ("usemtl", "g", "o")  # label sources, in order of preference


MTL_HEADER = "# facelsys labels"  # the first line of every MTL facelsys writes


def save_obj(mesh: PolyMesh, path: PathLike) -> None:
    """Write `path` and the MTL beside it (same stem, `.mtl`), faces in the mesh's order; both
    or neither. An existing MTL that facelsys did not write is refused, not replaced."""
    path = Path(path)
    mtl_path = check_mtl_target(path)
    with atomic_files([mtl_path, path], "wb") as (mtl, obj):
        mtl.write(_mtl_text(mesh.labels).encode())
        obj.write(f"# facelsys polygon mesh\nmtllib {mtl_path.name}\n".encode())
        obj.writelines(coordinate_lines(mesh.vertices, b"v "))
        obj.writelines(_face_lines(mesh))


def check_mtl_target(path: PathLike) -> Path:
    """The MTL path an OBJ at `path` writes (same stem, `.mtl`), once it is known to be free:
    absent, or an MTL facelsys wrote (it starts with `# facelsys labels`). Any other file
    there is someone's materials: `MeshFormatError`, nothing written."""
    mtl_path = Path(path).with_suffix(".mtl")
    try:
        with open_input(mtl_path, "an MTL file", MAX_MTL_BYTES) as (handle, _):
            head = handle.read(len(MTL_HEADER))
    except FileNotFoundError:
        return mtl_path
    except OSError as error:
        raise format_error(mtl_path, f"cannot check it: {error.strerror}") from None
    if head != MTL_HEADER.encode():
        raise format_error(
            mtl_path,
            f"exists and was not written by facelsys (it does not start with {MTL_HEADER!r}); "
            f"writing {Path(path).name} would replace it: move it away or choose another "
            "output name",
        )
    return mtl_path


def _face_lines(mesh: PolyMesh) -> Iterator[bytes]:
    """The `f` lines in face order, with a `usemtl` line wherever the label changes, a block
    of faces at a time (`facelsys.io.text.integer_lines`)."""
    label = mesh.face_label
    starts = np.r_[True, label[1:] != label[:-1]]
    names = mesh.labels.names
    heads = [b"f ", *(f"usemtl {name}\nf ".encode() for name in names)]
    pieces = [*heads, b"\n", b" "]
    newline, space = len(heads), len(heads) + 1
    offsets, corners = mesh.face_offsets, mesh.corner_vertex
    for first in range(0, mesh.n_faces, ROWS):
        last = min(first + ROWS, mesh.n_faces)
        head = np.where(starts[first:last], label[first:last] + 1, 0)
        yield integer_lines(
            corners[offsets[first] : offsets[last]] + 1,
            offsets[first : last + 1] - offsets[first],
            head,
            np.full(last - first, newline),
            pieces,
            [space, space],
        )


def _mtl_text(labels: LabelTable) -> str:
    lines = [f"{MTL_HEADER}: Kd is the label's sRGB colour / 255"]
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


class _Blocks:
    """What the blocks of an OBJ's lines add up to, as numpy arrays per block: the Python
    token lists of one block are freed before the next is read."""

    def __init__(self) -> None:
        self.vertices: list[np.ndarray] = []
        self.degree: list[np.ndarray] = []
        self.written: list[np.ndarray] = []  # vertex indices as written (1-based, or negative)
        self.lines: list[np.ndarray] = []  # line of each face
        self.seen: list[np.ndarray] = []  # vertices defined before each face
        self.names: list[np.ndarray] = []  # (faces, 3) current usemtl, g, o name ids
        self.n_vertices = 0


def _parse(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, LabelTable]:
    names: dict[str, dict[str, int]] = {key: {} for key in _NAME_KEYS}
    current = dict.fromkeys(_NAME_KEYS, -1)
    mtllibs: list[tuple[str, int]] = []  # (name, line)
    blocks = _Blocks()
    with open_input(path) as (handle, _):
        for first, text_lines in text_blocks(handle, path, "an OBJ text file"):
            _parse_block(path, first, text_lines, blocks, names, current, mtllibs)

    vertices = (
        np.concatenate(blocks.vertices) if blocks.vertices else np.zeros((0, 3), dtype=np.float64)
    )
    if not blocks.degree:  # also what any non-OBJ text reads as: unreadable, not an empty mesh
        raise format_error(path, "no faces: an OBJ mesh needs 'f' lines")
    degree = np.concatenate(blocks.degree)
    written = np.concatenate(blocks.written)
    lines = np.concatenate(blocks.lines)
    relative = np.repeat(np.concatenate(blocks.seen), degree)
    corners = np.where(written < 0, relative + written, written - 1)
    corners[written == 0] = -1  # index 0 does not exist in OBJ
    check_indices(path, corners, len(vertices), degree, lines, shown=written)
    column = next((i for i, k in enumerate(_NAME_KEYS) if names[k]), 0)
    key = _NAME_KEYS[column]
    colors = _read_mtl_colors(path, mtllibs) if key == "usemtl" else {}
    name_ids = np.concatenate(blocks.names)[:, column]
    face_label, labels = _labels(name_ids, names[key], colors)
    return vertices, degree, corners, face_label, labels


def _parse_block(
    path: Path,
    first: int,
    text_lines: list[str],
    blocks: _Blocks,
    names: dict[str, dict[str, int]],
    current: dict[str, int],
    mtllibs: list[tuple[str, int]],
) -> None:
    """One block of lines: `v` and `f` rows converted to arrays, names and MTL libraries
    collected (`current` carries the active names into the next block)."""
    vertex_rows: list[list[str]] = []
    vertex_lines: list[int] = []
    face_rows: list[list[str]] = []
    face_lines: list[int] = []
    face_seen: list[int] = []
    face_names: list[tuple[int, int, int]] = []
    before = blocks.n_vertices
    for number, line in enumerate(text_lines, first):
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
            face_seen.append(before + len(vertex_rows))
            face_names.append((current["usemtl"], current["g"], current["o"]))
        elif key in current:
            name = line.split(None, 1)[1].strip() if len(parts) > 1 else _DEFAULT_LABEL
            current[key] = names[key].setdefault(name, len(names[key]))
        elif key == "mtllib":
            mtllibs.extend((name, number) for name in parts[1:])
    if vertex_rows:
        blocks.vertices.append(_parse_vertices(path, vertex_rows, vertex_lines))
        blocks.n_vertices += len(vertex_rows)
    if face_rows:
        degree, written = _parse_faces(path, face_rows, face_lines)
        blocks.degree.append(degree)
        blocks.written.append(written)
        blocks.lines.append(np.asarray(face_lines, dtype=np.int64))
        blocks.seen.append(np.asarray(face_seen, dtype=np.int64))
        blocks.names.append(np.array(face_names, dtype=np.int64).reshape(-1, 3))


def _parse_vertices(path: Path, rows: list[list[str]], lines: list[int]) -> np.ndarray:
    short = [i for i, row in enumerate(rows) if len(row) < 3]
    if short:
        raise format_error(path, "a vertex needs three coordinates", lines[short[0]])
    tokens = [token for row in rows for token in row]
    values = parse_tokens(path, tokens, lines, [3] * len(rows), np.float64, "coordinate")
    return values.reshape(-1, 3)


def _parse_faces(
    path: Path, rows: list[list[str]], lines: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Degrees and the vertex indices as written (before relative ones are resolved)."""
    degree = np.array([len(row) for row in rows], dtype=np.int64)
    if np.any(degree < 3):
        raise format_error(
            path, "a face needs at least three vertices", lines[int(np.argmin(degree))]
        )
    tokens = [token.partition("/")[0] for row in rows for token in row]
    return degree, parse_tokens(path, tokens, lines, degree, np.int64, "vertex index")


MAX_MTL_BYTES = 1 << 26  # 64 MiB: thousands of materials


def _read_mtl_colors(
    obj_path: Path, mtllibs: list[tuple[str, int]]
) -> dict[str, tuple[int, int, int]]:
    """Material name -> sRGB colour from `Kd`, over every MTL the OBJ names. A missing MTL is
    skipped (the mesh is still usable with palette colours); one that is not a regular file,
    too large, binary, or has a `Kd` that is not three finite numbers is an error at its line."""
    colors: dict[str, tuple[int, int, int]] = {}
    for name, obj_line in mtllibs:
        mtl = obj_path.parent / name
        material = None
        try:
            with open_input(mtl, "an MTL file", MAX_MTL_BYTES) as (handle, _):
                for first, text_lines in text_blocks(handle, mtl, "an MTL text file"):
                    material = _mtl_block(mtl, first, text_lines, colors, material)
        except FileNotFoundError:
            continue
        except OSError as error:
            raise format_error(
                obj_path, f"cannot read its MTL file {name!r}: {error.strerror}", obj_line
            ) from None
        except MeshFormatError as error:
            raise MeshFormatError(f"{error} (the MTL of {obj_path}:{obj_line})") from None
    return colors


def _mtl_block(
    path: Path,
    first: int,
    text_lines: list[str],
    colors: dict[str, tuple[int, int, int]],
    material: str | None,
) -> str | None:
    """`Kd` colours of one block of an MTL's lines; returns the material still current."""
    for number, line in enumerate(text_lines, first):
        parts = line.split()
        if len(parts) >= 2 and parts[0] == "newmtl":
            material = line.split(None, 1)[1].strip()
        elif parts and parts[0] == "Kd" and material is not None:
            if len(parts) > 1 and parts[1] in ("spectral", "xyz"):
                continue  # the MTL format's other colour forms: a palette colour
            try:
                kd = np.array(parts[1:4], dtype=np.float64)
                if len(kd) == 1:
                    kd = np.repeat(kd, 3)  # 'Kd r' means r r r
                if len(kd) != 3:
                    raise ValueError
            except ValueError:
                raise format_error(path, "Kd needs three numbers (r g b, 0..1)", number) from None
            if not np.all(np.isfinite(kd)):
                raise format_error(path, "Kd values must be finite numbers (0..1)", number)
            colors[material] = tuple(int(c) for c in np.rint(np.clip(kd, 0.0, 1.0) * 255.0))
    return material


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
