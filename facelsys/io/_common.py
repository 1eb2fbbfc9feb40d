"""Helpers shared by the format modules: error messages, colour maths,
and the last step of every reader (drop unused vertices, build the mesh, validate)."""

from __future__ import annotations

import contextlib
import gc
import os
from collections.abc import Iterator, Sequence

import numpy as np

from facelsys.base.errors import MeshFormatError
from facelsys.core.labels import LabelTable
from facelsys.core.mesh import PolyMesh
from facelsys.core.validate import require_valid

PathLike = str | os.PathLike[str]


def format_error(path: PathLike, message: str, line: int | None = None) -> MeshFormatError:
    """`path:line: message`, the form editors and terminals turn into links."""
    where = f"{os.fspath(path)}:{line}" if line is not None else os.fspath(path)
    return MeshFormatError(f"{where}: {message}")


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while text is split into millions of token lists:
    none of them can form a cycle, yet each collection rescans them all, which doubles the
    parse time of a large file."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def srgb_to_linear(srgb: np.ndarray) -> np.ndarray:
    """The exact sRGB decoding function (IEC 61966-2-1) on 0..1 values."""
    c = np.asarray(srgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def labels_from_colors(colors: np.ndarray) -> tuple[np.ndarray, LabelTable]:
    """Face labels for (F, 3) uint8 face colours: one label per distinct colour, numbered in
    order of first appearance."""
    keys = colors.astype(np.int64) @ np.array([1 << 16, 1 << 8, 1])
    unique, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    table = LabelTable.from_names(
        (f"L{i}" for i in range(len(unique))),
        [tuple(int(c) for c in colors[first[k]]) for k in order],
    )
    return rank[inverse].astype(np.int32), table


def parse_tokens(
    path: PathLike,
    tokens: list[str],
    row_lines: Sequence[int] | np.ndarray,
    row_sizes: Sequence[int] | np.ndarray,
    dtype: type[np.generic],
    what: str,
) -> np.ndarray:
    """Text tokens to numbers in one numpy conversion; if that fails, the error names the line
    of the first bad token (row `i` holds `row_sizes[i]` tokens from line `row_lines[i]`)."""
    try:
        return np.array(tokens, dtype=dtype)
    except (ValueError, OverflowError):
        pass
    ends = np.cumsum(row_sizes)
    for i, token in enumerate(tokens):
        try:
            np.array([token], dtype=dtype)
        except (ValueError, OverflowError):
            line = int(row_lines[int(np.searchsorted(ends, i, side="right"))])
            raise format_error(path, f"bad {what} {token!r}", line) from None
    raise format_error(path, f"bad {what}")  # only if the bulk and per-token rules disagree


def check_indices(
    path: PathLike,
    corners: np.ndarray,
    n_vertices: int,
    degree: np.ndarray,
    face_lines: np.ndarray | None = None,
    shown: np.ndarray | None = None,
) -> None:
    """Raise a `MeshFormatError` at the first corner whose vertex index is out of range,
    naming the line (text formats) or face number (binary formats) and the index as written
    (`shown`, default `corners`)."""
    bad = np.flatnonzero((corners < 0) | (corners >= n_vertices))
    if not len(bad):
        return
    corner = int(bad[0])
    face = int(np.searchsorted(np.cumsum(degree), corner, side="right"))
    value = int((corners if shown is None else shown)[corner])
    message = f"vertex index {value} out of range ({n_vertices} vertices)"
    if face_lines is None:
        raise format_error(path, f"face {face}: {message}")
    raise format_error(path, message, int(face_lines[face]))


def assemble(
    path: PathLike,
    vertices: np.ndarray,
    degree: np.ndarray,
    corners: np.ndarray,
    face_label: np.ndarray,
    labels: LabelTable,
    validate: bool,
) -> PolyMesh:
    """The mesh read from `path`, with vertices no face uses dropped (files may carry them;
    the mesh may not), validated when asked. A file with no faces is unreadable, not an
    empty mesh."""
    if not len(degree):
        raise format_error(path, "no faces: the file holds no mesh")
    used = np.zeros(len(vertices), dtype=bool)
    used[corners] = True
    if not used.all():
        remap = np.cumsum(used) - 1
        vertices, corners = vertices[used], remap[corners]
    offsets = np.zeros(len(degree) + 1, dtype=np.int64)
    np.cumsum(degree, out=offsets[1:])
    mesh = PolyMesh(vertices, offsets, corners, face_label, labels)
    if validate:
        require_valid(mesh, os.fspath(path))
    return mesh
