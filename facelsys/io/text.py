"""Rows of text for the OBJ, OFF and 3MF writers, a block of rows at a time, each row's
numbers spelt exactly as Python's `%` spells them (`%r` of coordinates, `%.{d}f` of float32,
`%d`), without a Python call per number: the compiled kernels of `facelsys.io.text_kernels`
write a block into one buffer; rows holding a value they cannot prove (see there) are left
out and spliced in from Python's own formatting.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

ROWS = 1 << 16  # rows per block: bounds each block's buffer (a few MB)
_DECIMAL_BYTES = 40  # the most a decimal takes: sign, 18 digits, point, 20 decimals
Python = Callable[[int], str]  # row i's text by Python's own formatting


def _pack(pieces: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pieces of text as one uint8 array with each piece's start and length."""
    lengths = np.array([len(p) for p in pieces], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return np.frombuffer(b"".join(pieces) or b"\0", np.uint8), starts, lengths


def _kernels() -> Any:
    import facelsys.io.text_kernels as kernels  # lazy: numba, only once text is written

    return kernels


def _spliced(out: np.ndarray, ends: np.ndarray, python_rows: np.ndarray, python: Python) -> bytes:
    """The rows written, with Python's text for the rows left out."""
    if not python_rows.any():
        return out[: int(ends[-1])].tobytes() if len(ends) else b""
    pieces: list[bytes] = []
    at = 0
    for i in np.flatnonzero(python_rows).tolist():
        cut = int(ends[i])
        pieces += [out[at:cut].tobytes(), python(i).encode()]
        at = cut
    pieces.append(out[at : int(ends[-1])].tobytes())
    return b"".join(pieces)


def _decimal_lines(
    kernel: Callable[..., np.ndarray],
    values: np.ndarray,
    extra: tuple[Any, ...],
    pieces: Sequence[bytes],
    python: Python,
) -> bytes:
    """Rows of c decimals (values (rows, c)) between c + 1 pieces of text; rows the kernel
    leaves out are `python(i)`."""
    rows, columns = values.shape
    text, starts, lengths = _pack(pieces)
    out = np.empty(rows * (int(lengths.sum()) + columns * _DECIMAL_BYTES), dtype=np.uint8)
    python_rows = np.empty(rows, dtype=bool)
    ends = kernel(out, values, *extra, python_rows, text, starts, lengths)
    return _spliced(out, ends, python_rows, python)


def _pack_words(pieces: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pieces of text as uint64 words, each piece padded to whole words, with each piece's
    first word and its length in bytes."""
    padded = [p + b"\0" * (-len(p) % 8) for p in pieces]
    words = np.frombuffer(b"".join(padded) or b"\0" * 8, np.uint64)
    starts = np.concatenate([[0], np.cumsum([len(p) // 8 for p in padded])[:-1]])
    return words, starts.astype(np.int64), np.array([len(p) for p in pieces], dtype=np.int64)


def integer_lines(
    values: np.ndarray,
    offsets: np.ndarray,
    head: np.ndarray,
    tail: np.ndarray,
    pieces: Sequence[bytes],
    separators: Sequence[int],
) -> bytes:
    """Rows of integers >= 0 (row r: values[offsets[r]:offsets[r + 1]]) between pieces of
    text: piece head[r] first, piece separators[k] before the k-th value (the last one for
    every later value; separators[0] is unused), piece tail[r] last."""
    text, starts, lengths = _pack_words(pieces)
    widest = int(lengths.max()) + 8
    bound = (len(offsets) - 1) * 2 * widest + len(values) * (27 + widest) + 16
    out = np.empty(bound + -bound % 8, dtype=np.uint8)  # whole words, one to spare
    ends = _kernels().integer_rows(
        out,
        np.ascontiguousarray(values, dtype=np.int64),
        np.ascontiguousarray(offsets, dtype=np.int64),
        np.ascontiguousarray(head, dtype=np.int64),
        np.ascontiguousarray(tail, dtype=np.int64),
        np.asarray(separators, dtype=np.int64),
        text,
        starts,
        lengths,
    )
    return out[: int(ends[-1])].tobytes() if len(ends) else b""


def coordinate_lines(vertices: np.ndarray, prefix: bytes) -> Iterator[bytes]:
    """Lines `prefix x y z`, the coordinates as `repr` writes them (`%r`: the shortest
    decimal that reads back the same), a block of `ROWS` at a time."""
    template = prefix.decode() + "%r %r %r\n"
    pieces = [prefix, b" ", b" ", b"\n"]
    for first in range(0, len(vertices), ROWS):
        block = np.ascontiguousarray(vertices[first : first + ROWS], dtype=np.float64)
        yield _decimal_lines(
            _kernels().shortest_rows,
            block,
            (),
            pieces,
            lambda i, block=block: template % tuple(block[i].tolist()),
        )


def fixed_lines(positions: np.ndarray, decimals: int, pieces: Sequence[bytes]) -> Iterator[bytes]:
    """Rows of three float32 coordinates as `%.{decimals}f` prints them (decimals 1..16),
    between four pieces of text, a block of `ROWS` at a time."""
    form = f"%.{decimals}f".join(p.decode().replace("%", "%%") for p in pieces)
    for first in range(0, len(positions), ROWS):
        block = np.ascontiguousarray(positions[first : first + ROWS], dtype=np.float32)
        yield _decimal_lines(
            _kernels().fixed_rows,
            block,
            (decimals,),
            pieces,
            lambda i, block=block: form % tuple(block[i].tolist()),
        )
