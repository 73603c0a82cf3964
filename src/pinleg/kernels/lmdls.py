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

:func:`lmdls_flat` solves independent targets (each from its start) or a trajectory (each sample from the
previous answer), :func:`lmdls_one` one target; all run the same per-target loop (:func:`solve_into`), so a
target gets the same answer alone, in a sequence from the same start, or in a batch.
Stop codes: :data:`CONVERGED` (1), :data:`MAX_ITERATIONS` (2), :data:`STALLED` (3).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numba.core.cpu import CPUTargetOptions

from .planar import PlanarChain, fk_arrays_into, packed_floats, tip_verdict_flat, verdict_constants

#: ``njit`` options of a loop without reference counts (:func:`lmdls_loop`). ``_nrt`` is a private option of
#: numba's CPU target: where a numba release lacks it, the loop compiles with the counts (same answers, slower).
NO_REFCOUNTS: dict[str, Any] = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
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
    """Scratch arrays of one kernel call (the fields in :func:`lmdls_loop`'s order): the kinematics, postures and
    step of the iteration, the best posture so far, a target's start and the target."""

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
def _work(nq):
    return _Work(np.empty((nq, 3)), np.empty(2), np.empty((2, nq)), np.empty(2), np.empty((2, nq)), np.empty(nq),
                 np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq), np.empty(2))


# The hot loop passes arrays and scalars, never the settings, chain or work tuples: every array taken out of a
# tuple costs an atomic reference count, and with the tuples passed down to each helper these counts took about
# half the time of an iteration.

@njit(cache=True, error_model="numpy", inline="always")
def joint_weight(u, a4j, spanj, a, b, floor, inv_mu):
    """W_jj = 1 / D_jj = (1 / mu) / (a |2 u / (q_max,j - q_min,j)|^b + floor) for u = q_j - q_c,j (rad), ``inv_mu`` =
    1 / mu; for b = 2 as (1 / mu) / (A_j u^2 + floor) with A_j = ``a4j`` = 4 a / (q_max,j - q_min,j)^2. Scalars only
    (no reference counts when inlined)."""
    if b == 2.0:
        return inv_mu / (a4j * (u * u) + floor)
    return inv_mu / (a * abs(2.0 * u / spanj) ** b + floor)


@njit(cache=True, error_model="numpy", inline="always")
def weighted_step_into(q, centre, a4, span, a, b, floor, mu, jac, ex, ey, w, dq):
    """The per-joint weights (:func:`joint_weight`) into ``w`` (nq,) and the damped step of
    :func:`damped_step_into` into ``dq``, in one pass over the joints for the 2x2 system (one inlined call: each
    binds its array arguments with a reference count)."""
    inv = 1.0 / mu
    a11, a12, a22 = 1.0, 0.0, 1.0
    for j in range(q.shape[0]):
        w[j] = wj = joint_weight(q[j] - centre[j], a4[j], span[j], a, b, floor, inv)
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
def null_motion_into(q, lower, upper, centre, grad_scale, null_gain, jac, err, dq, z):
    """Adds the null-space comfort motion k f N z / max(1, ||N z||) to ``dq`` (nq,) (module docstring). N = I - J^+ J
    is the projector onto the complement of J's row space, spanned by the orthonormal u = J_1 / |J_1| and
    v = (J_2 - (J_2 . u) u) / |...| (Gram-Schmidt; v dropped where J has rank 1, |...| <= 1e-15 |J_2|, as numpy's
    pinv cuts singular values): N z = z - (z . u) u - (z . v) v, u and v written as rescaled rows of J; ``z``
    (nq,) is scratch."""
    n = q.shape[0]
    j1j1, j1j2, j2j2, zj1, zj2 = 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(n):
        z[j] = zj = _comfort_descent(q[j], lower[j], upper[j], centre[j], grad_scale[j])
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
    scale = null_gain * (fade * fade) / max(1.0, math.sqrt(length))
    for j in range(n):
        dq[j] += scale * z[j]


@njit(cache=True, error_model="numpy")
def null_motion_add(s, q, jac, err, dq, z):
    """:func:`null_motion_into` with the constants of the settings ``s``."""
    null_motion_into(q, s.lower, s.upper, s.centre, s.grad_scale, s.null_gain, jac, err, dq, z)


@njit(cache=True, error_model="numpy", inline="always")
def _comfort_descent(q, lower, upper, centre, grad_scale):
    """z_j = -dC/dq_j for one joint at q (rad): the barrier's gradient 1 / (q_max - q) - 1 / (q - q_min), taken
    1e-9 rad inside the limits, plus the comfort term's 8 (q - q_c) / (q_max - q_min)^2 (``grad_scale`` = 8 /
    (q_max - q_min)^2), negated."""
    inner = min(max(q, lower + BARRIER_INSET), upper - BARRIER_INSET)
    barrier_grad = 1.0 / (upper - inner) - 1.0 / (inner - lower)
    return -(barrier_grad + grad_scale * (q - centre))


@njit(cache=True, error_model="numpy", inline="always")
def _freeze_blocked(q, dq, lower, upper, w):
    """Sets W_jj = 0 for each joint at a limit that the step dq pushes out of the box; whether there was one."""
    blocked = False
    for j in range(q.shape[0]):
        if (q[j] <= lower[j] and dq[j] < 0.0) or (q[j] >= upper[j] and dq[j] > 0.0):
            w[j] = 0.0
            blocked = True
    return blocked


@njit(cache=True, error_model="numpy", inline="always")
def step_into(q, ex, ey, err, jac, mu, lower, upper, centre, a4, span, grad_scale, a, b, floor, null_gain, w, dq,
              q_n, z):
    """The next candidate q_n = clip(q + dq) (module docstring): the damped step with per-joint weights, joints at
    a limit that it pushes out of the box frozen and the step solved again, plus the null-space motion if on
    (``z`` (nq,) its scratch)."""
    weighted_step_into(q, centre, a4, span, a, b, floor, mu, jac, ex, ey, w, dq)
    if _freeze_blocked(q, dq, lower, upper, w):
        damped_step_into(jac, w, ex, ey, dq)
    if null_gain > 0.0:
        null_motion_into(q, lower, upper, centre, grad_scale, null_gain, jac, err, dq, z)
    for j in range(q.shape[0]):
        q_n[j] = min(max(q[j] + dq[j], lower[j]), upper[j])


@njit(cache=True, error_model="numpy")
def candidate_into(s, q, ex, ey, err, jac, mu, w, dq, q_n, z):
    """:func:`step_into` with the constants of the settings ``s``: one candidate of the iteration."""
    step_into(q, ex, ey, err, jac, mu, s.lower, s.upper, s.centre, s.a4, s.span, s.grad_scale, s.a, s.b, s.floor,
              s.null_gain, w, dq, q_n, z)


@njit(cache=True, error_model="numpy", inline="always")
def _tip_error(parents, offsets, angles, signs, levers, cs, q, target, frames, tip, jac):
    """FK and Jacobian of q into ``tip``, ``jac``; returns the tip error (ex, ey, |e|) to ``target`` (2,) m.
    ``cs`` = (tip joint, tip angle) of the chain."""
    fk_arrays_into(parents, offsets, angles, signs, levers, cs[0], cs[2], cs[1], q, frames, tip, jac)
    ex, ey = target[0] - tip[0], target[1] - tip[1]
    return ex, ey, math.sqrt(ex * ex + ey * ey)


@njit(cache=True, error_model="numpy", inline="always")
def solve_into(parents, offsets, angles, signs, levers, cs, lower, upper, centre, a4, span, grad_scale, starts, ss,
               target, q0, known, q_out, row, frames, tip, jac, tip_n, jac_n, q, q_n, w, dq, z, best):
    """One target (2,) m from q0 (nq,) rad (clipped into the limits): the answer into row ``row`` of ``q_out``
    (N, nq) (no view of the row is made: each would cost a reference count); returns
    (iterations over all starts, stop code, restarts used, whether ``q``, ``tip`` and ``jac`` end holding the
    answer and its kinematics). ``known``: they already hold q0 and its kinematics (a trajectory's previous
    answer), which are then not computed again. The chain's arrays, ``cs`` = (tip joint, tip angle, tip offset),
    the settings' arrays and scalars ``ss`` (:func:`flat_settings`) and the scratch come one by one (see above). The
    current and candidate postures and Jacobians live in two buffers each; a taken candidate is copied over the
    current one."""
    tol, max_iterations, patience, a, b, floor, mu0, mu_min, up, down, null_gain = ss
    n = q0.shape[0]
    if known:
        ex, ey = target[0] - tip[0], target[1] - tip[1]
        err = math.sqrt(ex * ex + ey * ey)
    else:
        for j in range(n):
            q[j] = min(max(q0[j], lower[j]), upper[j])
        ex, ey, err = _tip_error(parents, offsets, angles, signs, levers, cs, q, target, frames, tip, jac)
    mu, it, local, stall, used, code = mu0, 0, 0, 0, 0, CONVERGED
    best_err = math.inf
    tip_joint, tip_angle, tip_offset = cs
    tx, ty = target[0], target[1]
    while err > tol:
        # step_into and _tip_error written out: each inlined call binds its array arguments anew (a reference
        # count each), and calling them through those two helpers cost about 30 % more per iteration
        weighted_step_into(q, centre, a4, span, a, b, floor, mu, jac, ex, ey, w, dq)
        if _freeze_blocked(q, dq, lower, upper, w):
            damped_step_into(jac, w, ex, ey, dq)
        if null_gain > 0.0:
            null_motion_into(q, lower, upper, centre, grad_scale, null_gain, jac, err, dq, z)
        for j in range(n):
            q_n[j] = min(max(q[j] + dq[j], lower[j]), upper[j])
        fk_arrays_into(parents, offsets, angles, signs, levers, tip_joint, tip_offset, tip_angle, q_n, frames, tip_n,
                       jac_n)
        nex, ney = tx - tip_n[0], ty - tip_n[1]
        nerr = math.sqrt(nex * nex + ney * ney)
        it += 1
        local += 1
        if nerr < err:
            stall = stall + 1 if err - nerr < 1e-3 * err else 0
            _take(q, tip, jac, q_n, tip_n, jac_n)
            ex, ey, err = nex, ney, nerr
            mu = max(mu * down, mu_min)
        else:
            stall += 1
            mu = min(mu * up, MU_MAX)
        if (stall >= patience or local >= max_iterations) and err > tol:
            best_err = _keep_best(q, err, best, best_err)
            if used == starts.shape[0]:
                code = MAX_ITERATIONS if local >= max_iterations else STALLED
                break
            _set_row(q, starts, used)
            used += 1
            ex, ey, err = _tip_error(parents, offsets, angles, signs, levers, cs, q, target, frames, tip, jac)
            mu, local, stall = mu0, 0, 0
    current = not best_err < err
    _write_row(q_out, row, q if current else best)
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
def _write_row(q_out, row, answer):
    """``answer`` (nq,) into row ``row`` of q_out (N, nq)."""
    for j in range(answer.shape[0]):
        q_out[row, j] = answer[j]


@njit(cache=True, error_model="numpy", inline="always")
def _keep_best(q, err, best, best_err):
    """q into ``best`` if its error is below ``best_err``; the best error."""
    if err < best_err:
        _copy(best, q)
        return err
    return best_err


@njit(cache=True, error_model="numpy", inline="always")
def _take(q, tip, jac, q_n, tip_n, jac_n):
    """The candidate becomes the current posture: q, tip and Jacobian copied over."""
    tip[0], tip[1] = tip_n[0], tip_n[1]
    for j in range(q.shape[0]):
        q[j] = q_n[j]
        jac[0, j] = jac_n[0, j]
        jac[1, j] = jac_n[1, j]


class StartTable(NamedTuple):
    """Answers on a grid of targets, the start of independent targets (:func:`table_start_into`). Node (i, k) is
    the target (x0 + i h, y0 + k h) m; ``q`` (G, G, nq) rad its answer, ``reached`` (G, G) whether it was
    reached within the tolerance; ``grid`` = (x0, y0, 1 / h)."""

    q: np.ndarray
    reached: np.ndarray
    grid: tuple


#: Corners of a cell whose answers differ by more than this (rad, any joint) are not interpolated: they lie on
#: different branches of the self-motion, and their mean is no answer at all.
TABLE_SPREAD = 0.5


@njit(cache=True, error_model="numpy", inline="always")
def table_start_into(table_q, reached, grid, centre, tx, ty, start):
    """The start of target (tx, ty) m from the table into ``start`` (nq,): the bilinear interpolation of the
    answers at the four nodes around it when all four were reached and agree within :data:`TABLE_SPREAD`, else
    the answer of the reached corner nearest to it (the largest bilinear weight), else the comfort ``centre``
    (no corner reached, or the target off the grid)."""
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


@njit(cache=True)
def flat_chain(chain):
    """The chain's fields in :func:`lmdls_flat`'s order (parents, offsets, angles, signs, levers, tip joint, tip
    angle, tip offset)."""
    return (chain.parents, chain.offsets, chain.angles, chain.signs, chain.levers, chain.tip_joint,
            chain.tip_angle, chain.tip_offset)


@njit(cache=True)
def flat_settings(s):
    """The settings' arrays and their scalars as one tuple, in :func:`lmdls_flat`'s order."""
    return (s.lower, s.upper, s.centre, s.a4, s.span, s.grad_scale, s.starts,
            (s.tol, s.max_iterations, s.patience, s.a, s.b, s.floor, s.mu0, s.mu_min, s.up, s.down, s.null_gain))


@njit(cache=True, error_model="numpy")
def lmdls_flat(parents, offsets, angles, signs, levers, tip_joint, tip_angle, tip_offset, lower, upper, centre, a4,
               span, grad_scale, starts, ss, table_q, table_reached, grid, use_table, targets, q0, q_out, iterations,
               codes, restarts, warm):
    """The kernels' one loop, on the chain's and settings' fields one by one (:func:`flat_chain`,
    :func:`flat_settings`: a call with the tuples spends tens of microseconds typing them, more with cold caches).
    Targets (N, 2) m: each from the previous answer when ``warm`` (the first from q0[0], or from its start in the
    table when ``use_table``), else from its start in the table when ``use_table``, else target i from q0[i] (or
    q0[0] for all when q0 has one row). Fills q_out (N, nq), iterations, codes and restarts (N,); O(nq) scratch,
    allocated here for :func:`lmdls_loop`."""
    frames, tip, jac, tip_n, jac_n, q, q_n, w, dq, z, best, start, target = _work(q0.shape[1])
    lmdls_loop(parents, offsets, angles, signs, levers, tip_joint, tip_angle, tip_offset, lower, upper, centre, a4,
               span, grad_scale, starts, ss, table_q, table_reached, grid, use_table, targets, q0, q_out, iterations,
               codes, restarts, warm, frames, tip, jac, tip_n, jac_n, q, q_n, w, dq, z, best, start, target)


# The loop runs without numba's reference counting (the private ``_nrt=False`` flag of ``njit``): every array it
# touches is an argument that its caller holds for the whole call, and it allocates nothing (no np.empty, no slice
# assignment, which may copy through a temporary). With the counts on, the arrays each inlined helper binds cost
# an atomic increment and decrement apiece: about 190 ns a target (two thirds of a target that needs no step) and
# a third of a batch's time on random targets, measured with ``perf``; the answers are the same, bit for bit.
@njit(cache=True, error_model="numpy", **NO_REFCOUNTS)
def lmdls_loop(parents, offsets, angles, signs, levers, tip_joint, tip_angle, tip_offset, lower, upper, centre, a4,
               span, grad_scale, starts, ss, table_q, table_reached, grid, use_table, targets, q0, q_out, iterations,
               codes, restarts, warm, frames, tip, jac, tip_n, jac_n, q, q_n, w, dq, z, best, start, target):
    """:func:`lmdls_flat` with its scratch given (:class:`_Work`)."""
    cs = (tip_joint, tip_angle, tip_offset)
    shared = q0.shape[0] == 1
    known = False
    _set_row(start, q0, 0)
    for i in range(targets.shape[0]):
        target[0], target[1] = targets[i, 0], targets[i, 1]
        if use_table and (i == 0 or not warm):
            table_start_into(table_q, table_reached, grid, centre, target[0], target[1], start)
        elif not shared and not warm:
            _set_row(start, q0, i)
        iterations[i], codes[i], restarts[i], current = solve_into(
            parents, offsets, angles, signs, levers, cs, lower, upper, centre, a4, span, grad_scale, starts, ss,
            target, start, known, q_out, i, frames, tip, jac, tip_n, jac_n, q, q_n, w, dq, z, best)
        if warm:
            _set_row(start, q_out, i)
            known = current


def one_target_constants(chain: PlanarChain, s: LMDLSSettings, lower: np.ndarray,
                         upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What :func:`lmdls_one` takes of the chain, the settings and the verdict's limits ``lower``, ``upper`` (nq,)
    rad: one float array (the chain's offsets, angles, signs, levers, tip offset and tip angle; the settings'
    lower, upper, centre, a4, span, grad_scale, starts and scalars in :func:`flat_settings`'s order; then
    ``lower`` and ``upper``) and one int array (the chain's parents, its tip joint, the number of starts)."""
    scalars = (s.tol, s.max_iterations, s.patience, s.a, s.b, s.floor, s.mu0, s.mu_min, s.up, s.down, s.null_gain)
    chain_ints, chain_floats = verdict_constants(chain)
    floats = packed_floats((chain_floats, s.lower, s.upper, s.centre, s.a4, s.span, s.grad_scale, s.starts, scalars,
                            lower, upper))
    return floats, np.concatenate([chain_ints, (len(s.starts),)]).astype(np.int64)


@njit(cache=True, error_model="numpy")
def lmdls_one(floats, ints, table_q, table_reached, grid, use_table, tx, ty, q0, q_out):
    """One target (tx, ty) m by :func:`lmdls_flat` from q0 (1, nq) rad (or its start in the table when
    ``use_table``), on the constants of :func:`one_target_constants` (two arrays cross the call, not the loop's 27
    arguments, which numba types and unboxes at every call), and the verdict's numbers of the answer
    (:func:`pinleg.kernels.planar.tip_verdict_flat`). Fills q_out (1, nq); returns (iterations, stop code, restarts
    used, tip error m (NaN for a non-finite answer), whether lower <= q <= upper)."""
    n = ints.shape[0] - 2
    parents, tip_joint, m = ints[:n], ints[n], ints[n + 1]
    offsets = floats[:2 * n].reshape((n, 2))
    angles, signs, levers = floats[2 * n:3 * n], floats[3 * n:4 * n], floats[4 * n:5 * n]
    tip_offset, tip_angle = floats[5 * n:5 * n + 2], floats[5 * n + 2]
    o = 5 * n + 3
    lower, upper, centre = floats[o:o + n], floats[o + n:o + 2 * n], floats[o + 2 * n:o + 3 * n]
    a4, span, grad_scale = floats[o + 3 * n:o + 4 * n], floats[o + 4 * n:o + 5 * n], floats[o + 5 * n:o + 6 * n]
    o += 6 * n
    starts = floats[o:o + m * n].reshape((m, n))
    c = floats[o + m * n:o + m * n + 11]
    ss = (c[0], int(c[1]), int(c[2]), c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10])
    o += m * n + 11
    targets = np.empty((1, 2))
    targets[0, 0], targets[0, 1] = tx, ty
    iterations, codes, restarts = np.empty(1, np.int64), np.empty(1, np.int8), np.empty(1, np.int64)
    warm = n < 0   # False as a runtime bool: a literal False would compile a second copy of lmdls_flat
    lmdls_flat(parents, offsets, angles, signs, levers, tip_joint, tip_angle, tip_offset, lower, upper, centre, a4,
               span, grad_scale, starts, ss, table_q, table_reached, grid, use_table, targets, q0, q_out, iterations,
               codes, restarts, warm)
    error, inside = tip_verdict_flat(parents, offsets, angles, signs, levers, tip_joint, tip_offset, tip_angle,
                                     q_out[0], tx, ty, floats[o:o + n], floats[o + n:o + 2 * n])
    return iterations[0], codes[0], restarts[0], error, inside

def warmup(chain: PlanarChain, s: LMDLSSettings) -> None:
    """Compile (or load from numba's disk cache) what the solver calls, outside any timed call: the loop
    :func:`lmdls_flat` (one target, trajectory, batch, with and without the table), :func:`table_start_into`, the
    field tuples and the one-target call :func:`lmdls_one`."""
    nq = len(s.lower)
    t = np.zeros((1, 2))
    q0 = np.ascontiguousarray(s.centre)[None]
    out = np.empty((1, nq))
    ints = (np.empty(1, np.int64), np.empty(1, np.int8), np.empty(1, np.int64))
    table = StartTable(np.tile(s.centre, (2, 2, 1)), np.ones((2, 2), dtype=np.bool_), (0.0, 0.0, 1.0))
    args = (*flat_chain(chain), *flat_settings(s), table.q, table.reached, table.grid, True, t, q0, out, *ints, False)
    lmdls_flat(*args)
    table_start_into(table.q, table.reached, table.grid, s.centre, 0.0, 0.0, out[0])
    lmdls_one(*one_target_constants(chain, s, s.lower, s.upper), table.q, table.reached, table.grid, True, 0.0, 0.0,
              q0, out)
