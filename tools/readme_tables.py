"""Regenerate the README's registry tables (operators, schemes): `make readme`."""

from __future__ import annotations

from pathlib import Path

from facelsys.catalogue import operators_markdown, schemes_markdown

README = Path(__file__).resolve().parents[1] / "README.md"


def replace_block(text: str, name: str, table: str) -> str:
    begin, end = f"<!-- {name}:begin -->\n", f"<!-- {name}:end -->"
    return text[: text.index(begin) + len(begin)] + table + text[text.index(end) :]


if __name__ == "__main__":
    text = README.read_text()
    text = replace_block(text, "operators", operators_markdown())
    text = replace_block(text, "schemes", schemes_markdown())
    README.write_text(text)
