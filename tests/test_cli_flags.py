"""Flags every command shares, taken the same way by all: -q/--quiet; and a param value so
large that the positions it gives overflow, refused at the rule that placed them without a
numpy warning before the error."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import facelsys
from facelsys.cli import main
from facelsys.cli.parser import COMMANDS

# The commands that list what facelsys has (no file read, nothing to be quiet about).
LISTINGS = {"seeds", "ops"}

# h has no declared range: -D h=1e308 reaches the rule, and its extrusion places vertices at
# 1e308, where every length and area overflows.
FREE = """\
seed cube
generations 1
label Body
label Top
param h = 0.6
rule Body -> extrude(height: h * size, scale: 0.5) { top: Top, sides: Body }
rule Top -> inset(scale: 0.7) { top: Body }
"""


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    rules = tmp_path / "free.flsys"
    rules.write_text(FREE)
    bounded = tmp_path / "plain.flsys"  # what fuzz finds no failure in
    bounded.write_text("seed cube\nlabel A\nparam h = 0.3 in 0.1 .. 0.4\n")
    cube = tmp_path / "cube.ply"
    facelsys.save_mesh(facelsys.make_seed("cube"), cube)
    return {"rules": rules, "bounded": bounded, "mesh": cube, "out": tmp_path}


def test_every_command_that_reads_or_writes_a_file_takes_quiet(files, capsys) -> None:
    rules, mesh, out = str(files["rules"]), str(files["mesh"]), files["out"]
    words = {
        "seed": ["cube", "-o", str(out / "s.ply")],
        "validate": [mesh],
        "apply": ["extrude", mesh, "-o", str(out / "a.ply")],
        "check": [rules],
        "run": [rules, "-o", str(out / "r.ply")],
        "family": [rules, "--gens", "0..1", "-o", str(out / "family")],
        "explain": [rules, "--face", "0"],
        "render": [rules, "-o", str(out / "r.png"), "--size", "64x48"],
        "view": [rules, "-o", str(out / "v.html")],
        "watch": None,  # serves until Ctrl-C: its parse is checked below
        "compile": [rules],
        "fuzz": [str(files["bounded"]), "--examples", "2"],
        "sweep": [rules, "-o", str(out / "sweep"), "--gens", "1", "--stats-only"],
        "stats": [mesh],
    }
    assert set(words) == set(COMMANDS) - LISTINGS  # a new command says how it is quiet
    for long in ("-q", "--quiet"):
        parsed = facelsys.cli.build_parser(["watch"]).parse_args(["watch", rules, long])
        assert parsed.quiet
    for command, rest in words.items():
        if rest is None:
            continue
        capsys.readouterr()
        assert main([command, *rest, "-q"]) == 0, (command, capsys.readouterr().err)
        printed = capsys.readouterr()
        if command in ("explain", "compile"):  # what was asked for is the output
            assert printed.out, command
        else:
            assert printed.out == "", (command, printed.out)
        assert printed.err == "", (command, printed.err)


def test_quiet_stats_and_validate_answer_by_exit_code(files, capsys) -> None:
    broken = files["out"] / "open.obj"
    broken.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    for command in ("stats", "validate"):
        code = main([command, str(broken), "-q"])
        assert capsys.readouterr().out == ""
        assert code == (1 if command == "validate" else 0)  # stats reports, validate judges


@pytest.mark.filterwarnings("error")  # a numpy RuntimeWarning fails the test
def test_overflowing_positions_are_a_located_error_without_warnings(files, capsys) -> None:
    out = files["out"] / "far.ply"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(["run", str(files["rules"]), "-D", "h=1e308", "-o", str(out), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.startswith(f"facelsys: error: rule at {files['rules']}:6 (generation 1): extrude")
    assert "too far out to measure" in err and err.count("\n") == 1


def test_overflow_in_a_sweep_is_its_row_without_warnings(files) -> None:
    """Pool workers print to the terminal the client has: nothing there but the summary."""
    folder = files["out"] / "sweep"
    words = [sys.executable, "-m", "facelsys", "sweep", "free.flsys", "-o", "sweep"]
    done = subprocess.run(
        [*words, "-D", "h=0.5,1e308", "--gens", "1", "--stats-only", "-j", "1"],
        capture_output=True,
        text=True,
        cwd=files["out"],
        timeout=120,
    )
    assert done.returncode == 0 and done.stderr.count("Warning") == 0, done.stderr
    import pyarrow.parquet as pq  # the sweep's own dependency

    rows = {r["param_h"]: r for r in pq.read_table(folder / "results.parquet").to_pylist()}
    assert rows[0.5]["status"] == "ok"
    assert rows[1e308]["error"].startswith("rule at free.flsys:6 (generation 1): extrude")
