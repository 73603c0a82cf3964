"""Compiled Moore-Penrose pseudo-inverse method on a serial planar chain (the MPPI method, ``solvers/mppi.py``).

Newton-Raphson on f(q) = target (eq. 50): q_(k+1) = q_k + J^+(q_k) (target - f(q_k)), with the planar tip f and
its Jacobian J (2, nq), column j = s_j perp(t - p_j), from :func:`~pinleg.kernels.planar.fk_jacobian_into`. The step has
the pseudo-inverse's meaning of ``numpy.linalg.pinv(J, rcond)``: singular values of J at or below ``rcond`` times
the largest are dropped. It is computed from a pivoted Gram-Schmidt factorisation of J's two rows,
J = L Q^T (L (2, 2) lower triangular, Q (nq, 2) orthonormal columns), whose singular values are those of J:

- full rank (sigma_2 > rcond sigma_1): J^+ e = Q L^-1 e, the minimum-norm solution of J dq = e;
- rank one: J^+ e = J^T u_1 (u_1 . e) / sigma_1^2, u_1 the leading eigenvector of J J^T; rank zero: dq = 0.

The step norm is capped at ``max_step`` rad. Joint limits are not enforced, as in the paper.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .planar import PlanarChain, bound, copy_into, fk_jacobian_into, new_path, path_start_into

#: Status codes the solver turns into reasons.
CONVERGED, MAX_ITERATIONS, STALLED = 0, 1, 2


@njit(cache=True)
def pinv_step(jac, ex, ey, rcond, dq):
    """dq = J^+ e (rad) into ``dq`` (nq,) for J (2, nq) and e = (ex, ey) (m), singular values <= rcond sigma_1
    dropped (as ``numpy.linalg.pinv``)."""
    nq = jac.shape[1]
    # pivot: the row of larger norm first (g1), its partner second (g2); e follows the rows
    n0 = 0.0
    n1 = 0.0
    for j in range(nq):
        n0 += jac[0, j] * jac[0, j]
        n1 += jac[1, j] * jac[1, j]
    first = 0 if n0 >= n1 else 1
    second = 1 - first
    e1, e2 = (ex, ey) if first == 0 else (ey, ex)
    r11 = math.sqrt(max(n0, n1))
    if r11 == 0.0:
        dq[:] = 0.0
        return
    r12 = 0.0
    for j in range(nq):
        r12 += jac[first, j] * jac[second, j] / r11
    r22sq = 0.0
    for j in range(nq):
        v = jac[second, j] - r12 * jac[first, j] / r11
        r22sq += v * v
    r22 = math.sqrt(r22sq)
    frob = r11 * r11 + r12 * r12 + r22 * r22
    det = r11 * r22
    sigma1 = math.sqrt(0.5 * (frob + math.sqrt(max(frob * frob - 4.0 * det * det, 0.0))))
    sigma2 = det / sigma1
    if sigma2 > rcond * sigma1:
        # L y = e, L = [[r11, 0], [r12, r22]]; dq = y1 q1 + y2 q2 with q1 = g1 / r11, q2 = (g2 - r12 q1) / r22
        y1 = e1 / r11
        y2 = (e2 - r12 * y1) / r22
        for j in range(nq):
            q1 = jac[first, j] / r11
            dq[j] = y1 * q1 + y2 * (jac[second, j] - r12 * q1) / r22
        return
    # rank one: the leading eigenvector u of A = J J^T = [[a, b], [b, c]]
    a, b, c = n0, 0.0, n1
    for j in range(nq):
        b += jac[0, j] * jac[1, j]
    lam = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) * (a - c) + b * b)
    ux, uy = (lam - c, b) if abs(lam - c) + abs(b) >= abs(lam - a) + abs(b) else (b, lam - a)
    norm = math.hypot(ux, uy)
    if norm == 0.0:
        ux, uy, norm = 1.0, 0.0, 1.0
    ux, uy = ux / norm, uy / norm
    k = (ux * ex + uy * ey) / (sigma1 * sigma1)
    for j in range(nq):
        dq[j] = (jac[0, j] * ux + jac[1, j] * uy) * k


@njit(cache=True)
def solve_one(chain, target, q, tol, max_iterations, max_step, rcond):
    """Newton-Raphson with the pseudo-inverse from q (nq,) rad (overwritten with the answer) towards target (2,) m:
    stops when the tip error <= ``tol`` (m), after ``max_iterations`` steps, or when a step vanishes (norm < 1e-15
    rad: the error is outside the range of J). Returns (steps, status code)."""
    nq = q.shape[0]
    frames, tip, jac = np.empty((nq, 3)), np.empty(2), np.empty((2, nq))
    dq = np.empty(nq)
    steps = 0
    while True:
        fk_jacobian_into(chain, q, frames, tip, jac)
        ex, ey = target[0] - tip[0], target[1] - tip[1]
        if math.hypot(ex, ey) <= tol:
            return steps, CONVERGED
        if steps >= max_iterations:
            return steps, MAX_ITERATIONS
        pinv_step(jac, ex, ey, rcond, dq)
        norm = 0.0
        for j in range(nq):
            norm += dq[j] * dq[j]
        norm = math.sqrt(norm)
        if norm < 1e-15:
            return steps, STALLED
        scale = min(1.0, max_step / norm)
        for j in range(nq):
            q[j] += scale * dq[j]
        steps += 1


class MPPISettings(NamedTuple):
    """The method's constants: ``tol`` (m), ``max_iterations``, ``max_step`` (rad) and ``rcond`` (the
    pseudo-inverse's cut-off)."""

    tol: float
    max_iterations: int
    max_step: float
    rcond: float


@njit(cache=True)
def solve_path(chain, s, path):
    """:func:`solve_one` for each target of the :class:`~pinleg.kernels.planar.Path` (its answers filled in), with the
    :class:`MPPISettings` ``s``."""
    q_out = path.q
    q = np.empty(q_out.shape[1])
    for i in range(path.targets.shape[0]):
        path_start_into(q, path, i)
        path.iterations[i], path.status[i] = solve_one(chain, path.targets[i], q, s.tol, s.max_iterations,
                                                       s.max_step, s.rcond)
        copy_into(q_out[i], q)


@njit(cache=True)
def solve_one_fields(fields, target, q, tol, max_iterations, max_step, rcond):
    """:func:`solve_one` on the chain's fields as a plain tuple (``tuple(chain)``): the one-target call (numba types
    a plain tuple in C, the :class:`~pinleg.kernels.planar.PlanarChain` named tuple in Python, at a microsecond or
    more a call)."""
    return solve_one(PlanarChain(*fields), target, q, tol, max_iterations, max_step, rcond)


def warmup(chain: PlanarChain, s: MPPISettings):
    """Compile (or load from numba's disk cache) the MPPI kernels for these types, outside any timed call; the
    trajectory and batch call :func:`solve_path` bound to the records' types (:func:`~.planar.bound`)."""
    nq = len(chain.signs)
    t = np.zeros((1, 2))
    solve_one(chain, t[0], np.zeros(nq), 1e-10, 1, 0.5, 1e-10)
    solve_one_fields(tuple(chain), t[0], np.zeros(nq), 1e-10, 1, 0.5, 1e-10)
    return bound(solve_path, chain, s, new_path(t, np.zeros((1, nq)), True))
