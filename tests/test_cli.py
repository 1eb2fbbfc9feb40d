"""The command line as a user meets it: outputs, messages and exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.core.seeds import SEEDS
from facelsys.io import load_mesh

CATALOGUE = default_catalogue()


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", sorted(SEEDS))
def test_every_seed_writes_a_valid_file(tmp_path: Path, capsys, name: str) -> None:
    target = tmp_path / f"{name}.ply"
    code, out, _ = run(capsys, "seed", name, "-o", str(target))
    assert code == 0 and "wrote" in out
    code, out, _ = run(capsys, "validate", str(target))
    assert code == 0 and "valid closed 2-manifold" in out


def test_seed_parameters_and_bad_seed(tmp_path: Path, capsys) -> None:
    code, _, _ = run(capsys, "seed", "prism", "7", "-o", str(tmp_path / "p.obj"))
    assert code == 0
    assert load_mesh(tmp_path / "p.obj").n_faces == 9
    code, _, err = run(capsys, "seed", "prism", "2", "-o", str(tmp_path / "q.obj"))
    assert code == 2 and "n >= 3" in err
    assert not (tmp_path / "q.obj").exists()
    code, _, err = run(capsys, "seed", "sphere", "-o", str(tmp_path / "s.obj"))
    assert code == 2 and "unknown seed 'sphere'" in err
    code, _, _ = run(capsys, "seed", "prism(7)", "-o", str(tmp_path / "p7.obj"))
    assert code == 0 and load_mesh(tmp_path / "p7.obj").n_faces == 9


def test_validate_exit_codes(tmp_path: Path, capsys) -> None:
    open_mesh = tmp_path / "open.obj"
    open_mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, out, _ = run(capsys, "validate", str(open_mesh))
    assert code == 1 and "boundary edges" in out
    code, out, _ = run(capsys, "validate", "--json", str(open_mesh))
    report = json.loads(out)
    assert code == 1 and report["ok"] is False
    code, _, err = run(capsys, "validate", str(tmp_path / "missing.obj"))
    assert code == 2 and "missing.obj" in err
    garbage = tmp_path / "bad.ply"
    garbage.write_text("not a ply file\n")
    code, _, err = run(capsys, "validate", str(garbage))
    assert code == 2 and "bad.ply" in err


def test_stats_text_and_json(tmp_path: Path, capsys) -> None:
    target = tmp_path / "torus.obj"
    run(capsys, "seed", "torus", "12", "6", "-o", str(target))
    code, out, _ = run(capsys, "stats", str(target))
    assert code == 0 and "genus 1" in out and "V E F       72 144 72" in out
    code, out, _ = run(capsys, "stats", "--json", str(target))
    stats = json.loads(out)
    assert stats["genus"] == 1 and stats["faces_per_degree"] == {"4": 72}
    assert stats["euler_characteristic"] == 0


def test_apply_labels_roles_with_modulus(tmp_path: Path, capsys) -> None:
    cube, out_file = tmp_path / "cube.obj", tmp_path / "spiky.obj"
    run(capsys, "seed", "cube", "-o", str(cube))
    code, _, _ = run(
        capsys,
        "apply",
        "extrude",
        str(cube),
        "-o",
        str(out_file),
        "-p",
        "height=0.4",
        "-r",
        "top=Spike",
        "-r",
        "sides=RimA,RimB",
    )
    assert code == 0
    mesh = load_mesh(out_file)
    assert mesh.label_counts() == {"Spike": 6, "RimA": 12, "RimB": 12}
    # Only one label's faces.
    code, _, _ = run(
        capsys,
        "apply",
        "stellate",
        str(out_file),
        "-l",
        "Spike",
        "-o",
        str(out_file),
        "-r",
        "sides=Tip",
    )
    assert code == 0
    assert load_mesh(out_file).label_counts()["Tip"] == 24


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["apply", "extrud"], "did you mean 'extrude'"),
        (["apply", "extrude", "-p", "hieght=1"], "did you mean 'height'"),
        (["apply", "extrude", "-p", "height=tall"], "not a number"),
        (["apply", "extrude", "-p", "scale=0"], "outside its range"),
        (["apply", "extrude", "-l", "Nope"], "has no label 'Nope'"),
        (["apply", "extrude", "-r", "sides"], "NAME=VALUE"),
    ],
)
def test_apply_bad_input_exits_2_and_writes_nothing(tmp_path: Path, capsys, argv, fragment) -> None:
    cube, target = tmp_path / "cube.obj", tmp_path / "out.obj"
    run(capsys, "seed", "cube", "-o", str(cube))
    operator, *rest = argv[1:]
    code, _, err = run(capsys, "apply", operator, str(cube), "-o", str(target), *rest)
    assert code == 2
    assert fragment in err
    assert not target.exists()


def test_ops_lists_every_operator(capsys) -> None:
    from facelsys.ops import OPERATORS

    code, out, _ = run(capsys, "ops")
    assert code == 0
    for name in OPERATORS:
        assert f"{name}:" in out


def test_console_script_help() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "facelsys.cli", "--help"], capture_output=True, text=True
    )
    assert done.returncode == 0
    for command in ("seed", "validate", "stats", "apply", "ops"):
        assert command in done.stdout


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_run_writes_a_valid_mesh_and_is_reproducible(tmp_path: Path, capsys) -> None:
    first, second = tmp_path / "a.ply", tmp_path / "b.ply"
    for target in (first, second):
        code, out, _ = run(capsys, "run", str(EXAMPLES / "rubble.flsys"), "-o", str(target))
        assert code == 0 and "wrote" in out
    assert first.read_bytes() == second.read_bytes()
    code, _, _ = run(
        capsys, "run", str(EXAMPLES / "rubble.flsys"), "--seed", "5", "-o", str(second)
    )
    assert code == 0 and first.read_bytes() != second.read_bytes()
    assert validate_file(first)


def validate_file(path: Path) -> bool:
    from facelsys.core.validate import validate

    return validate(load_mesh(path, validate=False)).ok


def test_run_generations_params_and_budget(tmp_path: Path, capsys) -> None:
    target = tmp_path / "spiky.obj"
    spiky = str(EXAMPLES / "spiky-cube.flsys")
    code, _, _ = run(capsys, "run", spiky, "-n", "1", "-D", "h=1.5", "-o", str(target))
    assert code == 0 and load_mesh(target).n_faces == 30
    code, _, err = run(capsys, "run", spiky, "-D", "h=9", "-o", str(target))
    assert code == 2 and "outside the param's range" in err
    code, _, err = run(
        capsys, "run", spiky, "-n", "9", "--max-faces", "100000", "-o", str(tmp_path / "big.obj")
    )
    assert code == 2 and "over the budget" in err and "generation" in err
    assert not (tmp_path / "big.obj").exists()


def test_run_and_check_report_located_errors(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.flsys"
    bad.write_text("seed cube\nlabel A\nrule A -> extrud(height: 1)\n")
    for command in ("run", "check"):
        extra = ["-o", str(tmp_path / "x.obj")] if command == "run" else []
        code, _, err = run(capsys, command, str(bad), *extra)
        assert code == 2
        assert f"{bad}:3:11: error: unknown operator 'extrud'" in err
        assert "did you mean 'extrude'?" in err
    code, out, _ = run(capsys, "check", "--json", str(bad))
    assert code == 2 and json.loads(out)["diagnostics"][0]["span"]["line"] == 3
    assert not (tmp_path / "x.obj").exists()


def test_check_predict_and_compile_ir(capsys) -> None:
    code, out, _ = run(capsys, "check", "--predict", str(EXAMPLES / "spiky-cube.flsys"))
    assert code == 0 and "exact" in out and "gen" in out
    code, out, _ = run(capsys, "compile", "--ir", str(EXAMPLES / "spiky-cube.flsys"))
    assert code == 0 and out.startswith("seed cube")
    code, out, _ = run(capsys, "compile", "--ir", "--json", str(EXAMPLES / "spire.flsys"))
    assert code == 0 and json.loads(out)["node"] == "Program"


def test_family_writes_each_generation_and_a_summary(tmp_path: Path, capsys) -> None:
    out = tmp_path / "family"
    code, _, _ = run(
        capsys, "family", str(EXAMPLES / "spiky-cube.flsys"), "--gens", "0..2", "-o", str(out)
    )
    assert code == 0
    summary = json.loads((out / "family.json").read_text())
    faces = [row["faces"] for row in summary["generations"]]
    assert faces == [6, 30, 6 * 4 + 12 * 5 + 12]  # spikes, inset RimA, kept RimB
    for row in summary["generations"]:
        assert load_mesh(out / row["file"]).n_faces == row["faces"]
    # The last generation of a family is the mesh `run` makes.
    single = tmp_path / "two.ply"
    run(capsys, "run", str(EXAMPLES / "spiky-cube.flsys"), "-n", "2", "-o", str(single))
    assert load_mesh(single).n_faces == faces[-1]


def test_explain_walks_back_to_the_seed(capsys) -> None:
    code, out, _ = run(capsys, "explain", str(EXAMPLES / "spire.flsys"), "--face", "36")
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "face 36 (Spire)"
    assert "stellate, role sides" in lines[1] and "Tier(4)" in lines[1]
    assert lines[-1].startswith("  <- seed face")
    assert sum("extrude, role top" in line for line in lines) == 4
    code, _, err = run(capsys, "explain", str(EXAMPLES / "spire.flsys"), "--face", "999")
    assert code == 2 and "not in the mesh" in err
    code, out, _ = run(capsys, "explain", str(EXAMPLES / "spire.flsys"), "--face", "36", "--json")
    assert code == 0 and json.loads(out)["chain"] == lines


def test_explain_walks_back_through_schemes_and_finally_steps(capsys, tmp_path: Path) -> None:
    """Scheme steps are links of the chain too, and face K is face K of what `run` writes,
    the `finally` steps included."""
    menger = EXAMPLES / "menger.flsys"
    out = tmp_path / "menger.ply"
    assert run(capsys, "run", str(menger), "-o", str(out), "-q")[0] == 0
    last = load_mesh(out).n_faces - 1
    code, text, _ = run(capsys, "explain", str(menger), "--face", str(last))
    assert code == 0
    lines = text.splitlines()
    assert "in the finally steps by the scheme catmull_clark at" in lines[1]
    assert sum("by the scheme checkerboard at" in line for line in lines) == 2
    seed = int(lines[-1].rsplit(" ", 1)[1])
    assert 0 <= seed < 6  # a cube's face, where the scheme steps were skipped before


def test_invalid_result_names_rule_and_generation(tmp_path: Path, capsys) -> None:
    program = tmp_path / "flat.flsys"
    program.write_text(
        "seed cube\nlabel A\nlabel B\npaint A\nrule A -> extrude(height: 0, scale: 1) { top: B }\n"
    )
    target = tmp_path / "flat.ply"
    code, _, err = run(capsys, "run", str(program), "--debug", "-o", str(target))
    assert code == 1
    assert "generation 1 is not a valid mesh" in err and f"{program}:5" in err
    assert "zero_area" in err and not target.exists()


def test_failed_family_and_run_json(tmp_path: Path, capsys) -> None:
    program = tmp_path / "flat.flsys"
    program.write_text(
        "seed cube\ngenerations 2\nlabel A\nlabel B\npaint A\n"
        "rule A -> extrude(height: 0, scale: 1) { top: B }\n"
    )
    out = tmp_path / "family"
    code, _, err = run(capsys, "family", str(program), "--gens", "0..2", "-o", str(out))
    assert code == 1 and "nothing written" in err
    assert list(out.iterdir()) == []  # generation 0 was written, then taken back
    code, text, _ = run(
        capsys, "run", str(EXAMPLES / "spire.flsys"), "--json", "-o", str(tmp_path / "s.ply")
    )
    result = json.loads(text)
    assert code == 0 and result["ok"] and result["faces"] == 37
    code, text, _ = run(capsys, "run", str(program), "--json", "-o", str(tmp_path / "f.ply"))
    assert code == 1 and json.loads(text)["ok"] is False
    code, _, err = run(
        capsys, "render", str(EXAMPLES / "spire.flsys"), "-o", str(tmp_path / "s.jpg")
    )
    assert code == 2 and "PNG" in err


def test_nested_operator_needs_no_brackets_and_operator_names_get_a_hint(tmp_path: Path) -> None:
    from facelsys.compiler import CompileError, compile_source

    ok = compile_source(
        "seed cube\nlabel A\nlabel Tip\npaint A\n"
        "rule A -> extrude { top: stellate { sides: Tip } }\n",
        catalogue=CATALOGUE,
    )
    assert ok.program.rules[0].alternatives[0].apply.outputs[0][1].operator == "stellate"
    with pytest.raises(CompileError) as caught:
        compile_source(
            "seed cube\nlabel A\npaint A\nrule A -> extrude { top: stellate }\n",
            catalogue=CATALOGUE,
        )
    assert "is an operator: write stellate()" in caught.value.errors[0].hint
