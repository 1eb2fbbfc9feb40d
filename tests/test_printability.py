"""The printability report and its command line: exact findings on the defect set, none on
clean controls, `--strict` exit codes, provenance in messages, units, `fuzz`, and random
clamped programs whose outputs are checked."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from printability_defects import DEFECTS, DENT, UNPRINTABLE, clean_controls
from reference_intersections import reference_pairs

from facelsys.base.errors import FacelsysError
from facelsys.cli import main
from facelsys.core.intersect import default_tolerance, self_intersections
from facelsys.core.printability import printability
from facelsys.core.triangulate import triangulate
from facelsys.core.validate import validate
from facelsys.driver import compile_program
from facelsys.io import save_mesh
from facelsys.runtime.interpreter import Interpreter

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", sorted(UNPRINTABLE))
def test_each_defect_gives_exactly_its_findings(name):
    case = UNPRINTABLE[name]()
    assert validate(case.mesh).ok
    report = printability(case.mesh, case.min_feature)
    assert {f.check: set(f.faces.tolist()) for f in report.findings} == case.findings


@pytest.mark.parametrize("name", sorted(set(clean_controls()) - {"twisted_towers"}))
def test_clean_controls_are_printable(name):
    mesh = clean_controls()[name]
    report = printability(mesh)
    findings = {f.check for f in report.findings}
    # Catmull-Clark smoothing bends quads; every other control is flat-faced.
    assert findings == ({"non_planar"} if name == "catmull_clark" else set())


@pytest.mark.parametrize("name", ["poke_through", "flat_contact"])  # valid 2-manifolds
def test_validate_strict_fails_on_the_defects(tmp_path: Path, capsys, name):
    path = tmp_path / f"{name}.ply"
    save_mesh(DEFECTS[name]().mesh, path)
    code, _, err = run(capsys, "validate", str(path))
    assert code == 0 and "warning: not printable" in err and "intersect or touch" in err
    code, _, err = run(capsys, "validate", str(path), "--strict")
    assert code == 1 and "error: not printable" in err


def test_validate_strict_passes_clean_meshes_and_reports_json(tmp_path: Path, capsys):
    path = tmp_path / "spikes.ply"
    save_mesh(clean_controls()["spikes"], path)
    code, out, err = run(capsys, "validate", str(path), "--strict")
    assert code == 0 and err == "" and "printable" in out
    code, out, _ = run(capsys, "validate", str(path), "--json", "--min-feature", "0.01")
    report = json.loads(out)["printability"]
    assert report["printable"] is True and report["min_feature"] == 0.01


def test_thin_walls_and_units_on_stats(tmp_path: Path, capsys):
    path = tmp_path / "slab.ply"
    save_mesh(UNPRINTABLE["thin_slab"]().mesh, path)
    code, out, err = run(capsys, "stats", str(path), "--min-feature", "0.1", "--units", "cm")
    assert code == 0 and "printable   no" in out
    assert "walls thinner than 0.1 cm (1 mm)" in err and "thinnest 0.05 cm (0.5 mm)" in err
    code, out, _ = run(capsys, "stats", str(path), "--json", "--min-feature", "0.1", "--strict")
    checks = [f["check"] for f in json.loads(out)["printability"]["findings"]]
    assert code == 1 and sorted(checks) == ["short_edge", "thin_wall"]


def test_run_names_the_rule_and_generation_and_strict_writes_nothing(tmp_path: Path, capsys):
    rules = tmp_path / "dent.flsys"
    rules.write_text(DENT.format(high=2))
    out_file = tmp_path / "dent.ply"
    code, _, err = run(capsys, "run", str(rules), "-D", "d=1.5", "-o", str(out_file), "-q")
    assert code == 0 and out_file.exists()
    assert "4 pairs of faces intersect" in err and "dent.flsys:9 (generation 2)" in err
    strict = tmp_path / "strict.ply"
    code, _, err = run(capsys, "run", str(rules), "-D", "d=1.5", "-o", str(strict), "--strict")
    assert code == 1 and "nothing written" in err and not strict.exists()
    args = ("run", str(rules), "-D", "d=1.5", "-o", str(strict), "--strict", "--json")
    code, out, _ = run(capsys, *args)  # what was found reaches a tool too
    answer = json.loads(out)
    assert code == 1 and answer["ok"] is False and not strict.exists()
    assert answer["printability"]["findings"][0]["check"] == "self_intersection"
    code, out, _ = run(capsys, "run", str(rules), "-o", str(strict), "--json")
    assert code == 0 and json.loads(out)["printability"]["printable"] is True


def test_3mf_records_the_unit(tmp_path: Path, capsys):
    rules = tmp_path / "dent.flsys"
    rules.write_text(DENT.format(high=2))
    for units, name in (("mm", "millimeter"), ("in", "inch")):
        target = tmp_path / f"dent-{units}.3mf"
        assert run(capsys, "run", str(rules), "-o", str(target), "--units", units, "-q")[0] == 0
        model = zipfile.ZipFile(target).read("3D/3dmodel.model").decode()
        assert f'unit="{name}"' in model


def test_fuzz_finds_the_breaking_depth_and_its_command_fails(tmp_path: Path, capsys):
    rules = tmp_path / "deep.flsys"
    rules.write_text(DENT.format(high=2))
    code, out, _ = run(capsys, "fuzz", str(rules), "--examples", "30")
    assert code == 1 and "intersect or touch" in out
    command = out.strip().splitlines()[-1].split()
    assert command[:3] == ["facelsys", "run", str(rules)]
    d = float(command[command.index("-D") + 1].split("=")[1])
    assert 1.0 <= d <= 2.0 and command[command.index("-n") + 1] == "2"
    target = tmp_path / "fuzz-case.ply"
    argv = [*command[1:-1], str(target)]
    assert run(capsys, *argv)[0] == 1 and not target.exists()


def test_fuzz_passes_a_safe_range(tmp_path: Path, capsys):
    rules = tmp_path / "shallow.flsys"
    rules.write_text(DENT.format(high=0.8))
    code, out, _ = run(capsys, "fuzz", str(rules), "--examples", "15")
    assert code == 0 and out.strip() == "no failure in 15 examples"


@st.composite
def clamped_programs(draw) -> str:
    """A small rule file: a seed, one or two rules of random extrusions (inward ones
    included), every one clamped."""
    seed = draw(st.sampled_from(["cube", "tetrahedron", "prism(5)", "octahedron"]))
    lines = [f"seed {seed}", "label A #c0c0c0", "label B #e03c28", "paint A"]
    for label, other in (("A", "B"), ("B", "A"))[: draw(st.integers(1, 2))]:
        op = draw(st.sampled_from(["extrude", "stellate", "octahedral"]))
        height = draw(st.floats(-2.5, 1.0).filter(lambda h: abs(h) > 0.05))
        extra = f", scale: {draw(st.floats(0.3, 0.9)):.3f}" if op == "extrude" else ""
        lines.append(
            f"rule {label} -> {op}(height: {height:.3f} * size{extra}, clamp: true) "
            f"{{ sides: {other} }}"
        )
    return "\n".join(lines) + "\n"


@settings(max_examples=25, deadline=None)
@given(clamped_programs(), st.integers(1, 2))
def test_random_clamped_programs_stay_valid_and_embedded(tmp_path_factory, text, generations):
    path = tmp_path_factory.mktemp("programs") / "random.flsys"
    path.write_text(text)
    program = compile_program(path).program
    interpreter = Interpreter(program)
    try:
        mesh = interpreter.run(interpreter.start(path.parent), generations)
    except FacelsysError as error:  # a clamped face with no clear height is named, not kept
        assert "clamp:" in str(error)
        return
    assert validate(mesh).ok
    assert len(self_intersections(mesh)) == 0
    if mesh.n_faces <= 400:
        triangles, _ = triangulate(mesh)
        tol = default_tolerance(mesh.vertices)
        assert reference_pairs(mesh.vertices, triangles, tol) == set()
    assert np.isfinite(mesh.vertices).all()


def test_a_report_too_big_for_memory_is_skipped_and_said(tmp_path: Path, capsys, monkeypatch):
    """The memory gate estimates what the report asked for takes: finding every pair
    (validate) more than a verdict (--strict) or the bounded report."""
    import facelsys.printable

    path = tmp_path / "cube.ply"
    save_mesh(clean_controls()["cube"], path)
    every, bounded = (facelsys.printable.report_bytes(12, flag) for flag in (True, False))
    assert every > bounded
    # free memory between the two: the verdict fits, every pair does not
    monkeypatch.setattr(facelsys.printable, "available_bytes", lambda: (every + bounded) / 1.6)
    code, _, err = run(capsys, "validate", str(path))
    assert code == 0 and "warning: printability report skipped" in err
    code, _, err = run(capsys, "validate", str(path), "--strict")
    assert code == 0 and "skipped" not in err
    monkeypatch.setattr(facelsys.printable, "available_bytes", lambda: bounded)
    code, _, err = run(capsys, "validate", str(path), "--strict")
    assert code == 1 and "error: printability report skipped" in err


def test_run_and_stats_check_big_meshes_only_when_asked(tmp_path: Path, capsys, monkeypatch):
    """Over AUTO_TRIANGLES, `run` and `stats` say they skipped the report; --printability
    and --strict check anyway; `validate` always checks."""
    import facelsys.printable

    monkeypatch.setattr(facelsys.printable, "AUTO_TRIANGLES", 10)
    rules = tmp_path / "dent.flsys"
    rules.write_text(DENT.format(high=2))
    out_file = tmp_path / "dent.ply"
    code, _, err = run(capsys, "run", str(rules), "-D", "d=1.5", "-o", str(out_file), "-q")
    assert code == 0 and "printability not checked" in err and "intersect" not in err
    code, _, err = run(
        capsys, "run", str(rules), "-D", "d=1.5", "-o", str(out_file), "--printability"
    )
    assert code == 0 and "4 pairs of faces intersect" in err
    code, _, err = run(capsys, "stats", str(out_file))
    assert code == 0 and "printability not checked" in err
    code, _, err = run(capsys, "validate", str(out_file))
    assert code == 0 and "4 pairs of faces intersect" in err


def test_bent_faces_are_a_note_unless_strict(tmp_path: Path, capsys):
    """Non-planar faces print (as a triangulation) and every smoothed result has them: a
    note, exit 0; --strict makes them an error like any finding."""
    from printability_defects import twisted_tower

    path = tmp_path / "twisted.ply"
    save_mesh(twisted_tower().mesh, path)
    code, _, err = run(capsys, "validate", str(path))
    assert code == 0 and "note: " in err and "not planar" in err and "warning" not in err
    code, _, err = run(capsys, "validate", str(path), "--strict")
    assert code == 1 and "error: not printable: " in err and "not planar" in err


def test_the_carved_ball_example_needs_its_clamp(tmp_path: Path, capsys):
    """examples/carved-ball.flsys: with clamp: true the deep dents pass --strict; the same
    file without it is not even a valid solid."""
    example = Path(__file__).parents[1] / "examples" / "carved-ball.flsys"
    code, _, err = run(capsys, "run", str(example), "-o", str(tmp_path / "ball.ply"), "--strict")
    assert code == 0, err
    unclamped = tmp_path / "unclamped.flsys"
    unclamped.write_text(example.read_text().replace(", clamp: true", ""))
    code, _, err = run(capsys, "run", str(unclamped), "-o", str(tmp_path / "bad.ply"))
    assert code == 1 and not (tmp_path / "bad.ply").exists()


def test_a_note_alone_leaves_the_mesh_printable(tmp_path: Path, capsys):
    """Bent faces (every smoothed result has them) are a note, not a warning: `stats` and
    `--json` say printable; only --strict refuses them."""
    path = tmp_path / "smooth.ply"
    save_mesh(clean_controls()["catmull_clark"], path)
    code, out, err = run(capsys, "stats", str(path))
    assert code == 0 and "printable   yes (1 note: see above)" in out
    assert "note: " in err and "warning" not in err
    code, out, _ = run(capsys, "stats", str(path), "--json")
    report = json.loads(out)["printability"]
    assert report["printable"] is True and report["notes"] == 1
    assert [f["kind"] for f in report["findings"]] == ["note"]
    code, out, _ = run(capsys, "validate", str(path))
    assert code == 0 and "printable: no self-intersection, float32-safe (1 note)" in out
    code, _, err = run(capsys, "stats", str(path), "--strict")
    assert code == 1 and "error: not printable" in err


def test_menger_example_is_printable_with_its_note(tmp_path: Path, capsys):
    out_file = tmp_path / "menger.ply"
    code, out, err = run(
        capsys, "run", str(EXAMPLES / "menger.flsys"), "-o", str(out_file), "-q", "--json"
    )
    report = json.loads(out)["printability"]
    assert code == 0 and report["printable"] is True and "warning" not in err
    assert [f["check"] for f in report["findings"]] == ["non_planar"]


def test_stats_of_a_3mf_measures_in_the_unit_it_records(tmp_path: Path, capsys):
    """A 3MF written in cm read back as mm made every length 10x off."""
    rules = tmp_path / "dent.flsys"
    rules.write_text(DENT.format(high=2))
    target = tmp_path / "dent-cm.3mf"
    assert run(capsys, "run", str(rules), "-o", str(target), "--units", "cm", "-q")[0] == 0
    code, out, _ = run(capsys, "stats", str(target), "--json", "--min-feature", "0.01")
    assert code == 0 and json.loads(out)["printability"]["units"] == "cm"
    code, out, _ = run(capsys, "validate", str(target), "--json", "--units", "in")
    assert json.loads(out)["printability"]["units"] == "in"  # the flag still wins
    plain = tmp_path / "dent.ply"
    assert run(capsys, "run", str(rules), "-o", str(plain), "-q")[0] == 0
    code, out, _ = run(capsys, "stats", str(plain), "--json")
    assert json.loads(out)["printability"]["units"] == "mm"
