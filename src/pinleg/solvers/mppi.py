"""The Moore-Penrose pseudo-inverse method (paper, sec. 3.2.2, eq. 50): Newton-Raphson on N(q) = f(q) - p_d = 0,

    q_{k+1} = q_k + J^+(q_k) (p_d - f(q_k)),    J^+ = J^T (J J^T)^-1 for a full-rank J in R^(2x3),

with J the Pinocchio frame Jacobian's task rows (``Leg.jacobian`` in 2-D, ``Leg.jacobian3`` in 3-D) and J^+ from
``numpy.linalg.pinv`` (an SVD that drops singular values below ``rcond`` times the largest, so a rank-deficient J
at the straight-knee singularity gives a finite step). As in the paper the joint limits are not enforced
(``respects_limits = False``); the step norm is capped at ``max_step`` rad so that a near-singular J cannot throw
the leg far away.

2-D targets on a serial planar chain run in the compiled kernel :mod:`pinleg.kernels.mppi` (one target, a
warm-started trajectory or independent targets, each one compiled call; the pseudo-inverse from a pivoted
Gram-Schmidt factorisation of J with pinv's cut-off, tested equal to ``numpy.linalg.pinv``). Elsewhere all targets
of a batch are stepped together with numpy, each stopping when its tip error <= ``tol``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels import ccd as chain_kernel
from ..kernels import mppi as kernel
from . import register
from .base import RawBatch, RawSolution, StopReason, start_rows
from .batch import BatchSolver
from .options import SolverOptions, integer, real

#: The kernel's status codes as reasons.
_REASONS = {kernel.CONVERGED: StopReason.CONVERGED, kernel.MAX_ITERATIONS: StopReason.MAX_ITERATIONS,
            kernel.STALLED: StopReason.STALLED_SINGULAR}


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
    _scalars: tuple[float, int, float, float]            # tol [m], max steps, max_step [rad], rcond

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        self._chain = chain_kernel.serial_chain(leg)   # None where the kernel does not apply
        self._chain_fields = None if self._chain is None else tuple(self._chain)   # the one-target call's form
        self._scalars = (self.tol, self.max_iterations, self.options.max_step, self.options.rcond)
        self._settings = kernel.MPPISettings(float(self.tol), int(self.max_iterations), float(self.options.max_step),
                                             float(self.options.rcond))
        if self._chain is not None:            # compile or load the kernels here, never in a timed call
            self._solve_path_kernel = kernel.warmup(self._chain, self._settings)

    # ------------------------------------------------------------------ the compiled kernel (2-D, serial chain)
    def _kernel_path(self, targets: np.ndarray, q0: np.ndarray, warm: bool):
        """The kernel on targets (N, 2): a trajectory (``warm``, q0 (1, nq)) or independent targets (q0 (N, nq)).
        Returns (q (N, nq), iterations (N,), reasons)."""
        path = kernel.new_path(targets, q0, warm)
        self._solve_path_kernel(self._chain, self._settings, path)
        return path.q, path.iterations, [_REASONS[c] for c in path.status.tolist()]

    def _solve(self, task, target, q0):
        if self._chain is None or task.dim != 2:
            return super()._solve(task, target, q0)
        q = np.array(q0, dtype=float)
        iterations, status = kernel.solve_one_fields(self._chain_fields, np.ascontiguousarray(target), q,
                                                     *self._scalars)
        return RawSolution(q, iterations, _REASONS[status])

    def _solve_path(self, task, targets, q0):
        """A trajectory: each sample warm-started from the previous answer (the first from q0); with the kernel,
        the whole sequence is one compiled call."""
        if self._chain is None or task.dim != 2:
            return super()._solve_path(task, targets, q0)   # 3-D targets or a chain the kernel does not take
        return RawBatch(*self._kernel_path(targets, q0[None, :], warm=True))

    def _solve_batch(self, task, targets, q0):
        q0 = start_rows(q0, len(targets))
        if self._chain is not None and task.dim == 2:
            return RawBatch(*self._kernel_path(targets, q0, warm=False))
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
