"""The built LALR parser is cached on disk; a damaged or missing file is rebuilt."""

from __future__ import annotations

from pathlib import Path

import pytest

from facelsys.compiler import parse

SOURCE = "seed cube\nlabel A\npaint A\nrule A -> extrude(height: 0.5) { top: A, sides: [A] }\n"


@pytest.fixture
def cache_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("FACELSYS_NO_CACHE", raising=False)
    return tmp_path


def _build():
    return parse.parser.__wrapped__()  # past the in-process cache


def test_the_cached_parser_parses_like_a_fresh_one(cache_home: Path) -> None:
    fresh = _build()
    (cached_file,) = (cache_home / "facelsys").glob("parser-*.lark")
    loaded = _build()
    assert loaded is not fresh
    assert loaded.parse(SOURCE) == fresh.parse(SOURCE)
    assert cached_file.stat().st_size > 1000


def test_a_damaged_cache_file_is_rebuilt(cache_home: Path) -> None:
    _build()
    (cached_file,) = (cache_home / "facelsys").glob("parser-*.lark")
    cached_file.write_bytes(b"not a parser")
    assert _build().parse(SOURCE).data == "start"
    assert cached_file.read_bytes() != b"not a parser"


def test_no_cache_when_turned_off(cache_home: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FACELSYS_NO_CACHE", "1")
    assert _build().parse(SOURCE).data == "start"
    assert not (cache_home / "facelsys").exists()
