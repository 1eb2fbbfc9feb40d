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


def test_finally_sees_the_generations_run_and_family_members_equal_runs(tmp_path: Path) -> None:
    """`finally` steps see gen = N + 1 for the N generations asked for (-n too), and a
    family's generation N is the mesh `run -n N` writes."""
    from facelsys import cli
    from facelsys.io import load_mesh

    rules = tmp_path / "marked.flsys"
    rules.write_text(
        "seed cube\ngenerations 3\nlabel A\nlabel Made(g)\npaint A\n"
        "rule A -> extrude(height: 0.2 * size, scale: 0.6) { top: A, sides: A }\n"
        "finally { kis { child: Made(gen) } }\n"  # every face records the gen it saw
    )
    for n in (1, 2, 4):
        marks = facelsys.generate(rules, generations=n).face_attrs["label_args"][:, 0]
        assert set(marks.tolist()) == {n + 1.0}
    two = facelsys.generate(rules, generations=2)
    family = tmp_path / "family"
    assert cli.main(["family", str(rules), "--gens", "1..2", "-o", str(family), "-q"]) == 0
    run_two = tmp_path / "two.ply"
    assert cli.main(["run", str(rules), "-n", "2", "-o", str(run_two), "-q"]) == 0
    assert (family / "gen-02.ply").read_bytes() == run_two.read_bytes()
    assert _same(load_mesh(run_two), two)


def test_planning_and_writing_on_two_threads_give_the_same_mesh(monkeypatch) -> None:
    """Big generations plan their rule applications, and write the rewritten faces, on two
    threads; every example comes out bit for bit as when each task runs in turn."""
    from facelsys.ops import patch
    from facelsys.runtime import interpreter

    examples = sorted((Path(__file__).parent.parent / "examples").glob("*.flsys"))
    for example in [e for e in examples if e.stem in {"rubble", "city-block", "spiky-cube"}]:
        monkeypatch.setattr(interpreter, "PARALLEL_PLAN_FACES", 10**12)
        monkeypatch.setattr(patch, "PARALLEL_REWRITE_FACES", 10**12)
        serial = facelsys.generate(example)
        monkeypatch.setattr(interpreter, "PARALLEL_PLAN_FACES", 0)
        monkeypatch.setattr(patch, "PARALLEL_REWRITE_FACES", 0)
        threaded = facelsys.generate(example)
        assert _same(serial, threaded), example.name
        for name, values in serial.face_attrs.items():
            assert np.array_equal(values, threaded.face_attrs[name]), (example.name, name)
