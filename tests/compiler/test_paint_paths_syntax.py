"""`paint L at K on PATHS`: the syntax, its IR (canonical paths), the printer's round trip and
`compact`'s brief form, and located, bounded errors for every way a path list can be wrong."""

from __future__ import annotations

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from facelsys.catalogue import default_catalogue
from facelsys.compiler import CompileError, compile_source
from facelsys.compiler import paths as paths_module
from facelsys.compiler.diagnostics import FlsysError
from facelsys.compiler.paths import (
    MAX_PAINT_PATHS,
    MAX_PATH_NESTING,
    MAX_PATH_SEGMENTS,
    PathText,
    canonical,
    compact,
    expand,
    parse_paths,
    wrapped,
)
from facelsys.compiler.printer import to_source
from facelsys.lang import ir

CATALOGUE = default_catalogue()

HEAD = """seed cube
generations 3
label A #ff0000
label Roof #00ff00
label Spike(h)
paint A
rule A -> extrude(segments: 2) { top: A }
each { rules }
at 3 { truncate }
"""


def program(lines: str) -> ir.Program:
    return compile_source(HEAD + lines, catalogue=CATALOGUE).program


def paths_of(lines: str) -> tuple[str, ...]:
    return program(lines).path_paints[0].paths


@pytest.mark.parametrize(
    ("written", "paths"),
    [
        ("3/top/sides.1", ("3/top/sides.1",)),
        ("3/top.0/sides.1.0", ("3/top/sides.1",)),  # .0 may be left out
        ("3/sides.0.1", ("3/sides.0.1",)),  # the second band of side 0
        ("2-4/top", ("2/top", "3/top", "4/top")),
        ("3/top/sides.0-2", ("3/top/sides", "3/top/sides.1", "3/top/sides.2")),
        ("{1, 3}/top", ("1/top", "3/top")),
        ("3/{top, sides.2/top}", ("3/sides.2/top", "3/top")),
        ("5/top, 3/top, 5/top", ("3/top", "5/top")),  # sorted, each once
        ("0/{top/{top, sides.1}, sides}", ("0/sides", "0/top/sides.1", "0/top/top")),
        ("3/top,\n    # a comment\n    4/top", ("3/top", "4/top")),  # wraps after a comma
        ("3/{\n  top, sides.1\n}", ("3/sides.1", "3/top")),
    ],
)
def test_each_path_form(written: str, paths: tuple[str, ...]) -> None:
    assert paths_of(f"paint Roof at 2 on {written}\n") == paths


def test_the_ir_names_when_and_what() -> None:
    p = program(
        "paint Roof at 0 on 3\npaint Spike(2) at 2 on 1/top\npaint Roof at final on 0/top/face\n"
    )
    assert [(x.at, x.paths) for x in p.path_paints] == [
        (0, ("3",)),
        (2, ("1/top",)),
        ("final", ("0/top/face",)),
    ]
    assert p.path_paints[1].label == ir.LabelOut(2, (ir.Const(2.0),))
    assert p.paints_at(2) == (p.path_paints[1],)
    assert p.path_paints[0].source == "<string>:10"


def test_a_paint_line_before_an_at_step_is_still_two_statements() -> None:
    """`paint A` then `at 2 { ... }`: the lexer tells it from `paint A at 2 on`."""
    p = program("paint Roof\nat 2 { catmull_clark }\n")
    assert not p.path_paints and len(p.paints) == 2 and p.at[0][0] == 2


def test_print_and_compile_again_is_the_same_program() -> None:
    lines = (
        "paint Roof at 2 on 3/top/sides.1, 3/top/{sides.2, top}, 5/top, 0-5/sides.1\n"
        "paint Spike(size * 2) at 1 on 0/sides.0.1\n"
        "paint Roof at final on "
        + ", ".join(f"{k}/top/sides.{i}" for k in range(6) for i in (0, 2))
    )
    p = program(lines + "\n")
    printed = to_source(p)
    again = compile_source(printed, catalogue=CATALOGUE).program
    assert again == p
    assert to_source(again) == printed
    assert (
        "paint Roof at 2 on 0-2/sides.1, 3/{sides.1, top/{sides.1-2, top}}, 4/sides.1, "
        "5/{sides.1, top}\n" in printed
    )
    assert "paint Roof at final on 0-5/top/{sides, sides.2}" in printed


def test_many_paths_print_briefly_on_short_lines() -> None:
    paths = [f"{s}/top/{_segment('sides', i, 0)}/top" for s in range(6) for i in range(4)] + [
        f"{s}/{_segment('sides', i, 0)}/top/{_segment('sides', j, 0)}"
        for s in range(600)
        for i in range(4)
        for j in (0, 2, 3)
    ]
    items = compact(canonical(paths))
    assert len(items) <= 3
    lines = wrapped("paint Roof at 3 on", items, 96)
    assert all(len(line) <= 100 for line in lines)
    text = "\n".join(lines)
    read = parse_paths(PathText(text[len("paint Roof at 3 on ") :], "x", 1, 1))
    assert canonical(expand(read)) == canonical(paths)


SEGMENT = st.tuples(
    st.sampled_from(["top", "sides", "face", "vertex"]), st.integers(0, 6), st.integers(0, 2)
)
PATH = st.tuples(st.integers(0, 40), st.lists(SEGMENT, max_size=4)).map(
    lambda p: "/".join([str(p[0])] + [_segment(*s) for s in p[1]])
)


def _segment(role: str, index: int, rank: int) -> str:
    return role if not (index or rank) else f"{role}.{index}" + (f".{rank}" if rank else "")


@settings(max_examples=200, deadline=None)
@given(st.lists(PATH, min_size=1, max_size=60), st.integers(20, 120))
def test_compact_names_exactly_the_paths(paths: list[str], width: int) -> None:
    """Whatever set of paths, the brief form, wrapped at any width, reads back as that set."""
    items = compact(canonical(paths))
    text = "\n".join(wrapped("", items, width)).strip()
    assert canonical(expand(parse_paths(PathText(text, "x", 1, 1)))) == canonical(paths)


def errors_of(lines: str) -> list:
    with pytest.raises(CompileError) as caught:
        compile_source(HEAD + lines, catalogue=CATALOGUE)
    return caught.value.errors


LINE = HEAD.count("\n") + 1  # the line the paint line is on


@pytest.mark.parametrize(
    ("written", "column", "message", "hint"),
    [
        ("3//top", 22, "expected a seed face number, a role name or '{'", "3/top/sides.1"),
        ("3/top/sides.", 32, "expected a number (the role index)", "sides.2"),
        ("3/top/sides.1-", 34, "expected the end of the range", "a-b"),
        ("3/top/sides.3-1", 32, "the range 3-1 is empty", "1-3"),
        ("3/{top, sides", 33, "expected ',' or '}'", "is not closed"),
        ("3/top 4/top", 26, "unexpected '4'", "expected"),  # Lark's: the list ended
        ("3/top/sides.99999999999", 32, "too large for a path", None),
        ("top/sides", 20, "a path starts with its seed face's number, not 'top'", "3/top"),
        ("3/top/4", 26, "only a path's first step is a seed face number", None),
        (
            "3/top/sidse.1",
            26,
            "no operator or scheme of the program makes faces of role 'sidse'",
            "sides",
        ),
        ("3/vertex", 22, "role 'vertex' by generation 2", "roles made by generation 2"),
        ("3/top$", 25, "unexpected character '$'", None),
        ("3/top, $", 27, "unexpected character", None),
    ],
)
def test_a_malformed_path_is_a_located_error(
    written: str, column: int, message: str, hint: str | None
) -> None:
    errors = errors_of(f"paint Roof at 2 on {written}\n")
    error = errors[0]
    assert (error.span.line, error.span.column) == (LINE, column), error.message
    assert message in error.message
    assert hint is None or hint in (error.hint or "")


def test_a_role_made_later_is_an_error_then_and_fine_after() -> None:
    """`truncate` runs at generation 3: its vertex faces have no path at 2, they have at 3."""
    assert errors_of("paint Roof at 2 on 3/vertex\n")
    assert paths_of("paint Roof at 3 on 3/vertex.0.1\n") == ("3/vertex.0.1",)
    assert errors_of("paint Roof at 0 on 3/top\n")[0].message.endswith("by generation 0")


def test_at_beyond_the_generations_is_a_located_warning_and_kept() -> None:
    """Like an `at N` block past the end: lowering `generations` below a line the page wrote
    keeps the file running; `run -n` past it applies the line."""
    compiled = compile_source(HEAD + "paint Roof at 4 on 3/top\n", catalogue=CATALOGUE)
    (warning,) = [w for w in compiled.warnings if "never applies" in w.message]
    assert (warning.span.line, warning.span.column) == (LINE, 15)
    assert warning.message == "paint at 4 never applies: the program has 3 generations"
    assert "-n 5" in (warning.hint or "")
    assert [(p.at, p.paths) for p in compiled.program.path_paints] == [(4, ("3/top",))]
    for bad in ("99999999999999999999999", "1001"):
        error = errors_of(f"paint Roof at {bad} on 3\n")[0]
        assert (error.span.line, error.span.column) == (LINE, 15)
        assert "at needs a whole number" in error.message


def test_unknown_label_and_argument_count_are_located() -> None:
    assert "unknown label 'Rof'" in errors_of("paint Rof at 1 on 3/top\n")[0].message
    error = errors_of("paint Spike at 1 on 3/top\n")[0]
    assert "takes 1 argument" in error.message
    error = errors_of("paint Spike(face) at 1 on 3/top\n")[0]
    assert "face" in error.message


def test_hostile_path_lists_are_refused_bounded() -> None:
    deep = "3/" + "{" * (MAX_PATH_NESTING + 5) + "top" + "}" * (MAX_PATH_NESTING + 5)
    error = errors_of(f"paint Roof at 2 on {deep}\n")[0]
    assert "nested deeper" in error.message and error.span.line == LINE
    long = "3" + "/top" * (MAX_PATH_SEGMENTS + 10)  # 400 kB, one path
    error = errors_of(f"paint Roof at 2 on {long}\n")[0]
    assert f"more than {MAX_PATH_SEGMENTS:,} segments" in error.message
    wide = "0-2147483647/top/sides.0-2147483647"
    error = errors_of(f"paint Roof at 2 on {wide}\n")[0]
    assert f"more than {MAX_PAINT_PATHS:,} faces" in error.message
    assert error.span.line == LINE
    many = errors_of(
        "".join("paint Roof at 2 on 0-999/top/sides.0-999/{top, sides.0-9}\n" for _ in range(3))
    )
    assert "more than" in many[0].message


def test_path_errors_of_several_lines_are_all_reported() -> None:
    errors = errors_of("paint Roof at 2 on 3//x\npaint Roof at 1 on 4/top/\n")
    assert [e.span.line for e in errors] == [LINE, LINE + 1]


LISTS = st.lists(PATH, min_size=1, max_size=8).map(lambda paths: ", ".join(compact(paths)))


@settings(max_examples=500, deadline=None)
@given(st.one_of(st.text(alphabet="0123456789/.-,{} \n#abtop_", max_size=40), LISTS))
@example("3/{top, sides.0-3/{top,\n # c\n sides.1.2}}, 0-5/face")
@example("3/{" * 33 + "top" + "}" * 33)
@example("3/top.1-0")
def test_the_fast_and_the_careful_reading_agree(text: str) -> None:
    """A list reads in one fast pass, or (with a mistake) again carefully to explain it: both
    take the same lists to the same paths."""
    where = PathText(text, "x", 1, 1)
    try:
        fast = paths_module._fast(text)
    except paths_module._Mistake:
        fast = None
    try:
        careful = paths_module._Scanner(where)
        items = careful.items(0)
        careful = items if careful.peek()[0] is None else None
    except FlsysError:
        careful = None
    assert fast == careful
