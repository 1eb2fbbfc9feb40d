"""Fuzzing the compiler: whatever the text, only a facelsys diagnostic (`CompileError`) escapes.

Three sources of text: the grammar itself (`hypothesis.extra.lark.from_lark`, with name-like
tokens padded by spaces so adjacent ones do not merge into one), arbitrary text, and valid
programs with a few characters deleted, inserted or duplicated. A text that does compile must
also survive the printer (IR -> source -> the same IR).

The bugs these found are fixed and kept fixed by test_compiler_regressions.py.
"""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
from pathlib import Path

from flsys_programs import valid_programs
from hypothesis import HealthCheck, event, example, given, note, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark
from lark import Lark
from lark.lexer import PatternStr

from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import CompileError, compile_source
from facelsys.compiler.diagnostics import FlsysError
from facelsys.compiler.parse import grammar_text, parser
from facelsys.compiler.printer import to_source

CATALOGUE = default_catalogue()

FUZZ = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# drawing from the grammar is slower: fewer examples keep each test well under 20 s
GRAMMAR_FUZZ = settings(FUZZ, max_examples=150)

# -- what every program must do -----------------------------------------------------------


def outcome(text: str) -> str:
    """'ok' or 'error' (a CompileError); anything else escaping fails the test."""
    try:
        compiled = compile_source(text, catalogue=CATALOGUE)
    except CompileError as error:
        assert error.errors and all(isinstance(e, FlsysError) for e in error.errors)
        assert str(error)  # renders
        return "error"
    check_printer_roundtrip(compiled.program)
    return "ok"


def check_printer_roundtrip(program) -> None:
    printed = to_source(program)
    note(printed)
    assert compile_source(printed, catalogue=CATALOGUE).program == program


# -- from the grammar ---------------------------------------------------------------------

GRAMMAR = Lark(grammar_text(), parser="lalr")


def padded(strategy: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return strategy.map(lambda s: f" {s} ")


def regex_of(name: str) -> str:
    return next(t for t in GRAMMAR.terminals if t.name == name).pattern.to_regexp()


KEYWORDS = {
    t.name: padded(st.just(t.pattern.value))
    for t in GRAMMAR.terminals
    if isinstance(t.pattern, PatternStr) and re.fullmatch(r"[a-z]+", t.pattern.value)
}
NAMES = [
    # labels, seeds, operators, schemes, params, roles, queries, functions
    "A", "B", "Body", "cube", "prism", "torus", "extrude", "inset", "stellate", "keep",
    "catmull_clark", "smooth", "dual", "height", "scale", "segments", "top", "sides",
    "child", "face", "size", "area", "gen", "i", "n", "normal", "x", "rand", "count",
    "neighbours", "min", "sqrt", "h", "k",
]  # fmt: skip
EXPLICIT = {
    **KEYWORDS,
    "NAME": padded(st.sampled_from(NAMES) | st.from_regex(regex_of("NAME"), fullmatch=True)),
    "NUMBER": padded(
        st.sampled_from(["0", "1", "2", "3", "0.5", "100", "1e3", "2.5e-1", "64", "65"])
        | st.from_regex(regex_of("NUMBER"), fullmatch=True)
    ),
    # never name a real file: imports resolve against the current folder
    "STRING": padded(st.sampled_from(['"no_such_file.flsys"', '"missing.obj"', '""', '"."'])),
    "COLOR": padded(
        st.sampled_from(["#c8c8c8", "#E03C28", "#12345", "#1"])
        | st.from_regex(r"#[0-9a-fA-F]{1,8}", fullmatch=True)
    ),
    "COMMENT": st.just("# a comment\n"),
    "WS": st.sampled_from([" ", "  ", "\n", "\t", "\n\n  "]),
    "PAINT_AT": padded(st.sampled_from(["at 0 on", "at 1 on", "at 2\non", "at final on"])),
    "PATHS": padded(
        st.sampled_from(["3", "3/top/sides.1", "0-5/top", "3/{top, sides.0-2}", "1/top,\n 2/x"])
        | st.from_regex(r"[0-9]{1,3}(/[a-z]{1,5}(\.[0-9]{1,2}){0,2}){0,3}", fullmatch=True)
    ),
}
GRAMMAR_TEXTS = from_lark(GRAMMAR, explicit=EXPLICIT)
# Whole programs from the grammar rarely get past "no seed" and "unknown label": also draw
# grammatical statements after a header that declares a few things.
HEADERS = ["", "seed cube\n", "seed cube\nlabel A\nlabel B(k) #c8c8c8\nparam h = 1 in 0 .. 2\n"]
STATEMENT_TEXTS = st.builds(
    lambda head, body: head + "\n".join(body),
    st.sampled_from(HEADERS),
    st.lists(from_lark(GRAMMAR, start="statement", explicit=EXPLICIT), max_size=6),
)


@GRAMMAR_FUZZ
@given(GRAMMAR_TEXTS)
@example("seed cube\nlabel A\nrule A -> extrude(height: 0.5 * size) { top: A }\n")
@example(" seed  cube \n label  A \n paint  A \n")
def test_grammar_texts_raise_only_diagnostics(text: str) -> None:
    event(outcome(text))


@GRAMMAR_FUZZ
@given(STATEMENT_TEXTS)
def test_grammar_statements_raise_only_diagnostics(text: str) -> None:
    event(outcome(text))


@settings(GRAMMAR_FUZZ, max_examples=60)
@given(GRAMMAR_TEXTS | STATEMENT_TEXTS)
def test_grammar_strategies_pad_names(text: str) -> None:
    """Adjacent names stay apart: every drawn text parses, as the grammar says it must."""
    parser().parse(text)


CLI_FUZZ = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@CLI_FUZZ
@given(GRAMMAR_TEXTS)
def test_cli_check_exits_0_or_2_on_grammar_texts(text: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.flsys"
        path.write_text(text, encoding="utf-8")
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["check", str(path)])
    assert code in (0, 2), err.getvalue()
    assert (code == 0) == ("ok (" in out.getvalue())
    if code == 2:
        assert re.search(r":\d+:\d+: error: |^error: ", err.getvalue(), re.MULTILINE)
    event(f"exit {code}")


# -- arbitrary text ------------------------------------------------------------------------

FLSYS_ALPHABET = st.sampled_from(
    [
        *"seedcubrlaiptnmwhfgxyz ABS_0123456789.#\"(){}[]:,%|<>=!+-*/^\n\t",
        "seed", "cube", "label", "rule", "->", "extrude", "paint", "where", "param", "each",
        "at", "finally", "rules", "random", "times", "start", "when", "size", "rand()",
    ]
)  # fmt: skip


@FUZZ
@given(st.text())
@example("")
@example("\x00")
@example("seed cube\r\nlabel A\r\n")
def test_arbitrary_text_raises_only_diagnostics(text: str) -> None:
    event(outcome(text))


@FUZZ
@given(st.lists(FLSYS_ALPHABET, max_size=60).map("".join))
def test_text_of_flsys_words_raises_only_diagnostics(text: str) -> None:
    event(outcome(text))


# -- mutated valid programs -------------------------------------------------------------

INSERTABLE = [*'()[]{},:%#."-<>=|*/^0123456789 \n', "e", "A", "x"]


@st.composite
def mutated_programs(draw) -> str:
    text = draw(valid_programs(max_labels=3, max_rules=3))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["delete", "insert", "duplicate"]))
        at = draw(st.integers(0, max(len(text) - 1, 0)))
        if kind == "delete":
            text = text[:at] + text[at + 1 :]
        elif kind == "insert":
            char = draw(st.sampled_from(INSERTABLE) | st.characters(codec="utf-8"))
            text = text[:at] + char + text[at:]
        else:
            text = text[:at] + text[at : at + 1] + text[at:]
    return text


@FUZZ
@given(mutated_programs())
def test_mutated_programs_raise_only_diagnostics(text: str) -> None:
    event(outcome(text))
