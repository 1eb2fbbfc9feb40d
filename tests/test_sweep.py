"""`facelsys sweep`: every case as `facelsys run` makes it (numbers and mesh bytes), on the
process pool and on a Dask LocalCluster; resume; failing and over-budget cases recorded;
Ctrl-C (a real SIGINT to a subprocess) leaving a consistent table a second run completes;
hostile flags refused with exit 2 before anything is written; the two table files agreeing;
the gallery escaped and sortable (in Chromium); the engine surviving a worker that dies.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from html.parser import HTMLParser
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from browser import chromium
from children import default_signals
from printability_defects import DENT

from facelsys.cli import main
from facelsys.cli.meshes import mesh_stats
from facelsys.driver import compile_program
from facelsys.io import load_mesh
from facelsys.sweep.cases import Grid, parse_axis, parse_counts
from facelsys.sweep.engine import Crashed, Engine, run_tasks
from facelsys.sweep.gallery import write_gallery
from facelsys.sweep.runner import Tally, _progress_text
from facelsys.sweep.table import columns, read_csv

# sqrt(h - gen): a run error in the generation where gen passes h, so which cases fail
# depends on the case's values.
PROGRAM = """\
seed cube
generations 2
random 3

label Body #c8c8c8
label Top #e03c28

paint Body

param h = 1.5 in 0 .. 3
param s = 0.5 in 0.2 .. 0.8

rule Body -> extrude(height: sqrt(h - gen) * size, scale: s) { top: Top, sides: Body }
rule Top -> inset(scale: 0.7) { top: Body }
"""
# the same program importing its second rule from a library one folder up (a bundle's case)
MAIN = PROGRAM.replace(
    "rule Top -> inset(scale: 0.7) { top: Body }\n", 'import "../lib/top.flsys"\n'
)
LIBRARY = "rule Top -> inset(scale: 0.7) { top: Body }\n"
SCHEMA_PARAMS = ["h", "s"]
# a larger program: 9 generations take seconds (a case for timeouts)
SPIKY = Path(__file__).resolve().parent.parent / "examples" / "spiky-cube.flsys"
VARYING = {"seconds", "peak_memory_bytes", "worker"}  # what differs between two runs of a case


@pytest.fixture
def program(tmp_path: Path) -> Path:
    (tmp_path / "rules").mkdir()
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "top.flsys").write_text(LIBRARY)
    path = tmp_path / "rules" / "t.flsys"
    path.write_text(MAIN)
    return path


def sweep(*words: object) -> int:
    return main(["sweep", *map(str, words), "-q"])


def table(folder: Path) -> list[dict]:
    return pq.read_table(folder / "results.parquet").to_pylist()


def stable(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in VARYING}


def test_cases_match_single_runs(program: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    code = sweep(program, "-o", out, "-D", "h=1.2,2.5", "--seeds", "1,2", "--gens", "1..2")
    assert code == 0
    rows = table(out)
    assert len(rows) == 8
    statuses = {(r["param_h"], r["generations"]): r["status"] for r in rows}
    assert statuses == {(1.2, 1): "ok", (1.2, 2): "error", (2.5, 1): "ok", (2.5, 2): "ok"}
    for row in rows:
        if row["status"] != "ok":
            assert row["error_kind"] == "ExpressionError"
            assert str(program) in row["error"]  # named as the user's file, not a copy
            assert row["mesh"] is None
            continue
        capsys.readouterr()
        single = tmp_path / f"single-{row['case_id']}.ply"
        args = ["run", program, "-o", single, "-q", "--seed", row["seed"]]
        args += ["-n", row["generations"], "-D", f"h={row['param_h']!r}"]
        assert main(list(map(str, args))) == 0
        assert (out / row["mesh"]).read_bytes() == single.read_bytes()
        numbers = mesh_stats(load_mesh(single))
        assert (row["vertices"], row["edges"], row["faces"], row["genus"]) == (
            numbers["vertices"],
            numbers["edges"],
            numbers["faces"],
            numbers["genus"],
        )
        assert row["volume"] == pytest.approx(numbers["volume"])
        assert row["param_s"] == 0.5 and row["valid"]
        checks = {k: v for k, v in row.items() if k.startswith("findings_")}
        assert len(checks) == 5 and all(isinstance(v, int) for v in checks.values()), checks
        # the same printability verdict `run` warned of (walls meeting at generation 2)
        unprintable = "not printable" in capsys.readouterr().err
        assert row["printable"] == ("no" if unprintable else "yes")
        assert (row["findings_self_intersection"] == 1) == unprintable
    # the two table files agree value for value, in the documented schema
    schema = columns(SCHEMA_PARAMS)
    assert list(pq.read_table(out / "results.parquet").schema.names) == list(schema)
    assert read_csv(out / "results.csv", schema) == rows


def test_dask_local_cluster_gives_the_pools_results(program: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    flags = ["-D", "h=2.5", "-D", "s=0.3..0.7:2", "--gens", "1..2", "--no-pictures"]
    assert sweep(program, "-o", tmp_path / "pool", "-j", "2", *flags) == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        address = cluster.scheduler_address
        assert sweep(program, "-o", tmp_path / "dask", "--scheduler", address, *flags) == 0
        workers = {r["worker"] for r in table(tmp_path / "dask")}
    pool, dask = table(tmp_path / "pool"), table(tmp_path / "dask")
    assert len(pool) == 4 and all(r["status"] == "ok" for r in pool)
    assert [stable(r) for r in pool] == [stable(r) for r in dask]
    for row in pool:
        assert (tmp_path / "pool" / row["mesh"]).read_bytes() == (
            tmp_path / "dask" / row["mesh"]
        ).read_bytes()
    assert all(w.split(":")[1] != str(os.getpid()) for w in workers)  # ran on the workers


def test_progress_in_a_log_is_not_a_line_a_case(program: Path, tmp_path: Path, capsys, monkeypatch):
    monkeypatch.setattr("facelsys.progress.PROGRESS_AFTER", 0.0)  # every line shown at once
    monkeypatch.setattr("facelsys.progress.LOG_TICK", 1e9)  # the ticker's later lines never
    flags = ["-D", "h=2.5", "--seeds", "0..29", "--stats-only", "--no-pictures", "-j", "1"]
    assert main(["sweep", str(program), "-o", str(tmp_path / "out"), *flags]) == 0
    counts = [line for line in capsys.readouterr().err.splitlines() if "cases run" in line]
    assert 1 <= len(counts) <= 2  # the ticker's first line, and the final count
    assert counts[-1].startswith("30/30 cases run (0 failed, 0 skipped) (")


def test_no_empty_folders_for_files_not_written(program: Path, tmp_path: Path) -> None:
    assert sweep(program, "-o", tmp_path / "a", "-D", "h=2.5", "--gens", "1", "--stats-only") == 0
    own = ["index.html", "results.csv", "results.parquet", "sweep.json"]
    assert sorted(os.listdir(tmp_path / "a")) == own
    assert sweep(program, "-o", tmp_path / "b", "-D", "h=2.5", "--gens", "1", "--no-pictures") == 0
    assert sorted(os.listdir(tmp_path / "b")) == sorted([*own, "meshes"])


def test_time_left_waits_for_the_pace() -> None:
    assert "left" not in _progress_text(Tally(run=4), 100, 60.0)  # a pool's first batch
    assert "left" not in _progress_text(Tally(run=50), 100, 1.0)  # a second of results
    assert _progress_text(Tally(run=11), 100, 10.0).endswith(", about 89 s left")
    assert "left" not in _progress_text(Tally(run=100), 100, 10.0)


def test_resume_reuses_finished_cases(program: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert sweep(program, "-o", out, "-D", "h=2.5", "--gens", "1", "--no-pictures") == 0
    first = table(out)
    capsys.readouterr()
    words = ["sweep", program, "-o", out, "-D", "h=2.5,2.8", "--gens", "1", "--no-pictures"]
    assert main(list(map(str, words))) == 0
    assert "2 cases run" not in capsys.readouterr().out
    rows = table(out)
    assert len(rows) == 2
    kept = next(r for r in rows if r["case_id"] == first[0]["case_id"])
    assert kept == first[0]  # not run again: its time and worker are the first run's
    # the same flags again: nothing to do
    assert sweep(program, "-o", out, "-D", "h=2.5,2.8", "--gens", "1", "--no-pictures") == 0
    assert table(out) == rows


def test_failing_and_over_budget_cases_are_rows(program: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    code = sweep(program, "-o", out, "-D", "h=0.5,2.9", "--gens", "1..3", "--max-faces", "60")
    assert code == 0
    rows = {(r["param_h"], r["generations"]): r for r in table(out)}
    assert rows[0.5, 1]["status"] == "error"  # sqrt(0.5 - 1)
    over = rows[2.9, 3]
    assert over["status"] == "over budget" and over["error_kind"] == "BudgetError"
    assert "60" in over["error"] and over["faces"] is None  # refused before it was built
    assert rows[2.9, 1]["status"] == "ok"
    # the mesh files are those of the cases that succeeded, nothing else
    written = sorted(p.name for p in (out / "meshes").iterdir())
    assert written == sorted(Path(r["mesh"]).name for r in rows.values() if r["mesh"])


def test_retry_failed_reruns_only_failures(program: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    flags = ["-D", "h=2.9", "--gens", "1..3", "--no-pictures"]
    assert sweep(program, "-o", out, *flags, "--max-faces", "60") == 0
    before = {r["generations"]: r for r in table(out)}
    assert before[3]["status"] == "over budget"
    # a different budget is a different sweep: refused, nothing changed
    assert sweep(program, "-o", out, *flags, "--max-faces", "1000", "--retry-failed") == 2
    assert sweep(program, "-o", out, *flags, "--max-faces", "60", "--retry-failed") == 0
    after = {r["generations"]: r for r in table(out)}
    assert after[1] == before[1]
    assert after[3]["status"] == "over budget" and after[3]["seconds"] != before[3]["seconds"]


def test_a_changed_program_is_not_resumed(program: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert sweep(program, "-o", out, "--gens", "1", "--no-pictures") == 0
    library = program.parent.parent / "lib" / "top.flsys"
    library.write_text(LIBRARY.replace("0.7", "0.6"))
    capsys.readouterr()
    assert sweep(program, "-o", out, "--gens", "1", "--no-pictures") == 2
    err = capsys.readouterr().err
    assert "another version of the program" in err
    assert f"({library} changed since, not only in comments" in err  # which file


def test_an_edit_that_changes_no_result_is_resumed(
    program: Path, tmp_path: Path, monkeypatch, capsys
) -> None:
    """Comments, blank lines and spacing (which move every rule's line) are not a new
    program; the sweep goes on, and names the files as the user does (relative)."""
    monkeypatch.chdir(tmp_path)
    main_file = Path("rules") / "t.flsys"
    flags = ["-o", "out", "-D", "h=0.5,2.5", "--gens", "1", "--no-pictures"]
    assert sweep(main_file, *flags) == 0
    first = table(Path("out"))
    failed = next(r for r in first if r["status"] != "ok")
    assert failed["error"].startswith("rule at rules/t.flsys:")  # as `run rules/t.flsys` says
    assert str(tmp_path) not in failed["error"]
    program.write_text("# a comment\n\n" + MAIN.replace(" -> ", "  ->  "))
    capsys.readouterr()
    assert sweep(main_file, *flags, "-D", "s=0.5,0.6") == 0  # 2 cases done, 2 new
    rows = {r["case_id"]: r for r in table(Path("out"))}
    assert len(rows) == 4 and all(rows[r["case_id"]] == r for r in first)


def test_a_seed_mesh_is_part_of_the_programs_identity(tmp_path: Path) -> None:
    """The rule file's comments do not count, the seed mesh's bytes do."""
    from facelsys.sweep.bundle import bundle_of, identity

    cube = tmp_path / "cube.obj"
    facelsys_save(cube, 0.0)
    rules = tmp_path / "seeded.flsys"
    rules.write_text('seed mesh "cube.obj"\nlabel A\nrule A -> extrude(height: 0.2) { top: A }\n')

    def digest() -> str:
        compiled = compile_program(rules)
        return identity(compiled, bundle_of(rules, compiled))

    first = digest()
    rules.write_text("# the same program\n" + rules.read_text())
    assert digest() == first
    facelsys_save(cube, 0.25)  # another seed shape: another program
    assert digest() != first


def facelsys_save(path: Path, shift: float) -> None:
    """A cube as an OBJ, moved by `shift`."""
    import facelsys

    cube = facelsys.make_seed("cube")
    facelsys.save_mesh(cube.replace(vertices=cube.vertices + shift), path)


def test_ctrl_c_leaves_a_consistent_table(program: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    words = [sys.executable, "-m", "facelsys", "sweep", str(program), "-o", str(out), "-j", "1"]
    words += ["-D", "h=2.9", "-D", "s=0.2..0.8:1000", "--gens", "1", "--no-pictures"]
    words += ["--no-printability", "--stats-only"]
    # its own process group, which the Ctrl-C goes to as a terminal's does: workers included
    process = subprocess.Popen(
        words, stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=default_signals
    )
    deadline = time.monotonic() + 120
    while not (out / "results.parquet").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert process.poll() is None, process.communicate()[1]
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "run the same command again" in err
    assert "leaked" not in err and "Warning" not in err  # the workers ended leave nothing
    rows = table(out)
    schema = columns(SCHEMA_PARAMS)
    assert read_csv(out / "results.csv", schema) == rows
    assert 0 < len(rows) < 1000 and all(r["status"] == "ok" for r in rows)
    assert not (out / "index.html").exists()
    # a second run does the rest, and only the rest
    finished = subprocess.run(words, capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    again = table(out)
    assert len(again) == 1000
    assert {r["case_id"]: r for r in again if r["case_id"] in {x["case_id"] for x in rows}} == {
        r["case_id"]: r for r in rows
    }


def test_a_second_ctrl_c_during_the_close_loses_no_row(program: Path, tmp_path: Path) -> None:
    """Two Ctrl-C a moment apart: the second lands while the sweep closes; every mesh the
    sweep wrote has its row in the table (the rows are committed before the workers end)."""
    out = tmp_path / "out"
    words = [sys.executable, "-m", "facelsys", "sweep", str(program), "-o", str(out), "-j", "2"]
    words += ["-D", "h=2.9", "-D", "s=0.2..0.8:1000", "--gens", "1", "--no-pictures"]
    words += ["--no-printability"]
    process = subprocess.Popen(
        words, stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=default_signals
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (
        (out / "results.parquet").exists() and len(os.listdir(out / "meshes")) >= 20
    ):
        time.sleep(0.05)
    assert process.poll() is None, process.communicate()[1]
    os.killpg(process.pid, signal.SIGINT)
    time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=60)
    # 130; or, when the second comes once the table is committed, the process ends by it
    assert process.returncode in (130, -signal.SIGINT), err
    assert "Traceback" not in err, err
    rows = table(out)
    meshes = {f"meshes/{name}" for name in os.listdir(out / "meshes")}
    assert meshes and meshes <= {r["mesh"] for r in rows}
    assert read_csv(out / "results.csv", columns(SCHEMA_PARAMS)) == rows


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["-D", "h=0..3:10000000"], "over the 1,000,000 cases"),
        (["-D", "h=0..3:1e12"], "is not a whole number"),
        (["-D", "h=0.1..2:1000", "-D", "s=0.2..0.8:1001"], "the sweep has 1,001,000 cases"),
        (["--seeds", "0..99999999999"], "over the 1,000,000 cases"),
        (["-D", "hh=1"], "did you mean 'h'?"),
        (["-D", "h=1,5"], "-D h=5 is outside the param's range 0..3"),
        (["-D", "h=1", "-D", "h=2"], "-D h is given twice"),
        (["-D", "h=nan"], "not a finite number"),
        (["-D", "h"], "write NAME=V1,V2"),
        (["-D", "h=1..2"], "needs its number of steps"),
        (["--gens", "0..5000"], "at most 1,000"),
        (["--gens", "3..1"], "--gens 3..1: need first <= last"),
        (["--seeds", "-1"], "--seeds -1: need whole numbers of 0 or more"),
        (["--seeds=-3..2"], "--seeds -3..2: need whole numbers of 0 or more"),
        (["--seeds", "-3..2"], "--seeds -3..2: need whole numbers of 0 or more"),
        (["--seeds", "-3,-1"], "--seeds -3,-1: need whole numbers of 0 or more"),
        (["--gens", "-1..2"], "--gens -1..2: need whole numbers of 0 or more"),
        (["-D", "h=-1..2:3"], "-D h=-1 is outside the param's range 0..3"),
        (["--seeds", "99999999999999999999999"], "seeds are below 2**63"),
        (["--seeds", "1,99999999999999999999999"], "seeds are below 2**63"),
        (["--gens", "99999999999999999999999"], "at most 1,000"),
        (["-D", "h=0..1:99999999999999999999999"], "over the 1,000,000 cases"),
        (["--seeds", "9" * 2000], "--seeds: a number of 2,000 digits, over any limit"),
        (["--samples", "0"], "--samples 0"),
        (["--samples", "3", "-D", "h=1", "-D", "s=0.5"], "no param left to draw"),
        (["--samples", "3", "--sample-seed", "-1"], "--sample-seed -1"),
        (["--jobs", "0"], "--jobs 0"),
        (["--max-faces", "0"], "--max-faces 0"),
        (["--min-feature", "-1"], "--min-feature must be positive"),
        (["--case-timeout", "0"], "--case-timeout 0: need more than 0"),
        (["--case-timeout", "nan"], "--case-timeout nan: need more than 0"),
        (["--case-timeout", "1e400"], "--case-timeout inf: need more than 0 and at most 604,800"),
    ],
)
def test_hostile_flags_are_refused_before_anything_is_written(
    program: Path, tmp_path: Path, capsys, flags: list[str], message: str
) -> None:
    out = tmp_path / "out"
    assert sweep(program, "-o", out, *flags) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("target", "kind"),
    [
        ("file", "a regular file, not a folder"),
        ("/dev/null", "a character device, not a folder"),
        ("foreign", "the folder holds other files"),
        ("missing-parent", "is missing, not a folder"),
        ("loop", "a symlink loop (too many levels of symlinks), not a folder"),
        ("dangling", "a symlink to nothing, not a folder"),
    ],
)
def test_output_that_is_not_a_sweep_folder_is_refused(
    program: Path, tmp_path: Path, capsys, target: str, kind: str
) -> None:
    if target == "loop":
        out = tmp_path / "loop"
        out.symlink_to(out)
    elif target == "dangling":
        out = tmp_path / "dangling"
        out.symlink_to(tmp_path / "nowhere")
    elif target == "file":
        out = tmp_path / "a.txt"
        out.write_text("mine")
    elif target == "foreign":
        out = tmp_path / "photos"
        out.mkdir()
        (out / "holiday.jpg").write_text("mine")
    elif target == "missing-parent":
        out = tmp_path / "no" / "such" / "place"
    else:
        out = Path(target)
    before = sorted(os.listdir(tmp_path))
    assert sweep(program, "-o", out, "--gens", "1") == 2
    err = capsys.readouterr().err
    assert f"-o {out}" in err and kind in err
    assert sorted(os.listdir(tmp_path)) == before
    if target == "foreign":
        assert os.listdir(out) == ["holiday.jpg"]


def test_a_scheduler_that_does_not_answer_is_refused_before_anything_is_written(
    program: Path, tmp_path: Path, capsys, monkeypatch
) -> None:
    pytest.importorskip("distributed")
    monkeypatch.setattr("facelsys.sweep.engine.CONNECT_TIMEOUT", 1)
    out = tmp_path / "out"
    assert sweep(program, "-o", out, "--scheduler", "tcp://127.0.0.1:9") == 2
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err
    assert not out.exists()


def _peer(says: bytes | None) -> str:
    """The address of a local TCP server that is no Dask scheduler: it accepts, then sends
    `says` (or nothing, keeping the connection open)."""
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []

    def serve() -> None:
        while True:
            connection, _ = server.accept()
            held.append(connection)
            if says is not None:
                connection.sendall(says)

    threading.Thread(target=serve, daemon=True).start()
    return f"tcp://127.0.0.1:{server.getsockname()[1]}"


GARBAGE = b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n"  # read as a 3 EiB frame


@pytest.mark.parametrize(
    ("address", "reason"),
    [
        ("silent", "no Dask scheduler answered in 1 s"),
        ("garbage", "not a Dask scheduler (its handshake failed: MemoryError"),
        ("foo", "not a scheduler address like tcp://host:8786 (missing port number"),
    ],
)
def test_a_peer_that_is_no_scheduler_is_refused_in_time(
    program: Path, tmp_path: Path, capsys, monkeypatch, address: str, reason: str
) -> None:
    pytest.importorskip("distributed")
    monkeypatch.setattr("facelsys.sweep.engine.CONNECT_TIMEOUT", 1)
    if address != "foo":
        address = _peer(None if address == "silent" else GARBAGE)
    out = tmp_path / "out"
    assert sweep(program, "-o", out, "--scheduler", address) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"facelsys: error: --scheduler {address}: {reason}")
    assert err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("command", ["sweep", "fuzz"])
def test_a_refused_scheduler_is_one_line_and_nothing_after(
    program: Path, tmp_path: Path, command: str
) -> None:
    """In a process of its own, as a user sees it: no traceback, no Client.__del__ noise."""
    pytest.importorskip("distributed")
    flags = ["-o", tmp_path / "out"] if command == "sweep" else []
    for address in ("foo", _peer(GARBAGE)):
        done = subprocess.run(
            [sys.executable, "-m", "facelsys", command, program, *flags, "--scheduler", address],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2
        assert done.stderr.startswith(f"facelsys: error: --scheduler {address}: ")
        assert done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "out").exists()


def test_samples_are_reproducible_and_in_range(program: Path) -> None:
    compiled = compile_program(program).program
    grid = Grid((parse_axis("h=2.5,2.8"),), 5, 7, parse_counts("1,2", "--seeds"), None)
    cases = list(grid.checked().cases(compiled))
    assert grid.count() == len(cases) == 20
    assert [c.id for c in cases] == [c.id for c in grid.cases(compiled)]
    drawn = {dict(c.params)["s"] for c in cases}
    assert len(drawn) == 5 and all(0.2 <= s <= 0.8 for s in drawn)
    assert {dict(c.params)["h"] for c in cases} == {2.5, 2.8}
    other = Grid((parse_axis("h=2.5,2.8"),), 5, 8, parse_counts("1,2", "--seeds"), None)
    assert {dict(c.params)["s"] for c in other.cases(compiled)} != drawn
    # every param with a range given by -D: nothing left to draw
    given = Grid((parse_axis("h=2.5"), parse_axis("s=0.5")), 3, 0, None, None)
    with pytest.raises(ValueError, match="no param left to draw"):
        list(given.cases(compiled))


def test_grid_points_are_the_decimals_a_user_types(program: Path) -> None:
    assert parse_axis("h=0.2..1.0:3").expanded() == (0.2, 0.6, 1.0)  # not 0.6000000000000001
    assert parse_axis("h=0.3..1.5:4").expanded() == (0.3, 0.7, 1.1, 1.5)  # not 1.0999999999999999
    assert parse_axis("h=0.2..1.0:5").expanded() == (0.2, 0.4, 0.6, 0.8, 1.0)
    assert parse_axis("h=0..1:4").expanded() == (0.0, 1 / 3, 2 / 3, 1.0)  # the nearest floats
    compiled = compile_program(program).program

    def ids(*defines: str) -> list[str]:
        grid = Grid(tuple(parse_axis(d) for d in defines), None, 0, None, None)
        return [case.id for case in grid.cases(compiled)]

    assert ids("h=0.2..1.0:3") == ids("h=0.2,0.6,1.0")
    assert ids("h=0.3..1.5:4", "s=0.2..0.8:4") == ids("h=0.3,0.7,1.1,1.5", "s=0.2,0.4,0.6,0.8")
    assert parse_axis("h=3").expanded() == (3.0,)
    assert parse_axis("h=1..2:1").expanded() == (1.0,)


def _dies_on_three(item: int) -> int:
    if item == 3:
        os._exit(7)  # a worker that dies: the kernel's OOM kill, a crash in native code
    return item * 10


def test_the_pool_survives_a_worker_that_dies() -> None:
    results = dict(run_tasks(_dies_on_three, range(8), Engine(jobs=2)))
    assert sorted(results) == list(range(8))
    crashed = results.pop(3)
    assert isinstance(crashed, Crashed) and "exit code 7" in crashed.message
    assert results == {k: k * 10 for k in results}


def _hangs_on_two(task: tuple[int, str]) -> int:
    """Task 2 hangs where no signal but SIGKILL reaches it (all blocked), its pid noted."""
    item, folder = task
    if item == 2:
        Path(folder, "hung.pid").write_text(str(os.getpid()))
        signal.pthread_sigmask(signal.SIG_BLOCK, set(signal.Signals))
        time.sleep(3600)
    return item * 10


@pytest.mark.parametrize("where", ["pool", "dask"])
def test_a_case_past_its_timeout_is_ended_and_the_others_go_on(tmp_path: Path, where: str):
    tasks = [(k, str(tmp_path)) for k in range(6)]
    if where == "pool":
        results = dict(run_tasks(_hangs_on_two, tasks, Engine(jobs=2, timeout=3)))
    else:
        distributed = pytest.importorskip("distributed")
        with distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=True, dashboard_address=":0"
        ) as cluster:
            engine = Engine(scheduler=cluster.scheduler_address, timeout=3)
            results = dict(run_tasks(_hangs_on_two, tasks, engine))
    hung = results.pop(tasks[2])
    assert isinstance(hung, Crashed) and hung.timed_out, hung
    assert "--case-timeout" in hung.message
    assert results == {task: task[0] * 10 for task in results} and len(results) == 5
    pid = int((tmp_path / "hung.pid").read_text())
    deadline = time.monotonic() + 60  # killed, not waited for: gone (a restart takes a while)
    while _running(pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _running(pid)


def _running(pid: int) -> bool:
    """Whether `pid` runs (a zombie, dead but not reaped by its parent, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_case_timeout_in_a_sweep_is_a_row(tmp_path: Path) -> None:
    """The 9-generation case (2.6M faces) takes seconds; it is ended at 1 s, the quick one
    stands."""
    out = tmp_path / "out"
    flags = ["--gens", "1,9", "--stats-only", "--no-printability", "-j", "2"]
    assert sweep(SPIKY, "-o", out, *flags, "--case-timeout", "1") == 0
    rows = {r["generations"]: r for r in table(out)}
    assert rows[1]["status"] == "ok"
    assert rows[9]["status"] == "timed out" and rows[9]["error_kind"] == "timeout"
    assert "1 s" in rows[9]["error"] and rows[9]["faces"] is None


def test_a_worker_ends_when_its_clients_pipe_closes() -> None:
    """The watchdog is the pipe, not the client's pid: a pid reused by another process of
    the same user (here the test itself, still running) does not keep a worker alive."""
    import multiprocessing

    from facelsys.sweep.engine import _end_with

    context = multiprocessing.get_context("forkserver")  # as the pool: no copy of `alive`
    life, alive = context.Pipe(duplex=False)
    watcher = context.Process(target=_end_with, args=(life,))
    watcher.start()
    time.sleep(0.2)
    assert watcher.is_alive()  # its client's end open: it waits
    alive.close()
    watcher.join(30)
    assert watcher.exitcode == 1


def test_a_pool_worker_ends_when_its_client_is_killed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    words = [sys.executable, "-m", "facelsys", "sweep", str(SPIKY), "-o", str(out), "-j", "1"]
    words += ["--gens", "9", "--stats-only", "--no-printability"]
    client = subprocess.Popen(words, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while not workers and time.monotonic() < deadline:  # the pool server's children
        time.sleep(0.1)
        servers = [p for p in _children(client.pid) if b"forkserver" in _cmdline(p)]
        workers = [w for server in servers for w in _children(server)]
    client.kill()  # SIGKILL: it cannot end its workers itself
    client.wait()
    deadline = time.monotonic() + 30
    while any(map(_running, workers)) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert workers and not any(map(_running, workers))


def _children(pid: int) -> list[int]:
    return [
        int(p.name)
        for p in Path("/proc").iterdir()
        if p.name.isdigit() and _parent(int(p.name)) == pid
    ]


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[1])
    except (OSError, ValueError):
        return None


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


class _Cells(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.scripts: list[str] = []
        self.tags: list[str] = []
        self.in_script = False

    def handle_starttag(self, tag: str, attrs) -> None:
        self.in_script = tag == "script"
        self.tags.append(tag)

    def handle_endtag(self, tag: str) -> None:
        self.in_script = False

    def handle_data(self, data: str) -> None:
        if self.in_script:
            self.scripts.append(data)


def _column(view, index: int) -> list[str]:
    """A column's texts as the page draws them (its current page of rows)."""
    return view.eval_on_selector_all(
        "#results tbody tr", f"rows => rows.map(r => r.cells[{index}].textContent)"
    )


def test_gallery_escapes_values_and_sorts(tmp_path: Path) -> None:
    hostile = '<script>alert("x")</script>'
    rows = [
        {"case_id": f"c{k}", "param_h": h, "seed": k, "status": "ok", "faces": faces}
        for k, (h, faces) in enumerate([(0.5, 300), (2.0, 40), (1.0, 1000)])
    ]
    rows.append({"case_id": "c3", "param_h": None, "status": "error", "error": hostile})
    rows[0]["volume"] = 123456.789  # shown as the table files' readers see it: %.4g
    page = tmp_path / "index.html"
    write_gallery(page, "sweep <of> t.flsys", rows, ["h"], "a & b")
    text = page.read_text()
    parsed = _Cells()
    parsed.feed(text)
    assert parsed.tags.count("script") == 2 and hostile not in text  # the data, the code
    assert "</script" not in parsed.scripts[0]  # no value closes the data block
    assert "sweep &lt;of&gt; t.flsys" in text and "a &amp; b" in text
    with chromium() as browser:
        view = browser.new_page()
        view.goto(page.as_uri())
        headers = view.eval_on_selector_all("#results th", "hs => hs.map(h => h.textContent)")
        faces = headers.index("faces")
        assert _column(view, headers.index("volume"))[0] == "1.235e+05"
        assert _column(view, headers.index("error"))[3] == hostile  # as text
        view.click(f"#results th:nth-child({faces + 1})")
        assert _column(view, faces) == ["40", "300", "1000", ""]  # numbers as numbers, empty last
        view.click(f"#results th:nth-child({faces + 1})")
        assert _column(view, faces) == ["1000", "300", "40", ""]
        view.fill("#filter", "error")
        assert view.eval_on_selector_all("#results tbody tr", "rs => rs.length") == 1
        assert view.text_content("#shown") == "1"
        assert view.evaluate("document.scripts.length") == 2  # the hostile value is text


def test_gallery_sorts_and_filters_every_row_of_a_large_sweep(tmp_path: Path) -> None:
    """100,000 rows: a sort orders all of them (the pages after the first too), empty cells
    last both ways, ties in the table's order; a filter counts over all of them."""
    import numpy as np

    count = 100_000
    rng = np.random.default_rng(5)
    volumes = rng.random(count).round(3).tolist()  # many ties
    rows = [
        {
            "case_id": f"c{k}",
            "seed": k,
            "status": "ok" if k % 7 else "error",
            "volume": None if k % 11 == 0 else volumes[k],
        }
        for k in range(count)
    ]
    page = tmp_path / "index.html"
    write_gallery(page, "large", rows, [], "")
    known = sorted((r["volume"], r["seed"]) for r in rows if r["volume"] is not None)
    empty = [r["seed"] for r in rows if r["volume"] is None]
    ascending = [seed for _, seed in known] + empty
    descending = [seed for _, seed in sorted(known, key=lambda p: (-p[0], p[1]))] + empty
    with chromium() as browser:
        view = browser.new_page()
        view.goto(page.as_uri())
        headers = view.eval_on_selector_all("#results th", "hs => hs.map(h => h.textContent)")
        seeds, volume = headers.index("seed"), headers.index("volume")

        def every_page() -> list[int]:
            """The seeds of every page in turn, turned by the page's own next button."""
            return view.evaluate(
                """column => {
                    const seen = [], next = document.getElementById("next");
                    const pages = Number(document.getElementById("page").textContent
                        .split(" of ")[1]);
                    for (let k = 0; k < pages; k++) {
                        if (k) next.click();
                        for (const row of document.querySelectorAll("#results tbody tr"))
                            seen.push(Number(row.cells[column].textContent));
                    }
                    return seen;
                }""",
                seeds,
            )

        view.click(f"#results th:nth-child({volume + 1})")
        assert view.text_content("#page") == "1 of 500"
        assert [int(t) for t in _column(view, seeds)] == ascending[:200]
        assert every_page() == ascending
        view.click(f"#results th:nth-child({volume + 1})")
        assert view.text_content("#page") == "1 of 500"  # a new sort starts at its first page
        assert every_page() == descending
        view.fill("#filter", "error")
        failed = [s for s in descending if s % 7 == 0]
        assert view.text_content("#shown") == f"{len(failed):,}"
        assert every_page() == failed


def test_gallery_of_a_sweep_has_thumbnails(program: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert sweep(program, "-o", out, "-D", "h=2.5", "--gens", "1..2", "--picture-faces", "40") == 0
    rows = {r["generations"]: r for r in table(out)}
    assert rows[1]["faces"] <= 40 < rows[2]["faces"]  # the budget by faces
    assert rows[2]["picture"] is None
    picture = out / rows[1]["picture"]
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = (out / "index.html").read_text()
    assert rows[1]["picture"] in page and rows[1]["mesh"] in page and rows[2]["mesh"] in page


def test_fuzz_searches_in_parallel_on_the_engine(tmp_path: Path, capsys) -> None:
    (tmp_path / "lib").mkdir()
    rules = tmp_path / "lib" / "deep.flsys"
    rules.write_text(DENT.format(high=2))
    assert main(["fuzz", str(rules), "--examples", "30", "--jobs", "2"]) == 1
    out = capsys.readouterr().out
    assert "intersect or touch" in out
    command = out.strip().splitlines()[-1].split()
    assert command[:3] == ["facelsys", "run", str(rules)]
    assert 1.0 <= float(command[command.index("-D") + 1].split("=")[1]) <= 2.0
    # the same jobs give the same case
    assert main(["fuzz", str(rules), "--examples", "30", "--jobs", "2"]) == 1
    assert capsys.readouterr().out == out
    rules.write_text(DENT.format(high=0.8))
    assert main(["fuzz", str(rules), "--examples", "15", "--jobs", "2"]) == 0
    assert capsys.readouterr().out.strip() == "no failure in 16 examples"  # 2 searches of 8
    assert main(["fuzz", str(rules), "--jobs", "0"]) == 2


def test_a_case_whose_report_would_not_fit_in_memory_is_not_checked(monkeypatch):
    """The sweep's report keeps run's memory gate: a case whose report would not fit in the
    memory free when it gets there says `not checked` (a failure with --strict)."""
    import facelsys.base.memory
    from facelsys.core import seeds
    from facelsys.sweep import worker

    mesh = seeds.cube()
    monkeypatch.setattr(facelsys.base.memory, "available_bytes", lambda: 1000)
    row: dict = {"status": "ok"}
    worker._printability(row, mesh, worker.Settings(), None)
    assert row == {"status": "ok", "printable": "not checked"}
    row = {"status": "ok"}
    worker._printability(row, mesh, worker.Settings(strict=True), None)
    assert row["printable"] == "not checked" and row["status"] == worker.NOT_PRINTABLE
    assert "more than is free" in row["error"]
    monkeypatch.setattr(facelsys.base.memory, "available_bytes", lambda: 2**40)
    row = {"status": "ok"}
    worker._printability(row, mesh, worker.Settings(), None)
    assert row["printable"] == "yes"
