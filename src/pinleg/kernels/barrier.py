"""Compiled interior-point optimisation on a serial planar chain (the optimisation method, ``solvers/optimization.py``).

The problem (sec. 3.2.3 with the target as equality constraints) is

    min_q  phi(q) = w_b b(q) + w_c C(q)    subject to  c(q) = FK(q) - target = 0,   q_min < q < q_max,

with the log barrier b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i)) (eq. 28) and the comfort distance
C(q) = sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2 (eq. 3). It is solved by Newton's method on the KKT
conditions grad phi(q) + J(q)^T lambda = 0, c(q) = 0 (n + 2 unknowns q (rad) and lambda, n = nq) from the
start; when that does not converge, from a feasible point found by :func:`restore` (from the start, then from
seeded configurations; :func:`newton_kkt`). Each Newton iteration (:func:`newton`) solves

    [ W   J^T ] [ dq       ]     [ -grad phi ]
    [ J   0   ] [ lambda+  ]  =  [ -c        ],     W = hess phi + sum_k lambda_k hess c_k (+ delta I),

with the exact Hessians: hess b and hess C are diagonal, and for the planar chain the second derivatives of the
tip are d^2 t / dq_i dq_j = -s_i s_j r_max(i,j) (r_k = t - p_k the lever of joint k, s_k its axis sign: turning
joint i rotates the lever of every joint beyond it). delta > 0 is added only when the step is not a descent
direction of the merit function M(q) = phi(q) + nu ||c(q)|| (nu >= ||lambda+||). The step length is at most
0.995 of the way to the box (fraction to the boundary: the iterate stays strictly inside, where b is finite); each
trial point q + alpha dq is pulled back towards c = 0 by up to three minimum-norm Newton steps
-J^T (J J^T)^-1 c (a second-order correction: without it the curvature of the constraint set makes the full step
raise ||c||, the merit function rejects it, and the iterates crawl along the set at ||c|| ~ 1e-4 m), and alpha is
halved until M decreases (Armijo, 1e-4). The multipliers start as the least-squares estimate
lambda = -(J J^T)^-1 J grad phi. Stop when ||grad phi + J^T lambda||_inf <= gtol and ||c||_inf <= gtol (scipy
trust-constr's rule), or when a step is shorter than xtol (rad), or after max_iterations.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .planar import PlanarChain, bound, copy_into, fk_jacobian_into, new_path, path_start_into

#: Status codes the solver turns into reasons.
CONVERGED, MAX_ITERATIONS, STALLED, SINGULAR = 0, 1, 2, 3

#: Fraction of the distance to the box a step may cover.
TAU = 0.995

#: Phase 1 (restoration): the margin (rad) inside the limits it keeps, and the largest norm of its steps (rad).
RESTORE_MARGIN, MAX_RESTORE_STEP = 1e-6, 0.5

#: Phase 1 steps per start.
RESTORE_STEPS = 50

#: Minimum-norm Newton steps pulling each trial point back towards the constraints.
PULL = 3


@njit(cache=True)
def objective(lower, upper, centre, q, w_barrier, w_comfort, grad, hess):
    """phi(q) = w_b b(q) + w_c C(q) (+inf outside the open box), its gradient into ``grad`` (nq,) and its
    (diagonal) Hessian into ``hess`` (nq,): db/dq_i = 1/(q_max - q_i) - 1/(q_i - q_min),
    d2b/dq_i^2 = 1/(q_max - q_i)^2 + 1/(q_i - q_min)^2, dC/dq_i = 8 (q_i - q_c,i) / range_i^2, d2C = 8 / range_i^2."""
    value = 0.0
    for i in range(q.shape[0]):
        up, low = upper[i] - q[i], q[i] - lower[i]
        if up <= 0.0 or low <= 0.0:
            return math.inf
        span = upper[i] - lower[i]
        u = 2.0 * (q[i] - centre[i]) / span
        value += -w_barrier * (math.log(up) + math.log(low)) + w_comfort * u * u
        grad[i] = w_barrier * (1.0 / up - 1.0 / low) + w_comfort * 8.0 * (q[i] - centre[i]) / (span * span)
        hess[i] = w_barrier * (1.0 / (up * up) + 1.0 / (low * low)) + w_comfort * 8.0 / (span * span)
    return value


@njit(cache=True)
def solve_linear(a, b, x):
    """x = a^-1 b for a small square system by Gaussian elimination with partial pivoting; a and b are
    overwritten. Returns False (x untouched) when a pivot is zero or not finite (a singular system)."""
    n = b.shape[0]
    for k in range(n):
        p = _pivot_row(a, k)
        if not abs(a[p, k]) > 0.0 or not math.isfinite(a[p, k]):
            return False
        if p != k:
            _swap_rows(a, b, k, p)
        _eliminate_below(a, b, k)
    _back_substitute(a, b, x)
    return True


@njit(cache=True)
def _pivot_row(a, k):
    """The row p >= k with the largest |a[p, k]| (the first of equals)."""
    p = k
    for i in range(k + 1, a.shape[0]):
        if abs(a[i, k]) > abs(a[p, k]):
            p = i
    return p


@njit(cache=True)
def _swap_rows(a, b, k, p):
    """Swaps rows k and p of a and b in place."""
    for j in range(a.shape[1]):
        a[k, j], a[p, j] = a[p, j], a[k, j]
    b[k], b[p] = b[p], b[k]


@njit(cache=True)
def _eliminate_below(a, b, k):
    """Subtracts multiples of row k from the rows below it, zeroing column k under the pivot a[k, k]."""
    n = b.shape[0]
    for i in range(k + 1, n):
        f = a[i, k] / a[k, k]
        for j in range(k, n):
            a[i, j] -= f * a[k, j]
        b[i] -= f * b[k]


@njit(cache=True)
def _back_substitute(a, b, x):
    """x = a^-1 b for an upper-triangular a."""
    n = b.shape[0]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * x[j]
        x[i] = s / a[i, i]


@njit(cache=True)
def constraint_hessian(signs, frames, tip, lam, out):
    """sum_k lambda_k d^2 t_k / dq^2 into the top-left (nq, nq) block of ``out``, for the planar tip t (m) of a serial
    chain: d^2 t / dq_i dq_j = -s_i s_j r_max(i,j) with r_k = t - p_k (``frames`` (nq, 3) holds p_k from
    :func:`~pinleg.kernels.planar.fk_jacobian_into`, ``tip`` (2,) t, ``lam`` (2,) the multipliers)."""
    n = signs.shape[0]
    for i in range(n):
        for j in range(n):
            k = max(i, j)
            rx, ry = tip[0] - frames[k, 0], tip[1] - frames[k, 1]
            out[i, j] = -signs[i] * signs[j] * (lam[0] * rx + lam[1] * ry)


class BarrierSettings(NamedTuple):
    """The method's constants, built once per solver: the limits ``lower``, ``upper`` and the comfort ``centre``
    (nq,) rad, the restarts ``starts`` (k, nq) rad, ``comfort`` (minimise the comfort distance with a vanishing
    barrier, else the barrier alone), ``max_iterations`` (Newton steps a solve), and the tolerances ``gtol``
    (KKT residual) and ``xtol`` (step, rad)."""

    lower: np.ndarray
    upper: np.ndarray
    centre: np.ndarray
    starts: np.ndarray
    comfort: bool
    max_iterations: int
    gtol: float
    xtol: float


# Inside a solve, ``weights`` = (w_b, w_c), the objective's weights of the barrier and of the comfort term, and
# ``kin`` = (frames, tip, jac, c, grad, hess): the kinematics at a posture (frames (nq, 3), tip (2,), Jacobian
# (2, nq)), the constraint c = FK(q) - target (2,) and the objective's gradient and Hessian diagonal (nq,).

@njit(cache=True, inline="always")
def _state(chain, s, target, q, weights, kin):
    """Kinematics, constraint c = FK(q) - target and the objective at q, into ``kin``; returns (phi, ||c||)."""
    frames, tip, jac, c, grad, hess = kin
    fk_jacobian_into(chain, q, frames, tip, jac)
    c[0], c[1] = tip[0] - target[0], tip[1] - target[1]
    return objective(s.lower, s.upper, s.centre, q, weights[0], weights[1], grad, hess), math.hypot(c[0], c[1])


@njit(cache=True)
def _pull(chain, lower, upper, target, q, frames, tip, jac, c, steps):
    """Pulls q (in place) towards the constraint set c(q) = 0 by up to ``steps`` minimum-norm Newton steps
    dq = -J^T (J J^T)^-1 c (the MPPI step, shortened to stay 0.995 of the way inside the box), stopping early once
    ||c|| <= 1e-15 m; leaves the kinematics and c of the final q in ``frames``, ``tip``, ``jac``, ``c``."""
    n = q.shape[0]
    for k in range(steps + 1):
        fk_jacobian_into(chain, q, frames, tip, jac)
        c[0], c[1] = tip[0] - target[0], tip[1] - target[1]
        if k == steps or math.hypot(c[0], c[1]) <= 1e-15:
            return
        a, b, d = 0.0, 0.0, 0.0
        for j in range(n):
            a += jac[0, j] * jac[0, j]
            b += jac[0, j] * jac[1, j]
            d += jac[1, j] * jac[1, j]
        det = a * d - b * b
        if not det > 1e-12 * (a + d) * (a + d):
            return
        y0 = (d * c[0] - b * c[1]) / det
        y1 = (a * c[1] - b * c[0]) / det
        alpha = 1.0                                # fraction to the boundary: stay inside the box
        for j in range(n):
            step = -(jac[0, j] * y0 + jac[1, j] * y1)
            if step > 0.0:
                alpha = min(alpha, TAU * (upper[j] - q[j]) / step)
            elif step < 0.0:
                alpha = min(alpha, TAU * (lower[j] - q[j]) / step)
        for j in range(n):
            q[j] -= alpha * (jac[0, j] * y0 + jac[1, j] * y1)


@njit(cache=True)
def _multipliers(jac, grad, lam):
    """Least-squares multipliers lambda = -(J J^T)^-1 J grad into ``lam`` (2,) (zero when J J^T is singular)."""
    a, b, d, g0, g1 = 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(jac.shape[1]):
        a += jac[0, j] * jac[0, j]
        b += jac[0, j] * jac[1, j]
        d += jac[1, j] * jac[1, j]
        g0 += jac[0, j] * grad[j]
        g1 += jac[1, j] * grad[j]
    det = a * d - b * b
    if det > 0.0:
        lam[0] = -(d * g0 - b * g1) / det
        lam[1] = -(a * g1 - b * g0) / det
    else:
        lam[0] = lam[1] = 0.0


@njit(cache=True)
def restore(chain, lower, upper, target, q, max_steps, ctol, xtol):
    """Phase 1, feasibility: moves q (in place) onto c(q) = 0 inside the box shrunk by ``RESTORE_MARGIN`` rad by
    bounded minimum-norm Newton steps: dq = -W J^T (J W J^T)^-1 c with W = diag(w), w_j = 1 for a free joint and 0
    for one the step would push past its (shrunk) limit (frozen, the step recomputed with the others, at most nq
    times), the result clipped into the shrunk box and the step halved until ||c|| decreases. Returns
    (steps, reached): reached when ||c|| <= ctol (m)."""
    n = q.shape[0]
    frames, tip, jac = np.empty((n, 3)), np.empty(2), np.empty((2, n))
    w, step, trial = np.empty(n), np.empty(n), np.empty(n)
    c = np.empty(2)
    for j in range(n):
        q[j] = min(max(q[j], lower[j] + RESTORE_MARGIN), upper[j] - RESTORE_MARGIN)
    fk_jacobian_into(chain, q, frames, tip, jac)
    c[0], c[1] = tip[0] - target[0], tip[1] - target[1]
    cnorm = math.hypot(c[0], c[1])
    for k in range(max_steps):
        if cnorm <= ctol:
            return k, True
        if not _bounded_step(lower, upper, q, jac, c, w, step):
            return k, False
        dnorm = _norm(step)
        alpha, tx, ty = _restore_search(chain, (lower, upper), target, q, step, (dnorm, cnorm), xtol, trial,
                                        (frames, tip, jac))
        if alpha * dnorm <= xtol:
            return k, False
        copy_into(q, trial)
        c[0], c[1] = tx, ty
        cnorm = math.hypot(tx, ty)
    return max_steps, cnorm <= ctol


@njit(cache=True)
def _bounded_step(lower, upper, q, jac, c, w, step):
    """The restoration step dq = -W J^T (J W J^T)^-1 c into ``step`` (nq,), freezing (w_j = 0, into ``w``) each
    joint it would push past its shrunk limit and recomputing, at most nq times. False when J W J^T is singular
    before any step was found."""
    n = q.shape[0]
    w[:] = 1.0
    ok = False
    for _ in range(n):
        a, b, d = _weighted_gram(jac, w)
        det = a * d - b * b
        if not det > 1e-14 * (a + d) * (a + d):
            break
        y0 = (d * c[0] - b * c[1]) / det
        y1 = (a * c[1] - b * c[0]) / det
        ok = True
        if not _freeze_blocked(lower, upper, q, jac, y0, y1, w, step):
            break
    return ok


@njit(cache=True)
def _weighted_gram(jac, w):
    """The entries (a, b, d) of the symmetric 2x2 J W J^T, W = diag(w)."""
    a, b, d = 0.0, 0.0, 0.0
    for j in range(jac.shape[1]):
        a += w[j] * jac[0, j] * jac[0, j]
        b += w[j] * jac[0, j] * jac[1, j]
        d += w[j] * jac[1, j] * jac[1, j]
    return a, b, d


@njit(cache=True)
def _freeze_blocked(lower, upper, q, jac, y0, y1, w, step):
    """step = -W J^T y into ``step``; sets w_j = 0 for each free joint the step takes past its shrunk limit.
    Returns whether any was frozen."""
    blocked = False
    for j in range(q.shape[0]):
        step[j] = -w[j] * (jac[0, j] * y0 + jac[1, j] * y1)
        v = q[j] + step[j]
        if w[j] > 0.0 and (v > upper[j] - RESTORE_MARGIN or v < lower[j] + RESTORE_MARGIN):
            w[j] = 0.0
            blocked = True
    return blocked


@njit(cache=True)
def _norm(v):
    """The Euclidean norm of v."""
    total = 0.0
    for j in range(v.shape[0]):
        total += v[j] * v[j]
    return math.sqrt(total)


@njit(cache=True)
def _restore_search(chain, box, target, q, step, norms, xtol, trial, kin):
    """The restoration's line search: alpha from min(1, MAX_RESTORE_STEP / ||step||), halved until the clipped
    trial point q + alpha step (into ``trial``; its kinematics into ``kin`` = (frames, tip, jac)) lowers ||c|| by
    the Armijo share 1e-4 alpha, or until alpha ||step|| <= xtol. ``box`` = (lower, upper), ``norms`` =
    (||step||, ||c||). Returns (alpha, c of the last trial)."""
    lower, upper = box
    dnorm, cnorm = norms
    frames, tip, jac = kin
    n = q.shape[0]
    alpha = min(1.0, MAX_RESTORE_STEP / dnorm) if dnorm > 0.0 else 0.0
    tx, ty = 0.0, 0.0
    while alpha * dnorm > xtol:
        for j in range(n):
            trial[j] = min(max(q[j] + alpha * step[j], lower[j] + RESTORE_MARGIN), upper[j] - RESTORE_MARGIN)
        fk_jacobian_into(chain, trial, frames, tip, jac)
        tx, ty = tip[0] - target[0], tip[1] - target[1]
        if math.hypot(tx, ty) < (1.0 - 1e-4 * alpha) * cnorm:
            break
        alpha *= 0.5
    return alpha, tx, ty


@njit(cache=True)
def newton_kkt(chain, s, target, q, weights):
    """The optimisation for the target (2,) m and the objective ``weights`` (w_b, w_c) from q (nq,) rad (strictly
    inside the limits; overwritten with the answer): :func:`newton` from q; if it does not converge,
    :func:`restore` from q and then from the rows of ``s.starts`` (k, nq) (seeded in-limit configurations) in
    turn, ``RESTORE_STEPS`` steps each, with :func:`newton` from each feasible point it finds, until one
    converges. When none does, q is the first attempt's answer. Returns (all steps, status code)."""
    lower, upper, starts = s.lower, s.upper, s.starts
    n = q.shape[0]
    start, first = q.copy(), np.empty(n)
    total, status = newton(chain, s, target, q, weights)
    if status == CONVERGED:
        return total, status
    copy_into(first, q)
    first_status = status
    for k in range(-1, starts.shape[0]):
        for j in range(n):
            value = start[j] if k < 0 else starts[k, j]
            q[j] = min(max(value, lower[j] + 1e-6), upper[j] - 1e-6)
        steps, reached = restore(chain, lower, upper, target, q, RESTORE_STEPS, s.gtol, s.xtol)
        total += steps
        if reached:
            steps, status = newton(chain, s, target, q, weights)
            total += steps
            if status == CONVERGED:
                return total, status
    copy_into(q, first)
    return total, first_status


@njit(cache=True)
def newton(chain, s, target, q, weights):
    """Phase 2: Newton-KKT from q (nq,) rad (strictly inside the limits; overwritten with the answer), at most
    ``s.max_iterations`` steps (the module docstring). Returns (steps, status code)."""
    gtol, xtol, max_iterations = s.gtol, s.xtol, s.max_iterations
    n = q.shape[0]
    m = n + 2
    frames, tip, jac = np.empty((n, 3)), np.empty(2), np.empty((2, n))
    c, grad, hess = np.empty(2), np.empty(n), np.empty(n)
    t_c, t_grad, t_hess = np.empty(2), np.empty(n), np.empty(n)
    lam, kkt, rhs, sol, trial = np.empty(2), np.empty((m, m)), np.empty(m), np.empty(m), np.empty(n)
    kin, trial_kin = (frames, tip, jac, c, grad, hess), (frames, tip, jac, t_c, t_grad, t_hess)
    phi, cnorm = _state(chain, s, target, q, weights, kin)
    if not math.isfinite(phi):
        return 0, STALLED
    _multipliers(jac, grad, lam)
    nu = 0.0
    for it in range(max_iterations):
        if _kkt_converged(jac, c, grad, lam, gtol):
            return it, CONVERGED
        solved, found, nu, dnorm, slope = _descent_step(chain.signs, kin, lam, cnorm, nu, xtol, (kkt, rhs, sol))
        if not solved:
            return it, SINGULAR
        if not found or dnorm <= xtol:
            return it, _feasible_status(c, gtol)
        alpha = _fraction_to_boundary(s.lower, s.upper, q, sol)
        accepted, alpha, t_phi, t_cn = _merit_search(chain, s, target, q, sol, (alpha, phi + nu * cnorm, slope, nu),
                                                     weights, trial, trial_kin)
        if not accepted:                           # restore the state at q and stop: no decrease found
            _state(chain, s, target, q, weights, kin)
            return it + 1, STALLED
        copy_into(q, trial)
        phi, cnorm = t_phi, t_cn
        copy_into(c, t_c)
        copy_into(grad, t_grad)
        copy_into(hess, t_hess)
        lam[0] += alpha * (sol[n] - lam[0])
        lam[1] += alpha * (sol[n + 1] - lam[1])
        if alpha * dnorm <= xtol:
            return it + 1, _feasible_status(c, gtol)
    return max_iterations, MAX_ITERATIONS


@njit(cache=True)
def _feasible_status(c, gtol):
    """CONVERGED when ||c||_inf <= gtol (a short step on the constraint set), else STALLED."""
    return CONVERGED if max(abs(c[0]), abs(c[1])) <= gtol else STALLED


@njit(cache=True)
def _kkt_converged(jac, c, grad, lam, gtol):
    """Whether ||c||_inf <= gtol and ||grad phi + J^T lambda||_inf <= gtol."""
    converged = max(abs(c[0]), abs(c[1])) <= gtol
    for j in range(grad.shape[0]):
        if abs(grad[j] + jac[0, j] * lam[0] + jac[1, j] * lam[1]) > gtol:
            converged = False
    return converged


@njit(cache=True, inline="always")
def _assemble_kkt(signs, kin, lam, delta, kkt, rhs):
    """The KKT matrix [[W + delta I, J^T], [J, 0]] into ``kkt`` and its right-hand side [-grad phi, -c] into
    ``rhs``, at the state ``kin``."""
    frames, tip, jac, c, grad, hess = kin
    n = grad.shape[0]
    constraint_hessian(signs, frames, tip, lam, kkt)
    for i in range(n):
        kkt[i, i] += hess[i] + delta
        kkt[i, n], kkt[i, n + 1] = jac[0, i], jac[1, i]
        kkt[n, i], kkt[n + 1, i] = jac[0, i], jac[1, i]
        rhs[i] = -grad[i]
    kkt[n, n] = kkt[n, n + 1] = kkt[n + 1, n] = kkt[n + 1, n + 1] = 0.0
    rhs[n], rhs[n + 1] = -c[0], -c[1]


@njit(cache=True, inline="always")
def _descent_step(signs, kin, lam, cnorm, nu, xtol, system):
    """The Newton-KKT step (dq, lambda+) at the state ``kin`` into ``sol``, with delta raised (from 0, up to 12
    tries) until dq descends the merit function (slope grad phi . dq - nu ||c|| < 0) or ||dq|| <= xtol; the penalty
    nu is raised to 1.1 ||lambda+|| + 1e-8 on the way. ``system`` = (kkt, rhs, sol): the linear system's scratch
    and the step. Returns (solved: False for a singular system, found, nu, ||dq||, slope)."""
    kkt, rhs, sol = system
    grad, hess = kin[4], kin[5]
    n = grad.shape[0]
    scale = 0.0
    for j in range(n):
        scale = max(scale, abs(hess[j]))
    delta, dnorm, slope = 0.0, 0.0, 0.0
    for _ in range(12):
        _assemble_kkt(signs, kin, lam, delta, kkt, rhs)
        if not solve_linear(kkt, rhs, sol):
            return False, False, nu, dnorm, slope
        nu = max(nu, 1.1 * math.hypot(sol[n], sol[n + 1]) + 1e-8)
        gdq, dnorm = 0.0, 0.0
        for j in range(n):
            gdq += grad[j] * sol[j]
            dnorm += sol[j] * sol[j]
        dnorm = math.sqrt(dnorm)
        slope = gdq - nu * cnorm
        if slope < 0.0 or dnorm <= xtol:
            return True, True, nu, dnorm, slope
        delta = max(10.0 * delta, 1e-8 * max(scale, 1.0))
    return True, False, nu, dnorm, slope


@njit(cache=True)
def _fraction_to_boundary(lower, upper, q, step):
    """The largest alpha <= 1 that keeps q + alpha step at least 1 - TAU of the way inside the box."""
    alpha = 1.0
    for j in range(q.shape[0]):
        if step[j] > 0.0:
            alpha = min(alpha, TAU * (upper[j] - q[j]) / step[j])
        elif step[j] < 0.0:
            alpha = min(alpha, TAU * (lower[j] - q[j]) / step[j])
    return alpha


@njit(cache=True, inline="always")
def _merit_search(chain, s, target, q, sol, line, weights, trial, kin):
    """Backtracking from alpha (halved, at most 40 times) until the pulled trial point (:func:`_pull` of
    q + alpha dq, into ``trial``; its kinematics, c, gradient and Hessian into ``kin``) meets Armijo's rule on the
    merit function; ``line`` = (alpha, the merit at q, its slope, the penalty nu). Returns (accepted, alpha, phi and
    ||c|| at the trial)."""
    alpha, merit, slope, nu = line
    frames, tip, jac, t_c, t_grad, t_hess = kin
    lower, upper = s.lower, s.upper
    t_phi, t_cn = 0.0, 0.0
    for _ in range(40):
        for j in range(q.shape[0]):
            trial[j] = q[j] + alpha * sol[j]
        _pull(chain, lower, upper, target, trial, frames, tip, jac, t_c, PULL)
        t_phi = objective(lower, upper, s.centre, trial, weights[0], weights[1], t_grad, t_hess)
        t_cn = math.hypot(t_c[0], t_c[1])
        if t_phi + nu * t_cn <= merit + 1e-4 * alpha * slope:
            return True, alpha, t_phi, t_cn
        alpha *= 0.5
    return False, alpha, t_phi, t_cn


@njit(cache=True)
def solve_one(chain, s, target, q):
    """The optimisation method from q (nq,) rad (moved 1e-6 rad inside the limits; overwritten with the answer):
    ``s.comfort`` False minimises the barrier b (one Newton-KKT solve); True minimises the comfort distance C with
    the barrier b / k of eq. 27 added, k = 10^2 ... 10^10 (each solve warm-started from the previous). Returns
    (Newton iterations, status code of the last solve)."""
    for j in range(q.shape[0]):
        q[j] = min(max(q[j], s.lower[j] + 1e-6), s.upper[j] - 1e-6)
    if not s.comfort:
        return newton_kkt(chain, s, target, q, (1.0, 0.0))
    total, status = 0, CONVERGED
    for e in range(2, 11):
        it, status = newton_kkt(chain, s, target, q, (10.0 ** -e, 1.0))
        total += it
    return total, status


@njit(cache=True)
def solve_path(chain, s, path):
    """:func:`solve_one` for each target of the :class:`~pinleg.kernels.planar.Path` (its answers filled in), with the
    :class:`BarrierSettings` ``s``."""
    q_out = path.q
    q = np.empty(q_out.shape[1])
    for i in range(path.targets.shape[0]):
        path_start_into(q, path, i)
        path.iterations[i], path.status[i] = solve_one(chain, s, path.targets[i], q)
        copy_into(q_out[i], q)


def warmup(chain: PlanarChain, s: BarrierSettings):
    """Compile (or load from numba's disk cache) the optimisation kernels for these types, outside any timed call;
    :func:`solve_one` and :func:`solve_path` bound to the records' types (:func:`~.planar.bound`)."""
    t = np.zeros((1, 2))
    small = s._replace(max_iterations=1)
    solve_one(chain, small, t[0], s.centre.copy())
    path = new_path(t, s.centre[None], True)
    solve_path(chain, small, path)
    return bound(solve_one, chain, s, t[0], s.centre.copy()), bound(solve_path, chain, s, path)
