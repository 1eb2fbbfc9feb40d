"""The SHA-256 of every example's output in every format, as `facelsys run` writes it.

A refactor must keep these bytes: `python tools/example_hashes.py --write` records them in
tests/data/example-hashes.txt, and tests/test_example_hashes.py compares a fresh run with it.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
HASHES = ROOT / "tests" / "data" / "example-hashes.txt"
FORMATS = ("ply", "obj", "off", "stl", "glb", "3mf")


def outputs(directory: Path) -> dict[str, str]:
    """`example.format -> sha256` of each example run at its own generations, one run each."""
    from facelsys.launch import run_command

    found: dict[str, str] = {}
    for program in sorted(EXAMPLES.glob("*.flsys")):
        for fmt in FORMATS:
            out = directory / f"{program.stem}.{fmt}"
            code = run_command(["run", str(program), "-o", str(out), "-q", "--no-printability"])
            if code != 0:
                raise SystemExit(f"{program.name} -> {fmt}: exit {code}")
            found[out.name] = hashlib.sha256(out.read_bytes()).hexdigest()
            if fmt == "obj":
                mtl = out.with_suffix(".mtl")
                if mtl.exists():
                    found[mtl.name] = hashlib.sha256(mtl.read_bytes()).hexdigest()
    return found


def read(path: Path = HASHES) -> dict[str, str]:
    pairs = (line.split() for line in path.read_text().splitlines() if line.strip())
    return {name: digest for digest, name in pairs}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="record the hashes")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        found = outputs(Path(scratch))
    if args.write:
        HASHES.write_text("".join(f"{d}  {n}\n" for n, d in sorted(found.items())))
        print(f"wrote {len(found)} hashes to {HASHES.relative_to(ROOT)}")
        return 0
    recorded = read()
    changed = sorted(n for n in found.keys() | recorded.keys() if found.get(n) != recorded.get(n))
    for name in changed:
        print(f"changed: {name}")
    print(f"{len(found) - len(changed)} of {len(found)} outputs as recorded")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
