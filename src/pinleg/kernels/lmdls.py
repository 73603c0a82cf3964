"""The LMDLS iteration (Levenberg-Marquardt damped least squares with per-joint damping, inside the joint limits)
for 2-D targets on a planar chain, compiled with numba.

One iteration from q (nq,) rad with tip error e = target - x(q) (2,) m and Jacobian J (2, nq) (:mod:`.planar`):

    W = D^-1,  D_jj = mu (a |2 (q_j - q_c,j) / (q_max,j - q_min,j)|^b + floor)        (per-joint damping, m^0)
    dq = W J^T (J W J^T + I)^-1 e  =  (J^T J + D)^-1 J^T e                         (push-through identity)

with the 2x2 system solved in closed form. Projection at the limits: a joint at a limit whose step points out
of the box is frozen (W_jj = 0) and the step is solved again on the free joints. With ``null_gain`` k > 0 the
comfort motion k f N z / max(1, ||N z||) is added, N = I - J^+ J the null-space projector, z = -grad C(q) with
C(q) = -sum_j (log(q_max,j - q_j) + log(q_j - q_min,j)) + sum_j (2 (q_j - q_c,j) / (q_max,j - q_min,j))^2 (the
barrier's gradient taken 1e-9 rad inside the limits) and f = min(1, ||e|| / 1 mm), which fades it as the tip
converges. The candidate is clip(q + dq, q_min, q_max). It is taken only if it lowers ||e||: then
mu <- max(mu down, mu_min), else mu <- min(mu up, mu_max); mu is ``mu0`` at each start. A target whose relative
error decrease stays below 1e-3 for ``patience`` iterations, or whose ``max_iterations`` run out, restarts from the
next of the ``starts`` (drawn once, inside the limits); the answer is the best posture over all starts.

:func:`lmdls_solve` solves one target, :func:`lmdls_sequence` a trajectory (each sample from the previous
answer), :func:`lmdls_batch` independent targets; all three run the same per-target loop
(:func:`solve_into`), so a target gets the same answer alone, in a sequence from the same start, or in a batch.
Stop codes: :data:`CONVERGED` (1), :data:`MAX_ITERATIONS` (2), :data:`STALLED` (3).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .planar import PlanarChain, fk_jacobian_into

#: Stop codes of the kernels.
CONVERGED, MAX_ITERATIONS, STALLED = 1, 2, 3
#: Cap of the adaptive factor mu: keeps D finite whatever ``patience`` is.
MU_MAX = 1e12
#: The null-space motion's fade length (m): full strength while ||e|| >= 1 mm.
NULL_FADE_M = 1e-3
#: How far inside the limits the barrier's gradient is taken (rad).
BARRIER_INSET = 1e-9


class LMDLSSettings(NamedTuple):
    """The method's constants, built once per solver (:func:`lmdls_settings`). Scalars: ``tol`` (m),
    ``max_iterations`` and ``patience`` (per start), ``a``, ``b``, ``floor`` (the damping), ``mu0`` (the adaptive
    factor at each start), ``mu_min``, ``up``, ``down`` (its updates), ``null_gain`` (rad). Arrays (nq,):
    ``lower``, ``upper``, ``centre`` (q_c) rad; ``a4`` = 4 a / (q_max - q_min)^2 (the damping for b = 2),
    ``span`` = q_max - q_min, ``grad_scale`` = 8 / (q_max - q_min)^2 (the comfort term's gradient); ``starts``
    (R, nq) rad, the restarts."""

    tol: float
    max_iterations: int
    patience: int
    a: float
    b: float
    floor: float
    mu0: float
    mu_min: float
    up: float
    down: float
    null_gain: float
    lower: np.ndarray
    upper: np.ndarray
    centre: np.ndarray
    a4: np.ndarray
    span: np.ndarray
    grad_scale: np.ndarray
    starts: np.ndarray


def lmdls_settings(leg, starts: np.ndarray, *, tol: float, max_iterations: int, patience: int, a: float, b: float,
                   floor: float, mu0: float, mu_min: float, up: float, down: float,
                   null_gain: float) -> LMDLSSettings:
    """The :class:`LMDLSSettings` of a Leg (limits and comfort centre) with the method's options and restarts
    ``starts`` (R, nq) rad."""
    span = np.ascontiguousarray(leg.upper - leg.lower, dtype=np.float64)
    return LMDLSSettings(tol=float(tol), max_iterations=int(max_iterations), patience=int(patience), a=float(a),
                         b=float(b), floor=float(floor), mu0=float(mu0), mu_min=float(mu_min), up=float(up),
                         down=float(down), null_gain=float(null_gain),
                         lower=np.ascontiguousarray(leg.lower, dtype=np.float64),
                         upper=np.ascontiguousarray(leg.upper, dtype=np.float64),
                         centre=np.ascontiguousarray(leg.comfort_centre, dtype=np.float64),
                         a4=4.0 * a / span**2, span=span, grad_scale=8.0 / span**2,
                         starts=np.ascontiguousarray(starts, dtype=np.float64).reshape(-1, len(span)))


class _Work(NamedTuple):
    """Scratch arrays of one solve, allocated once per kernel call."""

    frames: np.ndarray
    tip: np.ndarray
    jac: np.ndarray
    tip_n: np.ndarray
    jac_n: np.ndarray
    q: np.ndarray
    q_n: np.ndarray
    best: np.ndarray
    w: np.ndarray
    dq: np.ndarray
    z: np.ndarray


@njit(cache=True, error_model="numpy")
def _work(nq):
    return _Work(np.empty((nq, 3)), np.empty(2), np.empty((2, nq)), np.empty(2), np.empty((2, nq)), np.empty(nq),
                 np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq))


@njit(cache=True, error_model="numpy", inline="always")
def joint_weights_into(s, q, mu, w):
    """W_jj = 1 / D_jj = (1 / mu) / (a |2 (q_j - q_c,j) / (q_max,j - q_min,j)|^b + floor) into ``w`` (nq,);
    for b = 2 as (1 / mu) / (A_j (q_j - q_c,j)^2 + floor) with A_j = 4 a / (q_max,j - q_min,j)^2."""
    inv = 1.0 / mu
    for j in range(q.shape[0]):
        u = q[j] - s.centre[j]
        if s.b == 2.0:
            d = s.a4[j] * (u * u) + s.floor
        else:
            d = s.a * abs(2.0 * u / s.span[j]) ** s.b + s.floor
        w[j] = inv / d


@njit(cache=True, error_model="numpy", inline="always")
def damped_step_into(jac, w, ex, ey, dq):
    """dq = W J^T (J W J^T + I)^-1 e into ``dq`` (nq,) for J (2, nq), W = diag(w) and e = (ex, ey) m: the damped
    least-squares step (J^T J + W^-1)^-1 J^T e in its task-space form, the 2x2 system in closed form. A joint with
    w_j = 0 is frozen (dq_j = 0)."""
    n = w.shape[0]
    a11, a12, a22 = 1.0, 0.0, 1.0
    for j in range(n):
        wx, wy = w[j] * jac[0, j], w[j] * jac[1, j]
        a11 += wx * jac[0, j]
        a12 += wx * jac[1, j]
        a22 += wy * jac[1, j]
    inv_det = 1.0 / (a11 * a22 - a12 * a12)
    v1 = (a22 * ex - a12 * ey) * inv_det
    v2 = (a11 * ey - a12 * ex) * inv_det
    for j in range(n):
        dq[j] = w[j] * (jac[0, j] * v1 + jac[1, j] * v2)


@njit(cache=True, error_model="numpy", inline="always")
def null_motion_add(s, q, jac, err, dq, z):
    """Adds the null-space comfort motion k f N z / max(1, ||N z||) to ``dq`` (nq,) (module docstring). N = I - J^+ J
    is the projector onto the complement of J's row space, spanned by the orthonormal u = J_1 / |J_1| and
    v = (J_2 - (J_2 . u) u) / |...| (Gram-Schmidt; v dropped where J has rank 1, |...| <= 1e-15 |J_2|, as numpy's
    pinv cuts singular values): N z = z - (z . u) u - (z . v) v, u and v written as rescaled rows of J; ``z``
    (nq,) is scratch."""
    n = q.shape[0]
    j1j1, j1j2, j2j2, zj1, zj2 = 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(n):
        z[j] = zj = _comfort_descent(q[j], s.lower[j], s.upper[j], s.centre[j], s.grad_scale[j])
        j1j1 += jac[0, j] * jac[0, j]
        j1j2 += jac[0, j] * jac[1, j]
        j2j2 += jac[1, j] * jac[1, j]
        zj1 += zj * jac[0, j]
        zj2 += zj * jac[1, j]
    # u = J_1 / a with a = |J_1|; v = (J_2 - c J_1) / d with c = J_1.J_2 / |J_1|^2 and d = |J_2 - c J_1|
    a2 = j1j1
    cu = zj1 / a2 if a2 > 0.0 else 0.0                      # (z . u) u = cu J_1
    c = j1j2 / a2 if a2 > 0.0 else 0.0
    d2 = j2j2 - c * j1j2                                    # |J_2 - c J_1|^2
    cv = (zj2 - c * zj1) / d2 if d2 > 1e-30 * j2j2 and d2 > 0.0 else 0.0   # (z . v) v = cv (J_2 - c J_1)
    length = 0.0
    for j in range(n):
        z[j] -= cu * jac[0, j] + cv * (jac[1, j] - c * jac[0, j])
        length += z[j] * z[j]
    scale = s.null_gain * min(1.0, err / NULL_FADE_M) / max(1.0, math.sqrt(length))
    for j in range(n):
        dq[j] += scale * z[j]


@njit(cache=True, error_model="numpy", inline="always")
def _comfort_descent(q, lower, upper, centre, grad_scale):
    """z_j = -dC/dq_j for one joint at q (rad): the barrier's gradient 1 / (q_max - q) - 1 / (q - q_min), taken
    1e-9 rad inside the limits, plus the comfort term's 8 (q - q_c) / (q_max - q_min)^2 (``grad_scale`` = 8 /
    (q_max - q_min)^2), negated. Scalars only: a tuple of arrays passed per joint cost a reference count each."""
    inner = min(max(q, lower + BARRIER_INSET), upper - BARRIER_INSET)
    barrier_grad = 1.0 / (upper - inner) - 1.0 / (inner - lower)
    return -(barrier_grad + grad_scale * (q - centre))


@njit(cache=True, error_model="numpy", inline="always")
def candidate_into(s, q, ex, ey, err, jac, mu, w, dq, q_n, z):
    """The next candidate q_n = clip(q + dq) (module docstring): the damped step with per-joint weights, joints at
    a limit that it pushes out of the box frozen and the step solved again, plus the null-space motion if on
    (``z`` (nq,) its scratch)."""
    n = q.shape[0]
    joint_weights_into(s, q, mu, w)
    damped_step_into(jac, w, ex, ey, dq)
    blocked = False
    for j in range(n):
        if (q[j] <= s.lower[j] and dq[j] < 0.0) or (q[j] >= s.upper[j] and dq[j] > 0.0):
            w[j] = 0.0
            blocked = True
    if blocked:
        damped_step_into(jac, w, ex, ey, dq)
    if s.null_gain > 0.0:
        null_motion_add(s, q, jac, err, dq, z)
    for j in range(n):
        q_n[j] = min(max(q[j] + dq[j], s.lower[j]), s.upper[j])


@njit(cache=True, error_model="numpy", inline="always")
def _error(target, tip):
    ex, ey = target[0] - tip[0], target[1] - tip[1]
    return ex, ey, math.sqrt(ex * ex + ey * ey)


@njit(cache=True, error_model="numpy")
def solve_into(chain, s, target, q0, out, wk):
    """One target (2,) m from q0 (nq,) rad (clipped into the limits): the answer into ``out`` (nq,); returns
    (iterations over all starts, stop code, restarts used). The current and candidate postures and Jacobians live
    in two buffers each; a taken candidate is copied over the current one."""
    n = q0.shape[0]
    q, q_n, jac, jac_n = wk.q, wk.q_n, wk.jac, wk.jac_n
    for j in range(n):
        q[j] = min(max(q0[j], s.lower[j]), s.upper[j])
    fk_jacobian_into(chain, q, wk.frames, wk.tip, jac)
    ex, ey, err = _error(target, wk.tip)
    mu, it, local, stall, used, code = s.mu0, 0, 0, 0, 0, CONVERGED
    best_err = math.inf
    while err > s.tol:
        candidate_into(s, q, ex, ey, err, jac, mu, wk.w, wk.dq, q_n, wk.z)
        fk_jacobian_into(chain, q_n, wk.frames, wk.tip_n, jac_n)
        nex, ney, nerr = _error(target, wk.tip_n)
        it += 1
        local += 1
        if nerr < err:
            stall = stall + 1 if err - nerr < 1e-3 * err else 0
            for j in range(n):
                q[j] = q_n[j]
                jac[0, j] = jac_n[0, j]
                jac[1, j] = jac_n[1, j]
            ex, ey, err = nex, ney, nerr
            mu = max(mu * s.down, s.mu_min)
        else:
            stall += 1
            mu = min(mu * s.up, MU_MAX)
        if (stall >= s.patience or local >= s.max_iterations) and err > s.tol:
            if err < best_err:
                wk.best[:] = q
                best_err = err
            if used < s.starts.shape[0]:
                q[:] = s.starts[used]
                used += 1
                fk_jacobian_into(chain, q, wk.frames, wk.tip, jac)
                ex, ey, err = _error(target, wk.tip)
                mu, local, stall = s.mu0, 0, 0
            else:
                code = MAX_ITERATIONS if local >= s.max_iterations else STALLED
                break
    out[:] = wk.best if best_err < err else q
    return it, code, used


@njit(cache=True, error_model="numpy")
def lmdls_solve(chain, s, target, q0):
    """One target (2,) m from q0 (nq,) rad: (q (nq,) rad, iterations, stop code, restarts used)."""
    out = np.empty(q0.shape[0])
    it, code, used = solve_into(chain, s, target, q0, out, _work(q0.shape[0]))
    return out, it, code, used


@njit(cache=True, error_model="numpy")
def lmdls_sequence(chain, s, targets, q0, q_out, iterations, codes, restarts):
    """A trajectory: targets (N, 2) m in order, the first from q0 (nq,) rad, each next one from the previous answer.
    Fills q_out (N, nq), iterations (N,), codes (N,) and restarts (N,)."""
    wk = _work(q0.shape[0])
    start = q0
    for i in range(targets.shape[0]):
        iterations[i], codes[i], restarts[i] = solve_into(chain, s, targets[i], start, q_out[i], wk)
        start = q_out[i]


@njit(cache=True, error_model="numpy")
def lmdls_batch(chain, s, targets, q0, q_out, iterations, codes, restarts):
    """Independent targets (N, 2) m, target i from q0[i] ((N, nq) rad, or (1, nq): the same start for all). Fills
    q_out (N, nq), iterations (N,), codes (N,) and restarts (N,); O(nq) scratch, no temporaries of size N."""
    wk = _work(q0.shape[1])
    shared = q0.shape[0] == 1
    for i in range(targets.shape[0]):
        iterations[i], codes[i], restarts[i] = solve_into(chain, s, targets[i], q0[0] if shared else q0[i],
                                                          q_out[i], wk)


def warmup(chain: PlanarChain, s: LMDLSSettings) -> None:
    """Compile (or load from numba's disk cache) the solver's LMDLS kernels (one target, sequence, batch) for these
    types, outside any timed call."""
    nq = len(s.lower)
    t = np.zeros((1, 2))
    q0 = np.ascontiguousarray(s.centre)[None]
    out = np.empty((1, nq))
    ints = (np.empty(1, np.int64), np.empty(1, np.int8), np.empty(1, np.int64))
    lmdls_solve(chain, s, t[0], q0[0])
    lmdls_sequence(chain, s, t, q0[0], out, *ints)
    lmdls_batch(chain, s, t, q0, out, *ints)
