"""The ``human`` method's compiled loops (numba): its exact projection, per target the closed-form posture nearest a
reference posture along the foot angle (:func:`project_local`, the local search of
:meth:`pinleg.solvers.human.HumanSolver.project`), and its frame search's nearest stored features over rotations
(:func:`rotated_scores`).

The projection: for a tip E, a reference posture q_ref and weights w, with q(phi, b) the closed form of the
analytical method (:func:`pinleg.kernels.analytical.closed_form_into`, eqs. 8-15) and r(phi) = q(phi, b) - q_ref:
the branch b is the one whose closed form at the start phi_0 is nearer q_ref (reachable and inside the limits
first), then Newton's method on the cost sum_j w_j r_j^2 over phi, with J = dq/dphi and K = d2q/dphi2 by central
differences (step :data:`STEP` rad): phi -= J.Wr / max(J.WJ + r.WK, J.WJ / 4), each step at most ``max_step`` rad,
at most ``steps`` steps, stopping at a step below :data:`SETTLED` rad."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .analytical import Planar3R, closed_form_into

#: The central differences' step in the foot angle (rad).
STEP = 1e-4
#: A target has settled when its last Newton step is below this (rad).
SETTLED = 1e-8
#: The in-limit test's tolerance (rad), as :meth:`pinleg.Leg.within_limits`'s.
LIMIT_TOL = 1e-9


@njit(cache=True, error_model="numpy")
def _closed_form(k, tx, ty, phi, branch, q) -> bool:
    """:func:`pinleg.kernels.analytical.closed_form_into`, compiled once here (not inlined at each of its uses:
    a shorter compile)."""
    return closed_form_into(k, tx, ty, phi, branch, q)


@njit(cache=True, error_model="numpy", inline="always")
def _inside(k, q) -> bool:
    """Whether q (3,) is inside [lower, upper] to :data:`LIMIT_TOL` rad."""
    for j in range(3):
        if not (k.lower[j] - LIMIT_TOL <= q[j] <= k.upper[j] + LIMIT_TOL):
            return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _distance2(q, q_ref, w) -> float:
    """sum_j w_j (q_j - q_ref,j)^2."""
    total = 0.0
    for j in range(3):
        total += w[j] * (q[j] - q_ref[j]) ** 2
    return total


@njit(cache=True, error_model="numpy")
def _nearer_branch(k, tx, ty, phi, q_ref, w, q):
    """The branch (+-1) whose closed form at phi is nearer q_ref (reachable and inside the limits first; a tie
    goes to +1) and that closed form's weighted squared distance to q_ref."""
    best_b, best_key, best_cost = 1.0, math.inf, 0.0
    for b in (1.0, -1.0):
        reach = _closed_form(k, tx, ty, phi, b, q)
        cost = _distance2(q, q_ref, w)
        key = cost + (0.0 if reach and _inside(k, q) else 1e6)
        if key < best_key:
            best_b, best_key, best_cost = b, key, cost
    return best_b, best_cost


@njit(cache=True, error_model="numpy")
def project_local(k: Planar3R, targets, q_ref, w, steps: int, max_step: float, phi, q_out, branch_out, ok_out):
    """For targets (N, 2) m, reference postures q_ref (N, 3) rad and weights w (3,), from the foot angles ``phi``
    (N,) rad (overwritten by the answer's): the closed-form postures into q_out (N, 3), their branches into
    branch_out (N,), and ok_out (N,) True where the search settled on a posture in reach, inside the limits and
    no farther from q_ref than at the start (module docstring)."""
    q0, qp, qm = np.empty(3), np.empty(3), np.empty(3)
    for i in range(targets.shape[0]):
        tx, ty, r = targets[i, 0], targets[i, 1], q_ref[i]
        b, start = _nearer_branch(k, tx, ty, phi[i], r, w, q0)
        p, step = phi[i], math.inf
        for _ in range(steps):
            _closed_form(k, tx, ty, p, b, q0)
            _closed_form(k, tx, ty, p + STEP, b, qp)
            _closed_form(k, tx, ty, p - STEP, b, qm)
            jr, jj, rk = 0.0, 0.0, 0.0
            for j in range(3):
                jac = (qp[j] - qm[j]) / (2.0 * STEP)
                curv = (qp[j] - 2.0 * q0[j] + qm[j]) / (STEP * STEP)
                res = q0[j] - r[j]
                jr += w[j] * jac * res
                jj += w[j] * jac * jac
                rk += w[j] * res * curv
            bend = max(jj + rk, 0.25 * jj)
            step = min(max(jr / max(bend, 1e-12), -max_step), max_step)
            p -= step
            if abs(step) < SETTLED:
                break
        reach = _closed_form(k, tx, ty, p, b, q_out[i])
        phi[i], branch_out[i] = p, b
        ok_out[i] = (
            abs(step) < SETTLED and reach and _inside(k, q_out[i]) and _distance2(q_out[i], r, w) <= start + 1e-12
        )


def warmup(k: Planar3R) -> None:
    """Compile (or load from numba's disk cache) :func:`project_local` and :func:`rotated_scores`, outside any
    timed call."""
    project_local(
        k,
        np.array([[0.5, 0.1]]),
        np.zeros((1, 3)),
        np.ones(3),
        1,
        0.2,
        np.zeros(1),
        np.empty((1, 3)),
        np.empty(1),
        np.empty(1, np.bool_),
    )
    one = np.zeros((1, 1), dtype=np.float32)
    rotated_scores(one, one, one, np.ones(1), np.zeros(1), np.empty((1, 1)))


@njit(cache=True, error_model="numpy", fastmath=True)
def rotated_scores(p, q, v, cos, sin, best):
    """The frame search's nearest stored features (:meth:`pinleg.solvers.human.HumanSolver._best_rotation`): for
    rotations a (cosines ``cos``, sines ``sin`` (A,)) and samples i, best[a, i] = max_m (cos_a p[i, m] + sin_a
    q[i, m] + v[a, m]) from p, q (N, M) (the samples' vector features against the stored ones, unrotated and
    turned by 90 deg) and v (A, M) (what does not turn: the extent, the standardisation's offset, -|r|^2 / 2).
    float32 throughout, as the stored features (``fastmath``: the maximum in any order)."""
    for a in range(cos.shape[0]):
        c, s = np.float32(cos[a]), np.float32(sin[a])
        va = v[a]
        for i in range(p.shape[0]):
            pi, qi = p[i], q[i]
            top = np.float32(-np.inf)
            for m in range(p.shape[1]):
                top = max(top, c * pi[m] + s * qi[m] + va[m])
            best[a, i] = top
