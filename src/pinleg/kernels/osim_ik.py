"""The compiled frame loop of OpenSim-model marker IK (numba): a bounded Newton / Levenberg-Marquardt over the
free coordinates, frame after frame, with no Python per frame, marker or iteration.

Per frame the cost is OpenSim's assembly goal (Simbody's ``Markers`` and ``QValue`` conditions):

    F(q) = 1/(2 W) sum_i w_i |x_i(q) - m_i|^2 + 1/2 sum_j c_j (q_j - t_j)^2,   W = sum_i w_i

over the tracked markers i observed in the frame (a NaN marker drops out of the sums, W included) and the
coordinate tasks j; x_i(q) and its Jacobian come from :func:`pinleg.kernels.osim.marker_fk_jac`. The
Gauss-Newton matrix H = J^T S J + C and the gradient g = J^T S e + C (q - t) (S = w_i / W on a marker's rows) are
summed over each marker's support only (the free coordinates that move it). The markers' second-order term
sum_i w_i e_i . d2x_i/dq2 comes from the kinematics the FK leaves (each operation's axis a_k and origin o_k in
ground): for operations j before (or equal to) k on a chain, d2x / dtheta_j dtheta_k = a_j x v_k when j rotates
(v_k = a_k x (x - o_k), or a_k for a translation), 0 when it translates, so a pair adds g_j g_k a_j . U_k with
U_k = sum_i w_i v_k(x_i) x e_i, which per body is P a - o (E.a) - a (s - o.E) from the moments P = sum w x e^T,
E = sum w e, s = sum w x.e of the markers it moves (the second derivatives of the axis functions are left out:
Newton's matrix is then exact up to them, the gradient exactly).

A step solves (H' + mu diag(H) + eps I) dq = -g with H' the Newton matrix (Gauss-Newton's when Newton's is not
positive definite) over the free coordinates not held at a bound (a clamped coordinate at its bound whose
gradient points outwards is held), is projected on the bounds, and is kept only if F does not rise (mu /10
then, else x10). A frame stops when a step is shorter than ``tolerance`` (the largest coordinate change, rad or
m), or takes without a check a Newton step whose 10 |dq|^2 is below the tolerance (what quadratic convergence
leaves after it), or when a rejected step is already that short.

A frame starts from the previous answer moved by the first-order response to the change of the measurements
(the previous frame's factorised matrix and Jacobian: dq = -H^-1 dg, dg = -J^T S dm - C dt) plus what that
response missed the frame before; without it (other markers observed, no factor), from the linear extrapolation
of the two answers before when ``extrapolate``. The first frame starts from the default pose, fitted twice:
directly, and after a fit of the root joint's coordinates alone (the pelvis placed first: a first frame far
from the default pose), the lower cost kept.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .osim import ROTATE, TRANSLATE, marker_fk_jac, marker_positions_into

#: status codes of a frame
CONVERGED, MAX_ITERATIONS, NO_MARKERS, FAILED = 0, 1, 2, 3


class IKProblem(NamedTuple):
    """One trial's IK for the kernel. N frames, K tracked markers, n coordinates, F free ones, C tasks.

    measured (N, K, 3) m (NaN: missing); marker_index (K,) int: the row of each tracked marker in the model's
    markers; marker_weight (K,); free (F,) int: the free coordinates' indices in q; free_of (n,) int: each
    coordinate's free index (-1: not free); lower, upper (F,) bounds (+-inf where not clamped); root (F,) bool:
    the root joint's free coordinates (the first frame's first fit); task_free (C,) int: the free index of each
    coordinate task; task_weight (C,); task_target (N, C) rad or m; support_ptr (K+1,), support_idx: the free
    indices that move each marker (CSR), support_col: their coordinate indices; q0 (n,) the default pose;
    n_model_markers: the rows of the model's marker positions; tolerance (rad or m); max_iterations;
    extrapolate, predict: how a frame starts (see the module doc)"""

    measured: np.ndarray
    marker_index: np.ndarray
    marker_weight: np.ndarray
    free: np.ndarray
    free_of: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    root: np.ndarray
    task_free: np.ndarray
    task_weight: np.ndarray
    task_target: np.ndarray
    support_ptr: np.ndarray
    support_idx: np.ndarray
    support_col: np.ndarray
    q0: np.ndarray
    n_model_markers: int
    tolerance: float
    max_iterations: int
    extrapolate: bool
    predict: bool


class IKOutput(NamedTuple):
    """Filled by :func:`solve_frames`: q (N, n); sq_error (N, K) m^2, each tracked marker's squared distance (0
    when missing); cost (N,) F at the answer; iterations (N,) int, steps taken; status (N,) int (CONVERGED...)."""

    q: np.ndarray
    sq_error: np.ndarray
    cost: np.ndarray
    iterations: np.ndarray
    status: np.ndarray


class Work(NamedTuple):
    """Scratch of one call: positions/Jacobian at the current point and at the trial, the normal matrix and
    gradient at both, the reduced system, the step, the trial point and the held mask."""

    pos: np.ndarray
    jac: np.ndarray
    pos_t: np.ndarray
    jac_t: np.ndarray
    hess: np.ndarray
    grad: np.ndarray
    hess_t: np.ndarray
    grad_t: np.ndarray
    chol: np.ndarray
    rhs: np.ndarray
    step: np.ndarray
    x_t: np.ndarray
    held: np.ndarray
    free_index: np.ndarray
    block: np.ndarray
    curv: np.ndarray
    curv_t: np.ndarray
    agg: np.ndarray
    state: np.ndarray
    lag: np.ndarray


def make_output(n_frames: int, n_markers: int, n_coordinates: int) -> IKOutput:
    """Empty output arrays for :func:`solve_frames`."""
    return IKOutput(np.zeros((n_frames, n_coordinates)), np.zeros((n_frames, n_markers)), np.zeros(n_frames),
                    np.zeros(n_frames, dtype=np.int64), np.zeros(n_frames, dtype=np.int64))


@njit(cache=True)
def _work(n_model_markers, n, nf, n_bodies):
    m3 = 3 * n_model_markers
    return Work(np.zeros((n_model_markers, 3)), np.zeros((m3, n)), np.zeros((n_model_markers, 3)),
                np.zeros((m3, n)), np.zeros((nf, nf)), np.zeros(nf), np.zeros((nf, nf)), np.zeros(nf),
                np.zeros((nf, nf)), np.zeros(nf), np.zeros(nf), np.zeros(n), np.zeros(nf, dtype=np.bool_),
                np.zeros(nf, dtype=np.int64), np.zeros((3, nf)), np.zeros((nf, nf)), np.zeros((nf, nf)),
                np.zeros((n_bodies, 13)), np.zeros(1, dtype=np.int64), np.zeros(nf))


@njit(cache=True)
def _observed_weight(meas, weight):
    """W: the summed weight of the markers observed (finite) in a frame."""
    wtot = 0.0
    for k in range(meas.shape[0]):
        if math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            wtot += weight[k]
    return wtot


@njit(cache=True)
def _marker_terms(prob, meas, wtot, pos, jac, hess, grad, block):
    """The markers' share of F, added with theirs of H (upper triangle) and g: each marker's Jacobian over its
    support gathered into ``block`` (3, F), then its outer product."""
    cost = 0.0
    for k in range(meas.shape[0]):
        if not math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            continue
        w = prob.marker_weight[k] / wtot
        m = prob.marker_index[k]
        lo, hi = prob.support_ptr[k], prob.support_ptr[k + 1]
        e0, e1, e2 = pos[m, 0] - meas[k, 0], pos[m, 1] - meas[k, 1], pos[m, 2] - meas[k, 2]
        cost += 0.5 * w * (e0 * e0 + e1 * e1 + e2 * e2)
        for s in range(lo, hi):
            c = prob.support_col[s]
            b0, b1, b2 = jac[3 * m, c], jac[3 * m + 1, c], jac[3 * m + 2, c]
            block[0, s - lo], block[1, s - lo], block[2, s - lo] = w * b0, w * b1, w * b2
            grad[prob.support_idx[s]] += w * (b0 * e0 + b1 * e1 + b2 * e2)
        for s in range(lo, hi):
            u = prob.support_idx[s]
            c = prob.support_col[s]
            j0, j1, j2 = jac[3 * m, c], jac[3 * m + 1, c], jac[3 * m + 2, c]
            for t in range(s - lo, hi - lo):
                hess[u, prob.support_idx[lo + t]] += j0 * block[0, t] + j1 * block[1, t] + j2 * block[2, t]
    return cost


@njit(cache=True)
def _normal_equations(prob, f, x, pos, jac, hess, grad, block):
    """F at x for frame f (pos, jac already evaluated there), with H and g into hess, grad; -1 if no marker
    of the frame is observed and no task applies (nothing to fit)."""
    hess[:, :] = 0.0
    grad[:] = 0.0
    meas = prob.measured[f]
    wtot = _observed_weight(meas, prob.marker_weight)
    if wtot == 0.0 and prob.task_free.shape[0] == 0:
        return -1.0
    cost = _marker_terms(prob, meas, wtot, pos, jac, hess, grad, block) if wtot > 0.0 else 0.0
    for c in range(prob.task_free.shape[0]):
        u = prob.task_free[c]
        d = x[prob.free[u]] - prob.task_target[f, c]
        cost += 0.5 * prob.task_weight[c] * d * d
        grad[u] += prob.task_weight[c] * d
        hess[u, u] += prob.task_weight[c]
    for u in range(hess.shape[0]):  # the lower triangle from the upper one
        for v in range(u):
            hess[u, v] = hess[v, u]
    return cost


@njit(cache=True)
def _aggregates(rec, prob, meas, wtot, pos, agg):
    """Per body (tree order), over the observed markers of its subtree with weights w = w_i / W: P = sum w x e^T
    (agg[:, 0:9], row-major), E = sum w e (agg[:, 9:12]), s = sum w x.e (agg[:, 12]); e = x - m."""
    agg[:, :] = 0.0
    for k in range(meas.shape[0]):
        m = prob.marker_index[k]
        b = rec.marker_body[m]
        if b < 0 or not math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            continue
        w = prob.marker_weight[k] / wtot
        for i in range(3):
            e_i = pos[m, i] - meas[k, i]
            for j in range(3):
                agg[b, 3 * j + i] += w * pos[m, j] * e_i
            agg[b, 9 + i] += w * e_i
            agg[b, 12] += w * pos[m, i] * e_i
    for b in range(agg.shape[0] - 1, -1, -1):
        parent = rec.body_parent[b]
        if parent >= 0:
            agg[parent, :] += agg[b, :]


@njit(cache=True)
def _moment(rec, k, agg_b):
    """U_k = sum_i w_i v_k(x_i) x e_i over the markers op k moves: a x E for a translation, P a - o (E.a) -
    a (s - o.E) for a rotation about the axis a through o (v_k = a x (x - o))."""
    a = rec.op_wa[k]
    ex, ey, ez = agg_b[9], agg_b[10], agg_b[11]
    if rec.op_kind[k] == TRANSLATE:
        return a[1] * ez - a[2] * ey, a[2] * ex - a[0] * ez, a[0] * ey - a[1] * ex
    o = rec.op_wo[k]
    ea = ex * a[0] + ey * a[1] + ez * a[2]
    so = agg_b[12] - (o[0] * ex + o[1] * ey + o[2] * ez)
    u0 = agg_b[0] * a[0] + agg_b[1] * a[1] + agg_b[2] * a[2] - o[0] * ea - a[0] * so
    u1 = agg_b[3] * a[0] + agg_b[4] * a[1] + agg_b[5] * a[2] - o[1] * ea - a[1] * so
    u2 = agg_b[6] * a[0] + agg_b[7] * a[1] + agg_b[8] * a[2] - o[2] * ea - a[2] * so
    return u0, u1, u2


@njit(cache=True)
def _op_column(rec, prob, k):
    """(free index of the coordinate op k moves, d theta_k / d q of it); -1 when that coordinate is not free."""
    c = rec.op_coord[k]
    return prob.free_of[rec.coord_root[c]], rec.op_slope[k] * rec.dq[c]


@njit(cache=True)
def _curvature(rec, prob, agg, curv):
    """The second-order term of the markers' Hessian, curv = sum_i w_i sum_a e_ia d2 x_ia / dq2, from the
    kinematics left by the last FK: for operations j before (or equal to) k on a chain, d2 x / d theta_j
    d theta_k = a_j x v_k when j rotates (0 when it translates), so the pair adds g_j g_k a_j . U_k."""
    curv[:, :] = 0.0
    for b in range(rec.body_parent.shape[0]):
        parent = rec.body_parent[b]
        first = rec.chain_ptr[b]
        inherited = rec.chain_ptr[parent + 1] - rec.chain_ptr[parent] if parent >= 0 else 0
        for kk in range(first + inherited, rec.chain_ptr[b + 1]):
            k = rec.chain_ops[kk]
            uk, gk = _op_column(rec, prob, k)
            if uk < 0 or gk == 0.0:
                continue
            m0, m1, m2 = _moment(rec, k, agg[b])
            for jj in range(first, kk + 1):
                j = rec.chain_ops[jj]
                uj, gj = _op_column(rec, prob, j)
                if rec.op_kind[j] != ROTATE or uj < 0:
                    continue
                c = gj * gk * (rec.op_wa[j, 0] * m0 + rec.op_wa[j, 1] * m1 + rec.op_wa[j, 2] * m2)
                curv[uj, uk] += c
                if jj != kk:
                    curv[uk, uj] += c


@njit(cache=True)
def _evaluate(rec, prob, f, x, pos, jac, hess, grad, block, curv, agg):
    """FK and Jacobian at x, then F, H and g of frame f (see :func:`_normal_equations`) and the second-order
    term into curv."""
    marker_fk_jac(rec, x, pos, jac)
    cost = _normal_equations(prob, f, x, pos, jac, hess, grad, block)
    meas = prob.measured[f]
    wtot = _observed_weight(meas, prob.marker_weight)
    if wtot > 0.0:
        _aggregates(rec, prob, meas, wtot, pos, agg)
        _curvature(rec, prob, agg, curv)
    else:
        curv[:, :] = 0.0
    return cost


@njit(cache=True)
def _hold(prob, x, grad, active, held):
    """Mark the free coordinates that the step leaves alone: not active, or at a bound with the gradient
    pointing out of the range. Returns how many move."""
    free = prob.free
    count = 0
    for u in range(free.shape[0]):
        xi = x[free[u]]
        out_low = xi <= prob.lower[u] and grad[u] > 0.0
        out_high = xi >= prob.upper[u] and grad[u] < 0.0
        held[u] = (not active[u]) or out_low or out_high
        if not held[u]:
            count += 1
    return count


@njit(cache=True)
def _cholesky(a, n):
    """a[:n, :n] = its Cholesky factor L (lower triangle), in place; False if not positive definite."""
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


@njit(cache=True)
def _triangular_solves(a, b, n):
    """b[:n] = (L L^T)^-1 b[:n] with the factor L in a[:n, :n]."""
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


@njit(cache=True)
def _step(prob, x, work, mu, newton):
    """The damped step over the coordinates not held (Newton's with the second-order term when ``newton``,
    else Gauss-Newton's), projected on the bounds, into work.x_t; returns the largest coordinate change, or -1
    when the damped matrix is not positive definite."""
    idx, hess, chol, rhs = work.free_index, work.hess, work.chol, work.rhs
    n = 0
    for u in range(prob.free.shape[0]):
        if not work.held[u]:
            idx[n] = u
            n += 1
    scale = 0.0
    for a in range(n):
        scale = max(scale, hess[idx[a], idx[a]])
    eps = 1e-12 * (scale + 1e-300)
    for a in range(n):
        for b in range(n):
            chol[a, b] = hess[idx[a], idx[b]] + (work.curv[idx[a], idx[b]] if newton else 0.0)
        chol[a, a] += mu * hess[idx[a], idx[a]] + eps
        rhs[a] = -work.grad[idx[a]]
    if not _cholesky(chol, n):
        work.state[0] = 0
        return -1.0
    work.state[0] = n
    _triangular_solves(chol, rhs, n)
    work.x_t[:] = x
    longest = 0.0
    for a in range(n):
        u = idx[a]
        j = prob.free[u]
        work.x_t[j] = min(max(x[j] + rhs[a], prob.lower[u]), prob.upper[u])
        longest = max(longest, abs(work.x_t[j] - x[j]))
    return longest


@njit(cache=True)
def _accept(work):
    """The trial point's kinematics, H and g become the current ones."""
    work.pos[:, :] = work.pos_t
    work.jac[:, :] = work.jac_t
    work.hess[:, :] = work.hess_t
    work.grad[:] = work.grad_t
    work.curv[:, :] = work.curv_t


@njit(cache=True)
def _cost_at(prob, f, x, pos):
    """F of frame f at x from the marker positions pos (no derivatives)."""
    meas = prob.measured[f]
    wtot = _observed_weight(meas, prob.marker_weight)
    cost = 0.0
    for k in range(meas.shape[0]):
        if wtot > 0.0 and math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            m = prob.marker_index[k]
            for a in range(3):
                e = pos[m, a] - meas[k, a]
                cost += 0.5 * prob.marker_weight[k] / wtot * e * e
    for c in range(prob.task_free.shape[0]):
        d = x[prob.free[prob.task_free[c]]] - prob.task_target[f, c]
        cost += 0.5 * prob.task_weight[c] * d * d
    return cost


@njit(cache=True)
def _finish(rec, prob, f, x, work):
    """The last step taken without a check (see :func:`_fit`): x moves to work.x_t, the kinematics there."""
    x[:] = work.x_t
    marker_positions_into(rec, x, work.pos)
    return _cost_at(prob, f, x, work.pos)


@njit(cache=True)
def _fit(rec, prob, f, x, work, active):
    """Fit frame f from x (updated in place) over the ``active`` free coordinates; returns (cost, steps,
    status), the kinematics at the answer left in work.pos. A Newton step that is short enough (10 |dq|^2 below
    the tolerance: what quadratic convergence leaves after it) is taken without a check and ends the fit."""
    cost = _evaluate(rec, prob, f, x, work.pos, work.jac, work.hess, work.grad, work.block, work.curv, work.agg)
    if cost < 0.0:
        return 0.0, 0, NO_MARKERS
    if not math.isfinite(cost):
        return cost, 0, FAILED
    mu = 1e-6
    for it in range(prob.max_iterations):
        if _hold(prob, x, work.grad, active, work.held) == 0:
            return cost, it, CONVERGED
        newton = True
        longest = _step(prob, x, work, mu, True)
        if longest < 0.0:
            newton = False
            longest = _step(prob, x, work, mu, False)
        if longest < 0.0:
            mu *= 10.0
            continue
        if longest < prob.tolerance or (newton and 10.0 * longest * longest < prob.tolerance):
            return _finish(rec, prob, f, x, work), it + 1, CONVERGED
        trial = _evaluate(rec, prob, f, work.x_t, work.pos_t, work.jac_t, work.hess_t, work.grad_t, work.block,
                          work.curv_t, work.agg)
        if trial <= cost:
            x[:] = work.x_t
            cost = trial
            _accept(work)
            mu = max(mu * 0.1, 1e-9)
        else:
            mu *= 10.0
            if mu > 1e12:
                return cost, it + 1, CONVERGED
    return cost, prob.max_iterations, MAX_ITERATIONS


@njit(cache=True)
def _same_observations(meas_a, meas_b):
    """Whether two frames observe the same markers (the predictor needs the same W)."""
    for k in range(meas_a.shape[0]):
        if math.isfinite(meas_a[k, 0] + meas_a[k, 1] + meas_a[k, 2]) != math.isfinite(
                meas_b[k, 0] + meas_b[k, 1] + meas_b[k, 2]):
            return False
    return True


@njit(cache=True)
def _gradient_change(prob, f, work, dg):
    """dg = g_f - g_(f-1) at the same q, to first order: -J^T S (m_f - m_(f-1)) - C (t_f - t_(f-1)), with the
    Jacobian of the last evaluation."""
    meas, prev = prob.measured[f], prob.measured[f - 1]
    wtot = _observed_weight(meas, prob.marker_weight)
    dg[:] = 0.0
    for k in range(meas.shape[0]):
        if wtot == 0.0 or not math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            continue
        w = prob.marker_weight[k] / wtot
        m = prob.marker_index[k]
        for s in range(prob.support_ptr[k], prob.support_ptr[k + 1]):
            c = prob.support_col[s]
            for a in range(3):
                dg[prob.support_idx[s]] -= w * work.jac[3 * m + a, c] * (meas[k, a] - prev[k, a])
    for c in range(prob.task_free.shape[0]):
        dg[prob.task_free[c]] -= prob.task_weight[c] * (prob.task_target[f, c] - prob.task_target[f - 1, c])


@njit(cache=True)
def _predict(prob, f, x, work):
    """Frame f's start from frame f-1's answer x: -H^-1 dg (:func:`_gradient_change`) with the last factorised
    system of frame f-1, plus what this first-order step missed the frame before (``work.lag``, second order in
    the motion and smooth in time). False when it cannot (no factor, other markers observed)."""
    n = work.state[0]
    if n <= 0 or not _same_observations(prob.measured[f], prob.measured[f - 1]):
        return False
    dg = work.grad_t  # scratch: the trial buffers are rewritten by the next evaluation
    _gradient_change(prob, f, work, dg)
    for a in range(n):
        work.rhs[a] = -dg[work.free_index[a]]
    _triangular_solves(work.chol, work.rhs, n)
    work.step[:] = 0.0
    for a in range(n):
        work.step[work.free_index[a]] = work.rhs[a]
    for u in range(prob.free.shape[0]):
        j = prob.free[u]
        x[j] = min(max(x[j] + work.step[u] + work.lag[u], prob.lower[u]), prob.upper[u])
        work.lag[u] = work.step[u]  # the first-order step, kept: :func:`_carry` turns it into its miss
    return True


@njit(cache=True)
def _record(prob, f, x, work, result, out):
    """Store frame f's answer x and its per-marker squared errors (from work.pos)."""
    cost, steps, status = result
    out.q[f] = x
    out.cost[f] = cost
    out.iterations[f] = steps
    out.status[f] = status
    meas = prob.measured[f]
    for k in range(meas.shape[0]):
        m = prob.marker_index[k]
        e = 0.0
        for a in range(3):
            d = work.pos[m, a] - meas[k, a]
            e += d * d
        out.sq_error[f, k] = e if math.isfinite(e) else 0.0


@njit(cache=True)
def _first_frame(rec, prob, x, work, active):
    """Frame 0 from the default pose: a direct fit, and a fit after the root joint alone; the lower cost is
    kept in x (and its kinematics in work.pos)."""
    x[:] = prob.q0
    direct = _fit(rec, prob, 0, x, work, active)
    if not prob.root.any():
        return direct
    y = prob.q0.copy()
    _fit(rec, prob, 0, y, work, prob.root)
    staged = _fit(rec, prob, 0, y, work, active)
    if staged[0] < direct[0] or direct[2] != CONVERGED:
        x[:] = y
        return staged
    return _fit(rec, prob, 0, x, work, active)  # refit the direct answer: work.pos at x again (one evaluation)


@njit(cache=True)
def _warm_start(prob, f, out, x):
    """Frame f's start: the previous answer, extrapolated from the two before when asked (within bounds)."""
    x[:] = out.q[f - 1]
    if prob.extrapolate and f >= 2:
        for u in range(prob.free.shape[0]):
            j = prob.free[u]
            x[j] = min(max(2.0 * out.q[f - 1, j] - out.q[f - 2, j], prob.lower[u]), prob.upper[u])


@njit(cache=True)
def _carry(prob, f, x, out, work, predicted):
    """After frame f: what the first-order prediction missed of the step from frame f-1 (second order in the
    motion, smooth in time), added to the next prediction; zero when frame f was not predicted."""
    for u in range(prob.free.shape[0]):
        j = prob.free[u]
        work.lag[u] = (x[j] - out.q[f - 1, j]) - work.lag[u] if predicted else 0.0


@njit(cache=True)
def solve_frames(rec, prob, out):
    """Every frame of ``prob`` into ``out`` (see the module doc); rec: the model's kinematics record."""
    n_frames = prob.measured.shape[0]
    n = prob.q0.shape[0]
    work = _work(prob.n_model_markers, n, prob.free.shape[0], rec.body_parent.shape[0])
    active = np.ones(prob.free.shape[0], dtype=np.bool_)
    x = prob.q0.copy()
    for f in range(n_frames):
        if f == 0:
            result = _first_frame(rec, prob, x, work, active)
        else:
            x[:] = out.q[f - 1]
            predicted = prob.predict and _predict(prob, f, x, work)
            if not predicted:
                _warm_start(prob, f, out, x)
            result = _fit(rec, prob, f, x, work, active)
            _carry(prob, f, x, out, work, predicted)
        _record(prob, f, x, work, result, out)


@njit(cache=True)
def marker_positions(rec, q, rows, out):
    """The model's markers ``rows`` (K,) at each configuration q (N, n) into out (N, K, 3) m."""
    pos = np.zeros((rec.marker_body.shape[0], 3))
    for f in range(q.shape[0]):
        marker_positions_into(rec, q[f], pos)
        for k in range(rows.shape[0]):
            out[f, k] = pos[rows[k]]
