"""The Moore-Penrose pseudo-inverse method (paper, sec. 3.2.2, eq. 50): Newton-Raphson on N(q) = f(q) - p_d = 0,

    q_{k+1} = q_k + J^+(q_k) (p_d - f(q_k)),    J^+ = J^T (J J^T)^-1 for a full-rank J in R^(2x3),

with J the Pinocchio frame Jacobian's task rows (``Leg.jacobian`` in 2-D, ``Leg.jacobian3`` in 3-D) and J^+ from
``numpy.linalg.pinv`` (an SVD that drops singular values below ``rcond`` times the largest, so a rank-deficient J
at the straight-knee singularity gives a finite step). As in the paper the joint limits are not enforced
(``respects_limits = False``); the step norm is capped at ``max_step`` rad so that a near-singular J cannot throw
the leg far away. All targets of a batch are stepped together, each stopping when its tip error <= ``tol``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import register
from .base import RawBatch, StopReason
from .batch import BatchSolver
from .options import SolverOptions, integer, real


@dataclass(frozen=True)
class MPPIOptions(SolverOptions):
    """Options of ``mppi``: ``tol`` (m, 1e-10), ``max_iterations`` (Newton steps, 100), ``max_step`` (rad, cap on
    ||dq||, 0.5), ``rcond`` (relative cut-off of ``numpy.linalg.pinv``, 1e-10)."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(100, minimum=1)
    max_step: float = real(0.5, above=0.0, unit="rad")
    rcond: float = real(1e-10, above=0.0)


@register
class MPPISolver(BatchSolver):
    """Newton-Raphson with the pseudo-inverse of the Jacobian (eq. 50), no joint limits, bounded step.

    Options: ``tol`` (m, default 1e-10), ``max_iterations`` (Newton steps, default 100), ``max_step`` (rad, cap on
    ||dq||, default 0.5), ``rcond`` (relative cut-off of ``numpy.linalg.pinv``, default 1e-10).
    """

    name = "mppi"
    respects_limits = False
    Options = MPPIOptions
    options: MPPIOptions

    def _solve_batch(self, task, targets, q0):
        q = q0.copy()
        n = len(q)
        iterations = np.zeros(n, dtype=int)
        reasons = [StopReason.MAX_ITERATIONS] * n
        active = np.arange(n)
        for _ in range(self.max_iterations + 1):
            e = targets[active] - task.fk(q[active])
            done = np.linalg.norm(e, axis=1) <= self.tol
            for i in active[done]:
                reasons[i] = StopReason.CONVERGED
            keep = ~done
            active, e = active[keep], e[keep]
            if active.size == 0 or np.all(iterations[active] >= self.max_iterations):
                break
            pinv = np.linalg.pinv(task.jacobian(q[active]), rcond=self.options.rcond)
            dq = np.einsum("nij,nj->ni", pinv, e)  # eq. 50
            norm = np.linalg.norm(dq, axis=1)
            stalled = norm < 1e-15  # e orthogonal to the range of J: a singular point (unreachable target)
            for i in active[stalled]:
                reasons[i] = StopReason.STALLED_SINGULAR
            active, dq, norm = active[~stalled], dq[~stalled], norm[~stalled]
            dq *= np.minimum(1.0, self.options.max_step / np.maximum(norm, 1e-300))[:, None]
            q[active] += dq
            iterations[active] += 1
        return RawBatch(q, iterations, reasons)
