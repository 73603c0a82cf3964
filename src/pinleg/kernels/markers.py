"""The compiled marker-IK loop of a planar chain (numba): the bounded Levenberg-Marquardt of
:mod:`pinleg.solvers.markers`, frame after frame, with the kinematics of several frames written out.

The chain is a :class:`~pinleg.kernels.planar.PlanarChain` (joints 0-based, parent -1 the world): absolute angles
A_j = A_p(j) + alpha_j + s_j q_j and positions P_j = P_p(j) + R(A_p(j)) o_j. Marker i sits on joint t_i at the
offset u_i in that joint's frame (:class:`MarkerFrames`): x_i = P_t + R(A_t) u_i (t_i = -1: fixed in the world at
u_i). Column j of its Jacobian is l_ij perp(x_i - P_j), perp(v) = (-v_y, v_x), with l_ij = s_j if joint j moves
marker i, else 0.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .linalg import cholesky, cholesky_solve
from .planar import PlanarChain

#: reason codes of :func:`fit_sequence`
GRADIENT, STEP, LIMIT = 0, 1, 2
#: A frame's fit takes Gauss-Newton steps (J^T W J) until one is shorter than this (rad), then Newton steps with
#: the exact Hessian: safe descent far from the minimum (no jump into another posture's basin), quadratic
#: convergence near it, where a large residual leaves Gauss-Newton only linear.
NEWTON_BELOW = 0.01


class MarkerFrames(NamedTuple):
    """The marker frames of a planar chain: ``joint`` (M,) int, the joint each sits on (-1: the world);
    ``offset`` (M, 2) m, its position in that joint's frame (in the world for -1); ``levers`` (M, nq): s_j where
    joint j moves the frame, 0 where not."""

    joint: np.ndarray
    offset: np.ndarray
    levers: np.ndarray


@njit(cache=True)
def kinematics(chain, frames, q, pos, ang, x, jac, with_jac):
    """Marker positions into x (M, 2) m and, if ``with_jac``, Jacobians into jac (M, 2, nq) m/rad;
    pos (nq, 2) and ang (nq,) are scratch left holding P_j and A_j."""
    parents, signs, offsets, angles = chain.parents, chain.signs, chain.offsets, chain.angles
    mjoint, moffset, levers = frames.joint, frames.offset, frames.levers
    n = q.shape[0]
    for j in range(n):
        p = parents[j]
        bx, by, ba = 0.0, 0.0, 0.0
        if p >= 0:
            bx, by, ba = pos[p, 0], pos[p, 1], ang[p]
        c, s = math.cos(ba), math.sin(ba)
        pos[j, 0] = bx + c * offsets[j, 0] - s * offsets[j, 1]
        pos[j, 1] = by + s * offsets[j, 0] + c * offsets[j, 1]
        ang[j] = ba + angles[j] + signs[j] * q[j]
    for i in range(mjoint.shape[0]):
        t = mjoint[i]
        if t < 0:
            x[i, 0], x[i, 1] = moffset[i, 0], moffset[i, 1]
        else:
            c, s = math.cos(ang[t]), math.sin(ang[t])
            x[i, 0] = pos[t, 0] + c * moffset[i, 0] - s * moffset[i, 1]
            x[i, 1] = pos[t, 1] + s * moffset[i, 0] + c * moffset[i, 1]
        if with_jac:
            for j in range(n):
                jac[i, 0, j] = -levers[i, j] * (x[i, 1] - pos[j, 1])
                jac[i, 1, j] = levers[i, j] * (x[i, 0] - pos[j, 0])


@njit(cache=True)
def positions(chain, frames, q, out):
    """Marker positions into out (N, M, 2) m for configurations q (N, nq) rad."""
    n = q.shape[1]
    pos, ang = np.empty((n, 2)), np.empty(n)
    jac = np.empty((frames.joint.shape[0], 2, n))
    for f in range(q.shape[0]):
        kinematics(chain, frames, q[f], pos, ang, out[f], jac, False)


@njit(cache=True)
def _cost(x, target, sw):
    c = 0.0
    for i in range(x.shape[0]):
        dx, dy = x[i, 0] - target[i, 0], x[i, 1] - target[i, 1]
        c += sw[i] * sw[i] * (dx * dx + dy * dy)
    return c


@njit(cache=True)
def _normal_equations(frames, pos, x, jac, target, sw, g, a, h):
    """g = J_w^T r_w (nq,), a = J_w^T J_w (nq, nq) and h, the exact Hessian of C / 2: a plus the residual term
    sum_i w_i r_i . d2x_i/dq_j dq_k, where d2x_i/dq_j dq_k = -l_ij l_ik (x_i - P_max(j,k)) for a planar chain
    (parents come before their children, so the deeper of two joints that both move x_i has the larger index)."""
    n = g.shape[0]
    g[:] = 0.0
    a[:, :] = 0.0
    h[:, :] = 0.0
    for i in range(x.shape[0]):
        w2 = sw[i] * sw[i]
        r0, r1 = x[i, 0] - target[i, 0], x[i, 1] - target[i, 1]
        for j in range(n):
            g[j] += w2 * (jac[i, 0, j] * r0 + jac[i, 1, j] * r1)
            for k in range(n):
                a[j, k] += w2 * (jac[i, 0, j] * jac[i, 0, k] + jac[i, 1, j] * jac[i, 1, k])
                lever = frames.levers[i, j] * frames.levers[i, k]
                if lever != 0.0:
                    d = max(j, k)
                    h[j, k] -= w2 * lever * (r0 * (x[i, 0] - pos[d, 0]) + r1 * (x[i, 1] - pos[d, 1]))
    for j in range(n):
        for k in range(n):
            h[j, k] += a[j, k]


@njit(cache=True)
def _damped_step(h, a, g, free, lam, dq, m):
    """dq solving (H + lam diag(A)) dq = -g over the free joints (0 elsewhere), A = J^T W J; False where the
    matrix is not positive definite (H can be indefinite far from a minimum: lam then grows)."""
    n = g.shape[0]
    for j in range(n):
        for k in range(n):
            m[j, k] = h[j, k] if (free[j] and free[k]) else 0.0
        m[j, j] = h[j, j] + lam * max(a[j, j], 1e-12) if free[j] else 1.0
        dq[j] = -g[j] if free[j] else 0.0
    if not cholesky(m, n):
        return False
    cholesky_solve(m, dq, n)
    return True


@njit(cache=True)
def _free_joints(q, g, lower, upper, free):
    """Mark the joints not held at a limit by the gradient g; returns the largest |g| over them."""
    gmax = 0.0
    for j in range(q.shape[0]):
        free[j] = not ((q[j] <= lower[j] and g[j] > 0) or (q[j] >= upper[j] and g[j] < 0))
        if free[j]:
            gmax = max(gmax, abs(g[j]))
    return gmax


class FitSettings(NamedTuple):
    """The fit's constants: ``sw`` (M,) the square roots of the markers' weights, the limits ``lower``, ``upper``
    (nq,) rad, the tolerances ``gtol`` (the gradient on the free joints) and ``xtol`` (rad, the step), and
    ``max_iterations`` a frame."""

    sw: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    gtol: float
    xtol: float
    max_iterations: int


@njit(cache=True)
def _try_steps(chain, frames, target, s, q, cost, lam, system, trial):
    """Raise lam until a damped, clipped step does not raise the cost (or lam passes 1e12); returns
    (cost of q_new, lam); the cost is inf when no step could be computed. ``system`` = (h, a, g, free, dq, m): the
    step's matrix (the Hessian, or a = J^T J), the normal matrix, the gradient, the free joints, the step and its
    scratch; ``trial`` = (q_new, pos, ang, x_new, jac): the candidate and its kinematics."""
    h, a, g, free, dq, m = system
    q_new, pos, ang, x_new, jac = trial
    lower, upper = s.lower, s.upper
    cost_new = math.inf
    while True:
        if _damped_step(h, a, g, free, lam, dq, m):
            for j in range(q.shape[0]):
                q_new[j] = min(max(q[j] + dq[j], lower[j]), upper[j])
            kinematics(chain, frames, q_new, pos, ang, x_new, jac, False)
            cost_new = _cost(x_new, target, s.sw)
            if cost_new <= cost or lam > 1e12:
                return cost_new, lam
        elif lam > 1e12:
            return cost_new, lam
        lam *= 4.0


@njit(cache=True)
def _fit_frame(chain, frames, target, s, q, work):
    """Bounded LM for one frame from q (updated in place), with the :class:`FitSettings` ``s``; returns
    (iterations, reason code)."""
    pos, ang, x, jac, x_new, g, a, h, m, dq, q_new, free = work
    sw, lower, upper, gtol, xtol, max_iterations = s
    kinematics(chain, frames, q, pos, ang, x, jac, True)
    cost = _cost(x, target, sw)
    lam = 1e-3
    newton = False  # Gauss-Newton steps until a step is shorter than NEWTON_BELOW, then the exact Hessian
    for it in range(1, max_iterations + 1):
        _normal_equations(frames, pos, x, jac, target, sw, g, a, h)
        if _free_joints(q, g, lower, upper, free) < gtol:
            return it - 1, GRADIENT
        cost_new, lam = _try_steps(chain, frames, target, s, q, cost, lam, (h if newton else a, a, g, free, dq, m),
                                   (q_new, pos, ang, x_new, jac))
        if not cost_new <= cost:  # no step lowers the cost: a minimum to working precision
            return it, STEP
        step = 0.0
        for j in range(q.shape[0]):
            step = max(step, abs(q_new[j] - q[j]))
            q[j] = q_new[j]
        cost = cost_new
        lam = max(lam / 3.0, 1e-12)
        if step < xtol:
            return it, STEP
        newton = newton or step < NEWTON_BELOW
        kinematics(chain, frames, q, pos, ang, x, jac, True)
    return max_iterations, LIMIT


@njit(cache=True)
def fit_sequence(chain, frames, s, targets, q0, out):
    """Fit every frame of targets (N, M, 2) m, frame k from frame k - 1's answer (frame 0 from q0), with the
    :class:`FitSettings` ``s``; ``out`` = (q_out (N, nq), it_out (N,), code_out (N,)): the answers, iteration counts
    and reason codes."""
    q_out, it_out, code_out = out
    n, nm = q0.shape[0], frames.joint.shape[0]
    work = (np.empty((n, 2)), np.empty(n), np.empty((nm, 2)), np.empty((nm, 2, n)), np.empty((nm, 2)), np.empty(n),
            np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_))
    q = q0.copy()
    for f in range(targets.shape[0]):
        it_out[f], code_out[f] = _fit_frame(chain, frames, targets[f], s, q, work)
        q_out[f] = q


def marker_frames(chain: PlanarChain, joint: np.ndarray, offset: np.ndarray) -> MarkerFrames:
    """The :class:`MarkerFrames` of frames on joints ``joint`` (M,) (-1: the world) at ``offset`` (M, 2) m."""
    levers = np.zeros((len(joint), len(chain.signs)))
    for i, j in enumerate(joint):
        while j >= 0:
            levers[i, j] = chain.signs[j]
            j = chain.parents[j]
    return MarkerFrames(np.ascontiguousarray(joint, dtype=np.int64), np.ascontiguousarray(offset, dtype=np.float64),
                        levers)


def warmup(chain: PlanarChain, frames: MarkerFrames, lower: np.ndarray, upper: np.ndarray) -> None:
    """Compile (or load from numba's disk cache) the kernels for these types, outside any timed call."""
    nq, nm = len(chain.signs), len(frames.joint)
    q0 = np.ascontiguousarray((lower + upper) / 2, dtype=np.float64)
    s = FitSettings(np.ones(nm), np.ascontiguousarray(lower, dtype=np.float64),
                    np.ascontiguousarray(upper, dtype=np.float64), 1e-10, 1e-10, 1)
    fit_sequence(chain, frames, s, np.zeros((1, nm, 2)), q0, (np.empty((1, nq)), np.empty(1, np.int64),
                                                             np.empty(1, np.int64)))
    positions(chain, frames, q0[None], np.empty((1, nm, 2)))
