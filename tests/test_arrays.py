"""The shared array helpers against numpy's own answers."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from facelsys.base.arrays import distinct, ranges


@given(hnp.arrays(np.int64, st.integers(0, 200), elements=st.integers(-5, 5)))
def test_distinct_is_np_unique_on_integers(values):
    got = distinct(values)
    assert got.dtype == values.dtype
    assert np.array_equal(got, np.unique(values))


@given(
    hnp.arrays(
        np.float64,
        st.integers(0, 100),
        elements=st.sampled_from([0.0, -0.0, 1.5, -2.0, np.inf, -np.inf, np.nan]),
    )
)
def test_distinct_is_np_unique_on_floats_with_nan(values):
    assert np.array_equal(distinct(values), np.unique(values), equal_nan=True)


def test_distinct_of_other_kinds_is_np_unique():
    values = np.array([1 + 1j, np.nan, 1 + 1j, complex(np.nan, np.nan)])
    assert np.array_equal(distinct(values), np.unique(values), equal_nan=True)
    dates = np.array(["2026-12-20", "NaT", "NaT", "2026-01-01"], dtype="datetime64[D]")
    assert np.array_equal(distinct(dates), np.unique(dates), equal_nan=True)


def test_distinct_flattens_and_handles_empty():
    assert np.array_equal(distinct(np.array([[3, 1], [1, 2]])), [1, 2, 3])
    assert distinct(np.zeros(0, np.int64)).shape == (0,)


def test_ranges_concatenates_aranges():
    starts, lengths = np.array([5, 0, 9]), np.array([2, 0, 3])
    assert np.array_equal(ranges(starts, lengths), [5, 6, 9, 10, 11])
