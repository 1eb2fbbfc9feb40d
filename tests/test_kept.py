"""Kept results (`facelsys.driver.kept`): a run that reuses earlier generations gives what a
cold run gives, bit for bit, and reuses exactly the generations whose inputs are unchanged."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from facelsys.core.mesh import PolyMesh
from facelsys.driver import prepare
from facelsys.driver.kept import Kept, mesh_bytes
from facelsys.watch.session import Session

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

PROGRAM = """seed cube
generations 4
random 7
label A #ff0000
label B #00ff00
paint A
param h = 0.3 in 0 .. 1
param r = 0.25 in 0.05 .. 0.45
rule A -> extrude(height: h * size, scale: 0.6) { top: A, sides: B }
rule B -> inset(scale: 0.8) { top: B }
at 3 { corner_cutting(ratio: 0.25) }
finally { corner_cutting(ratio: r) }
"""


def _same(a: PolyMesh, b: PolyMesh) -> None:
    for name in ("vertices", "corner_vertex", "face_offsets", "face_label"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert a.face_attrs.keys() == b.face_attrs.keys()
    for name in a.face_attrs:
        assert a.face_attrs[name].tobytes() == b.face_attrs[name].tobytes(), name
    assert a.labels == b.labels


def _cold(path: Path, **kw) -> PolyMesh:
    return prepare(path, **kw).built()


@pytest.mark.parametrize("name", ["spiky-cube", "koch-island", "menger", "city-block"])
def test_a_kept_run_is_the_cold_run(name: str) -> None:
    path = EXAMPLES / f"{name}.flsys"
    kept = Kept()
    _same(kept.result(prepare(path)), _cold(path))
    _same(kept.result(prepare(path)), _cold(path))  # the second run reuses every generation
    assert kept.reused == prepare(path).generations


@pytest.mark.parametrize(
    ("edit", "reused"),
    [
        (("finally { corner_cutting(ratio: r) }", "finally { corner_cutting(ratio: 0.3) }"), 4),
        (("at 3 { corner_cutting(ratio: 0.25) }", "at 3 { corner_cutting(ratio: 0.2) }"), 2),
        (("rule B -> inset(scale: 0.8)", "rule B -> inset(scale: 0.7)"), 0),
        (("random 7", "random 8"), 0),
        (("param r = 0.25", "param r = 0.3"), 4),  # r is read by the finally step alone
        (("param h = 0.3", "param h = 0.35"), 0),  # h by the rules
        (("generations 4", "generations 5"), 4),
        (("label B #00ff00\n", "label B #00ff00\n\n# a comment\n"), 4),  # positions do not count
    ],
)
def test_an_edit_reruns_from_the_first_changed_generation(
    tmp_path: Path, edit: tuple[str, str], reused: int
) -> None:
    path = tmp_path / "p.flsys"
    path.write_text(PROGRAM)
    kept = Kept()
    kept.result(prepare(path))
    assert edit[0] in PROGRAM
    path.write_text(PROGRAM.replace(edit[0], edit[1]))
    _same(kept.result(prepare(path)), _cold(path))
    assert kept.reused == reused


def test_a_slider_override_and_a_seed_override_are_inputs(tmp_path: Path) -> None:
    path = tmp_path / "p.flsys"
    path.write_text(PROGRAM)
    kept = Kept()
    kept.result(prepare(path))
    _same(kept.result(prepare(path, params={"h": 0.4})), _cold(path, params={"h": 0.4}))
    assert kept.reused == 0
    both = {"h": 0.4, "r": 0.2}
    _same(kept.result(prepare(path, params=both)), _cold(path, params=both))
    assert kept.reused == 4  # a slider of the finally step alone
    _same(
        kept.result(prepare(path, params={"h": 0.4}, seed=3)),
        _cold(path, params={"h": 0.4}, seed=3),
    )
    assert kept.reused == 0


def test_kept_meshes_fit_their_budget_and_stay_exact(tmp_path: Path) -> None:
    path = tmp_path / "p.flsys"
    path.write_text(PROGRAM)
    final = mesh_bytes(prepare(path).built())
    kept = Kept(budget=final)  # room for the final mesh only: the last generation stays too
    kept.result(prepare(path))
    assert [key[1] for key, _ in kept.generations] == [4]
    path.write_text(PROGRAM.replace("finally { corner_cutting(ratio: r) }", "finally { dual }"))
    _same(kept.result(prepare(path)), _cold(path))
    assert kept.reused == 4
    path.write_text(PROGRAM.replace("at 3 { corner_cutting(ratio: 0.25) }", "at 4 { dual }"))
    _same(kept.result(prepare(path)), _cold(path))  # generation 3 was dropped: from the seed
    assert kept.reused == 0
    roomy = Kept()
    roomy.result(prepare(path))
    assert len(roomy.generations) == 5


def test_watch_reruns_an_edit_from_the_kept_generations(tmp_path: Path) -> None:
    """The live session keeps its runs: an edit of the `finally` step re-runs only that step,
    and the page gets what a cold session would show."""
    path = tmp_path / "p.flsys"
    path.write_text(PROGRAM)
    said = io.StringIO()
    session = Session(path, log=said)
    session._run_once()
    path.write_text(PROGRAM.replace("ratio: r) }", "ratio: 0.3) }"))
    session._run_once()
    assert session.kept.reused == 4
    assert said.getvalue().splitlines()[-1].endswith("generations 1-4 kept")
    cold = Session(path)
    cold.published.version = session.published.version - 1  # its header names the same run
    cold._run_once()
    assert session.published.result == cold.published.result
    assert session.published.error is None


def test_each_kept_generation_is_the_cold_run_of_that_many_generations() -> None:
    """`Kept.mesh(g)`: what the page's generation slider shows is a cold run of g generations
    (no finally steps), and a generation the budget dropped is None."""
    path = EXAMPLES / "spiky-cube.flsys"
    kept = Kept()
    run = prepare(path)
    kept.result(run)
    assert kept.mesh(0) is not None and kept.mesh(0).n_faces == run.start.n_faces
    for g in range(1, run.generations + 1):
        cold = prepare(path)
        _same(kept.mesh(g), cold.interpreter.run(cold.start, g))
    assert kept.mesh(run.generations + 1) is None
    small = Kept(budget=1)
    small.result(prepare(path))
    assert small.mesh(0) is None and small.mesh(run.generations) is not None


# Repainting at generation K (`paint L at K on ...`): generations 0..K are kept, K's mesh as
# shown is relabelled again, and the run goes on from K + 1.
PAINTED = (
    PROGRAM + "label C #0000ff\nrule C -> stellate\n" + "paint C at 2 on 0/top/top, 1/sides.1\n"
)


@pytest.mark.parametrize(
    ("edit", "reused"),
    [
        (("paint C at 2 on 0/top/top", "paint B at 2 on 0/top/top"), 2),  # another label
        (("paint C at 2 on 0/top/top, 1/sides.1", "paint C at 2 on 0/top/top"), 2),
        (("paint C at 2", "paint C at 3"), 2),  # moved to generation 3: from 3 on
        (("1/sides.1\n", "1/sides.1\npaint C at 3 on 2/top\n"), 3),
        (("1/sides.1\n", "1/sides.1\npaint C at 4 on 2/top\n"), 4),  # the finally step again
        (("1/sides.1\n", "1/sides.1\npaint C at final on 2/top/top/top/face\n"), 4),
        (("paint C at 2 on 0/top/top, 1/sides.1", "paint C at 0 on 0"), 0),  # the seed's
        (("label C #0000ff", "label C #0000ff\n# moved down a line"), 4),
    ],
)
def test_a_repaint_reruns_from_the_generation_after_it(
    tmp_path: Path, edit: tuple[str, str], reused: int
) -> None:
    path = tmp_path / "p.flsys"
    path.write_text(PAINTED)
    kept = Kept()
    kept.result(prepare(path))
    assert edit[0] in PAINTED
    path.write_text(PAINTED.replace(edit[0], edit[1]))
    _same(kept.result(prepare(path)), _cold(path))
    assert kept.reused == reused
    for g in range(5):  # each generation as shown: a cold run of g generations, its paints too
        cold = prepare(path)
        _same(kept.mesh(g), cold.interpreter.run(cold.start, g) if g else cold.start)


def test_a_repaint_at_the_last_kept_generation_relabels_it_again(tmp_path: Path) -> None:
    """Generation 2's mesh as made is kept, so a repaint at 2 only relabels it; a repaint
    whose paths name no face says so, located, from the kept generations too."""
    path = tmp_path / "p.flsys"
    path.write_text(PAINTED)
    kept = Kept()
    kept.result(prepare(path))
    made = kept.generations[2][1].made
    path.write_text(PAINTED.replace("1/sides.1", "1/sides.1, 5/top/top/top"))
    kept.result(prepare(path))
    assert kept.generations[2][1].made is made and kept.reused == 2
    assert [w.span.line for w in kept.warnings] == [PAINTED.count("\n")]
    assert "5/top/top/top" in kept.warnings[0].message
    path.write_text(PAINTED.replace("1/sides.1", "1/sides.1, 5/top/top/top") + "\n")
    kept.result(prepare(path))  # every generation kept: the warning still said
    assert kept.reused == 4 and len(kept.warnings) == 1
