"""Levenberg-Marquardt damped least squares (paper, sec. 3.2.2, eqs. 51-54) with the joint limits respected.

Each iteration minimises ||e - J dq||^2 + dq^T D dq (eq. 51 with NOTES.md's sign: the paper prints a minus), e the
tip error and J the Pinocchio frame Jacobian's task rows (``Leg.jacobian`` in 2-D, ``Leg.jacobian3`` in 3-D):

    dq = (J^T J + D(lambda))^-1 J^T e                                                        (NOTES.md's form)

The paper's J^T (J^T J + lambda I)^-1 does not type-check for J in R^(2x3); with a scalar lambda the form above
equals J^T (J J^T + lambda I)^-1 e. The per-joint damping (eq. 54, corrected: the magnitude, and a floor > 0)

    lambda_i = mu * (a |2 (q_i - q_c,i) / (q_max,i - q_min,i)|^b + floor)

grows towards the limits (q_c the comfort centre, eq. 3); mu is an adaptive Levenberg-Marquardt factor. Around
that step pinleg adds what the paper leaves out to keep every iterate inside the limits and to converge:

- projection: joints at a limit whose step points out of the box are frozen (their rows and columns of the
  system dropped) and the step is solved again on the free joints, then clipped into [q_min, q_max];
- step acceptance: a step is taken only if it lowers the tip error; mu is multiplied by ``down`` after a taken
  step (not below ``mu_min``) and by ``up`` after a refused one;
- restarts: a target whose relative error decrease stays below 1e-3 for ``patience`` iterations, or whose
  ``max_iterations`` run out, restarts from the next of ``restarts`` configurations drawn inside the limits with
  ``seed`` (deterministic, the same for every target); the answer is the best posture over all starts.

Optional (``null_gain`` k > 0, off by default): a comfort motion in the null space of J, k (I - J^+ J) (-grad C(q))
with C the analytical method's posture cost (log barrier + range-normalised distance to the comfort centre),
normalised to at most k rad and faded by min(1, ||e|| / 1 mm); it does not move the tip to first order and keeps a
warm-started path away from the limits.

All targets of a batch are stepped together with per-target masks. :meth:`LMDLSSolver.refine_many` exposes the
batch core to the hybrid nn+lmdls method.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigurationError, OptionError
from . import register
from ._common import BatchSolver, Restarts, clip, comfort_grad, count, damping, log_barrier_grad, positive
from .base import Task, check_targets

#: Cap of the adaptive factor: keeps D finite whatever ``patience`` is.
_MU_MAX = 1e12


@register
class LMDLSSolver(BatchSolver):
    """Levenberg-Marquardt damped least squares with per-joint damping D(lambda), inside the joint limits.

    Options (defaults): ``tol`` (1e-10 m), ``max_iterations`` (100 per start), ``a`` (1e-2), ``b`` (2.0) and
    ``floor`` (1e-4) of the damping lambda_i, ``mu_min`` (1e-8), ``up`` (10) and ``down`` (0.3) of the adaptive
    factor, ``restarts`` (10), ``seed`` (0), ``patience`` (10 iterations without a 1e-3 relative decrease),
    ``null_gain`` (0: off, the paper's method; k > 0 adds a comfort motion in the null space of J of at most k
    rad per iteration, see :meth:`_null_motion`).
    ``iterations`` counts every step over all starts; ``extra["restarts"]`` the restarts used.
    """

    name = "lmdls"
    respects_limits = True
    defaults = {"tol": 1e-10, "max_iterations": 100, "a": 1e-2, "b": 2.0, "floor": 1e-4, "mu_min": 1e-8,
                "up": 10.0, "down": 0.3, "restarts": 10, "seed": 0, "patience": 10, "null_gain": 0.0}

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        o = self.options
        self.a = positive(o, "a", allow_zero=True)
        self.b = positive(o, "b", allow_zero=True)
        self.floor = positive(o, "floor")
        self.mu_min = positive(o, "mu_min")
        self.up, self.down = positive(o, "up"), positive(o, "down")
        if not (self.up > 1 and self.down < 1):
            raise OptionError(f"up must be > 1 and down < 1, got up={self.up}, down={self.down}")
        self.restarts = count(o, "restarts")
        self.seed = count(o, "seed")
        self.patience = count(o, "patience", 1)
        self.null_gain = positive(o, "null_gain", allow_zero=True)

    def refine_many(self, task: Task | None, targets, q0):
        """The batch core for other methods (the hybrid nn+lmdls): targets (N, d) from starts q0 (N, nq) (or
        (nq,)), clipped silently into the limits. ``task`` None builds it from the targets' dimension.
        Returns q (N, nq), iterations (N,), reasons (list of N str)."""
        targets = check_targets(targets)
        if task is None:
            task = Task(self.leg, targets.shape[1])
        q0 = self.leg.check_q(q0, "q0")
        q0 = clip(self.leg, np.tile(q0, (len(targets), 1)) if q0.ndim == 1 else q0)
        if q0.shape[0] != len(targets):
            raise ConfigurationError(f"q0 must have {len(targets)} rows, one per target, got {q0.shape[0]}")
        q, iterations, reasons, _ = self._solve_batch(task, targets, q0)
        return q, iterations, reasons

    def _step(self, task, q, e, mu):
        """The projected damped least-squares step for configurations q (n, nq), tip errors e (n, d) and adaptive
        factors mu (n,): the new (clipped) configurations."""
        leg = self.leg
        jac = task.jacobian(q)
        jt = np.swapaxes(jac, 1, 2)
        lam = mu[:, None] * damping(leg, q, self.a, self.b, self.floor)
        jtj = jt @ jac
        g = np.einsum("nij,nj->ni", jt, e)
        eye = np.eye(leg.nq)
        dq = np.linalg.solve(jtj + lam[:, :, None] * eye, g[..., None])[..., 0]
        blocked = ((q <= leg.lower) & (dq < 0)) | ((q >= leg.upper) & (dq > 0))
        rows = np.flatnonzero(blocked.any(axis=1))
        if rows.size:  # freeze the blocked joints: unit rows/columns, no right-hand side
            free = (~blocked[rows]).astype(float)
            mask = free[:, :, None] * free[:, None, :]
            a = (jtj[rows] + lam[rows, :, None] * eye) * mask + (1 - free)[:, :, None] * eye
            dq[rows] = np.linalg.solve(a, (g[rows] * free)[..., None])[..., 0]
        if self.null_gain > 0:
            dq += self._null_motion(jac, q, e)
        return clip(leg, q + dq)

    def _null_motion(self, jac, q, e):
        """Optional comfort motion in the null space of J (gradient projection, Liegeois 1977):
        k f (I - J^+ J) z / max(1, ||(I - J^+ J) z||) with z = -grad C(q), C = b(q) + sum_i (2 (q_i - q_c,i) /
        (q_max,i - q_min,i))^2 (posture_cost), k = null_gain and f = min(1, ||e|| / 1 mm), which fades it as the
        tip converges; it is a gradient step, at most k rad long, that vanishes at the null-space optimum."""
        leg = self.leg
        inner = np.clip(q, leg.lower + 1e-9, leg.upper - 1e-9)   # the barrier's gradient is finite inside
        z = -(log_barrier_grad(leg, inner) + comfort_grad(leg, q))
        null = np.eye(leg.nq) - np.linalg.pinv(jac) @ jac
        dn = np.einsum("nij,nj->ni", null, z)
        fade = np.minimum(1.0, np.linalg.norm(e, axis=1) / 1e-3)
        return dn * (self.null_gain * fade / np.maximum(1.0, np.linalg.norm(dn, axis=1)))[:, None]

    def _solve_batch(self, task, targets, q0):
        leg = self.leg
        n = len(q0)
        q = clip(leg, q0)
        e = targets - task.fk(q)
        err = np.linalg.norm(e, axis=1)
        mu = np.ones(n)
        iterations = np.zeros(n, dtype=int)
        local = np.zeros(n, dtype=int)
        stall = np.zeros(n, dtype=int)
        reasons = ["max_iterations reached"] * n
        restarts = Restarts(leg, q, err, self.restarts, self.seed)
        active = np.arange(n)
        while True:
            done = err[active] <= self.tol
            for i in active[done]:
                reasons[i] = "converged"
            active = active[~done]
            if not active.size:
                break
            qn = self._step(task, q[active], e[active], mu[active])
            en = targets[active] - task.fk(qn)
            errn = np.linalg.norm(en, axis=1)
            old = err[active]
            take = errn < old
            idx = active[take]
            q[idx], e[idx], err[idx] = qn[take], en[take], errn[take]
            mu[active] = np.where(take, np.maximum(mu[active] * self.down, self.mu_min),
                                  np.minimum(mu[active] * self.up, _MU_MAX))
            slow = (old - np.where(take, errn, old)) < 1e-3 * old
            stall[active] = np.where(slow, stall[active] + 1, 0)
            iterations[active] += 1
            local[active] += 1
            restarts.record(idx, qn[take], errn[take])
            stuck = active[((stall[active] >= self.patience) | (local[active] >= self.max_iterations))
                           & (err[active] > self.tol)]
            if stuck.size:
                again, starts = restarts.take(stuck)
                if again.size:
                    q[again] = starts
                    e[again] = targets[again] - task.fk(starts)
                    err[again] = np.linalg.norm(e[again], axis=1)
                    mu[again], local[again], stall[again] = 1.0, 0, 0
                    restarts.record(again, starts, err[again])
                ended = np.setdiff1d(stuck, again)
                for i in ended:
                    reasons[i] = ("max_iterations reached" if local[i] >= self.max_iterations else
                                  "stalled at a joint limit or a local minimum of the error")
                active = np.setdiff1d(active, ended)
        best = restarts.best_error < err
        q[best] = restarts.best_q[best]
        return q, iterations, reasons, {"restarts": restarts.used}
