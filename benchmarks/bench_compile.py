"""Compile time of a large rule file: 1,000 rules over 200 labels (the goal: under 1 s).

Run: python benchmarks/bench_compile.py [--rules N] [--repeat R]
Prints the median over R runs of parse, check + lower, and the total, after a warm-up.
"""

from __future__ import annotations

import argparse
import statistics
import time

from facelsys.compiler import compile_source
from facelsys.compiler.parse import parse

OPERATORS = [
    "extrude(height: 0.3 * size, scale: 0.8) {{ top: L{a}, sides: [L{b}, L{c}] start random }}",
    "stellate(height: 0.5 * size) {{ sides: L{a} }}",
    "octahedral {{ top: L{a}, sides: L{b}, corners: L{c} }}",
    "inset(scale: 0.6) {{ top: stellate(height: 0.2 * size) {{ sides: L{b} }} }}",
    "60%: extrude(height: size) {{ top: L{a} }} | 40%: keep",
]


def program(rules: int, labels: int = 200) -> str:
    lines = ["seed cube", "generations 3", "random 1", "param h = 0.5 in 0 .. 1"]
    lines += [f"label L{k}" for k in range(labels)]
    lines.append("paint L0")
    for r in range(rules):
        a, b, c = (r * 7 + 1) % labels, (r * 11 + 2) % labels, (r * 13 + 3) % labels
        body = OPERATORS[r % len(OPERATORS)].format(a=a, b=b, c=c)
        guard = f" when size > {0.001 * (r % 10):g} and gen < 9" if r % 3 else ""
        lines.append(f"rule L{r % labels}{guard} -> {body}")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rules", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    text = program(args.rules)
    compile_source(text)  # warm-up: builds the parser once
    parse_times, total_times = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        parse(text, "<bench>")
        t1 = time.perf_counter()
        compile_source(text)
        t2 = time.perf_counter()
        parse_times.append(t1 - t0)
        total_times.append(t2 - t1)
    lines = text.count("\n")
    print(f"{args.rules} rules, {lines} lines, {len(text):,} characters")
    print(f"parse (grammar -> AST)         {statistics.median(parse_times):.3f} s")
    print(f"compile (parse, check, lower)  {statistics.median(total_times):.3f} s  (goal < 1 s)")


if __name__ == "__main__":
    main()
