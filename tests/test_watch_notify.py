"""How `watch` notices a save: the operating system's notifications (watchfiles) where they
work, polling the files' stamps where they do not; both re-run the program once per real
change, and both stop when the session stops."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from watching import nothing_left, save, wait

from facelsys.watch.session import Session

PROGRAM = "seed cube\ngenerations 1\nlabel A #ff0000\npaint A\nrule A -> extrude { top: A }\n"


def _runs_after_saves(path: Path) -> tuple[str, list[int]]:
    save(path, PROGRAM)
    session = Session(path)
    runs = []
    with nothing_left():
        session.start()
        try:
            wait(lambda: session.published.runs >= 1, "the first run")
            watcher = wait(
                lambda: session.watcher if session.watcher != "starting" else "", "a watcher"
            )
            for generations in (2, 3):
                save(path, PROGRAM.replace("generations 1", f"generations {generations}"))
                wait(
                    lambda g=generations: session.published.runs >= g,
                    f"the run of save {generations}",
                )
                runs.append(session.published.runs)
            wait(lambda: not session.published.building, "the last run")
            done = session.published.runs
            session._check_stamps()  # nothing changed since: no run is asked for
            assert session.published.runs == done and not session._wake.is_set()
        finally:
            assert session.stop()
    return watcher, runs


def test_saves_are_noticed_by_the_os_notifications(tmp_path: Path) -> None:
    watcher, runs = _runs_after_saves(tmp_path / "p.flsys")
    assert watcher == "watchfiles" and runs == [2, 3]


def test_saves_are_noticed_by_polling_without_watchfiles(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "watchfiles", None)  # `import watchfiles` fails
    watcher, runs = _runs_after_saves(tmp_path / "p.flsys")
    assert watcher == "polling" and runs == [2, 3]


@pytest.mark.parametrize("compiles", [True, False])
def test_a_save_that_lands_while_a_run_runs_is_run_after_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, compiles: bool
) -> None:
    """The file is saved after the run has read it but before the save's notification is
    heard (an editor's save in a run's last moments): the check after the run must still
    see the change and ask for a run, whether the run succeeded or failed."""
    path = tmp_path / "late.flsys"
    first = "seed cube\nlabel A #ff0000\npaint A\n" + ("" if compiles else "rule A ->\n")
    path.write_text(first)
    session = Session(path)
    real = session._run_program

    def saved_meanwhile():
        try:
            return real()
        finally:
            path.write_text(first + "# saved while the run ran\n")

    monkeypatch.setattr(session, "_run_program", saved_meanwhile)
    session._run_once()
    assert (session.published.error is None) == compiles
    session._wake.clear()
    session._check_stamps()  # the notification, heard after the run ended
    assert session._wake.is_set(), "the save during the run was taken as already seen"
