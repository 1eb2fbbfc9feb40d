"""Repainting faces at any generation by their paths (`paint L at K on 3/top/sides.1`).

Each face's path hash (the `path` attribute) names one face; a repaint at K is the run in
which those faces were relabelled by hand at K, bit for bit; `face_paths` gives the texts
that, written back as paint lines, repaint exactly the chosen faces; a path whose face an
edit removed is a located warning, not an error; the budget check never under-counts.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.base.hashing import seed_paths
from facelsys.compiler.diagnostics import render_all
from facelsys.core.mesh import PolyMesh
from facelsys.core.seeds import make_seed
from facelsys.driver import prepare
from facelsys.driver.kept import Kept
from facelsys.launch import run_command
from facelsys.ops.registry import OPERATORS
from facelsys.runtime.path_identity import PATH, path_hashes, scheme_paths
from facelsys.runtime.paths import PathMismatch, face_paths
from facelsys.schemes import SCHEMES
from facelsys.viewer.paint_lines import (
    painted_faces,
    painted_paths,
    with_painted_faces,
    with_painted_paths,
)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

PROGRAM = """seed cube
generations 3
random 5
label A #ff0000
label S #00ff00
label Picked #0000ff
paint A
rule A -> extrude(height: 0.3 * size, scale: 0.7) { top: A, sides: [S, A] }
rule S -> inset(scale: 0.8) { top: S }
rule Picked -> stellate(height: 0.2 * size)
"""


def _same(a: PolyMesh, b: PolyMesh) -> None:
    for name in ("vertices", "corner_vertex", "face_offsets", "face_label"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert a.face_attrs.keys() == b.face_attrs.keys()
    for name in a.face_attrs:
        assert a.face_attrs[name].tobytes() == b.face_attrs[name].tobytes(), name


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "name",
    ["spiky-cube", "koch-island", "menger", "city-block", "nautilus", "sierpinski-generalized"],
)
def test_every_face_has_a_path_of_its_own(name: str) -> None:
    """No two faces of any generation share a path (a scheme's vertex faces and an
    operator's bands of one role are told apart by their rank)."""
    run = prepare(EXAMPLES / f"{name}.flsys")
    for member in run.members(validate=False):
        paths = member.mesh.face_attrs[PATH]
        assert len(np.unique(paths)) == member.mesh.n_faces, member.generation


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_every_scheme_gives_each_face_a_path_of_its_own(scheme: str) -> None:
    for seed in ("cube", "tetrahedron", "icosahedron", "prism"):
        mesh = make_seed(seed)
        result = SCHEMES[scheme].kernel(mesh)
        paths = scheme_paths(seed_paths(mesh.n_faces), result, None)
        assert len(np.unique(paths)) == result.mesh.n_faces, seed


@pytest.mark.parametrize("operator", sorted(OPERATORS))
def test_every_operator_gives_each_face_a_path_of_its_own(tmp_path: Path, operator: str) -> None:
    path = _write(
        tmp_path / "p.flsys",
        f"seed prism(5)\ngenerations 2\nlabel A\npaint A\nrule A -> {operator} {{ top: A }}\n"
        if "top" in {r.name for r in OPERATORS[operator].roles}
        else f"seed prism(5)\ngenerations 1\nlabel A\npaint A\nrule A -> {operator}\n",
    )
    mesh = prepare(path).built()
    assert len(np.unique(mesh.face_attrs[PATH])) == mesh.n_faces


def test_ranks_tell_apart_faces_of_one_role_and_index(tmp_path: Path) -> None:
    """`extrude(segments: 3)` makes three sides at each i, `truncate` vertex faces all with
    i = 0 under one parent: their paths differ in the rank, and read back to those faces."""
    path = _write(
        tmp_path / "p.flsys",
        "seed cube\ngenerations 2\nlabel A\npaint A\nrule A -> extrude(segments: 3) { top: A }\n"
        "at 2 { truncate }\n",
    )
    run = prepare(path)
    kept = Kept()
    kept.result(run)
    one = face_paths(run, kept, 1, range(kept.mesh(1).n_faces))
    assert len(set(one)) == len(one)
    assert {"0/sides.1", "0/sides.1.1", "0/sides.1.2", "0/top"} <= set(one)
    two = face_paths(run, kept, 2, range(kept.mesh(2).n_faces))
    assert len(set(two)) == len(two)
    assert any(p.endswith("/vertex.0.1") for p in two)
    hashes = path_hashes(tuple(two))
    assert hashes.tobytes() == kept.mesh(2).face_attrs[PATH].tobytes()


def _by_hand(path: Path, generation: int, faces: np.ndarray, label: str) -> PolyMesh:
    """The run of `path` in which `faces` of generation `generation`'s mesh were given
    `label` by hand, then the run went on."""
    run = prepare(path)
    interpreter = run.interpreter
    mesh = interpreter.run(run.start, generation) if generation else run.start
    labels = mesh.face_label.copy()
    labels[faces] = run.program.labels.index(next(x for x in run.program.labels if x.name == label))
    mesh = mesh.replace(face_label=labels)
    mesh = interpreter.run(mesh, run.generations, first=generation + 1)
    return interpreter.finish(mesh, run.generations)


@pytest.mark.parametrize("generation", [0, 1, 2, 3])
def test_a_repaint_at_k_is_the_run_relabelled_by_hand_at_k(tmp_path: Path, generation: int) -> None:
    path = _write(tmp_path / "p.flsys", PROGRAM)
    run = prepare(path)
    kept = Kept()
    kept.result(run)
    faces = np.random.default_rng(generation).choice(
        kept.mesh(generation).n_faces, size=5, replace=False
    )
    expected = _by_hand(path, generation, faces, "Picked")
    texts = face_paths(run, kept, generation, faces)
    _write(path, with_painted_paths(PROGRAM, generation, texts, "Picked", "cube (6 faces)"))
    painted = prepare(path)
    _same(painted.built(), expected)
    assert painted.warnings() == []


def _copy_examples(tmp_path: Path) -> Path:
    folder = tmp_path / "examples"
    shutil.copytree(EXAMPLES, folder, ignore=shutil.ignore_patterns("*.ipynb", "*.md"))
    return folder


@pytest.mark.parametrize("name", ["spiky-cube", "koch-island", "menger", "city-block", "rubble"])
def test_face_paths_repaint_exactly_the_chosen_faces(tmp_path: Path, name: str) -> None:
    """Paths of random faces at a random generation, written as paint lines: at that
    generation those faces, and no other, have the new label."""
    path = _copy_examples(tmp_path) / f"{name}.flsys"
    text = path.read_text() + "\nlabel Picked #123456\n"
    path.write_text(text)
    run = prepare(path)
    kept = Kept()
    kept.result(run)
    rng = np.random.default_rng(len(name))
    for generation in sorted({int(rng.integers(0, run.generations + 1)), run.generations}):
        mesh = kept.mesh(generation)
        faces = rng.choice(mesh.n_faces, size=min(40, mesh.n_faces), replace=False)
        texts = face_paths(run, kept, generation, faces)
        path.write_text(with_painted_paths(text, generation, texts, "Picked", "seed"))
        painted = prepare(path)
        again = Kept()
        again.result(painted)
        picked = painted.program.labels.index(
            next(x for x in painted.program.labels if x.name == "Picked")
        )
        shown = again.mesh(generation)
        assert shown.n_faces == mesh.n_faces
        assert set(np.flatnonzero(shown.face_label == picked)) == set(faces.tolist())
        changed = np.flatnonzero(shown.face_label != mesh.face_label)
        assert set(changed) <= set(faces.tolist())
        assert again.warnings == []


def test_face_paths_of_the_final_mesh(tmp_path: Path) -> None:
    path = _copy_examples(tmp_path) / "menger.flsys"
    text = path.read_text() + "\nlabel Picked #123456\n"
    path.write_text(text)
    run = prepare(path)
    kept = Kept()
    final = kept.result(run)
    faces = np.arange(0, final.n_faces, 97)
    texts = face_paths(run, kept, "final", faces)
    path.write_text(with_painted_paths(text, "final", texts, "Picked", "cube"))
    painted = prepare(path).built()
    labels = {painted.labels.names[k] for k in painted.face_label[faces]}
    assert labels == {"Picked"}
    assert np.count_nonzero(painted.face_label != final.face_label) == len(faces)


def test_face_paths_refuses_a_run_that_is_not_the_kept_one(tmp_path: Path) -> None:
    path = _write(tmp_path / "p.flsys", PROGRAM)
    kept = Kept()
    kept.result(prepare(path))
    other = _write(
        tmp_path / "q.flsys",
        PROGRAM.replace("scale: 0.7", "scale: 0.6").replace("[S, A]", "[A, S]"),
    )
    with pytest.raises(PathMismatch):
        face_paths(prepare(other), kept, 2, range(20))
    with pytest.raises(ValueError, match="generation 9"):
        face_paths(prepare(path), kept, 9, [0])
    with pytest.raises(ValueError, match="faces must be"):
        face_paths(prepare(path), kept, 1, [10**9])


SURVIVES = "paint Picked at 2 on 3/top/top, 3/sides.1/top\n"


def test_a_repaint_survives_an_edit_that_leaves_its_lineage(tmp_path: Path) -> None:
    path = _write(tmp_path / "p.flsys", PROGRAM + SURVIVES)
    before = prepare(path)
    before.built()
    assert before.warnings() == []
    # The inset's scale and the stellate's height change geometry, not which faces exist.
    edited = PROGRAM.replace("inset(scale: 0.8)", "inset(scale: 0.6)") + SURVIVES
    run = prepare(_write(path, edited))
    mesh = run.built()
    assert run.warnings() == []
    assert mesh.label_counts()["Picked"] == 2 * 4  # two faces, stellated into 4 each at 3


def test_a_vanished_lineage_is_a_located_warning_not_an_error(tmp_path: Path, capsys) -> None:
    edited = PROGRAM.replace("{ top: A, sides: [S, A] }", "{ top: Other, sides: [S, A] }")
    path = _write(tmp_path / "p.flsys", edited + "label Other\n" + SURVIVES)
    run = prepare(path)
    run.built()
    (warning,) = run.warnings()
    assert (warning.span.line, warning.span.column) == (12, 22)
    assert "paint Picked at 2: 1 of its 2 paths name no face at generation 2: 3/top/top" in (
        warning.message
    )
    kept = Kept()
    kept.result(prepare(path))
    assert [w.message for w in kept.warnings] == [warning.message]
    out = tmp_path / "out.ply"
    assert run_command(["run", str(path), "-o", str(out), "--no-printability"]) == 0
    said = capsys.readouterr().err
    assert f"{path}:12:22: warning: paint Picked at 2" in said and "^^^" in said
    assert out.exists()
    assert "3/top/top" in render_all([warning], run.compiled.sources)


def test_check_predict_says_which_paths_named_no_face(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path / "p.flsys", PROGRAM + "paint Picked at 1 on 0/top, 7/top\n")
    assert run_command(["check", str(path), "--predict"]) == 0
    out = capsys.readouterr().out
    assert "exact" in out and f"warning: {path}:11:22: paint Picked at 1" in out


@pytest.mark.parametrize("random", [False, True])
def test_the_budget_never_undercounts_a_repaint(tmp_path: Path, random: bool) -> None:
    """Repainted faces grow under another rule: the prediction runs the program for real
    while it is small (exact), and a stochastic one, which it cannot, is bounded."""
    text = PROGRAM + "paint Picked at 1 on 0-5/top, 0-5/sides.0-3\n"
    if random:
        text = text.replace("rule S -> inset", "rule S -> 50%: keep | 50%: inset")
    run = prepare(_write(tmp_path / "p.flsys", text))
    prediction = run.prediction()
    members = [m.mesh.n_faces for m in run.members(validate=False)]
    assert all(row.faces_max >= faces for row, faces in zip(prediction.rows, members, strict=True))
    if not random:
        assert prediction.exact and [row.faces for row in prediction.rows] == members
    else:
        assert not prediction.exact and "paint lines at 1" in " ".join(prediction.notes)


def test_at_final_colours_the_output_only(tmp_path: Path) -> None:
    text = PROGRAM + "finally { catmull_clark }\n"
    path = _write(tmp_path / "p.flsys", text)
    run = prepare(path)
    kept = Kept()
    final = kept.result(run)
    texts = face_paths(run, kept, "final", [0, 1, 2])
    assert all(t.endswith(("/child", "/child.1", "/child.2", "/child.3")) for t in texts)
    _write(path, with_painted_paths(text, "final", texts, "Picked", "cube"))
    painted = prepare(path)
    again = Kept()
    shown = again.result(painted)
    assert again.reused == 0  # a new program: nothing kept
    assert np.flatnonzero(shown.face_label != final.face_label).tolist() == [0, 1, 2]
    _same(kept.mesh(3), again.mesh(3))


# -- the painted block -------------------------------------------------------------------

BASE = "seed cube\r\nlabel A #ff0000\r\nlabel B #00ff00\r\npaint A\r\n"


def test_the_block_keeps_the_rest_of_the_file_and_its_line_endings() -> None:
    once = with_painted_paths(BASE, 2, ["3/top/sides.1", "3/top"], "B", "cube (6 faces)")
    assert once.startswith(BASE) and "\n" not in once.replace("\r\n", "")
    assert "paint B at 2 on 3/{top, top/sides.1}\r\n" in once
    assert painted_paths(once) == {(2, "3/top"): "B", (2, "3/top/sides.1"): "B"}
    seeded = with_painted_faces(once + "rule A -> extrude\r\n", [1], "B", "cube (6 faces)")
    assert painted_faces(seeded) == {1: "B"} and len(painted_paths(seeded)) == 2
    assert seeded.endswith("# <<< end of painted faces\r\nrule A -> extrude\r\n")
    moved = with_painted_paths(seeded, 2, ["3/top"], "A", "cube (6 faces)")
    assert painted_paths(moved) == {(2, "3/top"): "A", (2, "3/top/sides.1"): "B"}
    final = with_painted_paths(moved, "final", ["0/child.2"], "A", "cube (6 faces)")
    assert painted_paths(final)[("final", "0/child.2")] == "A"
    cleared = with_painted_paths(final, 2, ["3/top", "3/top/sides.1"], None, "cube")
    cleared = with_painted_paths(cleared, "final", ["0/child.2"], None, "cube")
    cleared = with_painted_faces(cleared, [1], None, "cube")
    assert cleared == BASE + "\r\nrule A -> extrude\r\n"


def test_a_big_selection_stays_small_and_short_lined() -> None:
    """20,000 faces of one generation (what a page selection may be): well under the
    compiler's 1 MiB, no line much past 96 characters, read back the same."""
    rng = np.random.default_rng(1)
    every = [
        f"{s}/{a}/{b}/{c}"
        for s in range(6)
        for a in ("top", "sides", "sides.1", "sides.2", "sides.3")
        for b in ("top", "sides", "sides.1", "sides.2", "sides.3")
        for c in ("top", *(f"sides.{i}" for i in range(1, 200)))
    ]
    chosen = [every[k] for k in rng.choice(len(every), 20_000, replace=False)]
    text = with_painted_paths(BASE, 3, chosen, "B", "cube")
    assert len(text.encode()) < 400_000
    assert max(len(line) for line in text.splitlines()) <= 100
    assert set(painted_paths(text)) == {(3, p) for p in chosen}


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([0, 1, 2, "final"]),
            st.lists(
                st.sampled_from(["0/top", "1/top", "0/sides.2", "3", "2/top/top"]), max_size=4
            ),
            st.sampled_from(["A", "B", None]),
        ),
        max_size=8,
    )
)
def test_painted_paths_is_the_last_word_of_each_path(steps: list) -> None:
    """After any sequence of paints and unpaints, the block holds each path's last label."""
    text = BASE
    expected: dict = {}
    for generation, paths, label in steps:
        text = with_painted_paths(text, generation, paths, label, "cube")
        for p in paths:
            expected.pop((generation, p), None)
            if label is not None:
                expected[(generation, p)] = label
    assert painted_paths(text) == expected
    assert text.startswith(BASE)


@pytest.mark.parametrize(
    ("generation", "paths", "label", "match"),
    [
        (-1, ["3"], "B", "generation -1"),
        ("3", ["3"], "B", "generation '3'"),
        (True, ["3"], "B", "generation True"),
        (1, ["top/3"], "B", "not a face's path"),
        (1, ["3//x"], "B", "not a face's path"),
        (1, ["0-2147483647/top"], "B", "not a face's path"),  # one face each: no ranges
        (1, ["3/top.2147483648"], "B", "not a face's path"),
        (1, [3], "B", "not a face's path"),
        (1, ["3/top"] * 1_000_001, "B", "more than 1,000,000 paths"),
        (1, ["3"], "B\nrule B -> x", "not a label"),
    ],
)
def test_hostile_requests_are_refused(generation, paths, label, match) -> None:
    with pytest.raises(ValueError, match=match):
        with_painted_paths(BASE, generation, paths, label, "cube")


def test_the_repainted_example_grows_and_roofs_where_its_paths_say() -> None:
    """examples/repainted.flsys: the two sides repainted Tower at generation 1 grow towers
    of their own, and the three caps its last paint line names are Roof; no line misses."""
    run = prepare(EXAMPLES / "repainted.flsys")
    mesh = run.built()
    assert run.warnings() == []
    roof = mesh.labels.names.index("Roof")
    assert int((mesh.face_label == roof).sum()) == 3
    kept = Kept()
    kept.result(run)
    roofs = np.flatnonzero(kept.mesh(3).face_label == roof)
    assert sorted(face_paths(run, kept, 3, roofs)) == [  # `.0` is written as nothing
        "5/sides.2/top/top",
        "5/sides/top/top",
        "5/top/top/top",
    ]
