"""The built LALR parser is cached on disk as JSON data; a damaged, missing, foreign or
planted file is rebuilt, and no cache file can run code."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import lark
import pytest

from facelsys.compiler import ast, parse

SOURCE = "seed cube\nlabel A\npaint A\nrule A -> extrude(height: 0.5) { top: A, sides: [A] }\n"
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "spiky-cube.flsys"


@pytest.fixture
def cache_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("FACELSYS_NO_CACHE", raising=False)
    return tmp_path


def _build():
    return parse.parser.__wrapped__()  # past the in-process cache


def _cached_file(cache_home: Path) -> Path:
    (cached_file,) = (cache_home / "facelsys").glob("parser-*.json")
    return cached_file


def test_the_cached_parser_parses_like_a_fresh_one(cache_home: Path) -> None:
    fresh = _build()
    cached_file = _cached_file(cache_home)
    loaded = _build()
    assert loaded is not fresh
    assert loaded.parse(SOURCE) == fresh.parse(SOURCE)
    source = parse._blank_full_line_comments(EXAMPLE.read_text())
    assert loaded.parse(source) == fresh.parse(source)
    document = json.loads(cached_file.read_text())  # plain JSON data
    assert document["format"] == parse._CACHE_FORMAT
    assert document["key"] == parse._cache_key()
    assert cached_file.stat().st_mode & 0o777 == 0o644


def test_a_damaged_cache_file_is_rebuilt(cache_home: Path) -> None:
    _build()
    cached_file = _cached_file(cache_home)
    for damage in (b"not a parser", b'{"format": 1}', b"", b"\x80\x04K\x01."):
        cached_file.write_bytes(damage)
        assert isinstance(_build().parse(SOURCE), ast.Module)
        assert json.loads(cached_file.read_text())["key"] == parse._cache_key()


def test_a_cache_file_of_another_key_or_anyone_writable_is_not_used(
    cache_home: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _build()
    cached_file = _cached_file(cache_home)
    document = json.loads(cached_file.read_text())
    document["key"] = "0" * 64  # e.g. written for another grammar
    cached_file.write_text(json.dumps(document))
    assert isinstance(_build().parse(SOURCE), ast.Module)
    assert json.loads(cached_file.read_text())["key"] == parse._cache_key()
    os.chmod(cached_file, 0o666)
    built = []
    original = parse._tables
    monkeypatch.setattr(parse, "_tables", lambda fresh: built.append(1) or original(fresh))
    assert isinstance(_build().parse(SOURCE), ast.Module)
    assert built  # rebuilt from the grammar, not loaded from a file anyone could have written
    assert cached_file.stat().st_mode & 0o777 == 0o644


def test_a_symlink_in_the_cache_folder_is_replaced_not_written_through(cache_home: Path) -> None:
    _build()
    cached_file = _cached_file(cache_home)
    victim = cache_home / "victim.txt"
    victim.write_text("keep me\n")
    cached_file.unlink()
    cached_file.symlink_to(victim)
    assert isinstance(_build().parse(SOURCE), ast.Module)
    assert victim.read_text() == "keep me\n"
    assert not cached_file.is_symlink()
    assert json.loads(cached_file.read_text())["key"] == parse._cache_key()


def test_no_cache_when_turned_off(cache_home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACELSYS_NO_CACHE", "1")
    assert isinstance(_build().parse(SOURCE), ast.Module)
    assert not (cache_home / "facelsys").exists()


class _Planted:
    """A pickle that creates a file when it is loaded."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_planted_pickle_does_not_run_and_is_rebuilt(tmp_path: Path) -> None:
    """A file planted in $XDG_CACHE_HOME/facelsys, under the name of the cache of this
    version or of the earlier pickle cache, must not run code in the next process."""
    marker = tmp_path / "ran"
    folder = tmp_path / "cache" / "facelsys"
    folder.mkdir(parents=True)
    payload = pickle.dumps(_Planted(marker))
    grammar = parse.grammar_text()
    old_key = f"{grammar}{lark.__version__}{sys.version_info[:2]}".encode()
    planted = [folder / f"parser-{hashlib.sha256(old_key).hexdigest()[:16]}.lark"]  # pickles
    key = getattr(parse, "_cache_key", lambda: "")()
    planted.append(folder / f"parser-{key[:16]}.json")
    for path in planted:
        path.write_bytes(payload)
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    env.pop("FACELSYS_NO_CACHE", None)
    done = subprocess.run(
        [sys.executable, "-m", "facelsys.cli", "check", str(EXAMPLE)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert not marker.exists()
    assert json.loads(planted[1].read_text())["key"] == key
    assert not planted[0].exists()  # the old pickle is removed once a JSON cache is written
