"""Valid programs survive parse -> IR -> pretty-print -> parse unchanged.

`flsys_programs.valid_programs()` draws whole programs the compiler must accept; their IR,
printed back to source by `to_source`, must compile to the same IR, and printing is a fixed
point. The JSON form of the IR must be JSON.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from flsys_programs import valid_programs
from hypothesis import HealthCheck, example, given, settings

from facelsys.catalogue import default_catalogue
from facelsys.cli import main
from facelsys.compiler import compile_file, compile_source
from facelsys.compiler.printer import to_source
from facelsys.lang import ir

CATALOGUE = default_catalogue()

ROUNDTRIP = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

HAND_WRITTEN = """\
seed prism(5, 0.5)
generations 3
random 7
label Body #c8c8c8
label Spike(k) #e03c28
label RimA
label RimB #28C864
param h = 0.5 in 0 .. 2
param s = h + 0.1
paint Body
paint Spike(0) where normal.z > 0.9 and face != 2
rule Body when not (any neighbour is RimA)  # line breaks are free inside a statement
    -> extrude(height: h * size, scale: s + 0.2, segments: 2)
       { top: Spike(0), sides: [RimA, RimB] start random }
rule Body -> 70%: inset(scale: 0.5) { top: Body } | 30%: keep
rule Spike(k) when k < 3 -> stellate(height: size * 0.8 ^ k) { sides: Spike(k + 1) }
rule Spike(k) -> dome { top: doo_sabin(tau: 0.25) { top: [RimA] start 2, sides: Spike(i / n) } }
rule RimA when count(neighbours, Spike) >= 1 and gen < 2 -> relabel { face: RimB }
each { rules catmull_clark(smooth: false) { child: Body } }
at 2 { checkerboard(thickness: 0.25) { face: RimA, edge: RimB, corner: RimB } times 2 }
finally { smooth }
"""


def roundtrip(text: str) -> ir.Program:
    compiled = compile_source(text, catalogue=CATALOGUE)
    program = compiled.program
    printed = to_source(program)
    again = compile_source(printed, catalogue=CATALOGUE)
    assert again.program == program, f"IR changed through:\n{printed}"
    assert to_source(again.program) == printed, "to_source is not a fixed point"
    assert sorted(w.message for w in again.warnings) == sorted(
        w.message for w in compiled.warnings
    ), "printing changed the warnings"
    data = json.loads(program.to_json())
    assert data["node"] == "Program"
    assert [rule["source"] for rule in data["rules"]] == [r.source for r in program.rules]
    assert without_sources(json.loads(again.program.to_json())) == without_sources(data)
    return program


def without_sources(data: Any) -> Any:
    """The JSON IR without the provenance of rules and scheme steps (file:line differs
    between source and print)."""
    if isinstance(data, dict):
        return {k: without_sources(v) for k, v in data.items() if k != "source"}
    if isinstance(data, list):
        return [without_sources(v) for v in data]
    return data


@ROUNDTRIP
@given(valid_programs())
@example(HAND_WRITTEN)
@example("seed cube\nlabel A\n")
def test_valid_programs_roundtrip_through_the_printer(text: str) -> None:
    roundtrip(text)


def test_hand_written_program_lowers_as_expected() -> None:
    program = roundtrip(HAND_WRITTEN)
    assert program.seed == ir.SeedShape("prism", (5.0, 0.5))
    assert (program.generations, program.random_seed) == (3, 7)
    assert [label.name for label in program.labels] == ["Body", "Spike", "RimA", "RimB"]
    assert program.labels[1] == ir.Label("Spike", (0xE0, 0x3C, 0x28), 1)
    assert program.labels[2].color is None
    assert program.params == (ir.Param("h", 0.5, 0.0, 2.0), ir.Param("s", 0.6, None, None))
    assert len(program.rules) == 5
    body = program.rules[0].alternatives[0].apply
    assert body.args[1] == ("scale", ir.Const(0.8))  # s + 0.2, folded
    assert body.outputs[1] == (
        "sides",
        ir.Modulus((ir.LabelOut(2), ir.LabelOut(3)), None),
    )
    assert [a.weight for a in program.rules[1].alternatives] == [70.0, 30.0]
    assert [type(s).__name__ for s in program.steps_of(2)] == ["RulesPass", "Scheme", "Scheme"]
    assert program.at[0][1][0].times == 2
    assert program.final == (ir.Scheme("smooth", (), (), 1),)


def test_cli_compile_prints_the_canonical_source(tmp_path: Path, capsys) -> None:
    path = tmp_path / "p.flsys"
    path.write_text(HAND_WRITTEN)
    assert main(["compile", str(path), "--ir"]) == 0
    out, _ = capsys.readouterr()
    assert out == to_source(compile_file(path, catalogue=CATALOGUE).program)
    assert main(["compile", str(path), "--ir", "--json"]) == 0
    out, _ = capsys.readouterr()
    assert json.loads(out) == compile_file(path, catalogue=CATALOGUE).program.to_dict()


def test_generated_names_avoid_reserved_words() -> None:
    from flsys_programs import FORMAL_NAMES, LABEL_NAMES, PARAM_NAMES, RESERVED

    assert not RESERVED & {*LABEL_NAMES, *FORMAL_NAMES, *PARAM_NAMES}
    assert not set(FORMAL_NAMES) & set(PARAM_NAMES)  # formals never shadow params (a bug)


@pytest.mark.parametrize(
    ("value", "printed"),
    [(4.0, "4"), (0.0, "0"), (100.0, "100"), (0.5, "0.5"), (1e-05, "1e-05"), (1e20, "1e+20")],
)
def test_whole_numbers_print_without_a_decimal_point(value: float, printed: str) -> None:
    text = f"seed cube\nlabel A\nrule A -> extrude(height: {value!r}) {{ top: A }}\n"
    text += "each { rules kis(degree: 4) }\n"
    program = compile_source(text, catalogue=CATALOGUE).program
    source = to_source(program)
    assert f"extrude(height: {printed})" in source
    assert "kis(degree: 4)" in source
    assert compile_source(source, catalogue=CATALOGUE).program == program
