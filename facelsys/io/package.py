"""A zip package written entry by entry, the 3MF writer's container.

Why not `zipfile`: it deflates with zlib only, and zlib's level 6 takes 14 s over the 1.2 GB
model part of a 5M-face 3MF (level 1 still 3.3 s); ISA-L's deflate (`isal`) takes 0.9 s
for the same part (the file 14 % larger than level 6's). The bytes are laid out exactly as
`zipfile` lays them out for the same entries (fixed 1980 timestamps, Unix attributes, no
extra fields unless ZIP64 needs them, the local header rewritten once the sizes are known),
so a package deflated by zlib here is byte for byte the one `zipfile` writes (tested).

Large parts are deflated in a second thread while the caller formats the next block: zlib
and ISA-L let go of the GIL while they compress, so formatting and compression overlap.
"""

from __future__ import annotations

import queue
import struct
import threading
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO, Any

_ZIP64_LIMIT = (1 << 31) - 1  # zipfile's: sizes and offsets past it need ZIP64 fields
_DOS_DATE = (0 << 9) | (1 << 5) | 1  # 1980-01-01
_DOS_TIME = 0
_VERSION = 20  # 2.0: deflate
_ZIP64_VERSION = 45
_UNIX = 3
_MODE = 0o644 << 16  # rw-r--r--
_DEFLATED = 8
_QUEUED = 4  # blocks waiting for the compressing thread: bounds the memory in flight


@dataclass
class _Entry:
    name: bytes
    offset: int
    crc: int = 0
    compressed: int = 0
    size: int = 0
    zip64: bool = False


def _deflater(fast: bool) -> tuple[Any, Any]:
    """(raw deflate, CRC-32): ISA-L's level 1 (about 16x zlib's level 6 on 3MF model text)
    and its CRC-32 (the same checksum, 4x zlib's), or zlib's default level 6, as `zipfile`."""
    if fast:
        from isal import isal_zlib  # lazy: only large 3MF models need it

        return isal_zlib.compressobj(1, isal_zlib.DEFLATED, -15), isal_zlib.crc32
    return zlib.compressobj(zlib.Z_DEFAULT_COMPRESSION, zlib.DEFLATED, -15), zlib.crc32


class Package:
    """Entries written in order into `out` (a seekable binary file); `close` writes the
    central directory."""

    def __init__(self, out: IO[bytes]) -> None:
        self.out = out
        self.entries: list[_Entry] = []

    def add(self, name: str, data: bytes) -> None:
        """A small entry, deflated by zlib in one call."""
        with self.stream(name, fast=False, zip64=False) as write:
            write(data)

    @contextmanager
    def stream(self, name: str, fast: bool, zip64: bool) -> Iterator[Any]:
        """Yields `write(bytes)`: the entry's data, deflated in a second thread, by ISA-L if
        `fast`, else zlib. `zip64`: sizes may pass 2 GiB (decided before the first byte, as
        `zipfile` does)."""
        deflater, crc32 = _deflater(fast)
        entry = _Entry(name.encode("ascii"), self.out.tell(), zip64=zip64)
        self.out.write(_local_header(entry))
        work: queue.Queue[bytes | None] = queue.Queue(_QUEUED)
        failed: list[BaseException] = []

        def compress() -> None:
            ended = False  # the producer's end mark taken: nothing more will come
            try:
                while (data := work.get()) is not None:
                    entry.crc = crc32(data, entry.crc)
                    entry.size += len(data)
                    packed = deflater.compress(data)
                    entry.compressed += len(packed)
                    self.out.write(packed)
                ended = True
                packed = deflater.flush()
                entry.compressed += len(packed)
                self.out.write(packed)
            except BaseException as error:  # handed to the caller's thread
                failed.append(error)
                while not ended and work.get() is not None:  # let the producer finish
                    pass

        worker = threading.Thread(target=compress, name="deflate", daemon=True)
        worker.start()

        def write(data: bytes) -> None:
            if failed:
                raise failed[0]
            work.put(data)

        try:
            yield write
        finally:
            work.put(None)
            worker.join()
        if failed:
            raise failed[0]
        if not zip64 and max(entry.size, entry.compressed) > _ZIP64_LIMIT:
            raise RuntimeError(f"{name}: larger than 2 GiB without ZIP64")
        end = self.out.tell()
        self.out.seek(entry.offset)
        self.out.write(_local_header(entry))
        self.out.seek(end)
        self.entries.append(entry)

    def close(self) -> None:
        """The central directory and end records."""
        start = self.out.tell()
        for entry in self.entries:
            self.out.write(_central_header(entry))
        size = self.out.tell() - start
        count = len(self.entries)
        if count > 0xFFFF or start > _ZIP64_LIMIT or size > _ZIP64_LIMIT:
            record = self.out.tell()
            sizes = (count, count, size, start)
            self.out.write(struct.pack("<4sQ2H2L4Q", b"PK\x06\x06", 44, 45, 45, 0, 0, *sizes))
            self.out.write(struct.pack("<4sLQL", b"PK\x06\x07", 0, record, 1))
            count, size, start = min(count, 0xFFFF), min(size, 0xFFFFFFFF), min(start, 0xFFFFFFFF)
        self.out.write(struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, count, count, size, start, 0))


def _local_header(entry: _Entry) -> bytes:
    extra = b""
    compressed, size, version = entry.compressed, entry.size, _VERSION
    if entry.zip64:
        extra = struct.pack("<HHQQ", 1, 16, size, compressed)
        compressed = size = 0xFFFFFFFF
        version = _ZIP64_VERSION
    header = struct.pack(
        "<4s2B4HL2L2H", b"PK\x03\x04", version, 0, 0, _DEFLATED, _DOS_TIME, _DOS_DATE,
        entry.crc, compressed, size, len(entry.name), len(extra),
    )  # fmt: skip
    return header + entry.name + extra


def _central_header(entry: _Entry) -> bytes:
    fields: list[int] = []
    compressed, size, offset = entry.compressed, entry.size, entry.offset
    if size > _ZIP64_LIMIT or compressed > _ZIP64_LIMIT:
        fields += [size, compressed]
        compressed = size = 0xFFFFFFFF
    if offset > _ZIP64_LIMIT:
        fields.append(offset)
        offset = 0xFFFFFFFF
    extra = struct.pack(f"<HH{len(fields)}Q", 1, 8 * len(fields), *fields) if fields else b""
    version = _ZIP64_VERSION if fields or entry.zip64 else _VERSION
    header = struct.pack(
        "<4s4B4HL2L5H2L", b"PK\x01\x02", version, _UNIX, version, 0, 0, _DEFLATED, _DOS_TIME,
        _DOS_DATE, entry.crc, compressed, size, len(entry.name), len(extra), 0, 0, 0, _MODE,
        offset,
    )  # fmt: skip
    return header + entry.name + extra
