"""Every example's output, in every format, is byte for byte what tests/data/example-hashes.txt
records (`python tools/example_hashes.py --write` after a change that means to alter them)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _tool():
    tool = ROOT / "tools" / "example_hashes.py"
    spec = importlib.util.spec_from_file_location("example_hashes", tool)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_output_is_as_recorded(tmp_path: Path) -> None:
    tool = _tool()
    recorded = tool.read()
    found = tool.outputs(tmp_path)
    examples = len(list(tool.EXAMPLES.glob("*.flsys")))
    assert len(recorded) == examples * (len(tool.FORMATS) + 1)  # every format and OBJ's MTL
    assert sorted(found) == sorted(recorded)
    changed = [name for name in recorded if found[name] != recorded[name]]
    assert not changed, f"outputs changed: {changed}"
