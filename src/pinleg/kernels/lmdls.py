"""The LMDLS iteration (Levenberg-Marquardt damped least squares with per-joint damping, inside the joint limits)
for 2-D targets on a planar chain, compiled with numba.

One iteration from q (nq,) rad with tip error e = target - x(q) (2,) m and Jacobian J (2, nq) (:mod:`.planar`):

    W = D^-1,  D_jj = mu (a |2 (q_j - q_c,j) / (q_max,j - q_min,j)|^b + floor)        (per-joint damping, m^0)
    dq = W J^T (J W J^T + I)^-1 e  =  (J^T J + D)^-1 J^T e                         (push-through identity)

with the 2x2 system solved in closed form. Projection at the limits: a joint at a limit whose step points out
of the box is frozen (W_jj = 0) and the step is solved again on the free joints. With ``null_gain`` k > 0 the
comfort motion k f N z / max(1, ||N z||) is added, N = I - J^+ J the null-space projector, z = -grad C(q) with
C(q) = -sum_j (log(q_max,j - q_j) + log(q_j - q_min,j)) + sum_j (2 (q_j - q_c,j) / (q_max,j - q_min,j))^2 (the
barrier's gradient taken 1e-9 rad inside the limits) and f = min(1, ||e|| / 1 mm)^2, which fades it as the tip
converges. The candidate is clip(q + dq, q_min, q_max). It is taken only if it lowers ||e||: then
mu <- max(mu down, mu_min), else mu <- min(mu up, mu_max); mu is ``mu0`` at each start. A target whose relative
error decrease stays below 1e-3 for ``patience`` iterations, or whose ``max_iterations`` run out, restarts from the
next of the ``starts`` (drawn once, inside the limits); the answer is the best posture over all starts.

:func:`lmdls_flat` solves a :class:`Batch`: independent targets (each from its start) or a trajectory (each sample
from the previous answer); :func:`lmdls_one` one target; all run the same per-target loop (:func:`solve_into`), so
a target gets the same answer alone, in a sequence from the same start, or in a batch. The kernels take records
built once per solver: the chain (:class:`~pinleg.kernels.planar.PlanarChain`), the settings
(:class:`LMDLSSettings`), the start table (:class:`StartTable`), and per call a :class:`Batch` of targets and
answers; a solver calls them through entry points bound to the records' types (:func:`warmup`).
Stop codes: :data:`CONVERGED` (1), :data:`MAX_ITERATIONS` (2), :data:`STALLED` (3).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .planar import NO_REFCOUNTS, PlanarChain, bound, fk_jacobian_into, tip_verdict

#: Stop codes of the kernels.
CONVERGED, MAX_ITERATIONS, STALLED = 1, 2, 3
#: Cap of the adaptive factor mu: keeps D finite whatever ``patience`` is.
MU_MAX = 1e12
#: The null-space motion's fade length (m): full strength while ||e|| >= 1 mm, then (||e|| / 1 mm)^2.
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


def lmdls_settings(leg, starts: np.ndarray, options) -> LMDLSSettings:
    """The :class:`LMDLSSettings` of a Leg (limits and comfort centre) with the method's options (``tol``,
    ``max_iterations``, ``patience``, ``a``, ``b``, ``floor``, ``mu0``, ``mu_min``, ``up``, ``down``,
    ``null_gain``: the fields of ``LMDLSOptions``) and restarts ``starts`` (R, nq) rad."""
    o = options
    span = np.ascontiguousarray(leg.upper - leg.lower, dtype=np.float64)
    return LMDLSSettings(tol=float(o.tol), max_iterations=int(o.max_iterations), patience=int(o.patience),
                         a=float(o.a), b=float(o.b), floor=float(o.floor), mu0=float(o.mu0), mu_min=float(o.mu_min),
                         up=float(o.up), down=float(o.down), null_gain=float(o.null_gain),
                         lower=np.ascontiguousarray(leg.lower, dtype=np.float64),
                         upper=np.ascontiguousarray(leg.upper, dtype=np.float64),
                         centre=np.ascontiguousarray(leg.comfort_centre, dtype=np.float64),
                         a4=4.0 * o.a / span**2, span=span, grad_scale=8.0 / span**2,
                         starts=np.ascontiguousarray(starts, dtype=np.float64).reshape(-1, len(span)))


class StartTable(NamedTuple):
    """Answers on a grid of targets, the start of independent targets (:func:`table_start_into`). Node (i, k) is
    the target (x0 + i h, y0 + k h) m; ``q`` (G, G, nq) rad its answer, ``reached`` (G, G) whether it was
    reached within the tolerance; ``grid`` = (x0, y0, 1 / h). A table of fewer than 2 x 2 nodes is no table
    (:func:`no_table`): every target starts from its own q0."""

    q: np.ndarray
    reached: np.ndarray
    grid: tuple


def no_table(nq: int) -> StartTable:
    """The empty :class:`StartTable`: the kernels start each target from its q0."""
    return StartTable(np.empty((0, 0, nq)), np.empty((0, 0), dtype=np.bool_), (0.0, 0.0, 0.0))


class Batch(NamedTuple):
    """One kernel call's targets and answers: ``targets`` (N, 2) m, ``q0`` (1 or N, nq) rad (one row: the same
    start for all), the answers filled in: ``q`` (N, nq) rad, ``iterations`` (N,) int64 (over all starts),
    ``codes`` (N,) int8 (stop codes), ``restarts`` (N,) int64 (restarts used); ``warm``: the targets are a
    trajectory, each from the previous answer (else independent)."""

    targets: np.ndarray
    q0: np.ndarray
    q: np.ndarray
    iterations: np.ndarray
    codes: np.ndarray
    restarts: np.ndarray
    warm: bool


def new_batch(targets: np.ndarray, q0: np.ndarray, warm: bool) -> Batch:
    """A :class:`Batch` of targets (N, 2) from q0 (1 or N, nq), its answer arrays allocated."""
    n, nq = len(targets), q0.shape[-1]
    return Batch(np.ascontiguousarray(targets, dtype=np.float64), np.ascontiguousarray(q0, dtype=np.float64),
                 np.empty((n, nq)), np.empty(n, np.int64), np.empty(n, np.int8), np.empty(n, np.int64), bool(warm))


class Work(NamedTuple):
    """Scratch arrays of one kernel call: the kinematics (``frames``, ``tip``, ``jac``; ``tip_n``, ``jac_n`` of the
    candidate), the postures (``q``, the candidate ``q_n``, the ``best`` so far, a target's ``start``), the step
    (the weights ``w``, ``dq`` and the null-space scratch ``z``) and the ``target``."""

    frames: np.ndarray
    tip: np.ndarray
    jac: np.ndarray
    tip_n: np.ndarray
    jac_n: np.ndarray
    q: np.ndarray
    q_n: np.ndarray
    w: np.ndarray
    dq: np.ndarray
    z: np.ndarray
    best: np.ndarray
    start: np.ndarray
    target: np.ndarray


@njit(cache=True, error_model="numpy")
def new_work(nq):
    """The :class:`Work` of a chain of nq joints."""
    return Work(np.empty((nq, 3)), np.empty(2), np.empty((2, nq)), np.empty(2), np.empty((2, nq)), np.empty(nq),
                np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(2))


# The loop (lmdls_loop) runs without numba's reference counting, so the records cost nothing to read there: every
# array it touches belongs to a record its caller holds for the whole call, and it allocates nothing (no np.empty,
# no slice assignment, which may copy through a temporary). With the counts on, each array an inlined helper
# takes out of a record costs an atomic increment and decrement.

@njit(cache=True, error_model="numpy", inline="always")
def joint_weight(s, j, u, inv_mu):
    """W_jj = 1 / D_jj = (1 / mu) / (a |2 u / (q_max,j - q_min,j)|^b + floor) for u = q_j - q_c,j (rad), ``inv_mu`` =
    1 / mu; for b = 2 as (1 / mu) / (A_j u^2 + floor) with A_j = ``s.a4[j]`` = 4 a / (q_max,j - q_min,j)^2."""
    if s.b == 2.0:
        return inv_mu / (s.a4[j] * (u * u) + s.floor)
    return inv_mu / (s.a * abs(2.0 * u / s.span[j]) ** s.b + s.floor)


@njit(cache=True, error_model="numpy", inline="always")
def weighted_step_into(s, q, mu, jac, e, w, dq):
    """The per-joint weights (:func:`joint_weight`) into ``w`` (nq,) and the damped step of
    :func:`damped_step_into` for the error e = (ex, ey) m into ``dq``, in one pass over the joints for the 2x2
    system."""
    inv = 1.0 / mu
    ex, ey = e[0], e[1]
    a11, a12, a22 = 1.0, 0.0, 1.0
    for j in range(q.shape[0]):
        w[j] = wj = joint_weight(s, j, q[j] - s.centre[j], inv)
        wx, wy = wj * jac[0, j], wj * jac[1, j]
        a11 += wx * jac[0, j]
        a12 += wx * jac[1, j]
        a22 += wy * jac[1, j]
    inv_det = 1.0 / (a11 * a22 - a12 * a12)
    v1 = (a22 * ex - a12 * ey) * inv_det
    v2 = (a11 * ey - a12 * ex) * inv_det
    for j in range(q.shape[0]):
        dq[j] = w[j] * (jac[0, j] * v1 + jac[1, j] * v2)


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
def null_motion_into(s, q, jac, err, dq, z):
    """Adds the null-space comfort motion k f N z / max(1, ||N z||) to ``dq`` (nq,) (module docstring), k =
    ``s.null_gain``, for the tip error ``err`` (m). N = I - J^+ J is the projector onto the complement of J's row
    space, spanned by the orthonormal u = J_1 / |J_1| and v = (J_2 - (J_2 . u) u) / |...| (Gram-Schmidt; v dropped
    where J has rank 1, |...| <= 1e-15 |J_2|, as numpy's pinv cuts singular values): N z = z - (z . u) u - (z . v) v,
    u and v written as rescaled rows of J; ``z`` (nq,) is scratch."""
    n = q.shape[0]
    j1j1, j1j2, j2j2, zj1, zj2 = 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(n):
        z[j] = zj = comfort_descent(s, j, q[j])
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
    fade = min(1.0, err / NULL_FADE_M)
    scale = s.null_gain * (fade * fade) / max(1.0, math.sqrt(length))
    for j in range(n):
        dq[j] += scale * z[j]


@njit(cache=True, error_model="numpy", inline="always")
def comfort_descent(s, j, q):
    """z_j = -dC/dq_j for joint j at q (rad): the barrier's gradient 1 / (q_max - q) - 1 / (q - q_min), taken
    1e-9 rad inside the limits, plus the comfort term's 8 (q - q_c) / (q_max - q_min)^2 (``s.grad_scale``),
    negated."""
    lower, upper = s.lower[j], s.upper[j]
    inner = min(max(q, lower + BARRIER_INSET), upper - BARRIER_INSET)
    barrier_grad = 1.0 / (upper - inner) - 1.0 / (inner - lower)
    return -(barrier_grad + s.grad_scale[j] * (q - s.centre[j]))


@njit(cache=True, error_model="numpy", inline="always")
def _freeze_blocked(s, q, dq, w):
    """Sets W_jj = 0 for each joint at a limit that the step dq pushes out of the box; whether there was one."""
    blocked = False
    for j in range(q.shape[0]):
        if (q[j] <= s.lower[j] and dq[j] < 0.0) or (q[j] >= s.upper[j] and dq[j] > 0.0):
            w[j] = 0.0
            blocked = True
    return blocked


@njit(cache=True, error_model="numpy", inline="always")
def candidate_into(s, q, e, jac, mu, work):
    """The next candidate clip(q + dq) of the iteration into ``work.q_n`` (module docstring) for the tip error
    e = (ex, ey, |e|) m at q with Jacobian ``jac`` and adaptive factor ``mu``: the damped step with per-joint
    weights, joints at a limit that it pushes out of the box frozen and the step solved again, plus the null-space
    motion if on (``work.w``, ``work.dq``, ``work.z`` its scratch)."""
    w, dq, q_n = work.w, work.dq, work.q_n
    weighted_step_into(s, q, mu, jac, e, w, dq)
    if _freeze_blocked(s, q, dq, w):
        damped_step_into(jac, w, e[0], e[1], dq)
    if s.null_gain > 0.0:
        null_motion_into(s, q, jac, e[2], dq, work.z)
    for j in range(q.shape[0]):
        q_n[j] = min(max(q[j] + dq[j], s.lower[j]), s.upper[j])


@njit(cache=True, error_model="numpy", inline="always")
def tip_error(chain, q, target, frames, tip, jac):
    """FK and Jacobian of q into ``tip``, ``jac``; returns the tip error (ex, ey, |e|) to ``target`` (2,) m."""
    fk_jacobian_into(chain, q, frames, tip, jac)
    ex, ey = target[0] - tip[0], target[1] - tip[1]
    return ex, ey, math.sqrt(ex * ex + ey * ey)


@njit(cache=True, error_model="numpy", inline="always")
def solve_into(chain, s, q0, known, out, row, work):
    """One target (``work.target``, m) from q0 (nq,) rad (clipped into the limits): the answer into row ``row``
    of ``out`` (N, nq) (no view of the row is made); returns (iterations over all starts, stop code, restarts
    used, whether ``work.q``, ``work.tip`` and ``work.jac`` end holding the answer and its kinematics).
    ``known``: they already hold q0 and its kinematics (a trajectory's previous answer), which are then not
    computed again. The current and candidate postures and Jacobians live in two buffers each; a taken candidate
    is copied over the current one."""
    q, tip, jac, frames, target = work.q, work.tip, work.jac, work.frames, work.target
    n = q0.shape[0]
    if known:
        ex, ey = target[0] - tip[0], target[1] - tip[1]
        err = math.sqrt(ex * ex + ey * ey)
    else:
        for j in range(n):
            q[j] = min(max(q0[j], s.lower[j]), s.upper[j])
        ex, ey, err = tip_error(chain, q, target, frames, tip, jac)
    mu, it, local, stall, used, code = s.mu0, 0, 0, 0, 0, CONVERGED
    best_err = math.inf
    while err > s.tol:
        candidate_into(s, q, (ex, ey, err), jac, mu, work)
        nex, ney, nerr = tip_error(chain, work.q_n, target, frames, work.tip_n, work.jac_n)
        it += 1
        local += 1
        if nerr < err:
            stall = stall + 1 if err - nerr < 1e-3 * err else 0
            _take(work)
            ex, ey, err = nex, ney, nerr
            mu = max(mu * s.down, s.mu_min)
        else:
            stall += 1
            mu = min(mu * s.up, MU_MAX)
        if (stall >= s.patience or local >= s.max_iterations) and err > s.tol:
            best_err = _keep_best(q, err, work.best, best_err)
            if used == s.starts.shape[0]:
                code = MAX_ITERATIONS if local >= s.max_iterations else STALLED
                break
            _set_row(q, s.starts, used)
            used += 1
            ex, ey, err = tip_error(chain, q, target, frames, tip, jac)
            mu, local, stall = s.mu0, 0, 0
    current = not best_err < err
    _write_row(out, row, q if current else work.best)
    return it, code, used, current


@njit(cache=True, error_model="numpy", inline="always")
def _copy(dst, src):
    """src (nq,) into dst (nq,), element by element (see :func:`_set_row`)."""
    for j in range(dst.shape[0]):
        dst[j] = src[j]


@njit(cache=True, error_model="numpy", inline="always")
def _set_row(dst, src, row):
    """Row ``row`` of src (R, nq) into dst (nq,), element by element (a slice assignment may copy through a
    temporary array: an allocation, which :func:`lmdls_loop` cannot make)."""
    for j in range(dst.shape[0]):
        dst[j] = src[row, j]


@njit(cache=True, error_model="numpy", inline="always")
def _write_row(out, row, answer):
    """``answer`` (nq,) into row ``row`` of out (N, nq)."""
    for j in range(answer.shape[0]):
        out[row, j] = answer[j]


@njit(cache=True, error_model="numpy", inline="always")
def _keep_best(q, err, best, best_err):
    """q into ``best`` if its error is below ``best_err``; the best error."""
    if err < best_err:
        _copy(best, q)
        return err
    return best_err


@njit(cache=True, error_model="numpy", inline="always")
def _take(work):
    """The candidate becomes the current posture: q, tip and Jacobian copied over."""
    q, jac, q_n, jac_n = work.q, work.jac, work.q_n, work.jac_n
    work.tip[0], work.tip[1] = work.tip_n[0], work.tip_n[1]
    for j in range(q.shape[0]):
        q[j] = q_n[j]
        jac[0, j] = jac_n[0, j]
        jac[1, j] = jac_n[1, j]


#: Corners of a cell whose answers differ by more than this (rad, any joint) are not interpolated: they lie on
#: different branches of the self-motion, and their mean is no answer at all.
TABLE_SPREAD = 0.5


@njit(cache=True, error_model="numpy", inline="always")
def table_start_into(table, centre, tx, ty, start):
    """The start of target (tx, ty) m from the :class:`StartTable` into ``start`` (nq,): the bilinear interpolation
    of the answers at the four nodes around it when all four were reached and agree within :data:`TABLE_SPREAD`,
    else the answer of the reached corner nearest to it (the largest bilinear weight), else the comfort ``centre``
    (no corner reached, or the target off the grid)."""
    table_q, reached, grid = table.q, table.reached, table.grid
    g = table_q.shape[0]
    fx, fy = (tx - grid[0]) * grid[2], (ty - grid[1]) * grid[2]
    i, k = int(math.floor(fx)), int(math.floor(fy))
    _copy(start, centre)
    if not (0 <= i < g - 1 and 0 <= k < g - 1):
        return
    u, v = fx - i, fy - k
    weights = ((1.0 - u) * (1.0 - v), u * (1.0 - v), (1.0 - u) * v, u * v)
    corners = ((i, k), (i + 1, k), (i, k + 1), (i + 1, k + 1))
    best, best_w, spread = -1, -1.0, 0.0
    for c in range(4):
        ci, ck = corners[c]
        if not reached[ci, ck]:
            spread = math.inf
            continue
        if weights[c] > best_w:
            best, best_w = c, weights[c]
        for j in range(start.shape[0]):
            spread = max(spread, abs(table_q[ci, ck, j] - table_q[i, k, j]))
    if best < 0:
        return
    if spread <= TABLE_SPREAD:
        for j in range(start.shape[0]):
            start[j] = (weights[0] * table_q[i, k, j] + weights[1] * table_q[i + 1, k, j]
                        + weights[2] * table_q[i, k + 1, j] + weights[3] * table_q[i + 1, k + 1, j])
    else:
        ci, ck = corners[best]
        _set_row(start, table_q[ci], ck)


@njit(cache=True, error_model="numpy")
def lmdls_flat(chain, s, table, batch):
    """The kernels' one loop on a :class:`Batch` of targets (N, 2) m: each from the previous answer when warm
    (the first from q0[0], or from its start in the table), else each from its start in the table, or, with
    :func:`no_table`, target i from q0[i] (q0[0] for all when q0 has one row). Fills the batch's answers; O(nq)
    scratch (:class:`Work`), allocated here for :func:`lmdls_loop`."""
    lmdls_loop(chain, s, table, batch, new_work(batch.q0.shape[1]))


@njit(cache=True, error_model="numpy", **NO_REFCOUNTS)
def lmdls_loop(chain, s, table, batch, work):
    """:func:`lmdls_flat` with its scratch given."""
    targets, q0, start, target, warm = batch.targets, batch.q0, work.start, work.target, batch.warm
    use_table = table.q.shape[0] > 1
    shared = q0.shape[0] == 1
    known = False
    _set_row(start, q0, 0)
    for i in range(targets.shape[0]):
        target[0], target[1] = targets[i, 0], targets[i, 1]
        if use_table and (i == 0 or not warm):
            table_start_into(table, s.centre, target[0], target[1], start)
        elif not shared and not warm:
            _set_row(start, q0, i)
        batch.iterations[i], batch.codes[i], batch.restarts[i], current = solve_into(
            chain, s, start, known, batch.q, i, work)
        if warm:
            _set_row(start, batch.q, i)
            known = current


class OneTarget(NamedTuple):
    """What the one-target call :func:`lmdls_one` takes besides the target: the chain, the settings, the start
    table (or :func:`no_table`), and the verdict's limits ``lower``, ``upper`` (nq,) rad."""

    chain: PlanarChain
    settings: LMDLSSettings
    table: StartTable
    lower: np.ndarray
    upper: np.ndarray


@njit(cache=True, error_model="numpy")
def lmdls_one(one, tx, ty, q0, q_out):
    """One target (tx, ty) m by :func:`lmdls_flat` from q0 (1, nq) rad (or its start in the table), and the
    verdict's numbers of the answer (:func:`pinleg.kernels.planar.tip_verdict` against ``one.lower``,
    ``one.upper``). Fills q_out (1, nq); returns (iterations, stop code, restarts used, tip error m (NaN for a
    non-finite answer), whether lower <= q <= upper)."""
    targets = np.empty((1, 2))
    targets[0, 0], targets[0, 1] = tx, ty
    batch = Batch(targets, q0, q_out, np.empty(1, np.int64), np.empty(1, np.int8), np.empty(1, np.int64), False)
    lmdls_flat(one.chain, one.settings, one.table, batch)
    error, inside = tip_verdict(one.chain, q_out[0], tx, ty, one.lower, one.upper)
    return batch.iterations[0], batch.codes[0], batch.restarts[0], error, inside


class Kernels(NamedTuple):
    """A solver's compiled calls, bound to its records' types (:func:`pinleg.kernels.planar.bound`: no per-call
    typing of the records): ``flat`` (:func:`lmdls_flat`) and ``one`` (:func:`lmdls_one`)."""

    flat: object
    one: object


def warmup(chain: PlanarChain, s: LMDLSSettings, lower: np.ndarray, upper: np.ndarray) -> Kernels:
    """Compile (or load from numba's disk cache) what the solver calls, outside any timed call, and bind them: the
    loop :func:`lmdls_flat` (one target, trajectory, batch, with and without the table) and the one-target call
    :func:`lmdls_one`."""
    nq = len(s.lower)
    table = StartTable(np.tile(s.centre, (2, 2, 1)), np.ones((2, 2), dtype=np.bool_), (0.0, 0.0, 1.0))
    batch = new_batch(np.zeros((1, 2)), np.ascontiguousarray(s.centre)[None], False)
    flat = bound(lmdls_flat, chain, s, table, batch)
    one = OneTarget(chain, s, table, np.ascontiguousarray(lower, dtype=np.float64),
                    np.ascontiguousarray(upper, dtype=np.float64))
    return Kernels(flat, bound(lmdls_one, one, 0.0, 0.0, batch.q0, np.empty((1, nq))))
