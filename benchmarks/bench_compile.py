"""Compile time against program size: it should grow linearly, per phase.

Programs of 1k, 10k and 100k terms in one expression (`height: 0.001 * size * (0*k + 1*k +
...) / N`, k a rule parameter, so no term folds away), and a rule file of 1,000 rules over 200
labels. Prints the median over R runs of each phase's CPU time (parse, check, lower: other
processes on a shared machine change wall times more than CPU times), the total, the wall
time, and the CPU time per term; the last column should stay flat as the programs grow.

Run: python benchmarks/bench_compile.py [--terms 1000 10000 100000] [--rules 1000] [--repeat R]
"""

from __future__ import annotations

import argparse
import statistics
import time

from facelsys.catalogue import default_catalogue
from facelsys.compiler.check import Checker
from facelsys.compiler.lower import Lowering
from facelsys.compiler.parse import parse, paused_collection

OPERATORS = [
    "extrude(height: 0.3 * size, scale: 0.8) {{ top: L{a}, sides: [L{b}, L{c}] start random }}",
    "stellate(height: 0.5 * size) {{ sides: L{a} }}",
    "octahedral {{ top: L{a}, sides: L{b}, corners: L{c} }}",
    "inset(scale: 0.6) {{ top: stellate(height: 0.2 * size) {{ sides: L{b} }} }}",
    "60%: extrude(height: size) {{ top: L{a} }} | 40%: keep",
]


def terms_program(terms: int) -> str:
    """One rule whose height is a sum of `terms` per-face products."""
    total = " + ".join(f"{t}*k" for t in range(terms))
    return (
        "seed cube\nlabel A(k)\npaint A(1)\n"
        f"rule A(k) -> extrude(height: 0.001 * size * ({total}) / {terms}) {{ top: A(k) }}\n"
    )


def rules_program(rules: int, labels: int = 200) -> str:
    """`rules` rules over `labels` labels, with guards, nesting and stochastic choice."""
    lines = ["seed cube", "generations 3", "random 1", "param h = 0.5 in 0 .. 1"]
    lines += [f"label L{k}" for k in range(labels)]
    lines.append("paint L0")
    for r in range(rules):
        a, b, c = (r * 7 + 1) % labels, (r * 11 + 2) % labels, (r * 13 + 3) % labels
        body = OPERATORS[r % len(OPERATORS)].format(a=a, b=b, c=c)
        guard = f" when size > {0.001 * (r % 10):g} and gen < 9" if r % 3 else ""
        lines.append(f"rule L{r % labels}{guard} -> {body}")
    return "\n".join(lines) + "\n"


def phases(text: str) -> dict[str, float]:
    """CPU seconds of each compiler phase for `text` (one run), and the wall time."""
    catalogue = default_catalogue()
    with paused_collection():  # as compile_file runs the phases
        wall, t0 = time.perf_counter(), time.process_time()
        module = parse(text, "<bench>")
        t1 = time.process_time()
        symbols = Checker(catalogue).check([module])
        t2 = time.process_time()
        assert not symbols.errors, symbols.errors
        Lowering(symbols, catalogue).program([module])
        t3 = time.process_time()
    return {
        "parse": t1 - t0,
        "check": t2 - t1,
        "lower": t3 - t2,
        "total": t3 - t0,
        "wall": time.perf_counter() - wall,
    }


def median_phases(text: str, repeat: int) -> dict[str, float]:
    runs = [phases(text) for _ in range(repeat)]
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def report(name: str, text: str, units: int, unit: str, repeat: int) -> None:
    times = median_phases(text, repeat)
    per = times["total"] / units * 1e6
    print(
        f"{name:<14} {len(text):>10,} chars  parse {times['parse']:7.3f} s  "
        f"check {times['check']:7.3f} s  lower {times['lower']:7.3f} s  "
        f"total {times['total']:7.3f} s  (wall {times['wall']:7.3f} s)  {per:6.1f} us/{unit}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--terms", type=int, nargs="*", default=[1000, 10000, 100000])
    parser.add_argument("--rules", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    phases(terms_program(10))  # warm-up: builds (or loads) the parser once
    for terms in args.terms:
        report(f"{terms:,} terms", terms_program(terms), terms, "term", args.repeat)
    if args.rules:
        report(f"{args.rules:,} rules", rules_program(args.rules), args.rules, "rule", args.repeat)


if __name__ == "__main__":
    main()
