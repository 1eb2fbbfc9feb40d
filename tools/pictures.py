"""Render every example program (and one family's contact sheet) for the README: `make pictures`.

Writes docs/pictures/NAME.png for each examples/NAME.flsys at its default generations, and
docs/pictures/koch-island-family.png, generations 0..3.
"""

from __future__ import annotations

from pathlib import Path

import facelsys
from facelsys.render import contact_sheet, render

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "pictures"
SIZE = (480, 360)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for program in sorted((ROOT / "examples").glob("*.flsys")):
        mesh = facelsys.generate(program)
        target = OUT / f"{program.stem}.png"
        render(mesh, target, SIZE)
        print(f"{target.relative_to(ROOT)}: {mesh.n_faces:,} faces")
    family = facelsys.family(ROOT / "examples" / "koch-island.flsys", generations=3)
    panels = [(f"gen {g}: {m.n_faces:,} faces", m) for g, m in enumerate(family)]
    contact_sheet(panels, OUT / "koch-island-family.png", panel=(320, 280))
    print("docs/pictures/koch-island-family.png")


if __name__ == "__main__":
    main()
