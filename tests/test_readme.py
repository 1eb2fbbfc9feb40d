"""The README's operator table is the registry's: regenerate it with `facelsys ops --markdown`."""

from __future__ import annotations

from pathlib import Path

from facelsys.catalogue import operators_markdown, schemes_markdown

README = Path(__file__).resolve().parents[1] / "README.md"


def test_operator_table_matches_the_registry() -> None:
    text = README.read_text()
    begin, end = "<!-- operators:begin -->\n", "<!-- operators:end -->"
    table = text[text.index(begin) + len(begin) : text.index(end)]
    assert table == operators_markdown(), "README operator table is stale: run `make readme`"


def test_scheme_table_matches_the_registry() -> None:
    text = README.read_text()
    begin, end = "<!-- schemes:begin -->\n", "<!-- schemes:end -->"
    table = text[text.index(begin) + len(begin) : text.index(end)]
    assert table == schemes_markdown(), "README scheme table is stale: run `make readme`"


def test_every_example_is_pictured_in_the_readme() -> None:
    text = README.read_text()
    for program in sorted((README.parent / "examples").glob("*.flsys")):
        picture = README.parent / "docs" / "pictures" / f"{program.stem}.png"
        assert picture.exists(), f"run `make pictures` for {program.name}"
        assert f"docs/pictures/{program.stem}.png" in text, f"README lacks {program.name}"
