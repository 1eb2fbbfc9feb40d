"""Bad input found before any work, in plain words; an interrupted run writes nothing."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from children import default_signals

from facelsys import cli
from facelsys import progress as progress_line
from facelsys.cli import running
from facelsys.driver import run as driver_run

EXAMPLES = Path(__file__).parent.parent / "examples"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = cli.main(argv)
    return code, capsys.readouterr().err


def test_negative_generations_are_bad_usage(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["run", str(EXAMPLES / "spiky-cube.flsys"), "-n", "-2", "-o", "x.ply"])
    assert exit_info.value.code == 2
    assert "need 0 or more" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("output", "fragment"),
    [("out.xyz", "cannot write format 'xyz'"), ("missing/out.ply", "does not exist")],
)
def test_an_unwritable_output_is_refused_before_the_run(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    output: str,
    fragment: str,
) -> None:
    ran: list[bool] = []
    monkeypatch.setattr(running, "prepared", lambda *a: ran.append(True) or 2)
    code, err = _run(
        ["run", str(EXAMPLES / "spiky-cube.flsys"), "-o", str(tmp_path / output)], capsys
    )
    assert code == 2 and fragment in err
    assert not ran


def test_a_missing_file_reads_as_words_not_errno(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = _run(["validate", str(tmp_path / "nothere.ply")], capsys)
    assert code == 2
    assert "No such file or directory" in err and "Errno" not in err


def test_an_interrupted_run_exits_130_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*args: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(driver_run, "validate", interrupted)
    out = tmp_path / "out.ply"
    code, err = _run(["run", str(EXAMPLES / "spiky-cube.flsys"), "-o", str(out)], capsys)
    assert code == 130 and "interrupted; nothing written" in err
    assert list(tmp_path.iterdir()) == []


def test_a_stochastic_budget_refusal_says_the_bound_is_a_bound(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, err = _run(
        ["run", str(EXAMPLES / "rubble.flsys"), "-n", "8", "--max-faces", "50000", "-o", "x.ply"],
        capsys,
    )
    assert code == 2
    assert "expected about" in err and "largest alternative" in err


def test_browser_pages_default_to_a_budget_a_page_can_show() -> None:
    parser = cli.build_parser()
    for command in ("view", "watch"):
        args = parser.parse_args(
            [command, "x.flsys"] + (["-o", "x.html"] if command == "view" else [])
        )
        assert args.max_faces == cli.PAGE_MAX_FACES < cli.DEFAULT_MAX_FACES
    assert parser.parse_args(["run", "x.flsys", "-o", "x.ply"]).max_faces == cli.DEFAULT_MAX_FACES


def test_counts_read_as_words() -> None:
    from facelsys.base.wording import plural

    assert plural(1, "label") == "1 label"
    assert plural(25_656, "pair") == "25,656 pairs"
    assert plural(2, "vertex", "vertices") == "2 vertices"


def test_a_mesh_where_a_rule_file_goes_and_back_get_a_hint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mesh = tmp_path / "cube.ply"
    assert cli.main(["seed", "cube", "-o", str(mesh)]) == 0
    capsys.readouterr()
    code, err = _run(["explain", str(mesh), "--face", "1"], capsys)
    assert code == 2 and "is a mesh" in err and ".flsys rule file" in err
    code, err = _run(["stats", str(EXAMPLES / "spiky-cube.flsys")], capsys)
    assert code == 2 and "a rule file: `facelsys run`" in err


def test_progress_says_what_runs_once_a_run_passes_the_delay(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Nothing for a quick run; past the delay, the ticker names what is running even when
    no generation has ended, and phases print at once; leaving stops the ticker."""
    monkeypatch.setattr(progress_line, "PROGRESS_AFTER", 0.05)
    with progress_line.ProgressLine(quiet=False) as progress:
        progress.phase("validating 8 faces")
    time.sleep(0.1)
    assert capsys.readouterr().err == ""  # done before the delay: silent, ticker stopped
    with progress_line.ProgressLine(quiet=False) as progress:
        progress.phase("validating 8 faces")
        time.sleep(0.1)
        late = capsys.readouterr().err
        assert "validating 8 faces (" in late and " s so far)" in late
        progress.phase("writing out.ply")
        assert "writing out.ply" in capsys.readouterr().err
    with progress_line.ProgressLine(quiet=True) as progress:
        time.sleep(0.1)
        progress.phase("writing out.ply")
    assert capsys.readouterr().err == ""


def test_progress_keeps_ticking_through_a_long_step(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A long phase (printability of a million triangles: half a minute) never freezes the
    line: in a log a new line comes every LOG_TICK, on a terminal it is rewritten every TICK,
    each time with the seconds so far; after the command ends, nothing more."""
    for name, value in (("PROGRESS_AFTER", 0.02), ("TICK", 0.02), ("LOG_TICK", 0.1)):
        monkeypatch.setattr(progress_line, name, value)
    with progress_line.ProgressLine(quiet=False) as progress:
        time.sleep(0.05)
        progress.phase("checking printability of 1,119,744 triangles")
        time.sleep(0.55)
    log = [line for line in capsys.readouterr().err.splitlines() if "printability" in line]
    assert len(log) >= 3, log  # about one per LOG_TICK, not one in all
    seconds = [float(line.rsplit("(", 1)[1].split()[0]) for line in log]
    assert seconds == sorted(seconds) and seconds[-1] > seconds[0]
    time.sleep(0.1)
    assert capsys.readouterr().err == ""  # stopped with the command

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    with progress_line.ProgressLine(quiet=False) as progress:
        progress.phase("checking printability")
        time.sleep(0.3)
    screen = capsys.readouterr().err
    rewrites = screen.count("\rchecking printability (")
    assert rewrites >= 4 and screen.count("\n") <= 2, screen  # one line, rewritten


FACELSYS = [sys.executable, "-c", "import sys; from facelsys.launch import main; sys.exit(main())"]


def _python(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *argv], capture_output=True, text=True, timeout=60, check=False
    )


def test_version_is_answered_without_the_heavy_imports() -> None:
    import facelsys

    probe = (
        "import sys; sys.argv = ['facelsys', '--version']; from facelsys.launch import main; "
        "code = main(); print(sorted(m for m in ('numpy', 'lark', 'scipy') if m in sys.modules));"
        " sys.exit(code)"
    )
    result = _python("-c", probe)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [f"facelsys {facelsys.__version__}", "[]"]
    # and through argparse, however it is asked
    result = _python(*FACELSYS[1:], "-V")
    assert result.stdout.strip() == f"facelsys {facelsys.__version__}"


@pytest.mark.parametrize("module", ["argparse", "numpy"])
def test_ctrl_c_during_the_imports_exits_130_without_a_traceback(module: str) -> None:
    """A KeyboardInterrupt raised while the command line loads (argparse) or a command
    imports numpy (where a Ctrl-C in the first second lands) ends in one line and exit 130,
    not a traceback and -2."""
    probe = (
        "import builtins, sys\n"
        "real = builtins.__import__\n"
        "def importing(name, *args, **kwargs):\n"
        f"    if name == {module!r}:\n"
        "        raise KeyboardInterrupt\n"
        "    return real(name, *args, **kwargs)\n"
        "builtins.__import__ = importing\n"
        "sys.argv = ['facelsys', 'seeds']\n"
        "from facelsys.launch import main\n"
        "sys.exit(main())\n"
    )
    result = _python("-c", probe)
    assert result.returncode == 130, result.stderr
    assert "Traceback" not in result.stderr and "interrupted" in result.stderr


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.6])
def test_a_real_sigint_early_in_a_run_exits_130(tmp_path: Path, delay: float) -> None:
    process = subprocess.Popen(
        [
            *FACELSYS,
            "run",
            str(EXAMPLES / "spiky-cube.flsys"),
            "-n",
            "7",
            "-q",
            "-o",
            str(tmp_path / "out.ply"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_signals,
    )  # fmt: skip  (about 3 s of work: the signal lands in the imports or the first generations)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in err, err
    assert not (tmp_path / "out.ply").exists()


def test_apply_takes_true_and_false_for_a_switch(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cube = tmp_path / "cube.ply"
    assert cli.main(["seed", "cube", "-o", str(cube), "-q"]) == 0
    out = tmp_path / "out.ply"
    for value in ("true", "false", "True"):
        code, err = _run(
            ["apply", "extrude", str(cube), "-o", str(out), "-p", f"clamp={value}", "-q"], capsys
        )
        assert code == 0, err
    code, err = _run(["apply", "extrude", str(cube), "-o", str(out), "-p", "clamp=yes"], capsys)
    assert code == 2 and "'yes' is not true or false" in err
    code, err = _run(["apply", "extrude", str(cube), "-o", str(out), "-p", "height=x"], capsys)
    assert code == 2 and "'x' is not a number" in err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_output_on_a_terminal_never_lands_on_the_progress_line(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A warning or the summary printed while the line is shown clears it first (it was
    'writing sp9.stl (6.3 s so far)wrote sp9.stl: ...'); the ticker draws it again below."""
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(sys, "stdout", terminal)
    monkeypatch.setattr(progress_line, "PROGRESS_AFTER", 0.0)
    with progress_line.ProgressLine(quiet=False) as progress:
        progress.phase("writing sp9.stl")
        print("facelsys: warning: not printable", file=sys.stderr)
        print("wrote sp9.stl: 2,618,412 faces")
    screen = terminal.getvalue()
    assert "so far)facelsys" not in screen and "so far)wrote" not in screen
    assert "\r\x1b[Kfacelsys: warning" in screen  # the line cleared, then the warning
    assert sys.stderr is terminal and sys.stdout is terminal  # given back on leaving


def test_json_commands_answer_errors_in_json(capsys: pytest.CaptureFixture[str]) -> None:
    spiky = str(EXAMPLES / "spiky-cube.flsys")
    assert cli.main(["run", spiky, "-n", "12", "-o", "x.ply", "--json"]) == 2
    out, err = capsys.readouterr()
    answer = json.loads(out)
    assert answer["ok"] is False and "over the budget" in answer["error"]
    assert answer["file"] == spiky and "facelsys: error:" in err


def test_check_predicts_as_many_generations_as_asked(
    capsys: pytest.CaptureFixture[str],
) -> None:
    spiky = str(EXAMPLES / "spiky-cube.flsys")
    assert cli.main(["check", "--predict", "--json", spiky, "-n", "5"]) == 0
    rows = json.loads(capsys.readouterr().out)["prediction"]["generations"]
    assert [row["generation"] for row in rows] == [0, 1, 2, 3, 4, 5]
