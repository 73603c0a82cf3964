"""Compiled cyclic coordinate descent on a serial planar chain (the CCD method, ``solvers/ccd.py``).

The chain is a serial :class:`~pinleg.kernels.planar.PlanarChain` (joint j's parent is joint j - 1, the tip on the
last joint), read once from the Pinocchio model's joint placements; its kinematics are
:func:`~pinleg.kernels.planar.fk_jacobian_into`: joint positions p_j and the tip t (m), s_j = +-1 the axis signs.

A sweep turns the joints from the tip back to the root. Joint j is turned by the angle that aligns its lever
r_j = t - p_j (m) with w_j = target - p_j = r_j + d, d = target - t (m): dq_j = s_j atan2(r_j x w_j, r_j . w_j),
and the result is clipped into [lower_j, upper_j] (rad). Turning joint j by alpha = s_j (q_new - q_old) moves the
tip by R(alpha) r_j - r_j, which shifts the levers of the joints up to j by that vector and turns the levers of the
joints beyond j by alpha, so the levers are carried from turn to turn without kinematics (and recomputed from the
kinematics every ``REFRESH`` sweeps against rounding drift). All functions work on float64 arrays and are compiled
once per machine by numba (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .planar import PlanarChain, copy_into, fk_jacobian_into, planar_chain

#: Sweeps between two recomputations of the levers from the kinematics.
REFRESH = 25

#: Status codes the solvers turn into reasons.
CONVERGED, MAX_ITERATIONS, STALLED = 0, 1, 2


@njit(cache=True)
def tip_and_levers(chain, q, levers, frames, jac):
    """The tip (x, y) (m) of the planar chain at q (nq,) rad; fills ``levers`` (nq, 2) with r_j = t - p_j (m).
    ``frames`` (nq, 3) and ``jac`` (2, nq) are scratch for :func:`~pinleg.kernels.planar.fk_jacobian_into`."""
    tip = np.empty(2)
    fk_jacobian_into(chain, q, frames, tip, jac)
    for j in range(q.shape[0]):
        levers[j, 0] = tip[0] - frames[j, 0]
        levers[j, 1] = tip[1] - frames[j, 1]
    return tip[0], tip[1]


@njit(cache=True)
def sweep(signs, lower, upper, q, levers, d):
    """One CCD sweep, joint nq-1 back to joint 0, in place on q (nq,) rad, the levers (nq, 2) m and the gap
    d = target - tip (2,) m. A joint whose lever is zero (the tip on its axis) is left alone (atan2(0, 0) is no
direction). Returns the tip error ||d|| (m) after the sweep."""
    nq = q.shape[0]
    for j in range(nq - 1, -1, -1):
        x, y = levers[j, 0], levers[j, 1]
        if x == 0.0 and y == 0.0:       # the tip on the joint's axis (a chain ending at a joint): no turn moves it
            continue
        wx, wy = x + d[0], y + d[1]
        turn = signs[j] * math.atan2(x * wy - y * wx, x * wx + y * wy)
        new = min(max(q[j] + turn, lower[j]), upper[j])
        alpha = signs[j] * (new - q[j])
        q[j] = new
        c, s = math.cos(alpha), math.sin(alpha)
        sx, sy = (c - 1.0) * x - s * y, s * x + (c - 1.0) * y       # R(alpha) r_j - r_j
        for k in range(j + 1):
            levers[k, 0] += sx
            levers[k, 1] += sy
        for k in range(j + 1, nq):
            bx, by = levers[k, 0], levers[k, 1]
            levers[k, 0] = c * bx - s * by
            levers[k, 1] = s * bx + c * by
        d[0] -= sx
        d[1] -= sy
    return math.hypot(d[0], d[1])


@njit(cache=True)
def _restart(chain, target, q, levers, d, frames, jac):
    """Levers and gap for a fresh start q; returns its tip error (m)."""
    tx, ty = tip_and_levers(chain, q, levers, frames, jac)
    d[0], d[1] = target[0] - tx, target[1] - ty
    return math.hypot(d[0], d[1])


@njit(cache=True)
def solve_one(chain, lower, upper, target, q, starts, tol, max_sweeps, stall, restart_above):
    """CCD from q (nq,) rad (clipped into the limits first; overwritten with the answer) towards target (2,) m.

    A start ends when its error <= ``tol`` (m), when a sweep improves it by less than ``stall`` (m) while above
    ``tol`` (stalled), or after ``max_sweeps`` sweeps. A stalled start, or one whose sweeps ran out with the error
    above ``restart_above`` (m), restarts from the next row of ``starts`` (k, nq) while any are left. The answer
    is the best posture seen over all starts. Returns (sweeps over all starts, status code, restarts used)."""
    nq = q.shape[0]
    levers = np.empty((nq, 2))
    frames, jac = np.empty((nq, 3)), np.empty((2, nq))
    d = np.empty(2)
    best = np.empty(nq)
    for j in range(nq):
        q[j] = min(max(q[j], lower[j]), upper[j])
        best[j] = q[j]
    error = _restart(chain, target, q, levers, d, frames, jac)
    best_error = error
    iterations, local, used = 0, 0, 0
    status = MAX_ITERATIONS
    while True:
        if error <= tol:
            status = CONVERGED
            break
        if iterations > 0 and iterations % REFRESH == 0:
            _restart(chain, target, q, levers, d, frames, jac)
        new = sweep(chain.signs, lower, upper, q, levers, d)
        iterations += 1
        local += 1
        stalled = error - new < stall and new > tol
        error = new
        if error < best_error:
            best_error = error
            copy_into(best, q)
        out = local >= max_sweeps and error > tol and not stalled
        if out and error <= restart_above:
            status = MAX_ITERATIONS
            break
        if stalled or out:
            if used < starts.shape[0]:
                copy_into(q, starts[used])
                used += 1
                local = 0
                error = _restart(chain, target, q, levers, d, frames, jac)
                continue
            status = MAX_ITERATIONS if local >= max_sweeps else STALLED
            break
    if best_error < error:
        copy_into(q, best)
    return iterations, status, used


@njit(cache=True)
def solve_path(chain, lower, upper, targets, q0, starts, tol, max_sweeps, stall, restart_above, warm, q_out,
               iterations, status, used):
    """:func:`solve_one` for each row of targets (N, 2) m into q_out (N, nq) rad, iterations, status and used (N,).
    ``warm`` True: a trajectory, each target starting from the previous answer (the first from q0 (nq,));
    False: independent targets, target i from row i of q0 (N, nq)."""
    q = np.empty(q_out.shape[1])
    for i in range(targets.shape[0]):
        if warm:
            copy_into(q, q0[0] if i == 0 else q_out[i - 1])
        else:
            copy_into(q, q0[i])
        iterations[i], status[i], used[i] = solve_one(chain, lower, upper, targets[i], q, starts, tol, max_sweeps,
                                                      stall, restart_above)
        copy_into(q_out[i], q)


def serial_chain(leg) -> PlanarChain | None:
    """The leg's :class:`~pinleg.kernels.planar.PlanarChain` where the kernels apply (a planar chain, serial to the
    tip), else None."""
    chain = planar_chain(leg)
    return chain if chain is not None and chain.serial else None


@njit(cache=True)
def solve_one_fields(fields, lower, upper, target, q, starts, tol, max_sweeps, stall, restart_above):
    """:func:`solve_one` on the chain's fields as a plain tuple (``tuple(chain)``): the one-target call (numba types
    a plain tuple in C, the :class:`~pinleg.kernels.planar.PlanarChain` named tuple in Python, at a microsecond or
    more a call)."""
    return solve_one(PlanarChain(*fields), lower, upper, target, q, starts, tol, max_sweeps, stall, restart_above)


def warmup(chain: PlanarChain, lower: np.ndarray, upper: np.ndarray, starts: np.ndarray) -> None:
    """Compile (or load from numba's disk cache) the CCD kernels for these types, outside any timed call."""
    nq = len(chain.signs)
    q = np.ascontiguousarray(lower, dtype=float).copy()
    t = np.zeros((1, 2))
    solve_one(chain, lower, upper, t[0], q, starts, 1e-9, 1, 0.0, 0.0)
    solve_one_fields(tuple(chain), lower, upper, t[0], q, starts, 1e-9, 1, 0.0, 0.0)
    ints = [np.empty(1, dtype=np.int64) for _ in range(3)]
    solve_path(chain, lower, upper, t, q[None].copy(), starts, 1e-9, 1, 0.0, 0.0, True, np.empty((1, nq)), *ints)
