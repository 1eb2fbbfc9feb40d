"""The cases of a sweep: what `-D`, `--samples`, `--seeds` and `--gens` ask for, counted before
anything is built, and each case's stable id.

A case is one run of the rule file: a value for every declared param, a random seed and a
generation count. The cases are the cartesian product of each `-D` param's values, the
`--samples` random points (drawn over the ranged params no `-D` names), the seeds and the
generation counts. The product is counted from the flags' texts first, so an absurd grid
(`-D h=0..1:1e12`) is refused before any list of it is made.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction

from facelsys.base.limits import MAX_SWEEP_CASES, generation_count
from facelsys.lang import ir


@dataclass(frozen=True)
class Case:
    """One run: every declared param's value (in declaration order), the seed, the
    generations. `id` is derived from these values alone, so the same case has the same id in
    any grid and a larger re-run finds the cases already done."""

    params: tuple[tuple[str, float], ...]
    seed: int
    generations: int

    @property
    def id(self) -> str:
        values = {
            "params": {name: float(value).hex() for name, value in self.params},
            "seed": self.seed,
            "generations": self.generations,
        }
        digest = hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()
        return f"g{self.generations}-s{self.seed}-{digest[:12]}"


@dataclass(frozen=True)
class Axis:
    """One `-D` param's values: a list, or `count` even steps from `low` to `high`."""

    name: str
    text: str
    count: int
    values: tuple[float, ...] | None = None
    low: float = 0.0
    high: float = 0.0

    def expanded(self) -> tuple[float, ...]:
        """The values; a grid's points are the floats nearest their exact values, taking
        the ends as the decimals written (`0.2..1.0:3` has 0.6, as `-D h=0.6` gives it, not
        float steps' 0.6000000000000001), so a point's case id is that of the same value in a
        list."""
        if self.values is not None:
            return self.values
        if self.count == 1:
            return (self.low,)
        low, high = Fraction(repr(self.low)), Fraction(repr(self.high))
        scale = math.lcm(low.denominator, high.denominator) * (self.count - 1)
        start = low.numerator * (scale // low.denominator)
        span = high.numerator * (scale // high.denominator) - start
        steps = self.count - 1
        # int / int is correctly rounded: each point exact until its one rounding to a float
        return tuple((start + k * span // steps) / scale for k in range(self.count))

    @property
    def extremes(self) -> tuple[float, float]:
        if self.values is not None:
            return min(self.values), max(self.values)
        return min(self.low, self.high), max(self.low, self.high)


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what}: {text!r} is not a finite number")
    return value


def parse_axis(text: str) -> Axis:
    """`-D NAME=V1,V2,...` (a list), `-D NAME=LO..HI:K` (K even steps, both ends included) or
    `-D NAME=V`; a ValueError naming the flag otherwise."""
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not name or not spec:
        raise ValueError(f"-D {text!r}: write NAME=V1,V2,... or NAME=LO..HI:K")
    flag = f"-D {name}"
    if ".." in spec:
        span, colon, steps = spec.partition(":")
        if not colon:
            raise ValueError(f"{flag}={spec}: a grid needs its number of steps, e.g. {span}:5")
        low_text, _, high_text = span.partition("..")
        low, high = _number(low_text, flag), _number(high_text, flag)
        count = _whole(steps, f"{flag}={spec}: the number of steps")
        if count < 1:
            raise ValueError(f"{flag}={spec}: need at least 1 step")
        _bounded(count, f"{flag}={spec}")
        return Axis(name, text, count, low=low, high=high)
    items = spec.split(",")
    _bounded(len(items), flag)
    values = tuple(_number(item.strip(), flag) for item in items)
    return Axis(name, text, len(values), values=values)


# Digits a whole number may have: far beyond every bound its caller checks (which then names
# the bound), far below what makes int() slow.
WHOLE_DIGITS = 1000


def _whole(text: str, what: str) -> int:
    """A whole number written in `text` (digits only: `1e12` is refused, not expanded); its
    caller checks it against the bound it has."""
    text = text.strip()
    if not text.lstrip("-").isdigit():
        raise ValueError(f"{what}: {text!r} is not a whole number")
    if len(text) > WHOLE_DIGITS:
        raise ValueError(f"{what}: a number of {len(text):,} digits, over any limit")
    return int(text)


def _bounded(count: int, what: str) -> None:
    if count > MAX_SWEEP_CASES:
        raise ValueError(
            f"{what}: {count:,} values, over the {MAX_SWEEP_CASES:,} cases a sweep may have"
        )


@dataclass(frozen=True)
class Counts:
    """`--seeds` or `--gens`: a list of whole numbers or an inclusive range A..B, counted
    without being listed."""

    flag: str
    low: int
    high: int
    values: tuple[int, ...] | None = None

    @property
    def count(self) -> int:
        return len(self.values) if self.values is not None else self.high - self.low + 1

    def expanded(self) -> Sequence[int]:
        return self.values if self.values is not None else range(self.low, self.high + 1)


def parse_counts(text: str, flag: str) -> Counts:
    """`A..B` (inclusive) or `A,B,...` or `A`, whole numbers of 0 or more."""
    if ".." in text:
        low_text, _, high_text = text.partition("..")
        low, high = _whole(low_text, flag), _whole(high_text, flag)
        counts = Counts(flag, low, high)
        if low > high:
            raise ValueError(f"{flag} {text}: need first <= last")
    else:
        items = text.split(",")
        _bounded(len(items), flag)
        values = tuple(_whole(item, flag) for item in items)
        counts = Counts(flag, min(values), max(values), values)
    if counts.low < 0:
        raise ValueError(f"{flag} {text}: need whole numbers of 0 or more")
    _bounded(counts.count, f"{flag} {text}")
    return counts


def parse_seeds(text: str) -> Counts:
    counts = parse_counts(text, "--seeds")
    if counts.high > 2**63 - 1:
        raise ValueError(f"--seeds {text}: seeds are below 2**63")
    return counts


def parse_generations(text: str) -> Counts:
    counts = parse_counts(text, "--gens")
    try:
        generation_count(counts.high)
    except ValueError as error:
        raise ValueError(f"--gens {text}: {error}") from None
    return counts


@dataclass(frozen=True)
class Grid:
    """Everything the flags ask for, not yet listed: `-D` axes, the number of random samples
    (and their seed), the seeds and generation counts (None: the file's)."""

    axes: tuple[Axis, ...]
    samples: int | None
    sample_seed: int
    seeds: Counts | None
    generations: Counts | None

    def count(self) -> int:
        """How many cases, from the flags alone."""
        total = math.prod(axis.count for axis in self.axes)
        total *= self.samples if self.samples is not None else 1
        total *= self.seeds.count if self.seeds is not None else 1
        total *= self.generations.count if self.generations is not None else 1
        return total

    def checked(self) -> Grid:
        """The grid when its case count is within MAX_SWEEP_CASES, else a ValueError: before
        anything is listed, built or written."""
        names = [axis.name for axis in self.axes]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"-D {twice[0]} is given twice; give its values in one -D")
        if self.samples is not None and not 1 <= self.samples <= MAX_SWEEP_CASES:
            raise ValueError(f"--samples {self.samples}: need 1 to {MAX_SWEEP_CASES:,}")
        if not 0 <= self.sample_seed < 2**63:
            raise ValueError(f"--sample-seed {self.sample_seed}: need 0 to 2**63 - 1")
        total = self.count()
        if total > MAX_SWEEP_CASES:
            raise ValueError(
                f"the sweep has {total:,} cases, over the limit of {MAX_SWEEP_CASES:,}: "
                "fewer values per -D, fewer --samples, seeds or --gens"
            )
        return self

    def defines_at(self, end: int) -> dict[str, float]:
        """Each `-D` param at its least (`end` 0) or greatest (1) value: compiling with both
        checks every value against the declared range, in the compiler's located words."""
        return {axis.name: axis.extremes[end] for axis in self.axes}

    def sampled(self, program: ir.Program) -> list[ir.Param]:
        """The params `--samples` draws (those with a declared range no -D names); a
        ValueError when it is asked for and there are none."""
        given = {axis.name for axis in self.axes}
        sampled = [
            p
            for p in program.params
            if p.name not in given and p.low is not None and p.high is not None
        ]
        if self.samples is not None and not sampled:
            raise ValueError(
                "--samples: no param left to draw (every param with a declared range is "
                "given by -D, or none has a range: `param h = 1 in 0 .. 2`)"
            )
        return sampled

    def cases(self, program: ir.Program) -> Iterator[Case]:
        """The cases of `program` (compiled with the file's own values), in a fixed order:
        samples, then -D values, then seeds, then generations, the last varying fastest."""
        declared = [p.name for p in program.params]
        given = {axis.name: axis.expanded() for axis in self.axes}
        sampled = self.sampled(program)
        points = _samples(sampled, self.samples, self.sample_seed) if self.samples else [{}]
        seeds = self.seeds.expanded() if self.seeds is not None else (program.random_seed,)
        gens = (
            self.generations.expanded() if self.generations is not None else (program.generations,)
        )
        own = {p.name: p.value for p in program.params}
        names = list(given)
        for point in points:
            for values in itertools.product(*(given[n] for n in names)):
                chosen = {**own, **point, **dict(zip(names, values, strict=True))}
                params = tuple((name, float(chosen[name])) for name in declared)
                for seed in seeds:
                    for generations in gens:
                        yield Case(params, int(seed), int(generations))


def _samples(params: Sequence[ir.Param], count: int, seed: int) -> list[dict[str, float]]:
    """`count` points drawn uniformly in the params' declared ranges, reproducible from
    `seed` (numpy's PCG64)."""
    import numpy as np  # lazy: start-up (parsing the flags needs no numpy)

    rng = np.random.default_rng(seed)
    low = np.array([p.low for p in params], dtype=float)
    high = np.array([p.high for p in params], dtype=float)
    drawn = low + rng.random((count, len(params))) * (high - low)
    return [{p.name: float(v) for p, v in zip(params, row, strict=True)} for row in drawn.tolist()]
