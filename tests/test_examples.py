"""The command lines documented in README.md and examples/README.md run as written."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from facelsys.cli import main
from facelsys.core.validate import validate
from facelsys.io import load_mesh

ROOT = Path(__file__).resolve().parents[1]


def _facelsys_lines(markdown: Path) -> list[list[str]]:
    """The `facelsys ...` commands of the sh code blocks, split on `&&`."""
    blocks = re.findall(r"```sh\n(.*?)```", markdown.read_text(), flags=re.S)
    commands = []
    for block in blocks:
        for line in block.splitlines():
            for part in line.split("&&"):
                words = shlex.split(part)
                if words and words[0] == "facelsys":
                    commands.append(words[1:])
    return commands


@pytest.mark.parametrize("document", ["README.md", "examples/README.md"])
def test_documented_commands_run(document: str, tmp_path: Path, monkeypatch) -> None:
    commands = _facelsys_lines(ROOT / document)
    assert commands, f"no facelsys commands found in {document}"
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    for argv in commands:
        assert main(argv) == 0, f"{document}: facelsys {' '.join(argv)}"
    for written in tmp_path.glob("*.ply"):
        assert validate(load_mesh(written, validate=False)).ok
