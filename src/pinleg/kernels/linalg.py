"""Dense symmetric solves of the kernels (numba): a Cholesky factor in place and the two triangular solves with
it, over the leading n x n block of a scratch matrix (the kernels size their scratch once, for the largest
system, and solve smaller ones in it).

The dot products are summed in whatever order the compiler vectorises them (``fastmath`` reassociation only:
NaN and infinity keep their meaning, so a matrix that is not positive definite, NaN included, is reported as
such); the results agree with a sequential sum to rounding.
"""

from __future__ import annotations

import math

from .jit import njit

#: Floating-point reordering allowed in the sums (reassociation, fused multiply-adds); nothing else.
_SUMS = {"reassoc", "contract"}


@njit(cache=True, fastmath=_SUMS)
def cholesky(a, n):
    """a[:n, :n] = its Cholesky factor L (lower triangle; the upper one is left as it was), in place; False when
    the block is not positive definite (a pivot not > 0, NaN included)."""
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d
    return True


@njit(cache=True, fastmath=_SUMS)
def cholesky_solve(a, b, n):
    """b[:n] = (L L^T)^-1 b[:n] with the factor L of :func:`cholesky` in a[:n, :n]."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * b[k]
        b[i] = s / a[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= a[k, i] * b[k]
        b[i] = s / a[i, i]
