"""A rule file with everything it reads (its imports, a `seed mesh` file), as bytes: what a
sweep sends with each case, so a worker on another machine needs facelsys, not the client's
disk.

The files keep their places relative to the folder that holds them all, and a worker writes
them once into a private temporary folder, so imports (`import "../lib/walls.flsys"`) and
seed meshes resolve there as they did on the client. Files a worker writes are named in its
messages by the client's names again (`restore`). An import by absolute path is read from
the worker's own disk (rare; relative imports are the habit).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from facelsys.compiler import Compiled
from facelsys.lang import ir

# The companion files a seed mesh may read beside it (an OBJ's materials).
_COMPANIONS = (".mtl",)


@dataclass(frozen=True)
class Bundle:
    """`files` (path relative to `root` -> bytes), the main file's relative path, and the
    client's `root` (to name files in messages as the user knows them)."""

    root: str
    main: str
    files: tuple[tuple[str, bytes], ...]

    @property
    def key(self) -> str:
        """A digest of the files and their places: what a worker caches its copy by, and
        what tells a resumed sweep whether the program changed."""
        digest = hashlib.sha256(self.main.encode())
        for name, data in self.files:
            digest.update(b"\0" + name.encode() + b"\0" + hashlib.sha256(data).digest())
        return digest.hexdigest()

    def restore(self, text: str, local: Path) -> str:
        """`text` with the worker's copy (`local`: its main file) named as the client's."""
        copy = local.parents[len(Path(self.main).parts) - 1]
        return text.replace(str(copy), self.root)


def bundle_of(path: Path, compiled: Compiled) -> Bundle:
    """The rule file at `path` (compiled: its sources are the files it read) and its seed
    mesh file (with an OBJ's MTL beside it), by their places under their common folder."""
    files = [Path(os.path.abspath(name)) for name in compiled.sources]
    seed = compiled.program.seed
    if isinstance(seed, ir.SeedMesh):
        mesh = Path(seed.path)
        mesh = mesh if mesh.is_absolute() else Path(os.path.abspath(path.parent / mesh))
        files.append(mesh)
        files += [c for c in (mesh.with_suffix(s) for s in _COMPANIONS) if c.is_file()]
    main = Path(os.path.abspath(path))
    root = Path(os.path.commonpath([str(f.parent) for f in [main, *files]]))
    contents = {str(f.relative_to(root)): f.read_bytes() for f in files}
    # the compiled texts are what was checked: a file saved since is not sent in its place
    for name, text in compiled.sources.items():
        contents[str(Path(os.path.abspath(name)).relative_to(root))] = text.encode("utf-8")
    return Bundle(str(root), str(main.relative_to(root)), tuple(sorted(contents.items())))


_copies: dict[str, Path] = {}


def materialized(bundle: Bundle) -> Path:
    """The main file of this process's copy of `bundle` (written on first use, removed at
    exit)."""
    folder = _copies.get(bundle.key)
    if folder is None:
        folder = Path(tempfile.mkdtemp(prefix="facelsys-sweep-"))
        for name, data in bundle.files:
            target = folder / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        if not _copies:
            atexit.register(_remove_copies)
        _copies[bundle.key] = folder
    return folder / bundle.main


def _remove_copies() -> None:
    for folder in _copies.values():
        shutil.rmtree(folder, ignore_errors=True)
