"""The compiled frame loop of OpenSim-model marker IK (numba): a bounded Newton / Levenberg-Marquardt over the
free coordinates, frame after frame, with no Python per frame, marker or iteration.

Per frame the cost is OpenSim's assembly goal (Simbody's ``Markers`` and ``QValue`` conditions):

    F(q) = 1/(2 W) sum_i w_i |x_i(q) - m_i|^2 + 1/2 sum_j c_j (q_j - t_j)^2,   W = sum_i w_i

over the tracked markers i observed in the frame (a NaN marker drops out of the sums, W included) and the
coordinate tasks j. The kinematics are the model's record (:class:`pinleg.kernels.osim.OsimKinematics`: its
operations, functions and couplers), evaluated here for the tracked markers only, each body's frame held in
scalars while its operations apply (:func:`_forward`). No Jacobian is formed: the column of a moving operation k
at a marker x is v_k = g_k a_k (a translation) or g_k a_k x (x - o_k) (a rotation), with a_k, o_k its axis and
origin in ground and g_k = d theta / dq its slope, and every sum over markers that H and g need is a sum over the
markers of a body's subtree (those the operations of the body move) of a few moments (:func:`_aggregates`,
S = w_i / W): the gradient g = J^T S e + C (q - t) from E = sum w e and M = sum w x x e per operation
(g_k a_k . E, or g_k a_k . (M - o_k x E)); the Gauss-Newton matrix H = J^T S J + C from sum w, sum w y and
sum w y y^T (y = x - c, about body 0's origin c) per ordered pair j <= k of operations on a chain, k on body b
(the markers both move are b's subtree's; (a x u).(b x v) = (a.b)(u.v) - (a.v)(b.u)). The markers'
second-order term sum_i w_i e_i . d2x_i/dq2 comes from the same pairs: d2x / dtheta_j dtheta_k = a_j x v_k
when j rotates, 0 when it translates, so a pair adds g_j g_k a_j . U_k with U_k = sum_i w_i v_k(x_i) x e_i,
which per body is P a - o (E.a) - a (s - o.E) from P = sum w x e^T, E, s = sum w x.e (the second derivatives
of the axis functions are left out: Newton's matrix is then exact up to them, the gradient exactly). A frame
costs O(markers + operation pairs), not O(markers x coordinates^2).

A step solves (H' + mu diag(H) + eps I) dq = -g with H' the Newton matrix (Gauss-Newton's when Newton's is not
positive definite) over the free coordinates not held at a bound (a clamped coordinate at its bound whose
gradient points outwards is held), is projected on the bounds, and is kept only if F does not rise (mu /10
then, else x10). A frame stops when a step is shorter than ``tolerance`` (the largest coordinate change, rad or
m), or takes without a check a Newton step whose 10 |dq|^2 is below the tolerance (what quadratic convergence
leaves after it), or when a rejected step is already that short. After a Newton step dq1 that moved every free
coordinate and is short enough (100 |dq1|^3 below the tolerance), the next step is a chord step: the same
factorised matrix, the gradient at the new point (its FK and first moments, no new matrix); its error is about
10 |dq1| |dq2| (the matrix is off by O(dq1)), and when that is below the tolerance (and F did not rise) the
frame ends there; else the full evaluation follows.

A frame starts from the previous answer moved by the first-order response to the change of the measurements
(the previous frame's factorised matrix and kinematics: dq = -H^-1 dg, dg = -J^T S dm - C dt, from the
moments of dm as g's from those of e) plus what that response missed the frame before; without it (other
markers observed, no factor), from the linear extrapolation of the two answers before when ``extrapolate``.
The first frame starts from the default pose, fitted twice: directly, and after a fit of the root joint's
coordinates alone (the pelvis placed first: a first frame far from the default pose), the lower cost kept.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .linalg import cholesky, cholesky_solve
from .osim import FIXED, ROTATE, TRANSLATE, _horner, _piece, complete_into

#: status codes of a frame
CONVERGED, MAX_ITERATIONS, NO_MARKERS, FAILED = 0, 1, 2, 3
#: columns of the body moments (see :func:`_aggregates`)
AGGREGATES = 23


class IKProblem(NamedTuple):
    """One trial's IK for the kernel. N frames, K tracked markers, n coordinates, F free ones, C tasks.

    measured (N, K, 3) m (NaN: missing); marker_index (K,) int: the row of each tracked marker in the model's
    markers; marker_weight (K,); free (F,) int: the free coordinates' indices in q; free_of (n,) int: each
    coordinate's free index (-1: not free); lower, upper (F,) bounds (+-inf where not clamped); root (F,) bool:
    the root joint's free coordinates (the first frame's first fit); task_free (C,) int: the free index of each
    coordinate task; task_weight (C,); task_target (N, C) rad or m; q0 (n,) the default pose; tolerance (rad or
    m); max_iterations; extrapolate, predict: how a frame starts (see the module doc)."""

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
    q0: np.ndarray
    tolerance: float
    max_iterations: int
    extrapolate: bool
    predict: bool


class IKOutput(NamedTuple):
    """Filled by :func:`solve_frames`: q (N, n), every coordinate (the dependent ones completed); positions
    (N, K, 3) m, the tracked markers at q; sq_error (N, K) m^2, each tracked marker's squared distance (0 when
    missing); cost (N,) F at the answer; iterations (N,) int, steps taken; status (N,) int (CONVERGED...)."""

    q: np.ndarray
    positions: np.ndarray
    sq_error: np.ndarray
    cost: np.ndarray
    iterations: np.ndarray
    status: np.ndarray


class Point(NamedTuple):
    """The terms of F at one configuration: tracked marker positions (K, 3), the Gauss-Newton matrix (F, F), the
    gradient (F,) and the second-order term (F, F)."""

    pos: np.ndarray
    hess: np.ndarray
    grad: np.ndarray
    curv: np.ndarray


class Work(NamedTuple):
    """Scratch of one call: the terms at the current point and at the trial; the bodies' frames (B, 3, 3),
    (B, 3) and the operations' ground axes, origins and d theta / dq (O, 3), (O, 3), (O,) of the last FK; the
    body moments (B, AGGREGATES); the reduced system, the step, the trial point, the held mask and the moved
    indices; the markers' residuals (K, 3); state[0]: the size of the last factorised system (0: none); lag (F,);
    op_free (O,) int: the free index of the coordinate moving each operation (-1: none); kept.pos and the kept
    axes, origins and slopes: the kinematics of the current point (work.cur), for the next frame's prediction."""

    cur: Point
    trial: Point
    body_R: np.ndarray
    body_p: np.ndarray
    axis: np.ndarray
    origin: np.ndarray
    slope: np.ndarray
    agg: np.ndarray
    chol: np.ndarray
    rhs: np.ndarray
    step: np.ndarray
    x_t: np.ndarray
    held: np.ndarray
    free_index: np.ndarray
    res: np.ndarray
    state: np.ndarray
    lag: np.ndarray
    op_free: np.ndarray
    kept: Point
    kept_axis: np.ndarray
    kept_origin: np.ndarray
    kept_slope: np.ndarray


def make_output(n_frames: int, n_markers: int, n_coordinates: int) -> IKOutput:
    """Empty output arrays for :func:`solve_frames`."""
    return IKOutput(np.zeros((n_frames, n_coordinates)), np.zeros((n_frames, n_markers, 3)),
                    np.zeros((n_frames, n_markers)), np.zeros(n_frames), np.zeros(n_frames, dtype=np.int64),
                    np.zeros(n_frames, dtype=np.int64))


@njit(cache=True)
def _point(k, nf):
    return Point(np.zeros((k, 3)), np.zeros((nf, nf)), np.zeros(nf), np.zeros((nf, nf)))


@njit(cache=True)
def _work(rec, prob):
    k, n, nf = prob.marker_index.shape[0], prob.q0.shape[0], prob.free.shape[0]
    nb, no = rec.body_parent.shape[0], rec.op_kind.shape[0]
    op_free = np.full(no, -1, dtype=np.int64)
    for op in range(no):
        if rec.op_kind[op] != FIXED:
            op_free[op] = prob.free_of[rec.coord_root[rec.op_coord[op]]]
    return Work(_point(k, nf), _point(k, nf), np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((no, 3)),
                np.zeros((no, 3)), np.zeros(no), np.zeros((nb, AGGREGATES)), np.zeros((nf, nf)), np.zeros(nf),
                np.zeros(nf), np.zeros(n), np.zeros(nf, dtype=np.bool_), np.zeros(nf, dtype=np.int64), np.zeros((k, 3)),
                np.zeros(1, dtype=np.int64), np.zeros(nf), op_free, _point(k, 0), np.zeros((no, 3)),
                np.zeros((no, 3)), np.zeros(no))


# ---------------------------------------------------------------------------------------------------- kinematics
# Record arguments (NamedTuples of arrays) cost a reference count per array at every call: the per-marker and
# per-operation work below runs in loops over plain arrays, records passed only once per evaluation.
@njit(cache=True, inline="always")
def _times(r, m):
    """The 3x3 product r m of two row-major 9-tuples."""
    return (r[0] * m[0] + r[1] * m[3] + r[2] * m[6], r[0] * m[1] + r[1] * m[4] + r[2] * m[7],
            r[0] * m[2] + r[1] * m[5] + r[2] * m[8], r[3] * m[0] + r[4] * m[3] + r[5] * m[6],
            r[3] * m[1] + r[4] * m[4] + r[5] * m[7], r[3] * m[2] + r[4] * m[5] + r[5] * m[8],
            r[6] * m[0] + r[7] * m[3] + r[8] * m[6], r[6] * m[1] + r[7] * m[4] + r[8] * m[7],
            r[6] * m[2] + r[7] * m[5] + r[8] * m[8])


@njit(cache=True, inline="always")
def _rotation(u0, u1, u2, theta):
    """Rot(u, theta) as a row-major 9-tuple (Rodrigues)."""
    c, s = math.cos(theta), math.sin(theta)
    t = 1.0 - c
    return (t * u0 * u0 + c, t * u0 * u1 - s * u2, t * u0 * u2 + s * u1, t * u0 * u1 + s * u2, t * u1 * u1 + c,
            t * u1 * u2 - s * u0, t * u0 * u2 - s * u1, t * u1 * u2 + s * u0, t * u2 * u2 + c)


@njit(cache=True, inline="always")
def _frame_of(body_R, body_p, b):
    """Body b's frame as (row-major 9-tuple, 3-tuple); ground's for b < 0."""
    if b < 0:
        return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    return ((body_R[b, 0, 0], body_R[b, 0, 1], body_R[b, 0, 2], body_R[b, 1, 0], body_R[b, 1, 1], body_R[b, 1, 2],
             body_R[b, 2, 0], body_R[b, 2, 1], body_R[b, 2, 2]), (body_p[b, 0], body_p[b, 1], body_p[b, 2]))


@njit(cache=True, inline="always")
def _fixed_op(op_R, op_p, k, r, p):
    """The frame (r, p) times FIXED operation k's transform."""
    t0, t1, t2 = op_p[k, 0], op_p[k, 1], op_p[k, 2]
    p = (p[0] + r[0] * t0 + r[1] * t1 + r[2] * t2, p[1] + r[3] * t0 + r[4] * t1 + r[5] * t2,
         p[2] + r[6] * t0 + r[7] * t1 + r[8] * t2)
    m = (op_R[k, 0, 0], op_R[k, 0, 1], op_R[k, 0, 2], op_R[k, 1, 0], op_R[k, 1, 1], op_R[k, 1, 2], op_R[k, 2, 0],
         op_R[k, 2, 1], op_R[k, 2, 2])
    return _times(r, m), p


@njit(cache=True)
def _forward(rec, q, work):
    """Every body's frame in ground at q (coupled coordinates completed) into work.body_R, work.body_p, with
    the moving operations' ground axes, origins and slopes (d theta / d q of the independent coordinate)."""
    complete_into(rec, q, rec.q_full)
    kind, axis_in, qf, dq = rec.op_kind, rec.op_axis, rec.q_full, rec.dq
    body_R, body_p, axis, origin = work.body_R, work.body_p, work.axis, work.origin
    for b in range(rec.body_parent.shape[0]):
        r, p = _frame_of(body_R, body_p, rec.body_parent[b])
        for k in range(rec.body_op_ptr[b], rec.body_op_ptr[b + 1]):
            if kind[k] == FIXED:
                r, p = _fixed_op(rec.op_R, rec.op_p, k, r, p)
                continue
            c = rec.op_coord[k]
            piece = _piece(rec.fn_break_ptr, rec.fn_breaks, rec.fn_piece_ptr, rec.op_func[k], qf[c])
            value, slope = _horner(rec.fn_origins, rec.fn_coeffs, piece, qf[c])
            work.slope[k] = slope * dq[c]
            u0, u1, u2 = axis_in[k, 0], axis_in[k, 1], axis_in[k, 2]
            a0 = r[0] * u0 + r[1] * u1 + r[2] * u2
            a1 = r[3] * u0 + r[4] * u1 + r[5] * u2
            a2 = r[6] * u0 + r[7] * u1 + r[8] * u2
            axis[k, 0], axis[k, 1], axis[k, 2] = a0, a1, a2
            origin[k, 0], origin[k, 1], origin[k, 2] = p[0], p[1], p[2]
            if kind[k] == TRANSLATE:
                p = (p[0] + value * a0, p[1] + value * a1, p[2] + value * a2)
            else:
                r = _times(r, _rotation(u0, u1, u2, value))
        for i in range(3):
            body_p[b, i] = p[i]
            for j in range(3):
                body_R[b, i, j] = r[3 * i + j]


@njit(cache=True)
def _place(rec, prob, work, pos):
    """The tracked markers' positions in ground into pos (K, 3), after :func:`_forward`."""
    body_R, body_p, loc = work.body_R, work.body_p, rec.marker_loc
    for k in range(prob.marker_index.shape[0]):
        m = prob.marker_index[k]
        b = rec.marker_body[m]
        if b < 0:
            pos[k, 0], pos[k, 1], pos[k, 2] = loc[m, 0], loc[m, 1], loc[m, 2]
            continue
        for i in range(3):
            pos[k, i] = body_p[b, i] + body_R[b, i, 0] * loc[m, 0] + body_R[b, i, 1] * loc[m, 1] \
                + body_R[b, i, 2] * loc[m, 2]


@njit(cache=True)
def _kinematics(rec, prob, x, work, pt):
    """FK at x: the tracked markers' positions into pt.pos (the operations' axes, origins and slopes in work)."""
    _forward(rec, x, work)
    _place(rec, prob, work, pt.pos)


# ---------------------------------------------------------------------------------------------------- F, H, g
@njit(cache=True)
def _observed_weight(meas, weight):
    """W: the summed weight of the markers observed (finite) in a frame."""
    wtot = 0.0
    for k in range(meas.shape[0]):
        if math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            wtot += weight[k]
    return wtot


@njit(cache=True)
def _residuals(prob, meas, wtot, pos, res):
    """res = x_i - m_i of the observed markers (0 for the others); the markers' share of F."""
    cost = 0.0
    for k in range(meas.shape[0]):
        if wtot > 0.0 and math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            e0, e1, e2 = pos[k, 0] - meas[k, 0], pos[k, 1] - meas[k, 1], pos[k, 2] - meas[k, 2]
            cost += 0.5 * prob.marker_weight[k] / wtot * (e0 * e0 + e1 * e1 + e2 * e2)
        else:
            e0 = e1 = e2 = 0.0
        res[k, 0], res[k, 1], res[k, 2] = e0, e1, e2
    return cost


@njit(cache=True)
def _aggregates(rec, prob, meas, wtot, pos, res, agg, centre, second):
    """Per body (tree order), over the observed markers of its subtree with weights w = w_i / W: P = sum w x e^T
    (agg[:, 0:9], row-major), E = sum w e (9:12), s = sum w x.e (12), e the residual ``res``; with ``second``
    also the moments of the positions about the point ``centre`` (3,) (y = x - c): sum w (13), sum w y (14:17)
    and sum w y y^T (17:23: xx, xy, xz, yy, yz, zz)."""
    agg[:, :] = 0.0
    c0, c1, c2 = centre[0], centre[1], centre[2]
    for k in range(meas.shape[0]):
        b = rec.marker_body[prob.marker_index[k]]
        if b < 0 or not math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            continue
        w = prob.marker_weight[k] / wtot
        for i in range(3):
            e_i = res[k, i]
            for j in range(3):
                agg[b, 3 * j + i] += w * pos[k, j] * e_i
            agg[b, 9 + i] += w * e_i
            agg[b, 12] += w * pos[k, i] * e_i
        if second:
            y0, y1, y2 = pos[k, 0] - c0, pos[k, 1] - c1, pos[k, 2] - c2
            agg[b, 13] += w
            agg[b, 14] += w * y0
            agg[b, 15] += w * y1
            agg[b, 16] += w * y2
            agg[b, 17] += w * y0 * y0
            agg[b, 18] += w * y0 * y1
            agg[b, 19] += w * y0 * y2
            agg[b, 20] += w * y1 * y1
            agg[b, 21] += w * y1 * y2
            agg[b, 22] += w * y2 * y2
    _to_parents(rec.body_parent, agg, AGGREGATES if second else 13)


@njit(cache=True)
def _to_parents(parent, agg, width):
    """Each body's first ``width`` moments added into its parent's, leaves first (tree order reversed), element
    by element (a slice's += would copy its right side)."""
    for b in range(agg.shape[0] - 1, -1, -1):
        if parent[b] >= 0:
            for c in range(width):
                agg[parent[b], c] += agg[b, c]


@njit(cache=True, inline="always")
def _moment(translate, axis, origin, agg, b, k):
    """U_k = sum_i w_i v_k(x_i) x e_i over the markers op k moves (those of body b's subtree): a x E for a
    translation, P a - o (E.a) - a (s - o.E) for a rotation about the axis a through o (v_k = a x (x - o))."""
    a0, a1, a2 = axis[k, 0], axis[k, 1], axis[k, 2]
    ex, ey, ez = agg[b, 9], agg[b, 10], agg[b, 11]
    if translate:
        return a1 * ez - a2 * ey, a2 * ex - a0 * ez, a0 * ey - a1 * ex
    o0, o1, o2 = origin[k, 0], origin[k, 1], origin[k, 2]
    ea = ex * a0 + ey * a1 + ez * a2
    so = agg[b, 12] - (o0 * ex + o1 * ey + o2 * ez)
    u0 = agg[b, 0] * a0 + agg[b, 1] * a1 + agg[b, 2] * a2 - o0 * ea - a0 * so
    u1 = agg[b, 3] * a0 + agg[b, 4] * a1 + agg[b, 5] * a2 - o1 * ea - a1 * so
    u2 = agg[b, 6] * a0 + agg[b, 7] * a1 + agg[b, 8] * a2 - o2 * ea - a2 * so
    return u0, u1, u2


@njit(cache=True, inline="always")
def _pair(kind_j, kind_k, a, o, b_, p, agg, body):
    """sum_i w_i v_j(x_i) . v_k(x_i) over body ``body``'s subtree, per unit slopes, for ops j, k with ground axes
    a, b_ and origins o, p about the centre (v = axis for a translation, axis x (x - origin) for a rotation),
    from the moments of :func:`_aggregates`: (a x u).(b x v) = (a.b)(u.v) - (a.v)(b.u)."""
    s0 = agg[body, 13]
    s1 = (agg[body, 14], agg[body, 15], agg[body, 16])
    ab = a[0] * b_[0] + a[1] * b_[1] + a[2] * b_[2]
    if kind_j == TRANSLATE and kind_k == TRANSLATE:
        return s0 * ab
    if kind_k == TRANSLATE or kind_j == TRANSLATE:  # the rotation's a x (S1 - S0 o) dotted with the other axis
        r, t, c = (a, b_, o) if kind_k == TRANSLATE else (b_, a, p)
        d0, d1, d2 = s1[0] - s0 * c[0], s1[1] - s0 * c[1], s1[2] - s0 * c[2]
        return t[0] * (r[1] * d2 - r[2] * d1) + t[1] * (r[2] * d0 - r[0] * d2) + t[2] * (r[0] * d1 - r[1] * d0)
    xx, xy, xz, yy, yz, zz = agg[body, 17], agg[body, 18], agg[body, 19], agg[body, 20], agg[body, 21], agg[body, 22]
    uv = xx + yy + zz - (s1[0] * (o[0] + p[0]) + s1[1] * (o[1] + p[1]) + s1[2] * (o[2] + p[2])) \
        + s0 * (o[0] * p[0] + o[1] * p[1] + o[2] * p[2])
    s2b = (xx * b_[0] + xy * b_[1] + xz * b_[2], xy * b_[0] + yy * b_[1] + yz * b_[2],
           xz * b_[0] + yz * b_[1] + zz * b_[2])
    a_s1, b_s1 = a[0] * s1[0] + a[1] * s1[1] + a[2] * s1[2], b_[0] * s1[0] + b_[1] * s1[1] + b_[2] * s1[2]
    a_p, b_o = a[0] * p[0] + a[1] * p[1] + a[2] * p[2], b_[0] * o[0] + b_[1] * o[1] + b_[2] * o[2]
    av_bu = a[0] * s2b[0] + a[1] * s2b[1] + a[2] * s2b[2] - a_p * b_s1 - a_s1 * b_o + s0 * a_p * b_o
    return ab * uv - av_bu


@njit(cache=True, inline="always")
def _ground(axis, origin, k, centre):
    """Operation k's ground axis and its origin about the centre, as tuples."""
    return ((axis[k, 0], axis[k, 1], axis[k, 2]),
            (origin[k, 0] - centre[0], origin[k, 1] - centre[1], origin[k, 2] - centre[2]))


@njit(cache=True)
def _second_order(rec, work, hess, curv):
    """The markers' Gauss-Newton matrix hess = J^T S J and second-order term curv (see the module doc), both
    whole (symmetric), from work.agg and the kinematics of the last FK, by ordered pairs of operations j <= k
    on a chain (k on body b: the markers both move are b's subtree's): hess gets g_j g_k sum w v_j.v_k
    (:func:`_pair`), curv g_j g_k a_j . U_k when j rotates."""
    kind, ops, ptr, col, slope, axis = rec.op_kind, rec.chain_ops, rec.chain_ptr, work.op_free, work.slope, work.axis
    origin, agg, centre = work.origin, work.agg, work.body_p[0]
    for b in range(rec.body_parent.shape[0]):
        if agg[b, 13] == 0.0:  # no observed marker with a weight in its subtree
            continue
        parent = rec.body_parent[b]
        inherited = ptr[parent + 1] - ptr[parent] if parent >= 0 else 0
        for kk in range(ptr[b] + inherited, ptr[b + 1]):
            k = ops[kk]
            uk, gk = col[k], slope[k]
            if uk < 0 or gk == 0.0:
                continue
            m0, m1, m2 = _moment(kind[k] == TRANSLATE, axis, origin, agg, b, k)
            ak, ok = _ground(axis, origin, k, centre)
            for jj in range(ptr[b], kk + 1):
                j = ops[jj]
                uj, gj = col[j], slope[j]
                if uj < 0 or gj == 0.0:
                    continue
                aj, oj = _ground(axis, origin, j, centre)
                h = gj * gk * _pair(kind[j], kind[k], aj, oj, ak, ok, agg, b)
                c = gj * gk * (aj[0] * m0 + aj[1] * m1 + aj[2] * m2) if kind[j] == ROTATE else 0.0
                hess[uj, uk] += h
                curv[uj, uk] += c
                if jj != kk:
                    hess[uk, uj] += h
                    curv[uk, uj] += c


@njit(cache=True)
def _first_order(rec, col, axis, origin, slope, agg, grad, sign):
    """grad += sign J^T S e, e the residuals summed into work.agg (P, E): per operation k on body b,
    g_k a_k . E (translation) or g_k a_k . (M - o_k x E) (rotation), M = sum w x x e over b's subtree."""
    kind, ops, ptr = rec.op_kind, rec.chain_ops, rec.chain_ptr
    for b in range(rec.body_parent.shape[0]):
        parent = rec.body_parent[b]
        inherited = ptr[parent + 1] - ptr[parent] if parent >= 0 else 0
        ex, ey, ez = agg[b, 9], agg[b, 10], agg[b, 11]
        mx, my, mz = agg[b, 5] - agg[b, 7], agg[b, 6] - agg[b, 2], agg[b, 1] - agg[b, 3]
        for kk in range(ptr[b] + inherited, ptr[b + 1]):
            k = ops[kk]
            uk, gk = col[k], slope[k]
            if uk < 0 or gk == 0.0:
                continue
            vx, vy, vz = ex, ey, ez
            if kind[k] == ROTATE:
                o0, o1, o2 = origin[k, 0], origin[k, 1], origin[k, 2]
                vx, vy, vz = mx - (o1 * ez - o2 * ey), my - (o2 * ex - o0 * ez), mz - (o0 * ey - o1 * ex)
            grad[uk] += sign * gk * (axis[k, 0] * vx + axis[k, 1] * vy + axis[k, 2] * vz)


@njit(cache=True)
def _tasks(prob, f, x, grad, hess, with_matrix):
    """The coordinate tasks' share of F, added with theirs of g (and of H when ``with_matrix``)."""
    cost = 0.0
    for c in range(prob.task_free.shape[0]):
        u = prob.task_free[c]
        d = x[prob.free[u]] - prob.task_target[f, c]
        cost += 0.5 * prob.task_weight[c] * d * d
        grad[u] += prob.task_weight[c] * d
        if with_matrix:
            hess[u, u] += prob.task_weight[c]
    return cost


@njit(cache=True)
def _terms(rec, prob, f, x, work, pt, with_matrix):
    """F of frame f at x (pt.pos placed there, work's kinematics too) with g into pt and, when
    ``with_matrix``, H and the second-order term; -1 when no marker is observed and no task applies."""
    meas = prob.measured[f]
    wtot = _observed_weight(meas, prob.marker_weight)
    if wtot == 0.0 and prob.task_free.shape[0] == 0:
        return -1.0
    pt.grad[:] = 0.0
    if with_matrix:
        pt.hess[:, :] = 0.0
        pt.curv[:, :] = 0.0
    cost = _residuals(prob, meas, wtot, pt.pos, work.res)
    if wtot > 0.0:
        _aggregates(rec, prob, meas, wtot, pt.pos, work.res, work.agg, work.body_p[0], with_matrix)
        _first_order(rec, work.op_free, work.axis, work.origin, work.slope, work.agg, pt.grad, 1.0)
        if with_matrix:
            _second_order(rec, work, pt.hess, pt.curv)
    return cost + _tasks(prob, f, x, pt.grad, pt.hess, with_matrix)


@njit(cache=True)
def _evaluate(rec, prob, f, x, work, pt):
    """FK at x, then F, H, g and the second-order term of frame f into pt; F (-1: nothing to fit)."""
    _kinematics(rec, prob, x, work, pt)
    return _terms(rec, prob, f, x, work, pt, True)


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
def _step(prob, x, work, mu, newton):
    """The damped step over the coordinates not held (Newton's with the second-order term when ``newton``,
    else Gauss-Newton's), projected on the bounds, into work.x_t; returns the largest coordinate change, or -1
    when the damped matrix is not positive definite."""
    idx, hess, curv, chol, rhs = work.free_index, work.cur.hess, work.cur.curv, work.chol, work.rhs
    n = 0
    for u in range(prob.free.shape[0]):
        if not work.held[u]:
            idx[n] = u
            n += 1
    scale = 0.0
    for a in range(n):
        scale = max(scale, hess[idx[a], idx[a]])
    eps = 1e-12 * (scale + 1e-300)
    keep = 1.0 if newton else 0.0
    for a in range(n):  # the lower triangle: all the factorisation reads
        ia = idx[a]
        for b in range(a + 1):
            chol[a, b] = hess[ia, idx[b]] + keep * curv[ia, idx[b]]
        chol[a, a] += mu * hess[ia, ia] + eps
        rhs[a] = -work.cur.grad[ia]
    if not cholesky(chol, n):
        work.state[0] = 0
        return -1.0
    work.state[0] = n
    cholesky_solve(chol, rhs, n)
    work.x_t[:] = x
    longest = 0.0
    for a in range(n):
        u = idx[a]
        j = prob.free[u]
        work.x_t[j] = min(max(x[j] + rhs[a], prob.lower[u]), prob.upper[u])
        longest = max(longest, abs(work.x_t[j] - x[j]))
    return longest


@njit(cache=True)
def _damped_step(prob, x, work, mu):
    """(length, Newton's or not) of the damped step into work.x_t: Newton's, else Gauss-Newton's when Newton's
    matrix is not positive definite; length -1 when neither is."""
    longest = _step(prob, x, work, mu, True)
    if longest >= 0.0:
        return longest, True
    return _step(prob, x, work, mu, False), False


@njit(cache=True)
def _accept(work):
    """The trial point's terms become the current ones."""
    work.cur.pos[:, :] = work.trial.pos
    work.cur.hess[:, :] = work.trial.hess
    work.cur.grad[:] = work.trial.grad
    work.cur.curv[:, :] = work.trial.curv


@njit(cache=True)
def _cost_at(prob, f, x, pos):
    """F of frame f at x from the marker positions pos (no derivatives)."""
    meas = prob.measured[f]
    wtot = _observed_weight(meas, prob.marker_weight)
    cost = 0.0
    for k in range(meas.shape[0]):
        if wtot > 0.0 and math.isfinite(meas[k, 0] + meas[k, 1] + meas[k, 2]):
            for a in range(3):
                e = pos[k, a] - meas[k, a]
                cost += 0.5 * prob.marker_weight[k] / wtot * e * e
    for c in range(prob.task_free.shape[0]):
        d = x[prob.free[prob.task_free[c]]] - prob.task_target[f, c]
        cost += 0.5 * prob.task_weight[c] * d * d
    return cost


@njit(cache=True)
def _finish(rec, prob, f, x, work):
    """The last step taken without a check (see :func:`_fit`): x moves to work.x_t, the kinematics there."""
    x[:] = work.x_t
    _kinematics(rec, prob, x, work, work.cur)
    return _cost_at(prob, f, x, work.cur.pos)


@njit(cache=True)
def _chord(rec, prob, f, x, work, cost, first):
    """After a Newton step of length ``first`` from x to work.x_t that moved every free coordinate: a chord
    step from x_t with the same factorised matrix and the gradient at x_t (no new matrix). Its error is about
    10 ``first`` times its length (the matrix is off by O(first)); when that is below the tolerance and F did not
    rise at x_t, x takes both steps and the fit ends: returns F there. Else -1 (x unchanged); not tried when
    that error is not expected below the tolerance (the next step about 10 ``first``^2 long)."""
    if not 100.0 * first**3 < prob.tolerance or work.state[0] != prob.free.shape[0]:
        return -1.0
    _kinematics(rec, prob, work.x_t, work, work.trial)
    if not _terms(rec, prob, f, work.x_t, work, work.trial, False) <= cost:
        return -1.0
    n = work.state[0]
    for a in range(n):
        work.rhs[a] = -work.trial.grad[work.free_index[a]]
    cholesky_solve(work.chol, work.rhs, n)
    longest = 0.0
    for a in range(n):
        u = work.free_index[a]
        j = prob.free[u]
        moved = min(max(work.x_t[j] + work.rhs[a], prob.lower[u]), prob.upper[u]) - work.x_t[j]
        longest = max(longest, abs(moved))
    if not 10.0 * first * longest < prob.tolerance:
        return -1.0
    for a in range(n):
        u = work.free_index[a]
        j = prob.free[u]
        work.x_t[j] = min(max(work.x_t[j] + work.rhs[a], prob.lower[u]), prob.upper[u])
    return _finish(rec, prob, f, x, work)


@njit(cache=True)
def _fit(rec, prob, f, x, work, active):
    """Fit frame f from x (updated in place) over the ``active`` free coordinates; returns (cost, steps,
    status), the kinematics at the answer left in work.cur. A Newton step that is short enough (10 |dq|^2 below
    the tolerance: what quadratic convergence leaves after it) is taken without a check and ends the fit."""
    cost = _evaluate(rec, prob, f, x, work, work.cur)
    if cost < 0.0:
        return 0.0, 0, NO_MARKERS
    if not math.isfinite(cost):
        return cost, 0, FAILED
    _keep(work)
    mu = 1e-6
    for it in range(prob.max_iterations):
        if _hold(prob, x, work.cur.grad, active, work.held) == 0:
            return cost, it, CONVERGED
        longest, newton = _damped_step(prob, x, work, mu)
        if longest < 0.0:
            mu *= 10.0
            continue
        if longest < prob.tolerance or (newton and 10.0 * longest * longest < prob.tolerance):
            return _finish(rec, prob, f, x, work), it + 1, CONVERGED
        chord = _chord(rec, prob, f, x, work, cost, longest) if newton else -1.0
        if chord >= 0.0:
            return chord, it + 2, CONVERGED
        trial = _evaluate(rec, prob, f, work.x_t, work, work.trial)
        if trial <= cost:
            x[:] = work.x_t
            cost = trial
            _accept(work)
            _keep(work)
            mu = max(mu * 0.1, 1e-9)
        else:
            mu *= 10.0
            if mu > 1e12:
                return cost, it + 1, CONVERGED
    return cost, prob.max_iterations, MAX_ITERATIONS


@njit(cache=True)
def _keep(work):
    """The last FK's kinematics (at work.cur's point, just evaluated) kept for the next frame's prediction."""
    work.kept.pos[:, :] = work.cur.pos
    work.kept_axis[:, :] = work.axis
    work.kept_origin[:, :] = work.origin
    work.kept_slope[:] = work.slope


@njit(cache=True)
def _same_observations(meas_a, meas_b):
    """Whether two frames observe the same markers (the predictor needs the same W)."""
    for k in range(meas_a.shape[0]):
        if math.isfinite(meas_a[k, 0] + meas_a[k, 1] + meas_a[k, 2]) != math.isfinite(
                meas_b[k, 0] + meas_b[k, 1] + meas_b[k, 2]):
            return False
    return True


@njit(cache=True)
def _gradient_change(rec, prob, f, work, dg):
    """dg = g_f - g_(f-1) at the same q, to first order: -J^T S (m_f - m_(f-1)) - C (t_f - t_(f-1)), with the
    kinematics of the last evaluation (:func:`_keep`)."""
    meas, prev = prob.measured[f], prob.measured[f - 1]
    wtot = _observed_weight(meas, prob.marker_weight)
    dg[:] = 0.0
    if wtot > 0.0:
        res = work.res
        for k in range(meas.shape[0]):
            for a in range(3):
                d = meas[k, a] - prev[k, a]
                res[k, a] = d if math.isfinite(d) else 0.0
        _aggregates(rec, prob, meas, wtot, work.kept.pos, res, work.agg, work.body_p[0], False)
        _first_order(rec, work.op_free, work.kept_axis, work.kept_origin, work.kept_slope, work.agg, dg, -1.0)
    for c in range(prob.task_free.shape[0]):
        dg[prob.task_free[c]] -= prob.task_weight[c] * (prob.task_target[f, c] - prob.task_target[f - 1, c])


@njit(cache=True)
def _predict(rec, prob, f, x, work):
    """Frame f's start from frame f-1's answer x: -H^-1 dg (:func:`_gradient_change`) with the last factorised
    system of frame f-1, plus what this first-order step missed the frame before (``work.lag``, second order in
    the motion and smooth in time). False when it cannot (no factor, other markers observed)."""
    n = work.state[0]
    if n <= 0 or not _same_observations(prob.measured[f], prob.measured[f - 1]):
        return False
    dg = work.trial.grad  # scratch: the trial terms are rewritten by the next evaluation
    _gradient_change(rec, prob, f, work, dg)
    for a in range(n):
        work.rhs[a] = -dg[work.free_index[a]]
    cholesky_solve(work.chol, work.rhs, n)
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
    """Store frame f's answer x, its markers (work.cur.pos) and their squared errors."""
    cost, steps, status = result
    out.q[f] = x
    out.cost[f] = cost
    out.iterations[f] = steps
    out.status[f] = status
    meas = prob.measured[f]
    for k in range(meas.shape[0]):
        e = 0.0
        for a in range(3):
            out.positions[f, k, a] = work.cur.pos[k, a]
            d = work.cur.pos[k, a] - meas[k, a]
            e += d * d
        out.sq_error[f, k] = e if math.isfinite(e) else 0.0


@njit(cache=True)
def _first_frame(rec, prob, x, work, active):
    """Frame 0 from the default pose: a direct fit, and a fit after the root joint alone; the lower cost is
    kept in x (and its kinematics in work.cur)."""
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
    return _fit(rec, prob, 0, x, work, active)  # refit the direct answer: work.cur at x again (one evaluation)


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
    """Every frame of ``prob`` into ``out`` (see the module doc; out.q holds every coordinate, the dependent ones
    completed); rec: the model's kinematics record."""
    n_frames = prob.measured.shape[0]
    work = _work(rec, prob)
    active = np.ones(prob.free.shape[0], dtype=np.bool_)
    x = prob.q0.copy()
    for f in range(n_frames):
        if f == 0:
            result = _first_frame(rec, prob, x, work, active)
        else:
            x[:] = out.q[f - 1]
            predicted = prob.predict and _predict(rec, prob, f, x, work)
            if not predicted:
                _warm_start(prob, f, out, x)
            result = _fit(rec, prob, f, x, work, active)
            _carry(prob, f, x, out, work, predicted)
        _record(prob, f, x, work, result, out)
        complete_into(rec, out.q[f], out.q[f])  # the dependent coordinates too
