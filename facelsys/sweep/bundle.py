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
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from facelsys.compiler import Compiled
from facelsys.lang import ir

# The companion files a seed mesh may read beside it (an OBJ's materials).
_COMPANIONS = (".mtl",)


@dataclass(frozen=True)
class Bundle:
    """`files` (path relative to `root` -> bytes), the main file's relative path, and the
    client's `root` as the user names it (`shown`: relative to the working folder when the
    user named the rule file by a relative path), to name files in messages as run does."""

    root: str
    main: str
    files: tuple[tuple[str, bytes], ...]
    shown: str = ""

    @property
    def key(self) -> str:
        """A digest of the files' bytes and their places: what a worker caches its copy by."""
        digest = hashlib.sha256(self.main.encode())
        for name, data in self.files:
            digest.update(b"\0" + name.encode() + b"\0" + hashlib.sha256(data).digest())
        return digest.hexdigest()

    def digests(self) -> dict[str, str]:
        """Each file's SHA-256 by its name as the user knows it (what a resumed sweep names
        when the program changed)."""
        return {self.name(name): hashlib.sha256(data).hexdigest() for name, data in self.files}

    def name(self, relative: str) -> str:
        """A file of the bundle by the path the user would write."""
        shown = self.shown or self.root
        return relative if shown == os.curdir else os.path.join(shown, relative)

    def restore(self, text: str, local: Path) -> str:
        """`text` with the worker's copy (`local`: its main file) named as the client's
        files, by the paths the user would write."""
        copy = str(local.parents[len(Path(self.main).parts) - 1])
        shown = self.shown or self.root
        inside = "" if shown == os.curdir else shown + os.sep
        return text.replace(copy + os.sep, inside).replace(copy, shown)


# IR fields that say where a thing is written, not what it does: a comment or a blank line
# moves them and changes no result.
_PLACES = ("source", "column", "end_column")


def identity(compiled: Compiled, bundle: Bundle) -> str:
    """What a sweep's results depend on, as a digest: the compiled program (its IR without
    source places, so comments, spacing and line moves do not count) and the bytes of every
    file it reads that is not a rule file (a seed mesh, its MTL). A resumed sweep goes on
    when this is the same."""
    program = json.loads(compiled.program.to_json())
    digest = hashlib.sha256(json.dumps(_placeless(program), sort_keys=True).encode())
    rules = {str(Path(os.path.abspath(name)).relative_to(bundle.root)) for name in compiled.sources}
    for name, data in bundle.files:
        if name not in rules:
            digest.update(b"\0" + name.encode() + b"\0" + hashlib.sha256(data).digest())
    return digest.hexdigest()


def _placeless(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _placeless(v) for k, v in value.items() if k not in _PLACES}
    if isinstance(value, list):
        return [_placeless(v) for v in value]
    return value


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
    shown = str(root) if path.is_absolute() else os.path.relpath(root)
    return Bundle(str(root), str(main.relative_to(root)), tuple(sorted(contents.items())), shown)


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
