"""The malformed-program corpus: every file in `corpus/` fails to compile with a located error.

The first line of each corpus file states what it expects, machine-readably:

    # expect: FlsysNameError 4:11 unknown operator 'extrud' | hint: did you mean 'extrude'?

that is the error class, `[FILE:]LINE:COLUMN` (FILE relative to the corpus file, for errors
found in an imported file), a piece of the message and, after ` | hint: `, a piece of the hint.
Files under `corpus/lib/` are only imported by corpus files, never compiled on their own.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import CompileError, compile_file, compile_source, diagnostics
from facelsys.compiler.diagnostics import FlsysError, render

CATALOGUE = default_catalogue()

CORPUS = Path(__file__).parent / "corpus"
CASES = sorted(CORPUS.glob("*.flsys"))

EXPECT = re.compile(
    r"^# expect: (?P<kind>Flsys\w+) (?:(?P<file>[^\s:]+):)?(?P<line>\d+):(?P<column>\d+) "
    r"(?P<message>.+?)(?: \| hint: (?P<hint>.+))?$"
)


@dataclass(frozen=True)
class Expectation:
    kind: type[FlsysError]
    file: str  # the file name as the compiler reports it
    line: int
    column: int
    message: str
    hint: str | None


def read_expectation(path: Path) -> Expectation:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    match = EXPECT.match(first)
    assert match, f"{path.name}: the first line must be '# expect: CLASS LINE:COL MESSAGE'"
    kind = getattr(diagnostics, match["kind"], None)
    assert isinstance(kind, type) and issubclass(kind, FlsysError), match["kind"]
    file = str(path) if match["file"] is None else os.path.normpath(path.parent / match["file"])
    return Expectation(
        kind,
        file,
        int(match["line"]),
        int(match["column"]),
        match["message"],
        match["hint"],
    )


def describe(errors: list[FlsysError]) -> str:
    return "\n".join(
        f"  {type(e).__name__} {e.span.file if e.span else '-'}:"
        f"{e.span.line if e.span else '-'}:{e.span.column if e.span else '-'} "
        f"{e.message!r} hint={e.hint!r}"
        for e in errors
    )


def matching_error(errors: list[FlsysError], expected: Expectation) -> FlsysError:
    for error in errors:
        span = error.span
        if (
            type(error) is expected.kind
            and span is not None
            and (span.file, span.line, span.column)
            == (expected.file, expected.line, expected.column)
            and expected.message in error.message
            and (expected.hint is None or expected.hint in (error.hint or ""))
        ):
            return error
    raise AssertionError(
        f"no {expected.kind.__name__} at {expected.file}:{expected.line}:{expected.column} "
        f"with {expected.message!r} (hint {expected.hint!r}); got:\n{describe(errors)}"
    )


def test_the_corpus_is_large_and_covers_every_error_class() -> None:
    assert len(CASES) >= 35
    kinds = {read_expectation(path).kind for path in CASES}
    assert kinds == {
        diagnostics.FlsysSyntaxError,
        diagnostics.FlsysNameError,
        diagnostics.FlsysTypeError,
        diagnostics.FlsysValueError,
        diagnostics.FlsysImportError,
    }


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_malformed_program_reports_located_error(path: Path) -> None:
    expected = read_expectation(path)
    with pytest.raises(CompileError) as caught:
        compile_file(path, catalogue=CATALOGUE)
    error = caught.value
    assert error.errors, "a CompileError must carry at least one error"
    found = matching_error(error.errors, expected)

    # The rendered message: file:line:col: error: message, the source line, a caret under it.
    text = str(error)
    header = f"{expected.file}:{expected.line}:{expected.column}: error: {found.message}"
    assert header in text
    block = render(found, error.sources).splitlines()
    assert block[0] == header
    source_line = error.sources[expected.file].splitlines()[expected.line - 1]
    assert block[1] == "    " + source_line
    assert re.fullmatch(r"    " + " " * (expected.column - 1) + r"\^+", block[2]), block[2]
    if found.hint:
        assert f"hint: {found.hint}" in block
    assert "\n".join(block) in text


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_cli_check_json_reports_the_same_error(path: Path, capsys) -> None:
    expected = read_expectation(path)
    code = main(["check", "--json", str(path)])
    out, _ = capsys.readouterr()
    assert code == 2
    report = json.loads(out)
    assert report["ok"] is False
    assert any(
        d["type"] == expected.kind.__name__
        and d["severity"] == "error"
        and d["span"] is not None
        and (d["span"]["file"], d["span"]["line"], d["span"]["column"])
        == (expected.file, expected.line, expected.column)
        and expected.message in d["message"]
        for d in report["diagnostics"]
    ), report["diagnostics"]


def test_cli_check_text_output_shows_caret_and_count(capsys) -> None:
    path = CORPUS / "unknown_operator.flsys"
    code = main(["check", str(path)])
    _, err = capsys.readouterr()
    assert code == 2
    assert f"{path}:4:11: error: unknown operator 'extrud'" in err
    assert "    rule A -> extrud(height: 1)\n              ^^^^^^\n" in err
    assert "hint: did you mean 'extrude'?" in err
    assert err.rstrip().endswith("1 error")


# -- -D overrides ----------------------------------------------------------------------


RANGED = "seed cube\nparam h = 1 in 0 .. 2\nlabel A\nrule A -> extrude(height: h * size)\n"


def test_define_outside_the_param_range(tmp_path: Path) -> None:
    path = tmp_path / "ranged.flsys"
    path.write_text(RANGED)
    with pytest.raises(CompileError) as caught:
        compile_file(path, defines={"h": 3}, catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert type(error) is diagnostics.FlsysValueError
    # Located at the param's declaration, whose range it breaks.
    assert error.span is not None and (error.span.file, error.span.line, error.span.column) == (
        str(path),
        2,
        1,
    )
    assert error.message == "-D h=3 is outside the param's range 0..2"
    assert f"{path}:2:1: error: -D h=3 is outside the param's range 0..2" in str(caught.value)
    # Inside the range, and at its bounds, the override is taken.
    for value in (0.0, 1.5, 2.0):
        params = compile_file(path, defines={"h": value}, catalogue=CATALOGUE).program.params
        assert [(p.name, p.value) for p in params] == [("h", value)]


def test_define_of_an_unknown_param_suggests_the_nearest(tmp_path: Path) -> None:
    path = tmp_path / "ranged.flsys"
    path.write_text(RANGED)
    with pytest.raises(CompileError) as caught:
        compile_file(path, defines={"hh": 1}, catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert type(error) is diagnostics.FlsysNameError
    assert error.message == "-D hh: the program has no param 'hh'"
    assert error.hint == "did you mean 'h'?"
    with pytest.raises(CompileError) as caught:
        compile_file(path, defines={"width": 1}, catalogue=CATALOGUE)
    assert caught.value.errors[0].hint == "its params: h"
    assert "<command line>" in str(caught.value) and "    " not in str(caught.value)


def test_cli_define_out_of_range_exits_2(tmp_path: Path, capsys) -> None:
    path = tmp_path / "ranged.flsys"
    path.write_text(RANGED)
    assert main(["check", str(path), "-D", "h=3"]) == 2
    assert "-D h=3 is outside the param's range 0..2" in capsys.readouterr().err
    assert main(["check", str(path), "-D", "h=1.5"]) == 0
    assert main(["check", str(path), "-D", "h=abc"]) == 2
    assert "is not a number" in capsys.readouterr().err


# -- empty files -----------------------------------------------------------------------


@pytest.mark.parametrize("text", ["", "\n\n", "   \t\n", "# nothing but a comment\n"])
def test_empty_program_has_no_seed(text: str) -> None:
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    [error] = caught.value.errors
    assert type(error) is diagnostics.FlsysNameError
    assert error.span is not None and (error.span.line, error.span.column) == (1, 1)
    assert error.message == "the program has no seed line"
    assert str(caught.value).startswith("<string>:1:1: error: the program has no seed line")


# -- several errors in one file --------------------------------------------------------


def test_every_semantic_error_of_a_file_is_reported_in_source_order() -> None:
    text = (
        "seed cube\n"
        "label A\n"
        "rule B -> keep\n"
        "rule A -> extrude(scale: 0) { tops: A }\n"
        "paint A where 1\n"
        "generations 2.5\n"
    )
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    found = [(type(e).__name__, e.span.line, e.span.column) for e in caught.value.errors]
    assert found == [
        ("FlsysNameError", 3, 6),
        ("FlsysValueError", 4, 19),
        ("FlsysNameError", 4, 31),
        ("FlsysTypeError", 5, 15),
        ("FlsysValueError", 6, 1),
    ]
    rendered = str(caught.value)
    assert rendered.count(": error: ") == 5
    assert rendered.index("<string>:3:6") < rendered.index("<string>:6:1")


def test_every_broken_statement_reports_one_syntax_error() -> None:
    text = (
        "seed cube\n"
        "label A\n"
        "rule A -> extrude(height 1)\n"
        "rule A -> extrude(height: 1) )\n"
        "paint A\n"
        "label B C\n"
    )
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    found = [(type(e).__name__, e.span.line, e.span.column) for e in caught.value.errors]
    assert found == [
        ("FlsysSyntaxError", 3, 26),
        ("FlsysSyntaxError", 4, 30),
        ("FlsysSyntaxError", 6, 9),
    ]


def test_syntax_errors_are_capped_at_ten() -> None:
    text = "seed cube\n" + "label A B\n" * 15
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    assert len(caught.value.errors) == 10
    assert [e.span.line for e in caught.value.errors] == list(range(2, 12))


def test_syntax_errors_hide_semantic_ones() -> None:
    """A file that does not parse is not checked: only its syntax errors are reported."""
    text = "seed cube\nrule Nope -> extrud\nlabel A B\n"
    with pytest.raises(CompileError) as caught:
        compile_source(text, catalogue=CATALOGUE)
    assert [type(e).__name__ for e in caught.value.errors] == ["FlsysSyntaxError"]


def test_syntax_errors_in_two_imported_files_are_both_reported(tmp_path: Path) -> None:
    (tmp_path / "one.flsys").write_text("label L\nrule L -> extrude(height 1)\n")
    (tmp_path / "two.flsys").write_text("label M N\n")
    main_file = tmp_path / "main.flsys"
    main_file.write_text('import "one.flsys"\nimport "two.flsys"\nseed cube\n')
    with pytest.raises(CompileError) as caught:
        compile_file(main_file, catalogue=CATALOGUE)
    found = [(Path(e.span.file).name, e.span.line, e.span.column) for e in caught.value.errors]
    assert found == [("one.flsys", 2, 26), ("two.flsys", 1, 9)]


def test_semantic_errors_in_a_library_and_the_main_file_are_all_reported(tmp_path: Path) -> None:
    (tmp_path / "lib.flsys").write_text("label L\nrule L -> extrud\n")
    main_file = tmp_path / "main.flsys"
    main_file.write_text('import "lib.flsys"\nseed cube\nrule Q -> keep\n')
    with pytest.raises(CompileError) as caught:
        compile_file(main_file, catalogue=CATALOGUE)
    found = [(Path(e.span.file).name, e.span.line, e.span.column) for e in caught.value.errors]
    assert found == [("lib.flsys", 2, 11), ("main.flsys", 3, 6)]
    text = str(caught.value)
    assert f"{tmp_path / 'lib.flsys'}:2:11: error: unknown operator 'extrud'" in text
    assert "    rule L -> extrud\n" in text
