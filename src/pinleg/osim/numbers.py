"""Tables of numbers as text, compiled (numba): the rows of the files the IK tool writes (.mot, .sto), a value
per cell in ``%.15g``'s form (15 significant digits, trailing zeros dropped, an exponent below 1e-4 or from
1e15 on).

A cell's digits are the rounded integer |x| 10^(14 - e) (e the decimal exponent of x). For |x| from 1e-8 to
1e36 the power of ten is exact and the product rounded once: the text is within one unit of the 15th significant
digit of x (a relative 1e-14; ``%.15g`` may differ in that digit), what the files need (OpenSim reads them; the
IK's answers are converged to 1e-6 rad or m); beyond, the power is applied in steps (a few roundings more).
Python's own formatting costs about a microsecond a cell, more than an IK frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

DIGITS = 15
#: 10^0 ... 10^22, the powers of ten a double holds exactly.
POWERS = np.array([10.0**k for k in range(23)])
LOG10_2 = math.log10(2.0)


@njit(cache=True)
def _put(out, n, text):
    for c in text:
        out[n] = ord(c)
        n += 1
    return n


@njit(cache=True, inline="always")
def _scaled(a, e):
    """a 10^(14 - e), rounded: by exact powers of ten (products, or quotients for the negative powers)."""
    k = DIGITS - 1 - e
    while k > 22:  # beyond the exact powers (|a| below 1e-8): in steps, each within range
        a *= POWERS[22]
        k -= 22
    while k < -22:
        a /= POWERS[22]
        k += 22
    return round(a * POWERS[k]) if k >= 0 else round(a / POWERS[-k])


@njit(cache=True, inline="always")
def _mantissa(a):
    """(M, e): a = M 10^(e - 14) rounded, 10^14 <= M < 10^15 (a > 0). e first from the binary exponent (a
    logarithm costs more), then corrected by one where M falls outside."""
    e = int(math.floor((math.frexp(a)[1] - 1) * LOG10_2))
    m = _scaled(a, e)
    if m >= 10**DIGITS:
        e += 1
        m = _scaled(a, e)
    elif m < 10 ** (DIGITS - 1):
        e -= 1
        m = _scaled(a, e)
    return min(max(m, 10 ** (DIGITS - 1)), 10**DIGITS - 1), e


@njit(cache=True, inline="always")
def _digits(m, digits):
    """The decimal digits of m (< 10^15) into ``digits`` (most significant first); how many remain without the
    trailing zeros (at least one). Unsigned: Python's floor division of signed integers costs more."""
    ten, v = np.uint64(10), np.uint64(m)
    for i in range(DIGITS - 1, -1, -1):
        digits[i] = v % ten
        v //= ten
    count = DIGITS
    while count > 1 and digits[count - 1] == 0:
        count -= 1
    return count


@njit(cache=True, inline="always")
def _exponent(out, n, e):
    """``e-05``, ``e+17``: C's exponent (a sign, at least two digits)."""
    out[n], out[n + 1] = 101, 45 if e < 0 else 43  # e- or e+
    n += 2
    e = abs(e)
    if e >= 100:
        out[n] = 48 + e // 100
        n += 1
    out[n], out[n + 1] = 48 + (e // 10) % 10, 48 + e % 10
    return n + 2


@njit(cache=True, inline="always")
def _scientific(out, n, digits, count, e):
    """d.ddde+XX."""
    out[n] = 48 + digits[0]
    n += 1
    if count > 1:
        out[n] = 46
        n += 1
        for i in range(1, count):
            out[n] = 48 + digits[i]
            n += 1
    return _exponent(out, n, e)


@njit(cache=True, inline="always")
def _positional(out, n, digits, count, e):
    """0.000ddd (e < 0), ddd.ddd or ddd000."""
    if e < 0:
        out[n], out[n + 1] = 48, 46
        n += 2
        for _ in range(-e - 1):
            out[n] = 48
            n += 1
        for i in range(count):
            out[n] = 48 + digits[i]
            n += 1
        return n
    for i in range(max(count, e + 1)):
        if i == e + 1:
            out[n] = 46
            n += 1
        out[n] = 48 + (digits[i] if i < count else 0)
        n += 1
    return n


@njit(cache=True)
def _cell(out, n, x, digits):
    """x as ``%.15g`` writes it, at out[n:]; the new end."""
    if not math.isfinite(x):
        return _put(out, n, "nan" if x != x else ("inf" if x > 0 else "-inf"))
    if x == 0.0:
        out[n] = 48
        return n + 1
    if x < 0.0:
        out[n] = 45
        n += 1
    m, e = _mantissa(abs(x))
    count = _digits(m, digits)
    if e < -4 or e >= DIGITS:
        return _scientific(out, n, digits, count, e)
    return _positional(out, n, digits, count, e)


@njit(cache=True)
def _rows(t, values, sep, out):
    """Row i: t[i], then values[i, :], separated by ``sep`` (a byte), each ending with a newline; the length."""
    digits = np.zeros(DIGITS, dtype=np.int64)
    n = 0
    for i in range(values.shape[0]):
        n = _cell(out, n, t[i], digits)
        for j in range(values.shape[1]):
            out[n] = sep
            n = _cell(out, n + 1, values[i, j], digits)
        out[n] = 10
        n += 1
    return n


def table_rows(t, values, sep: str = "\t") -> str:
    """The rows ``t[i] sep values[i, 0] sep ... \\n`` (N,), (N, C), every cell in ``%.15g``'s form (see the
    module doc)."""
    t = np.ascontiguousarray(t, dtype=float)
    values = np.ascontiguousarray(values, dtype=float).reshape(len(t), -1)
    out = np.empty(len(t) * (values.shape[1] + 1) * 24 + 1, dtype=np.uint8)
    n = _rows(t, values, ord(sep), out)
    return out[:n].tobytes().decode("ascii")
