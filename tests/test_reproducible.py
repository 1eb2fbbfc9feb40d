"""Random draws are keyed by what a rule is, not by where its text sits: the same design
comes out of a moved, renamed or re-commented file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import facelsys

RUBBLE = Path(__file__).parent.parent / "examples" / "rubble.flsys"


def _same(a, b) -> bool:
    return (
        np.array_equal(a.vertices, b.vertices)
        and np.array_equal(a.corner_vertex, b.corner_vertex)
        and np.array_equal(a.face_label, b.face_label)
    )


def test_moving_renaming_and_commenting_a_file_keeps_its_random_design(tmp_path: Path) -> None:
    text = RUBBLE.read_text()
    original = facelsys.generate(RUBBLE)
    moved = tmp_path / "deeper" / "other-name.flsys"
    moved.parent.mkdir()
    moved.write_text("# a new first line\n\n\n" + text.replace("\nrule", "\n# note\nrule", 1))
    assert _same(original, facelsys.generate(moved))
    # A rule for another label, added before Rock's, changes nothing for Rock either.
    (tmp_path / "more.flsys").write_text(
        text.replace("\nrule Rock", "\nrule Crack -> keep\nrule Rock", 1)
    )
    assert _same(original, facelsys.generate(tmp_path / "more.flsys"))


def test_the_seed_still_changes_the_design() -> None:
    assert not _same(facelsys.generate(RUBBLE), facelsys.generate(RUBBLE, seed=7))
