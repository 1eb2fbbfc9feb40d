"""The numpy text layout (facelsys.io.text) prints exactly what Python's `%` prints: `%r` of
float64 and `%.{d}f` of float32, for every value, including the ones it hands to Python."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facelsys.io import text


def _shortest_text(values: np.ndarray) -> list[str]:
    """repr of each value as `coordinate_lines` writes it (one value per line, in triples)."""
    padded = np.concatenate([values, np.zeros(-len(values) % 3)]).reshape(-1, 3)
    out = b"".join(text.coordinate_lines(padded, b"")).decode().split()
    return out[: len(values)]


def _fixed_text(values: np.ndarray, decimals: int) -> list[str]:
    padded = np.concatenate([values, np.zeros(-len(values) % 3, np.float32)]).reshape(-1, 3)
    out = b"".join(text.fixed_lines(padded, decimals, [b"", b" ", b" ", b"\n"])).decode()
    return out.split()[: len(values)]


SPECIAL = [0.0, -0.0, 0.5, 1.0, 2.0, 0.1, 0.125, 0.375, 0.15, 2.675, 1.005, 123.456, 1e-4,
           9.999999999999999e-5, 1e16, 9999999999999998.0, 1e15 + 0.5, 2.0**53, 2.0**53 - 1,
           0.30000000000000004, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
           float("inf"), float("-inf"), float("nan")]  # fmt: skip


def test_shortest_is_repr_on_hard_and_random_values() -> None:
    rng = np.random.default_rng(19)
    digits = rng.integers(0, 9, 20_000)
    samples = [
        np.array(SPECIAL),
        rng.standard_normal(20_000),  # 16-17 digits
        rng.standard_normal(20_000) * 10.0 ** rng.integers(-6, 18, 20_000),  # every decade
        np.rint(rng.standard_normal(20_000) * 10.0**digits) / 10.0**digits,  # short decimals
        rng.integers(-(10**15), 10**15, 20_000).astype(np.float64),
        rng.standard_normal(20_000).astype(np.float32).astype(np.float64),
        np.ldexp(rng.integers(2**52, 2**53, 20_000).astype(float), rng.integers(-60, 3, 20_000)),
    ]
    bits = rng.integers(0, 2**63, 20_000, dtype=np.uint64).view(np.float64)
    samples.append(bits[np.isfinite(bits)])
    for values in samples:
        assert _shortest_text(values) == [repr(v) for v in values.tolist()]


def test_the_fast_path_proves_most_coordinates(monkeypatch: pytest.MonkeyPatch) -> None:
    """Typical coordinates (16-17 digits) are not handed to Python."""
    values = np.random.default_rng(1).standard_normal((10_000, 3))
    by_python: list[int] = []
    real = text._spliced

    def spliced(out, ends, python_rows, python):  # type: ignore[no-untyped-def]
        by_python.append(int(python_rows.sum()))
        return real(out, ends, python_rows, python)

    monkeypatch.setattr(text, "_spliced", spliced)
    lines = b"".join(text.coordinate_lines(values, b"v ")).decode().splitlines()
    assert lines == [f"v {x!r} {y!r} {z!r}" for x, y, z in values.tolist()]
    assert sum(by_python) < 10


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=50))
def test_shortest_is_repr_on_any_floats(values: list[float]) -> None:
    assert _shortest_text(np.array(values, dtype=np.float64)) == [repr(v) for v in values]


@pytest.mark.parametrize("decimals", [1, 2, 5, 8, 9, 12, 16])
def test_fixed_is_percent_f_of_float32(decimals: int) -> None:
    rng = np.random.default_rng(decimals)
    values = (rng.standard_normal(20_000) * 10.0 ** rng.integers(-12, 10, 20_000)).astype(
        np.float32
    )
    ties = np.arange(-64, 64, dtype=np.float32) / np.float32(2 ** min(decimals + 1, 20))
    with np.errstate(over="ignore"):  # float64's largest values are float32's infinity
        special = np.array(SPECIAL, dtype=np.float32)
    values = np.concatenate([values, ties, special])
    form = f"%.{decimals}f"
    assert _fixed_text(values, decimals) == [form % v for v in values.tolist()]


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(width=32, allow_nan=True, allow_infinity=True), min_size=1, max_size=50),
    st.integers(1, 16),
)
def test_fixed_is_percent_f_on_any_float32(values: list[float], decimals: int) -> None:
    form = f"%.{decimals}f"
    assert _fixed_text(np.array(values, dtype=np.float32), decimals) == [form % v for v in values]


def test_integer_rows_with_heads_separators_and_tails() -> None:
    values = np.array([0, 7, 1234567890123, 5, 50, 500, 9])
    offsets = np.array([0, 1, 3, 6, 7])
    out = text.integer_lines(
        values, offsets, np.array([0, 1, 0, 1]), np.array([2, 2, 3, 2]),
        [b"", b"<", b"\n", b"/>\n", b" ", b"-"], [0, 4, 5],
    )  # fmt: skip
    assert out == b"0\n<7 1234567890123\n5 50-500/>\n<9\n"
    edges = [0, 9, 10, 99_999_999, 10**8, 10**8 + 7, 10**16 - 1, 10**16, 2**63 - 1]
    edges += list(np.random.default_rng(2).integers(0, 2**63 - 1, 1000))
    out = text.integer_lines(
        np.array(edges), np.arange(len(edges) + 1), np.zeros(len(edges)),
        np.zeros(len(edges)) + 1, [b"", b"\n"], [0],
    )  # fmt: skip
    assert out.decode().split() == [str(v) for v in edges]
