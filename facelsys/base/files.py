"""Opening input files without trusting them: regular files only, a size limit, bounded reads.

Every reader of a user's file (meshes, MTL files, rule files, the parser cache) opens it here:

- the path is `stat`ed first and must be a regular file: a FIFO, a device (`/dev/zero`,
  `/dev/urandom`), a socket or a folder is refused by what it is, before it is opened (and
  again on the open descriptor, which is opened `O_NONBLOCK` so a FIFO swapped in meanwhile
  cannot block); a symlink loop is refused as one;
- its size must not exceed a limit, `FACELSYS_MAX_INPUT_BYTES` for meshes (default 1 GiB),
  checked before anything is read; reads stop at the limit even if the file grows meanwhile;
- text is read in blocks of whole lines (`text_blocks`), so the Python objects of a parse are
  bounded by a block, not by the file; a NUL byte (binary data, a sparse file) or a line
  longer than `MAX_LINE_BYTES` stops the read at once with its position.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from collections.abc import Iterator
from typing import BinaryIO

from facelsys.base.errors import MeshFormatError

PathLike = str | os.PathLike[str]

MAX_INPUT_ENV = "FACELSYS_MAX_INPUT_BYTES"
DEFAULT_MAX_INPUT_BYTES = 1 << 30  # 1 GiB: ~20M faces of binary PLY, ~10M of OBJ or OFF
MAX_LINE_BYTES = 1 << 24  # 16 MiB: a face of a million corners fits
BLOCK_BYTES = 1 << 22  # text read 4 MiB at a time, cut at the last line break

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


class InputFileError(MeshFormatError):
    """A file that cannot be read as asked: not a regular file, too large, binary where text
    is expected, malformed. `reason` is the message without the file name (for callers that
    place the name themselves, such as the compiler's located errors)."""

    def __init__(self, path: PathLike, reason: str, line: int | None = None) -> None:
        where = f"{os.fspath(path)}:{line}" if line is not None else os.fspath(path)
        super().__init__(f"{where}: {reason}")
        self.path = os.fspath(path)
        self.reason = reason
        self.line = line


def max_input_bytes() -> int:
    """The most bytes a mesh file (or a 3MF's unpacked model) may have: the environment's
    `FACELSYS_MAX_INPUT_BYTES`, else 1 GiB."""
    text = os.environ.get(MAX_INPUT_ENV, "").strip().replace("_", "")
    if not text:
        return DEFAULT_MAX_INPUT_BYTES
    if not text.isdigit() or int(text) <= 0:
        raise MeshFormatError(
            f"{MAX_INPUT_ENV} must be a positive whole number of bytes, got {text!r}"
        )
    return int(text)


# How a path that is a symlink loop is named, by every reader and writer of user paths.
SYMLINK_LOOP = "a symlink loop (too many levels of symlinks)"


def file_kind(mode: int) -> str:
    """'a FIFO (named pipe)', 'a character device', ... for a non-regular file's mode."""
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def path_kind(path: PathLike) -> str | None:
    """What `path` is, in the words of `file_kind` ('a folder', 'a FIFO (named pipe)', ...,
    'a regular file'), SYMLINK_LOOP, 'a symlink to nothing' (its target missing); None when
    nothing is there. For front ends refusing a path by what it is, in one wording."""
    try:
        mode = os.stat(path).st_mode
    except OSError as error:
        if error.errno == errno.ELOOP:
            return SYMLINK_LOOP
        if error.errno in (errno.ENOENT, errno.ENOTDIR):
            return "a symlink to nothing" if os.path.islink(path) else None
        raise
    return "a regular file" if stat.S_ISREG(mode) else file_kind(mode)


def _stat(path: PathLike) -> os.stat_result:
    try:
        return os.stat(path)
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise InputFileError(path, SYMLINK_LOOP) from None
        raise


def _require_regular(path: PathLike, status: os.stat_result, what: str) -> None:
    if not stat.S_ISREG(status.st_mode):
        raise InputFileError(
            path, f"{file_kind(status.st_mode)}, not a regular file: {what} must be a regular file"
        )


def _size_text(count: int) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if count >= size:
            return f"{count / size:.1f} {unit}"
    return f"{count} bytes"


@contextlib.contextmanager
def open_input(
    path: PathLike, what: str = "a mesh file", limit: int | None = None
) -> Iterator[tuple[BinaryIO, int]]:
    """The open file (binary) and its size, once it is known to be a regular file of at most
    `limit` bytes (default `max_input_bytes()`)."""
    limit = max_input_bytes() if limit is None else limit
    _require_regular(path, _stat(path), what)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        if error.errno in (errno.ELOOP, errno.ENXIO):
            raise InputFileError(path, f"cannot open: {error.strerror}") from None
        raise
    handle = os.fdopen(fd, "rb")
    with handle:
        status = os.fstat(fd)  # what was opened, which may not be what was stat'ed
        _require_regular(path, status, what)
        if status.st_size > limit:
            raise InputFileError(
                path,
                f"{_size_text(status.st_size)} is more than the {_size_text(limit)} facelsys "
                f"reads of {what}"
                + (f" (set {MAX_INPUT_ENV} to read more)" if what == "a mesh file" else ""),
            )
        yield handle, status.st_size


def read_limited(handle: BinaryIO, path: PathLike, count: int, limit: int) -> bytes:
    """Up to `count` bytes from `handle`, refusing a file that turns out longer than `limit`
    (it grew since its size was checked)."""
    data = handle.read(min(count, limit + 1))
    if len(data) > limit:
        raise InputFileError(path, f"the file grew past {_size_text(limit)} while being read")
    return data


def read_input(path: PathLike, what: str = "a mesh file", limit: int | None = None) -> bytes:
    """The whole content of a regular file of at most `limit` bytes."""
    limit = max_input_bytes() if limit is None else limit
    with open_input(path, what, limit) as (handle, size):
        return read_limited(handle, path, max(size, 0) + 1, limit)


def text_blocks(
    handle: BinaryIO,
    path: PathLike,
    what: str,
    first_line: int = 1,
    limit: int | None = None,
) -> Iterator[tuple[int, list[str]]]:
    """(number of the first line, lines) blocks of the text from `handle`'s position on, as
    `str.splitlines` numbers them, decoded as UTF-8 (bad bytes replaced). A NUL byte or an
    over-long line raises `InputFileError` at its line; so does more than `limit` bytes."""
    limit = max_input_bytes() if limit is None else limit
    position = handle.tell()  # byte offset of `data` in the file
    carry = b""
    line = first_line
    total = 0
    while True:
        chunk = handle.read(BLOCK_BYTES)
        total += len(chunk)
        if total > limit:
            raise InputFileError(path, f"the file grew past {_size_text(limit)} while being read")
        data = carry + chunk if carry else chunk
        nul = chunk.find(b"\0")
        if nul >= 0:
            at = len(carry) + nul
            raise InputFileError(
                path,
                f"binary data (a NUL byte) at byte {position + at}: not {what}",
                _line_at(data, at, line),
            )
        if not chunk:
            if data:
                yield line, data.decode("utf-8", "replace").splitlines()
            return
        cut = max(data.rfind(b"\n"), data.rfind(b"\r"))
        if cut == len(data) - 1 and data[cut] == 13:  # '\r' last: its '\n' may come next
            cut = max(data.rfind(b"\n", 0, cut), data.rfind(b"\r", 0, cut))
        lines = data[: cut + 1].decode("utf-8", "replace").splitlines() if cut >= 0 else []
        carry = data[cut + 1 :]
        if len(carry) > MAX_LINE_BYTES:
            raise InputFileError(
                path,
                f"a line longer than {_size_text(MAX_LINE_BYTES)}: not {what}",
                line + len(lines),
            )
        position += cut + 1
        if lines:
            yield line, lines
            line += len(lines)


def _line_at(data: bytes, at: int, first_line: int) -> int:
    """The number of the line holding byte `at` of `data`, whose first line is `first_line`."""
    parts = data[:at].decode("utf-8", "replace").splitlines(keepends=True)
    if not parts:
        return first_line
    ended = parts[-1].splitlines()[0] != parts[-1]  # the last part ends with a line break
    return first_line + len(parts) - (0 if ended else 1)
