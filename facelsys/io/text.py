"""Rows of text laid out by numpy: the OBJ and 3MF writers' numbers without a Python call
per number.

Python's `%` formatting costs about a microsecond a number: 9.6 s for the 15M coordinates and
20M vertex indices of a 5M-face OBJ. Here a block of rows is a (rows, width) byte table
of fixed-width slots, each field's digits written by whole columns (four digits at a time
from a table of '0000'..'9999'), together with a keep mask of the same shape; the row text is
the table's bytes where the mask holds (one boolean gather), so padding never reaches the
file.

Two float forms, each exactly what Python's `%` prints (the writers' old formatting):
- `shortest`: `repr` (`%r`), the shortest decimal that reads back to the same float and, of
  those, the nearest. Found by decimal places: the nearest decimal with q places is computed
  exactly (Dekker's two-product gives x 10^q as an unevaluated sum of two floats) and tested
  for a round trip exactly (Clinger: an integer below 2^53 divided by an exact power of ten
  is correctly rounded; past 2^53 the distance to x and the half-ulp are both exact floats).
  A round trip at q places implies one at q + 1, so the fewest places are searched.
- `fixed`: `%.{d}f` of float32 values, rounded half to even from their exact binary value by
  integer arithmetic (mantissa x 5^d, shifted).
A value the fast path cannot prove (repr's exponent form below 1e-4 or from 1e16, a power of
two, whose rounding interval is lopsided, a product within rounding of a half, a fixed value
too large for 62 bits, a non-finite one) marks its row, and those rows alone are formatted by
Python and spliced in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

import numpy as np

# '0000'..'9999' as little-endian uint32 words: four ASCII digits per gather.
_QUADS = (
    np.array([f"{k:04d}".encode() for k in range(10_000)], dtype="S4")
    .view(np.uint8)
    .reshape(-1, 4)
    .copy()
    .view("<u4")
    .ravel()
)
_POW10 = 10 ** np.arange(19, dtype=np.int64)  # exact, 10^0 .. 10^18
_POW10F = 10.0 ** np.arange(23)  # exact floats, 10^0 .. 10^22
_SPLIT = 134217729.0  # 2^27 + 1: Dekker's splitter for float64
_TWO53 = 2.0**53
_MANTISSA = np.int64((1 << 52) - 1)
_LOG10_2 = 0.30102999566398120


def _halves(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dekker's split: values = high + low, each with at most 26 significant bits."""
    scaled = values * _SPLIT
    high = scaled - (scaled - values)
    return high, values - high


_P_HIGH, _P_LOW = _halves(_POW10F)
ROWS = 1 << 14  # rows laid out per block: the block's byte tables stay cache-sized
# Faces of more corners are written by `%` templates: a face row has a slot per corner of
# its block's largest face.
MOST_DEGREE = 16


Fill = Callable[[np.ndarray, np.ndarray], None]  # (data slot, keep slot) -> None


class Row:
    """One block of rows being laid out: fields appended left to right, each a fixed-width
    slot of every row with its keep mask, written in place into one (rows, width) table when
    the text is rendered."""

    def __init__(self, rows: int) -> None:
        self.rows = rows
        self.fields: list[tuple[int, Fill]] = []

    def text(self, piece: bytes, present: np.ndarray | None = None) -> None:
        """A constant piece of text in every row (or in the rows `present` marks)."""
        chars = np.frombuffer(piece, np.uint8)

        def fill(data: np.ndarray, keep: np.ndarray) -> None:
            data[:] = chars
            keep[:] = True if present is None else present[:, None]

        self.fields.append((len(piece), fill))

    def choice(self, pieces: Sequence[bytes], which: np.ndarray) -> None:
        """Per row, one of `pieces` (row i takes pieces[which[i]])."""
        width = max(len(p) for p in pieces)
        table = np.zeros((len(pieces), width), dtype=np.uint8)
        for k, piece in enumerate(pieces):
            table[k, : len(piece)] = np.frombuffer(piece, np.uint8)
        lengths = np.array([len(p) for p in pieces], dtype=np.int64)

        def fill(data: np.ndarray, keep: np.ndarray) -> None:
            np.take(table, which, axis=0, out=data)
            np.less(np.arange(width), lengths[which][:, None], out=keep)

        if width:
            self.fields.append((width, fill))

    def digits(
        self,
        values: np.ndarray,
        keep_last: np.ndarray | None = None,
        present: np.ndarray | None = None,
    ) -> None:
        """Non-negative integers in decimal without leading zeros, or, with `keep_last`, as
        their last `keep_last[i]` digits zero-padded (a fraction's digits); only in the rows
        `present` marks, if given."""
        values = np.asarray(values, dtype=np.int64)
        quads = max(1, -(-len(str(int(values.max(initial=0)))) // 4))
        if keep_last is not None:
            quads = max(quads, -(-int(keep_last.max(initial=1)) // 4))
        width = 4 * quads

        def fill(data: np.ndarray, keep: np.ndarray) -> None:
            words = (
                data.view("<u4")
                if data.flags.c_contiguous
                else np.empty((self.rows, quads), dtype="<u4")
            )
            rest = values
            for k in range(quads - 1, 0, -1):
                high = rest // 10_000
                words[:, k] = _QUADS[rest - high * 10_000]
                rest = high
            words[:, 0] = _QUADS[rest]
            if not data.flags.c_contiguous:
                data[:] = words.view(np.uint8)
            shown = keep_last
            if shown is None:
                shown = np.searchsorted(_POW10[1:], values, side="right") + 1
            np.greater_equal(np.arange(width), width - shown[:, None], out=keep)
            if present is not None:
                keep &= present[:, None]

        self.fields.append((width, fill))

    def render(
        self, python_rows: np.ndarray | None = None, python: Callable[[int], str] = str
    ) -> bytes:
        """The rows' text; rows marked in `python_rows` are `python(i)` instead."""
        width = sum(w for w, _ in self.fields)
        data = np.empty((self.rows, width), dtype=np.uint8)
        keep = np.empty((self.rows, width), dtype=bool)
        at = 0
        for w, fill in self.fields:
            fill(data[:, at : at + w], keep[:, at : at + w])
            at += w
        if python_rows is None or not python_rows.any():
            return _kept(data, keep)
        keep[python_rows] = False
        lengths = keep.sum(axis=1)
        body = _kept(data, keep)
        ends = np.cumsum(lengths)
        pieces: list[bytes] = []
        at = 0
        for i in np.flatnonzero(python_rows).tolist():
            cut = int(ends[i])
            pieces += [body[at:cut], python(i).encode()]
            at = cut
        pieces.append(body[at:])
        return b"".join(pieces)


def _kept(data: np.ndarray, keep: np.ndarray) -> bytes:
    """The bytes of `data` where `keep` holds, in order: `np.compress` (a boolean index,
    `data[keep]`, branches per byte and measured 6x slower on these masks)."""
    return np.compress(keep.ravel(), data.ravel()).tobytes()


def coordinate_lines(vertices: np.ndarray, prefix: bytes) -> Iterator[bytes]:
    """Lines `prefix x y z`, the coordinates as `repr` writes them (`%r`: the shortest
    decimal that reads back the same), a block of `ROWS` at a time."""
    template = prefix.decode() + "%r %r %r\n"
    for first in range(0, len(vertices), ROWS):
        block = np.asarray(vertices[first : first + ROWS], dtype=np.float64)
        row = Row(len(block))
        row.text(prefix)
        python = shortest(row, block[:, 0])
        row.text(b" ")
        python |= shortest(row, block[:, 1])
        row.text(b" ")
        python |= shortest(row, block[:, 2])
        row.text(b"\n")
        yield row.render(python, lambda i, block=block: template % tuple(block[i].tolist()))


def shortest(row: Row, values: np.ndarray) -> np.ndarray:
    """Append `repr` of each float64 of `values` (one per row) to `row`; returns the rows
    whose value the fast path could not prove (their text is wrong: format them by Python)."""
    x = np.asarray(values, dtype=np.float64)
    places, scaled, unproven = _shortest_decimal(x)
    whole, fraction = np.divmod(scaled, _POW10[np.minimum(places, 18)])
    row.choice([b"", b"-"], np.signbit(x).astype(np.int64))
    row.digits(whole)
    row.text(b".")
    row.digits(fraction, keep_last=np.maximum(places, 1))
    return unproven


def _shortest_decimal(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(places q, integer n, unproven): repr(x) is n / 10^q written with q decimals (at
    least one), where proven."""
    size = np.abs(x)
    bits = size.view(np.int64)
    biased = bits >> 52  # the binary exponent + 1023
    zero = size == 0
    fast = ((size >= 1e-4) & (size < 1e16) & (bits & _MANTISSA != 0)) | zero
    safe = np.where(fast & ~zero, size, 1.0)
    biased = np.where(fast & ~zero, biased, 1023)
    # 2^k <= x < 2^(k+1) puts log10 x in [0.30103 k, 0.30103 (k + 1)): one step up at most.
    exponent = np.floor((biased - 1023) * _LOG10_2).astype(np.int64)
    exponent += safe >= _power(exponent + 1)
    unproven = ~fast
    live = fast & ~zero
    top = 16 - exponent  # 17 significant digits always read back: the search's upper end
    # 16 digits, every value at once (most need 16 or 17).
    best_n, ok, unsure = _nearest(safe, top - 1)
    unproven |= unsure & live
    good = ok & ~unsure & live
    best_q = np.where(good, top - 1, top)
    lower = np.where(good, -1, top - 1)  # places known not to read back
    at_top = np.flatnonzero(live & ~good & ~unsure)
    active = np.flatnonzero(good & (best_q > 0))
    for step in range(24):
        if not len(active):
            break
        # One more step down, then bisection.
        q = best_q[active] - 1 if step == 0 else (lower[active] + best_q[active]) // 2
        n, ok, unsure = _nearest(safe[active], q)
        unproven[active[unsure]] = True
        good = ok & ~unsure
        best_q[active[good]] = q[good]
        best_n[active[good]] = n[good]
        lower[active[~good]] = q[~good]
        active = active[~unsure]
        active = active[best_q[active] - lower[active] > 1]
    best_n[at_top] = _nearest(safe[at_top], top[at_top])[0]
    best_q[zero] = 0
    best_n[zero] = 0
    return best_q, best_n, unproven


# float(f"1e{k}") for k = -5 .. 17, as Python reads them: exact from 1e0; below, each the
# float just above the power (so x >= it exactly when x >= the power, for floats x).
_POWERS = np.array([float(f"1e{k}") for k in range(-5, 18)])


def _power(exponent: np.ndarray) -> np.ndarray:
    """10^exponent for exponents -5..17 (see `_POWERS`)."""
    return _POWERS[exponent + 5]


def _nearest(x: np.ndarray, places: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For positive normal floats x and places q (0..20): n, the integer nearest x 10^q;
    whether n / 10^q reads back as x; and where that could not be decided exactly.

    The rounded product's nearest integer is the exact product's unless the product lies
    within its own rounding (x 10^q 2^-53) of a half, or is an integer past 2^53: those few
    are redone exactly (`_nearest_exact`)."""
    scale = _POW10F[places]
    product = x * scale
    rounded = np.rint(product)
    n = rounded.astype(np.int64)
    ok = rounded / scale == x  # Clinger: exact below 2^53
    unsure = np.zeros(len(x), dtype=bool)
    redo = np.flatnonzero(np.abs(product - rounded) >= 0.5 - product * 2.0**-52)
    if len(redo):
        n[redo], ok[redo], unsure[redo] = _nearest_exact(x[redo], places[redo])
    return n, ok, unsure


def _nearest_exact(x: np.ndarray, places: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_nearest` with x 10^q as the exact sum of two floats (Dekker's two-product)."""
    scale = _POW10F[places]
    product = x * scale
    high, low = _halves(x)
    error = ((high * _P_HIGH[places] - product) + high * _P_LOW[places] + low * _P_HIGH[places]) + (
        low * _P_LOW[places]
    )  # x 10^q == product + error exactly
    rounded = np.rint(product)
    rest = (product - rounded) + error
    step = (rest > 0.5).astype(np.float64) - (rest < -0.5)
    ok = (rounded + step) / scale == x  # Clinger: exact below 2^53
    # Within rounding of a half, which integer is nearest is not proven; it matters only
    # where a candidate half a unit away can read back, which needs x 10^q >= 2^52 (the
    # half-ulp, scaled, is at most x 10^q 2^-53). An exact half (error 0) is a tie, and a tie
    # never reads back in repr's fixed range.
    unsure = (np.abs(np.abs(rest) - 0.5) < 2.0**-30) & (error != 0) & (product >= 2.0**52)
    big = np.flatnonzero(product >= _TWO53)
    if len(big):  # product is an even integer: the nearest is product + round(error)
        error_big = error[big]
        step[big] = np.rint(error_big)
        distance = np.abs(step[big] - error_big)  # exact
        bits = x[big].view(np.int64)
        half_ulp = (((bits >> 52) - 53) << 52).view(np.float64) * scale[big]  # exact
        ok[big] = (distance < half_ulp) | ((distance == half_ulp) & (bits & 1 == 0))
        unsure[big] = False
    return rounded.astype(np.int64) + step.astype(np.int64), ok, unsure


def fixed(row: Row, values: np.ndarray, decimals: int) -> np.ndarray:
    """Append `%.{decimals}f` of each float32 of `values` (one per row) to `row`; returns the
    rows the fast path could not format (too large or not finite)."""
    v = np.asarray(values, dtype=np.float32)
    n, unproven = _fixed_decimal(v, decimals)
    whole, fraction = np.divmod(n, _POW10[decimals]) if decimals <= 18 else (n, n)
    row.choice([b"", b"-"], np.signbit(v).astype(np.int64))
    row.digits(whole)
    row.text(b".")
    row.digits(fraction, keep_last=np.full(len(v), decimals, dtype=np.int64))
    return unproven


def _fixed_decimal(v: np.ndarray, decimals: int) -> tuple[np.ndarray, np.ndarray]:
    """round(|v| 10^d) half to even, exactly: |v| = m 2^(e - 24) with m < 2^24, so |v| 10^d
    = m 5^d 2^(e - 24 + d), and m 5^d < 2^62 for d <= 16."""
    finite = np.isfinite(v)
    fraction, exponent = np.frexp(np.where(finite, np.abs(v), 0).astype(np.float64))
    mantissa = (fraction * 2.0**24).astype(np.int64)
    product = mantissa * np.int64(5**decimals)
    shift = exponent.astype(np.int64) - 24 + decimals
    up = np.clip(shift, 0, 62)
    unproven = ~finite | (shift > 0) & (product >= (np.int64(1) << (62 - up)))
    left = np.where(unproven, 0, product << up)
    down = np.clip(-shift, 0, 62)
    quotient = product >> down
    remainder = product - (quotient << down)
    half = np.where(down > 0, np.int64(1) << np.maximum(down - 1, 0), 1 << 62)
    rounds_up = (remainder > half) | ((remainder == half) & (quotient % 2 == 1))
    right = np.where(-shift > 62, 0, quotient + rounds_up)
    return np.where(shift >= 0, left, right), unproven
