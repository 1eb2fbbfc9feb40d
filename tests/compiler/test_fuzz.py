"""Fuzzing the compiler: whatever the text, only a facelsys diagnostic (`CompileError`) escapes.

Three sources of text: the grammar itself (`hypothesis.extra.lark.from_lark`, with name-like
tokens padded by spaces so adjacent ones do not merge into one), arbitrary text, and valid
programs with a few characters deleted, inserted or duplicated. A text that does compile must
also survive the printer (IR -> source -> the same IR).

Known compiler bugs (test_compiler_known_bugs.py) would make these tests fail at random, so
`known_bug()` (and the two checks in `check_printer_roundtrip`) recognise exactly those
failures and let them pass as a hypothesis `event`. Remove a case once its strict xfail
test there starts passing.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
import traceback
from pathlib import Path

import pytest
from flsys_programs import erase_draws, non_finite_constants, valid_programs
from hypothesis import HealthCheck, event, example, given, note, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark
from lark import Lark
from lark.lexer import PatternStr

from facelsys.cli import main
from facelsys.compiler import CompileError, compile_source
from facelsys.compiler.diagnostics import FlsysError
from facelsys.compiler.parse import grammar_text, parser
from facelsys.compiler.printer import to_source

FUZZ = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# drawing from the grammar is slower: fewer examples keep each test well under 20 s
GRAMMAR_FUZZ = settings(FUZZ, max_examples=150)

# -- recognising the known bugs -----------------------------------------------------------

CHECK_PY = os.path.join("facelsys", "compiler", "check.py")


def known_bug(error: BaseException) -> str | None:
    """The name of the known bug `error` comes from, or None for anything else."""
    frames = traceback.extract_tb(error.__traceback__)
    if not frames:
        return None
    last = frames[-1]
    if isinstance(error, RecursionError) and any(
        os.path.join("facelsys", "compiler") in f.filename for f in frames
    ):
        return "deep expressions overflow the Python stack"
    if (
        isinstance(error, ZeroDivisionError | OverflowError | ValueError | TypeError)
        and last.name == "fold"
        and last.filename.endswith(CHECK_PY)
    ):
        return f"constant folding raised {type(error).__name__}"
    if (
        isinstance(error, OverflowError)
        and "infinity" in str(error)
        and last.filename.endswith(CHECK_PY)
    ):
        return "a number literal too large for a float in a whole-number place"
    return None


def outcome(text: str) -> str:
    """'ok' or 'error' (a CompileError); a known bug is an event; anything else fails."""
    try:
        compiled = compile_source(text)
    except CompileError as error:
        assert error.errors and all(isinstance(e, FlsysError) for e in error.errors)
        assert str(error)  # renders
        return "error"
    except Exception as error:
        bug = known_bug(error)
        if bug is None:
            raise
        event(f"known bug: {bug}")
        return "known bug"
    check_printer_roundtrip(compiled.program)
    return "ok"


def check_printer_roundtrip(program) -> None:
    printed = to_source(program)
    note(printed)
    if non_finite_constants(program):
        event("known bug: a non-finite constant does not print as source")
        return
    again = compile_source(printed).program
    if again != program and erase_draws(again) == erase_draws(program):
        event("known bug: rand() draws renumbered by the printer's step order")
        return
    assert again == program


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
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(["check", str(path)])
        except Exception as error:
            if known_bug(error) is None:
                raise
            event(f"known bug: {known_bug(error)}")
            return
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


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("seed cube\nlabel A\nrule A when size > 1/0 -> keep\n", id="div0"),
        pytest.param("seed cube\nparam h = (-8) ^ 0.5\n", id="complex"),
        pytest.param("seed cube\nparam h = " + " + ".join(["1"] * 3000) + "\n", id="deep"),
        pytest.param("seed cube\ngenerations 1e999\n", id="infinite-whole"),
    ],
)
def test_known_bugs_are_recognised(text: str) -> None:
    """The tolerance above matches exactly the reported bugs. When this fails because the
    compiler now reports a CompileError, remove the bug's case from `known_bug`."""
    with pytest.raises(Exception) as caught:
        compile_source(text)
    assert not isinstance(caught.value, CompileError), "fixed: drop it from known_bug()"
    assert known_bug(caught.value) is not None
    assert known_bug(ZeroDivisionError("no traceback")) is None
