"""Hostile input for test_hostile.py, made deterministically (a fixed random seed): rule files
mutated from the examples, deep nesting, huge numbers, special files where a file is
expected, and mesh files mutated byte by byte. Each case is a command line and the files it
needs, written into a folder of the test's own.
"""

from __future__ import annotations

import os
import random
import struct
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.flsys"))

# numbers an attacker (or a typo) puts where a small one goes
HUGE = ["1e308", "1e26", "99999999999999999999999", "-1e308", "1e-320", "0", "-0", "480", "1e9"]
# fragments spliced into rule files
TOKENS = [
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    "->",
    "%",
    ":",
    ",",
    "|",
    "when",
    "not",
    "and",
    "or",
    "^ 0.5",
    "/ 0",
    "* 1e308",
    "- 2",
    "(i - 2) ^ 0.5",
    "sqrt(-1)",
    "rand()",
    "start random",
    "start 99999999999999999999999",
    "times 1e30",
    "generations 1e9",
    "generations 1e26",
    "keep",
    "stellate",
    "extrude",
    "at 0 {",
    "each {",
    "finally {",
    "dual_",
    "\x00",
    "\xff",
    "\u2028",
    "\f",
    "\r",
    "\t",
    "#",
    '"',
    'import "/dev/zero"',
    "seed torus(100000, 100000)",
    "seed prism(1e30)",
]


def mutations(text: str, rng: random.Random, count: int) -> Iterator[str]:
    """`count` variants of `text`, each with 1-3 deletions, duplications, spliced tokens,
    extreme numbers or repeated and dropped lines."""
    for _ in range(count):
        chars = list(text)
        for _ in range(rng.randint(1, 3)):
            kind = rng.choice(["delete", "duplicate", "insert", "number", "line"])
            at = rng.randrange(max(len(chars), 1))
            if kind == "delete":
                del chars[at : at + rng.randint(1, 12)]
            elif kind == "duplicate":
                chars[at:at] = chars[at : at + rng.randint(1, 40)]
            elif kind == "insert":
                chars[at:at] = list(" " + rng.choice(TOKENS) + " ")
            elif kind == "number":
                digits = [i for i, c in enumerate(chars) if c.isdigit()]
                if digits:
                    spot = rng.choice(digits)
                    end = spot
                    while end < len(chars) and (chars[end].isdigit() or chars[end] == "."):
                        end += 1
                    chars[spot:end] = list(rng.choice(HUGE))
            else:  # a whole line repeated or dropped
                lines = "".join(chars).split("\n")
                k = rng.randrange(len(lines))
                lines[k:k] = [lines[k]] * rng.randint(0, 3) if rng.random() < 0.7 else []
                chars = list("\n".join(lines))
        yield "".join(chars)


def _nested(depth: int, inner: str) -> str:
    return "(" * depth + inner + ")" * depth


def deep_programs() -> dict[str, str]:
    """Nesting and chains deep enough to overflow a recursive parser, checker or evaluator."""
    head = "seed cube\nlabel A\nlabel B\n"
    nested_ops = "rule A -> " + "extrude { top: " * 15 + "B" + " }" * 15 + "\n"
    thousand_ops = "rule A -> " + "inset { top: " * 1000 + "B" + " }" * 1000 + "\n"
    return {
        "parens-10k": head + f"paint B where {_nested(10_000, 'normal.z')} > 0\n",
        "parens-1k": head + f"paint B where {_nested(1000, 'normal.z')} > 0\n",
        "or-chain-1k": head + "paint B where " + " or ".join(["normal.z > 0.5"] * 1000) + "\n",
        "not-chain-5k": head + "paint B where " + "not " * 5000 + "normal.z > 0\n",
        "sum-3k": head + "rule A -> extrude(height: " + " + ".join(["0.001"] * 3000) + ")\n",
        "minus-chain-10k": head + "rule A -> extrude(height: " + "-" * 10_000 + "1)\n",
        "nested-ops-15": head + nested_ops,
        "nested-ops-1000": head + thousand_ops,
        "times-1e30": head + "rule A -> extrude\neach { dual times 1e30 }\n",
        "times-1e6": head + "each { dual times 1000000 }\n",
        "generations-1e9-static": head + "generations 1000000000\n",
        "generations-1e26": head + "generations 1e26\nrule A -> extrude { top: A }\n",
        "start-huge": head + "rule A -> extrude { sides: [A, B] start 99999999999999999999999 }\n",
        "label-arg-huge": "seed cube\nlabel A(k)\npaint A(1e308 * 10)\n"
        "rule A(k) -> extrude(height: 0.1 * size) { top: A(k * 1e308) }\n",
        "power-negative": "seed cube\nlabel A\nlabel C(k)\n"
        "rule A -> extrude { top: A, sides: C((i - 2) ^ 0.5) }\n",
        "divide-zero": head + "rule A -> extrude(height: size / (i - i)) { top: B }\n",
        "seed-torus-huge": "seed torus(100000, 100000)\nlabel A\n",
        "seed-prism-1e30": "seed prism(1e30)\nlabel A\n",
        "many-labels": "seed cube\n" + "".join(f"label L{k}\n" for k in range(20_000)),
        "long-line": "seed cube\nlabel A\n# " + "x" * 2_000_000 + "\n",
    }


def special_files(folder: Path) -> dict[str, Path]:
    """Paths that are not regular files, made in `folder`: a FIFO, symlink loops, devices."""
    fifo = folder / "fifo.flsys"
    if not fifo.exists():
        os.mkfifo(fifo)
    loop_a, loop_b = folder / "loop-a.flsys", folder / "loop-b.flsys"
    for link, target in ((loop_a, loop_b), (loop_b, loop_a)):
        if not link.is_symlink():
            link.symlink_to(target.name)
    to_zero = folder / "zero.flsys"
    if not to_zero.is_symlink():
        to_zero.symlink_to("/dev/zero")
    directory = folder / "dir.flsys"
    directory.mkdir(exist_ok=True)
    return {
        "fifo": fifo,
        "loop": loop_a,
        "zero-link": to_zero,
        "dev-zero": Path("/dev/zero"),
        "dev-urandom": Path("/dev/urandom"),
        "directory": directory,
    }


def mesh_variants(cube_files: dict[str, bytes], rng: random.Random, count: int) -> Iterator:
    """(name, suffix, bytes) of meshes damaged byte by byte, truncated or given huge counts."""
    for suffix, data in sorted(cube_files.items()):
        for k in range(count):
            raw = bytearray(data)
            kind = ["flip", "truncate", "splice", "count"][k % 4]
            if kind == "flip":
                for _ in range(rng.randint(1, 8)):
                    raw[rng.randrange(len(raw))] = rng.randrange(256)
            elif kind == "truncate":
                raw = raw[: rng.randrange(1, len(raw))]
            elif kind == "splice":
                at = rng.randrange(len(raw))
                raw[at:at] = rng.choice(
                    [
                        b" 1e308",
                        b" -1",
                        b" 4.5",
                        b" nan",
                        b"\x00" * 9,
                        b" 99999999999999999999",
                        b"\n",
                        b" 1000000000",
                    ]
                )
            else:
                raw = _huge_count(suffix, raw)
            yield f"{suffix}-{kind}-{k}", suffix, bytes(raw)


def _huge_count(suffix: str, raw: bytearray) -> bytearray:
    """The header's element count (or the STL triangle count) set to a billion."""
    if suffix == "stl":
        raw[80:84] = struct.pack("<I", 1_000_000_000)
        return raw
    text = raw.decode("latin-1")
    if suffix in ("ply", "ply-binary"):
        return bytearray(text.replace("element face 6", "element face 1000000000", 1), "latin-1")
    if suffix == "off":
        lines = text.split("\n")
        lines[1] = "1000000000 6 0"
        return bytearray("\n".join(lines), "latin-1")
    return bytearray(text.replace("f ", "f 1000000000 ", 1), "latin-1")
