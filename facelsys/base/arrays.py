"""Array helpers every layer uses."""

from __future__ import annotations

import numpy as np


def ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated `arange(s, s + n)` for each (s, n), without a Python loop."""
    ends = np.cumsum(lengths)
    return np.arange(ends[-1] if len(ends) else 0, dtype=np.int64) + np.repeat(
        starts - (ends - lengths), lengths
    )


def distinct(values: np.ndarray) -> np.ndarray:
    """The sorted distinct values of a 1-d array: np.unique's answer, by a sort.

    Why not np.unique: since numpy 2.3 its plain form hashes integers, which costs about a
    microsecond per distinct value here (25M face pairs: 36 s, against 0.3 s for a sort);
    it stays fast only where few values repeat many times. Other kinds than booleans,
    integers and floats (complex, dates, strings) go to np.unique."""
    flat = np.asarray(values).reshape(-1)
    if flat.dtype.kind not in "biuf":
        return np.unique(flat)
    flat = np.sort(flat)
    if len(flat) < 2:
        return flat
    keep = np.empty(len(flat), dtype=bool)
    keep[0] = True
    np.not_equal(flat[1:], flat[:-1], out=keep[1:])
    if flat.dtype.kind == "f":  # NaNs sort last and are never equal: keep one, as np.unique
        nan = np.isnan(flat)
        keep[1:] &= ~(nan[1:] & nan[:-1])
    return flat[keep]
