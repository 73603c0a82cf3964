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
from typing import NamedTuple

import numpy as np
from numba import njit

from .planar import PlanarChain, bound, copy_into, fk_jacobian_into, path_start_into, planar_chain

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


class CCDSettings(NamedTuple):
    """The method's constants, built once per solver: the limits ``lower``, ``upper`` (nq,) rad, the restarts
    ``starts`` (R, nq) rad, ``tol`` (m), ``max_sweeps`` per start, ``stall`` (m: the least decrease of a sweep)
    and ``restart_above`` (m: a start that runs out of sweeps below it is kept)."""

    lower: np.ndarray
    upper: np.ndarray
    starts: np.ndarray
    tol: float
    max_sweeps: int
    stall: float
    restart_above: float


class Path(NamedTuple):
    """One call's targets (N, 2) m and starts ``q0`` (1 or N, nq) rad, its answers filled in (``q`` (N, nq) rad,
    ``iterations``, ``status``, ``used`` (N,) int64), and ``warm``: a trajectory, each target from the previous
    answer (the first from q0[0]); else independent targets, target i from q0[i]."""

    targets: np.ndarray
    q0: np.ndarray
    q: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    used: np.ndarray
    warm: bool


def new_path(targets: np.ndarray, q0: np.ndarray, warm: bool) -> Path:
    """A :class:`Path` of targets (N, 2) from q0 (1 or N, nq), its answer arrays allocated."""
    n, nq = len(targets), q0.shape[-1]
    return Path(np.ascontiguousarray(targets, dtype=np.float64), np.ascontiguousarray(q0, dtype=np.float64),
                np.empty((n, nq)), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64), bool(warm))


@njit(cache=True)
def solve_path(chain, s, path):
    """:func:`solve_one` for each target of the :class:`Path` (its answers filled in), with the
    :class:`CCDSettings` ``s``."""
    q_out = path.q
    q = np.empty(q_out.shape[1])
    for i in range(path.targets.shape[0]):
        path_start_into(q, path, i)
        path.iterations[i], path.status[i], path.used[i] = solve_one(
            chain, s.lower, s.upper, path.targets[i], q, s.starts, s.tol, s.max_sweeps, s.stall, s.restart_above)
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


def warmup(chain: PlanarChain, s: CCDSettings):
    """Compile (or load from numba's disk cache) the CCD kernels for these types, outside any timed call; the
    trajectory and batch call :func:`solve_path` bound to the records' types (:func:`~.planar.bound`)."""
    q = np.ascontiguousarray(s.lower, dtype=float).copy()
    t = np.zeros((1, 2))
    solve_one(chain, s.lower, s.upper, t[0], q, s.starts, 1e-9, 1, 0.0, 0.0)
    solve_one_fields(tuple(chain), s.lower, s.upper, t[0], q, s.starts, 1e-9, 1, 0.0, 0.0)
    return bound(solve_path, chain, s, new_path(t, q[None], True))
