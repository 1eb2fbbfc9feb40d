"""The bounds every front end applies before it builds anything, in one place.

A rule file, a flag or a notebook call can ask for any number; these keep an absurd one from
becoming a hang or an allocation the machine cannot make. Each is far above what a real shape
needs; the face budget (`--max-faces`, `max_faces=`) is the bound users meet and raise.
"""

from __future__ import annotations

# Faces a run may reach unless told otherwise: sized so a run fits in memory here (24 GiB),
# about 1 KB of peak memory per output face.
DEFAULT_MAX_FACES = 20_000_000
# Generations a run may ask for (`generations N`, `-n N`): a program that grows doubles its
# faces at least every few generations and meets the face budget long before; one that does
# not grow must still end (a static program asked for 1e9 generations ran for ever).
MAX_GENERATIONS = 1000
# Repeats of one global step (`catmull_clark times N`).
MAX_TIMES = 1000
# Faces a built-in seed shape may have (`seed torus(100000, 100000)` asked numpy for 74.5 GiB).
MAX_SEED_FACES = 100_000_000
# How deep a rule file may nest, checked by the parser before any pass walks the tree (every
# pass recurses once per level, so these keep them all far from Python's recursion limit).
# An expression level is an operator applied to another's result (`not not x`, `- - x`,
# `(a - (b - c))`, `2 ^ 2 ^ 2`) or a function call (`min(min(...))`); a chain of one
# precedence (`a + b - c + ...`, `x or y or ...`, `a * b / c`) is one level however long,
# so a painted block's long `or` chain is fine.
MAX_EXPRESSION_DEPTH = 100
# Operators nested in outputs (`top: extrude { top: inset { ... } }`), all in one generation.
MAX_OPERATOR_DEPTH = 64
# Work a face-count prediction may do: groups of faces (label, label arguments, degree) sent
# through a rule or a scheme, role faces labelled, over all generations (a unit is ~20 us
# here, so this is a few seconds). The examples need under 1,000; a program past it cannot
# have its face budget checked, so it is refused as a run over the budget is.
MAX_PREDICTION_WORK = 200_000
# Global scheme applications in one run, over all its generations and finally steps
# (`generations 1000` with `each { dual times 1000 }` is 1,000,000): each takes about a
# millisecond even on a cube, and a mesh that does not grow never meets the face budget.
MAX_SCHEME_STEPS = 10_000
# Cases one `facelsys sweep` may have (the product of its -D values, samples, seeds and
# generation counts), counted from the flags before any case is listed: the client keeps a row
# per case in memory (about 1.3 KB: 1.3 GB for a million) and rewrites the table as cases
# finish (100,000 rows in about 2.7 s here, under load).
MAX_SWEEP_CASES = 1_000_000


def generation_count(value: object) -> int:
    """`value` if it is a generation count a run may ask for (0 to MAX_GENERATIONS), else a
    ValueError saying why: the one check of the counts callers give (`-n`, `--gens`,
    `generations=`); a file's own `generations` line is checked, located, by the checker."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"generations must be a whole number, got {value!r}")
    if value < 0:
        raise ValueError(f"{value} generations: need 0 or more")
    if value > MAX_GENERATIONS:
        raise ValueError(
            f"{value} generations: at most {MAX_GENERATIONS:,} (a growing program meets the face "
            "budget long before)"
        )
    return value
