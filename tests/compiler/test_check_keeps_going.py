"""The checker keeps checking after an error (issue 14, item 7): each independent mistake in
a file is reported once, wherever it stands, and no mistake is reported as many.

An unknown operator, scheme, function, label, role or parameter, or a param whose value has
an error, stops nothing else from being checked: label references, argument expressions and
nested operators around it are checked still, by what is known (an unknown operator's
parameters and roles cannot be judged, so they are not reported).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from facelsys.catalogue import default_catalogue
from facelsys.compiler import CompileError, compile_source

CATALOGUE = default_catalogue()

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def errors_of(text: str, defines: dict[str, float] | None = None) -> list[tuple[int, int, str]]:
    """(line, column, message) of every error, in source order."""
    with pytest.raises(CompileError) as caught:
        compile_source(text, defines, catalogue=CATALOGUE)
    return [(e.span.line, e.span.column, e.message) for e in caught.value.errors]


def test_spiky_cube_with_a_misspelt_operator_and_label_reports_both() -> None:
    text = (EXAMPLES / "spiky-cube.flsys").read_text()
    broken = text.replace("-> extrude", "-> extrud").replace("top: Spike", "top: Spkie")
    assert errors_of(broken) == [
        (16, 15, "unknown operator 'extrud'"),
        (16, 59, "unknown label 'Spkie'"),
    ]


def test_role_block_on_the_next_line_of_an_unknown_operator() -> None:
    text = "seed cube\nlabel Body\nlabel Spike\nrule Body -> extrud(height: 1)\n  { top: Spkie }\n"
    assert errors_of(text) == [
        (4, 14, "unknown operator 'extrud'"),
        (5, 10, "unknown label 'Spkie'"),
    ]


HEAD = "seed cube\nlabel A\nlabel B\nlabel K(k)\n"


@pytest.mark.parametrize(
    ("lines", "expected"),
    [
        pytest.param(
            "rule Aa -> extrude { top: Bb }",
            [(5, 6, "unknown label 'Aa'"), (5, 27, "unknown label 'Bb'")],
            id="unknown-label-in-the-head",
        ),
        pytest.param(
            "rule A -> extrude { top: stelate(height: hh) { sides: Bb } }",
            [
                (5, 26, "unknown operator 'stelate'"),
                (5, 42, "unknown name 'hh'"),
                (5, 55, "unknown label 'Bb'"),
            ],
            id="unknown-operator-in-a-nested-role",
        ),
        pytest.param(
            "rule A -> extrude { tpo: Bb, top: B, top: Cc }",
            [
                (5, 21, "extrude has no role 'tpo'"),
                (5, 26, "unknown label 'Bb'"),
                (5, 38, "extrude: role 'top' given twice"),
                (5, 43, "unknown label 'Cc'"),
            ],
            id="unknown-and-repeated-roles",
        ),
        pytest.param(
            "rule A -> 50%: extrude { top: Bb } | 50%: stelate { sides: Cc }",
            [
                (5, 31, "unknown label 'Bb'"),
                (5, 43, "unknown operator 'stelate'"),
                (5, 60, "unknown label 'Cc'"),
            ],
            id="stochastic-alternatives",
        ),
        pytest.param(
            "rule A -> extrude(heigth: sizee, height: tru)",
            [
                (5, 19, "extrude has no parameter 'heigth'"),
                (5, 27, "unknown name 'sizee'"),
                (5, 42, "unknown name 'tru'"),
            ],
            id="unknown-parameter-and-its-value",
        ),
        pytest.param(
            "rule A -> extrude { top: Kk(1 / 0), sides: K(nn) }",
            [
                (5, 26, "unknown label 'Kk'"),
                (5, 29, "cannot compute this value"),
                (5, 46, "unknown name 'nn'"),
            ],
            id="arguments-of-an-unknown-label",
        ),
        pytest.param(
            "rule A when sqrtt(ss) > 0 or sqrt(1, vv) > 0 -> keep",
            [
                (5, 13, "unknown function 'sqrtt'"),
                (5, 19, "unknown name 'ss'"),
                (5, 30, "sqrt takes 1 argument, got 2"),
                (5, 38, "unknown name 'vv'"),
            ],
            id="arguments-of-an-unknown-function",
        ),
        pytest.param(
            "paint B where any neighbour is Bx",
            [
                (5, 15, "unknown label 'Bx'"),
                (5, 15, "neighbour context is not available here"),
            ],
            id="neighbours-where-there-are-none",
        ),
        pytest.param(
            "each { loop_styl(smooth: zz) { face: Ff } }\n"
            "at 2 { loop_style(smoth: 1 / 0) { fac: Hh } }\n"
            "finally { catmull_clark { child: extrud { top: Jj } } }",
            [
                (5, 8, "unknown scheme 'loop_styl'"),
                (5, 26, "unknown name 'zz'"),
                (5, 38, "unknown label 'Ff'"),
                (6, 19, "loop_style has no parameter 'smoth'"),
                (6, 26, "cannot compute this value"),
                (6, 35, "loop_style has no role 'fac'"),
                (6, 40, "unknown label 'Hh'"),
                (7, 34, "a scheme's role takes labels, not an operator"),
                (7, 48, "unknown label 'Jj'"),
            ],
            id="each-at-finally",
        ),
    ],
)
def test_every_independent_mistake_is_reported(
    lines: str, expected: list[tuple[int, int, str]]
) -> None:
    found = errors_of(HEAD + lines + "\n")
    assert len(found) == len(expected), found
    for (line, column, message), (want_line, want_column, want) in zip(
        found, expected, strict=True
    ):
        assert (line, column) == (want_line, want_column) and want in message, found


def test_a_seed_and_a_label_line_report_every_mistake() -> None:
    assert errors_of("seed cub(1 / 0)\nlabel A\nlabel A #12345\n") == [
        (1, 1, "unknown seed 'cub'"),
        (1, 10, "cannot compute this value: 1 / 0 divides by zero"),
        (3, 1, "label 'A' is declared twice"),
        (3, 1, "colour #12345 is not of the form #rrggbb"),
    ]


def test_param_declared_twice_or_reserved_still_has_its_value_checked() -> None:
    found = errors_of("seed cube\nparam h = 1\nparam h = sqrt(-1)\nparam size = hh\n")
    assert [(line, column) for line, column, _ in found] == [(3, 1), (3, 11), (4, 1), (4, 14)]


# -- no cascades ---------------------------------------------------------------------------


def test_a_param_whose_value_is_wrong_is_one_error_not_one_per_use() -> None:
    text = (
        "seed cube\nlabel A\nparam h = hh * 2 in 0 .. 3\n"
        "rule A when h > 1 -> extrude(height: h * size) { top: A }\n"
        "each { loop_style(smooth: h > 1) }\n"
    )
    assert errors_of(text) == [(3, 11, "unknown name 'hh'")]
    assert errors_of(text, {"h": 2.0}) == [(3, 11, "unknown name 'hh'")]  # -D h is fine


def test_an_unknown_operator_or_scheme_does_not_report_its_parameters_or_roles() -> None:
    text = (
        "seed cube\nlabel A\n"
        "rule A -> extrud(height: 1, anything: 2) { top: A, whatever: A }\n"
        "each { smoth(strength: 0.5) { face: A, spam: A } }\n"
    )
    assert errors_of(text) == [
        (3, 11, "unknown operator 'extrud'"),
        (4, 8, "unknown scheme 'smoth'"),
    ]
