"""Compiled writers of text rows (numba) for `facelsys.io.text`: each row's numbers decided
and its bytes written once, in place, into a preallocated buffer.

Why compiled: Python's `%` costs about a microsecond a number (9.6 s for a 5M-face OBJ, whose
coordinates need 16-17 digits each), and in numpy each number took a dozen whole-array passes
plus a compaction of padded slots (1-2 ns a byte over 1.2 GB of 3MF XML). Here a number costs
its digits.

The numbers are exactly what Python's `%` prints:
- `repr` (`%r`) of float64, the shortest decimal that reads back to the same float and, of
  those, the nearest, found by decimal places q: the integer nearest x 10^q is taken from the
  rounded product where that is provably the exact product's (not within rounding of a half),
  else from Dekker's two-product (x 10^q as an exact sum of two floats); its round trip is
  decided exactly (Clinger: an integer below 2^53 over an exact power of ten is correctly
  rounded; past 2^53 the distance and the half-ulp are exact floats). A round trip at q places
  implies one at q + 1, so the fewest places are found by stepping down, then bisecting.
- `%.{d}f` of float32, rounded half to even from the exact binary value with integers
  (mantissa x 5^d, shifted by the exponent).
A value this cannot prove (repr's exponent form, below 1e-4 or from 1e16; a power of two,
whose rounding interval is lopsided; a product within rounding of a half past 2^52; a fixed
value past 62 bits; a non-finite value) makes its row `python[r]`: the row is left out (its
end equals its start) for the caller to splice in Python's own text.

Arithmetic is plain IEEE double (numba: no fast math, no fused multiply-add), which Dekker's
split and Clinger's division rely on. Importing this module imports numba (about 0.3 s):
`facelsys.io.text` imports it on the first block it writes. `@njit(cache=True)` keeps the
compiled code (beside this file, in numba's user-wide cache, or NUMBA_CACHE_DIR); where no
cache can be written it is compiled in memory on each first call (a few seconds).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from facelsys.core.compiled import jit


def _inline(function: Callable[..., Any]) -> Any:
    """A helper inlined into the kernels (a call passing arrays costs more than its work)."""
    return njit(inline="always")(function)


_U1, _U2, _U8, _U10, _U16, _U32, _U48, _U64, _U100, _U10000 = (
    np.uint64(k) for k in (1, 2, 8, 10, 16, 32, 48, 64, 100, 10000)
)
_PAIRS = np.frombuffer("".join(f"{k:02d}" for k in range(100)).encode(), np.uint8).copy()
_POW10 = np.array([10**k for k in range(19)], dtype=np.int64)
_UPOW10 = _POW10.astype(np.uint64)
# "00" .. "99" as 16-bit words, the first digit in the low byte (the first in memory)
_PAIR_WORDS = _PAIRS.reshape(-1, 2).astype(np.uint64) @ np.array([1, 256], dtype=np.uint64)
_POW10F = 10.0 ** np.arange(23)  # exact floats, 10^0 .. 10^22
_SPLIT = 134217729.0  # 2^27 + 1: Dekker's splitter
_P_HIGH = _POW10F * _SPLIT - (_POW10F * _SPLIT - _POW10F)
_P_LOW = _POW10F - _P_HIGH
# float(f"1e{k}") for k = -5 .. 17 as Python reads them: exact from 1e0; below, each the float
# just above the power, so x >= it exactly when x >= the power, for floats x.
_POWERS = np.array([float(f"1e{k}") for k in range(-5, 18)])
_LOG10_2 = 0.30102999566398120
_TWO52, _TWO53 = 2.0**52, 2.0**53


# -- spelling --------------------------------------------------------------------------------
@_inline
def _piece(out, at, text, start, length):  # pragma: no cover - compiled
    for k in range(length):
        out[at + k] = text[start + k]
    return at + length


@_inline
def _padded(out, at, value, digits):  # pragma: no cover - compiled
    """The last `digits` decimal digits of value >= 0, zero-padded, two per division (in
    uint64 throughout: numba turns uint64 mixed with int64 into float64)."""
    rest = np.uint64(value)
    k = at + digits
    while k - at >= 2:
        high = rest // _U100
        pair = _U2 * (rest - high * _U100)
        out[k - 1] = _PAIRS[pair + _U1]
        out[k - 2] = _PAIRS[pair]
        rest = high
        k -= 2
    if k > at:
        out[at] = _U48 + rest % _U10
    return at + digits


@_inline
def _digits(value):  # pragma: no cover - compiled
    """How many decimal digits value >= 0 has."""
    digits = 1
    while digits < 19 and value >= _POW10[digits]:
        digits += 1
    return digits


@_inline
def _integer(out, at, value):  # pragma: no cover - compiled
    """Decimal digits of value >= 0, no leading zeros."""
    return _padded(out, at, value, _digits(value))


@_inline
def _decimal(out, at, negative, scaled, places):  # pragma: no cover - compiled
    """`-` if negative, then scaled / 10^q with max(q, 1) decimals (q <= 20, scaled <
    10^18): the last q digits of scaled, the point, the digits before them (at least one).
    Spelt from the right, so no division by a power of ten unknown when compiling."""
    if negative:
        out[at] = 45
        at += 1
    if places == 0:
        at = _integer(out, at, scaled)
        out[at] = 46
        out[at + 1] = 48
        return at + 2
    count = max(_digits(scaled), places + 1)
    end = at + count + 1
    rest = np.uint64(scaled)
    k = end
    while k - (end - places) >= 2:
        high = rest // _U100
        pair = _U2 * (rest - high * _U100)
        out[k - 1] = _PAIRS[pair + _U1]
        out[k - 2] = _PAIRS[pair]
        rest = high
        k -= 2
    if k > end - places:
        high = rest // _U10
        out[k - 1] = _U48 + (rest - high * _U10)
        rest = high
        k -= 1
    out[k - 1] = 46
    _padded(out, at, rest, count - places)
    return end


# -- shortest round trip ---------------------------------------------------------------------
@_inline
def _nearest_exact(x, q):  # pragma: no cover - compiled
    """(n, reads back, unsure) for x 10^q taken as Dekker's exact two-product."""
    scale = _POW10F[q]
    product = x * scale
    split = x * _SPLIT
    high = split - (split - x)
    low = x - high
    error = ((high * _P_HIGH[q] - product) + high * _P_LOW[q] + low * _P_HIGH[q]) + low * _P_LOW[q]
    rounded = np.rint(product)
    if product >= _TWO53:  # an even integer: the nearest is product + round(error)
        step = np.rint(error)
        distance = abs(step - error)  # exact
        fraction, exponent = math.frexp(x)
        half_ulp = math.ldexp(1.0, exponent - 54) * scale  # exact
        even = np.int64(fraction * _TWO53) % 2 == 0
        ok = distance < half_ulp or (distance == half_ulp and even)
        return np.int64(rounded) + np.int64(step), ok, False
    rest = (product - rounded) + error
    step = 1.0 if rest > 0.5 else (-1.0 if rest < -0.5 else 0.0)
    # Within rounding of a half the nearest integer is not proven; it matters only where a
    # candidate half a unit away can read back, which needs x 10^q >= 2^52. An exact half
    # (error 0) is a tie, and a tie never reads back in repr's fixed range.
    unsure = abs(abs(rest) - 0.5) < 2.0**-30 and error != 0 and product >= _TWO52
    return np.int64(rounded) + np.int64(step), (rounded + step) / scale == x, unsure


@_inline
def _nearest(x, q):  # pragma: no cover - compiled
    """For a positive normal float x and places q (0..20): n, the integer nearest x 10^q;
    whether n / 10^q reads back as x (Clinger: exact below 2^53); whether that is unproven.
    The rounded product's nearest integer is the exact product's unless the product lies
    within its own rounding (x 10^q 2^-53) of a half, or is an integer past 2^53."""
    scale = _POW10F[q]
    product = x * scale
    rounded = np.rint(product)
    if abs(product - rounded) < 0.5 - product * 2.0**-52:
        return np.int64(rounded), rounded / scale == x, False
    return _nearest_exact(x, q)


@_inline
def _shortest(value):  # pragma: no cover - compiled
    """(q, n, proven): repr(value) is n / 10^q with max(q, 1) decimals, where proven."""
    x = abs(value)
    if x == 0.0:
        return 0, np.int64(0), True
    if not (x >= 1e-4 and x < 1e16):  # repr's exponent form, or not finite
        return 0, np.int64(0), False
    fraction, exponent = math.frexp(x)
    if fraction == 0.5:  # a power of two: its rounding interval is lopsided
        return 0, np.int64(0), False
    # 2^k <= x < 2^(k + 1) puts log10 x in [0.30103 k, 0.30103 (k + 1)): one step up at most.
    decade = math.floor((exponent - 1) * _LOG10_2)
    if x >= _POWERS[decade + 6]:
        decade += 1
    top = 16 - decade  # 17 significant digits always read back
    best_q = top - 1
    best_n, ok, unsure = _nearest(x, best_q)  # 16 digits: most values need 16 or 17
    if unsure:
        return 0, np.int64(0), False
    if not ok:
        return top, _nearest(x, top)[0], True
    lower = -1  # places known not to read back
    step = 0
    while best_q - lower > 1:
        q = best_q - 1 if step == 0 else (lower + best_q) // 2  # one step down, then bisect
        step += 1
        n, ok, unsure = _nearest(x, q)
        if unsure:
            return 0, np.int64(0), False
        if ok:
            best_q, best_n = q, n
        else:
            lower = q
    return best_q, best_n, True


@jit()  # GIL released: the 3MF writer deflates in another thread meanwhile
def shortest_rows(out, values, python, text, starts, lengths):  # pragma: no cover - compiled
    """Rows of `repr` of values (rows, c): piece 0, value 0, piece 1, ..., value c-1, piece c.
    Returns each row's end in `out`; sets python[r] for rows left out."""
    rows, columns = values.shape
    ends = np.empty(rows, dtype=np.int64)
    places = np.empty(columns, dtype=np.int64)
    scaled = np.empty(columns, dtype=np.int64)
    at = 0
    for r in range(rows):
        proven = True
        for j in range(columns):
            q, n, ok = _shortest(values[r, j])
            places[j], scaled[j] = q, n
            proven = proven and ok
        python[r] = not proven
        if proven:
            at = _piece(out, at, text, starts[0], lengths[0])
            for j in range(columns):
                negative = math.copysign(1.0, values[r, j]) < 0
                at = _decimal(out, at, negative, scaled[j], places[j])
                at = _piece(out, at, text, starts[j + 1], lengths[j + 1])
        ends[r] = at
    return ends


# -- fixed decimals --------------------------------------------------------------------------
@_inline
def _fixed(value, decimals, five):  # pragma: no cover - compiled
    """(round(|value| 10^d) half to even, proven) for a float32 value: |value| = m 2^(e - 24)
    with m < 2^24, so |value| 10^d = m 5^d 2^(e - 24 + d), and m 5^d < 2^62 for d <= 16."""
    if not math.isfinite(value):
        return np.int64(0), False
    fraction, exponent = math.frexp(abs(np.float64(value)))
    product = np.int64(fraction * 16777216.0) * five
    shift = exponent - 24 + decimals
    if shift >= 0:
        if shift > 62 or product >= np.int64(1) << (62 - shift):
            return np.int64(0), False
        return product << shift, True
    down = -shift
    if down > 62:
        return np.int64(0), True
    quotient = product >> down
    remainder = product - (quotient << down)
    half = np.int64(1) << (down - 1)
    up = remainder > half or (remainder == half and quotient % 2 == 1)
    return quotient + np.int64(up), True


@jit()
def fixed_rows(out, values, decimals, python, text, starts, lengths):  # pragma: no cover - compiled
    """Rows of `%.{decimals}f` of float32 values (rows, c) between pieces, as
    `shortest_rows`."""
    rows, columns = values.shape
    ends = np.empty(rows, dtype=np.int64)
    scaled = np.empty(columns, dtype=np.int64)
    five = np.int64(5) ** decimals
    at = 0
    for r in range(rows):
        proven = True
        for j in range(columns):
            n, ok = _fixed(values[r, j], decimals, five)
            scaled[j] = n
            proven = proven and ok
        python[r] = not proven
        if proven:
            at = _piece(out, at, text, starts[0], lengths[0])
            for j in range(columns):
                negative = math.copysign(1.0, values[r, j]) < 0
                at = _decimal(out, at, negative, scaled[j], decimals)
                at = _piece(out, at, text, starts[j + 1], lengths[j + 1])
        ends[r] = at
    return ends


# -- integers ----------------------------------------------------------------------------
# Integer rows are written through a uint64 view of the buffer: a constant piece is stored a
# word at a time and a number's digits as one word (a byte at a time took twice as long).
@_inline
def _put_word(words, at, word):  # pragma: no cover - compiled
    """The 8 bytes of `word` (little-endian) at byte `at`; the bytes past the ones meant are
    overwritten by what follows (every buffer has a word of room past its end)."""
    i = at >> 3
    shift = np.uint64((at & 7) << 3)
    if shift == 0:
        words[i] = word
    else:
        words[i] = (words[i] & ((_U1 << shift) - _U1)) | (word << shift)
        words[i + 1] = word >> (_U64 - shift)


@_inline
def _word_piece(words, at, text, start, length):  # pragma: no cover - compiled
    """Piece of text `text[start:]` (uint64 words, the piece's bytes padded to whole words)
    of `length` bytes at byte `at`."""
    k = 0
    while k < length:
        _put_word(words, at + k, text[start + (k >> 3)])
        k += 8
    return at + length


@_inline
def _eight(value):  # pragma: no cover - compiled
    """value < 10^8 as eight zero-padded ASCII digits in one word, the first in its low byte."""
    high = value // _U10000
    low = value - high * _U10000
    h1 = high // _U100
    l1 = low // _U100
    return (
        _PAIR_WORDS[h1]
        | _PAIR_WORDS[high - h1 * _U100] << _U16
        | _PAIR_WORDS[l1] << _U32
        | _PAIR_WORDS[low - l1 * _U100] << _U48
    )


@_inline
def _word_integer(words, at, value):  # pragma: no cover - compiled
    """Decimal digits of value >= 0, no leading zeros: the leading chunk of up to 8 digits
    with its zeros shifted out (no branch on the length), then whole chunks of 8."""
    v = np.uint64(value)
    chunks = 1
    while chunks < 3 and v >= _UPOW10[8 * chunks]:
        chunks += 1
    lead = v
    for _ in range(chunks - 1):
        lead = lead // _UPOW10[8]
    digits = 1
    for k in range(1, 8):
        digits += lead >= _UPOW10[k]
    _put_word(words, at, _eight(lead) >> (_U8 * np.uint64(8 - digits)))
    at += digits
    for c in range(chunks - 2, -1, -1):
        chunk = v
        for _ in range(c):
            chunk = chunk // _UPOW10[8]
        _put_word(words, at, _eight(chunk % _UPOW10[8]))
        at += 8
    return at


@jit()
def integer_rows(
    out, values, offsets, head, tail, separators, text, starts, lengths
):  # pragma: no cover - compiled
    """Rows of integers >= 0: row r is piece head[r], values[offsets[r]:offsets[r + 1]] with
    piece separators[min(k, last)] before the k-th value (k >= 1; separators[0] is unused),
    then piece tail[r]. `out` is viewed as uint64 words (its length a multiple of 8), `text`
    is uint64 words, each piece starting at word starts[p]. Returns each row's end."""
    words = out.view(np.uint64)
    rows = len(offsets) - 1
    ends = np.empty(rows, dtype=np.int64)
    last = len(separators) - 1
    at = 0
    for r in range(rows):
        at = _word_piece(words, at, text, starts[head[r]], lengths[head[r]])
        for k in range(offsets[r], offsets[r + 1]):
            if k > offsets[r]:
                s = separators[min(k - offsets[r], last)]
                at = _word_piece(words, at, text, starts[s], lengths[s])
            at = _word_integer(words, at, values[k])
        at = _word_piece(words, at, text, starts[tail[r]], lengths[tail[r]])
        ends[r] = at
    return ends
