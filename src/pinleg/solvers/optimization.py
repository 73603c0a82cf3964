"""The optimisation method (paper, sec. 3.2.3): an interior-point solve of the constrained problem.

The paper writes the objective f(q) = |sqrt(xd^2 + yd^2) - r2| (eq. 26 in the printed order), the barrier form
B_k(q) = f(q) + b(q)/k (eq. 27) with the log barrier b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i))
(eq. 28), and the constraints x = xd, y = yd (eq. 29). With the target enforced as equality constraints
(docs/paper-errata.md), f vanishes on the whole feasible set, so on that set B_k reduces to b(q)/k and its
minimiser does not depend on k. pinleg therefore solves

    min_q  b(q)          subject to  FK(q) = target  (eq. 1; 2-D sagittal or 3-D),  q_min <= q <= q_max,

by Newton's method on its KKT conditions, an interior-point (barrier) method: every iterate stays strictly inside
the joint box, where b is finite. The redundant leg has a one-dimensional self-motion manifold through every
reachable target; b(q) picks the posture on it farthest from the limits in the barrier's sense.
``objective="comfort"`` minimises instead the squared, range-scaled distance to the comfort centre C(q) (eq. 3)
plus b(q)/k (eq. 27's barrier form, k = 10^2 ... 10^10), a smooth and bounded alternative.

2-D targets on a serial planar chain: the compiled kernel :mod:`pinleg.kernels.barrier` (Newton-KKT on the nq
angles and the two multipliers with exact second derivatives of the planar tip, a fraction-to-the-boundary rule
and a merit line search; see its docstring), one target, a warm-started trajectory or independent targets in one
compiled call; tested equal to scipy's trust-constr on the same problem. Other chains and 3-D targets:
``scipy.optimize.minimize(method="trust-constr")`` (Byrd, Hribar and Nocedal's trust-region interior point) with
the Pinocchio Jacobian, the exact gradient and (diagonal) Hessian of the objective and a central-difference
Hessian of the constraints (:func:`~pinleg.solvers._common.task_hessian_dot`); bounds kept feasible
(``keep_feasible=True``); starts moved 1e-6 rad inside the limits.

An unreachable target makes the equality constraints infeasible: when the solve ends above tolerance, a bounded
least-squares fit (:func:`~pinleg.solvers._common.bounded_least_squares`) from its answer and from seeded random
configurations looks for a feasible point to solve again from; the closest fit is the answer when none reaches the
target, reported with ``success=False`` (``extra["fallback"]`` says so).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, NonlinearConstraint, minimize

from ..kernels import barrier as kernel
from ..kernels.ccd import serial_chain
from ..kernels.planar import Path
from . import register
from ._common import bounded_least_squares, task_hessian_dot
from .base import RawBatch, RawSolution, StopReason, stack_raw, start_rows
from .batch import BatchSolver
from .costs import (
    comfort_cost,
    comfort_grad,
    comfort_hess,
    interior,
    log_barrier,
    log_barrier_grad,
    log_barrier_hess,
)
from .options import SolverOptions, choice, integer, real

_OBJECTIVES = ("barrier", "comfort")

#: The kernel's status codes as messages (the role of trust-constr's ``message``).
_MESSAGES = {kernel.CONVERGED: "KKT conditions met within gtol", kernel.MAX_ITERATIONS: "max_iterations reached",
             kernel.STALLED: "no decrease along the Newton step (a limit or an infeasible target)",
             kernel.SINGULAR: "singular KKT system (the Jacobian lost rank)"}


@dataclass(frozen=True)
class OptimizationOptions(SolverOptions):
    """Options of ``optimization`` (see :class:`OptimizationSolver`)."""

    tol: float = real(1e-9, above=0.0, unit="m")
    max_iterations: int = integer(200, minimum=1, doc="Newton iterations, or trust-constr's maxiter")
    objective: str = choice("barrier", _OBJECTIVES)
    gtol: float = real(1e-10, above=0.0, doc="stop on the Lagrangian gradient's and the constraints' norms")
    xtol: float = real(1e-12, above=0.0, unit="rad", doc="stop on the step (trust-constr: its trust radius)")
    restarts: int = integer(8, minimum=0)
    seed: int = integer(0, minimum=0)


@register
class OptimizationSolver(BatchSolver):
    """Interior-point optimisation (sec. 3.2.3): min b(q) (or the comfort distance) s.t. FK(q) = target and the
    joint limits, by the compiled Newton-KKT kernel (2-D, serial planar chains) or scipy's trust-constr.

    Options: ``tol`` (m, success threshold on the tip error, default 1e-9), ``max_iterations`` (Newton iterations,
    or trust-constr's ``maxiter``, 200), ``objective`` ("barrier" or "comfort"), ``gtol`` (the stop on the
    Lagrangian gradient's and the constraints' infinity norms) and ``xtol`` (rad: the stop on the step, or
    trust-constr's trust radius), ``restarts`` (8) and ``seed`` (0): when the first
    solve ends above tolerance, bounded least squares from the answer and from ``restarts`` seeded random
    configurations looks for a feasible point to restart from; the closest of these fits is the answer when none
    reaches the target.
    """

    name = "optimization"
    respects_limits = True
    Options = OptimizationOptions
    options: OptimizationOptions
    _settings: kernel.BarrierSettings                    # the limits, comfort centre, restarts and tolerances

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        leg, o = self.leg, self.options
        if o.objective == "barrier":
            self._f = (lambda q: float(log_barrier(leg, q)), lambda q: log_barrier_grad(leg, q),
                       lambda q: log_barrier_hess(leg, q))
        else:
            self._f = (lambda q: float(comfort_cost(leg, q)), lambda q: comfort_grad(leg, q),
                       lambda q: comfort_hess(leg, q))
        self._chain = serial_chain(leg)           # the compiled kernel's chain, None where it does not apply
        box = tuple(np.ascontiguousarray(v, dtype=float) for v in (leg.lower, leg.upper, leg.comfort_centre))
        starts = np.ascontiguousarray(leg.random_configurations(o.restarts, seed=o.seed), dtype=float)
        self._settings = kernel.BarrierSettings(*box, starts, o.objective == "comfort", int(o.max_iterations),
                                                float(o.gtol), float(o.xtol))
        if self._chain is not None:            # compile or load the kernels here, never in a timed call
            self._solve_one_kernel, self._solve_path_kernel = kernel.warmup(self._chain, self._settings)

    def _kernel(self, task) -> bool:
        return self._chain is not None and task.dim == 2

    def _minimize(self, task, target, start):
        """One interior-point solve from start: (q, iterations, message)."""
        if self._kernel(task):
            q = np.array(start, dtype=float)
            iterations, status = self._solve_one_kernel(self._chain, self._settings,
                                                        np.ascontiguousarray(target, dtype=float), q)
            return q, int(iterations), _MESSAGES[status]
        leg = self.leg
        fun, grad, hess = self._f
        con = NonlinearConstraint(task.fk, target, target, jac=task.jacobian,
                                  hess=lambda q, v: task_hessian_dot(task, q, v))
        start = interior(leg, start)
        with warnings.catch_warnings():  # "delta_grad == 0.0" and singular-Jacobian notes on infeasible targets
            warnings.simplefilter("ignore")
            res = minimize(fun, start, method="trust-constr", jac=grad, hess=hess, constraints=[con],
                           bounds=Bounds(leg.lower, leg.upper, keep_feasible=True),
                           options={"maxiter": self.max_iterations, "gtol": self.options.gtol,
                                    "xtol": self.options.xtol})
        q = np.clip(res.x, leg.lower, leg.upper) if np.all(np.isfinite(res.x)) else start
        return q, int(res.nit), str(res.message)

    def _solve(self, task, target, q0):
        leg = self.leg
        q, iterations, message = self._minimize(task, target, q0)
        error = float(task.error(q, target))
        extra = {"objective": self.options.objective, "restarts": 0, "fallback": False, "message": message}
        if error > self.tol:
            # The start's basin may hold no feasible point (a joint limit in the way): find one by bounded least
            # squares from the answer and from seeded random starts, and run the interior point again from it.
            best_q, best_e = q, error
            starts = [q] + list(leg.random_configurations(self.options.restarts, seed=self.options.seed))
            for k, start in enumerate(starts):
                q_ls, nfev = bounded_least_squares(task, target, start)
                iterations += nfev
                e_ls = float(task.error(q_ls, target))
                if e_ls <= self.tol:
                    q_ip, nit, message = self._minimize(task, target, q_ls)
                    iterations += nit
                    if task.error(q_ip, target) <= self.tol:
                        best_q, best_e, extra["message"] = q_ip, float(task.error(q_ip, target)), message
                        extra["restarts"] = k + 1
                        break
                if e_ls < best_e:
                    best_q, best_e = q_ls, e_ls
                    extra["fallback"] = True
                    extra["restarts"] = k + 1
            q, error = best_q, best_e
        extra["objective_value"] = float(self._f[0](q))
        if error <= self.tol:
            return RawSolution(q, iterations, StopReason.CONVERGED, extra)
        if extra["fallback"]:
            return RawSolution(q, iterations, StopReason.CONSTRAINTS_NOT_MET, extra)
        return RawSolution(q, iterations, StopReason.OPTIMIZER_ABOVE_TOL, extra, extra["message"])

    # ------------------------------------------------------------------ many targets
    def _kernel_path(self, task, targets, q0, warm: bool):
        """The kernel on targets (N, 2) (``warm``: a trajectory from q0 (1, nq); else target i from q0[i]); a target
        the kernel leaves above tolerance goes through :meth:`_solve` (restarts, fallback) and, on a trajectory,
        the next sample starts from that answer."""
        n = len(targets)
        q = np.empty((n, self.leg.nq))
        iterations, status = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        reasons, messages = [StopReason.CONVERGED] * n, [""] * n
        targets = np.ascontiguousarray(targets, dtype=float)
        start, done = np.ascontiguousarray(q0, dtype=float), 0
        while done < n:
            part = slice(done, n)
            path = Path(targets[part], start if warm else start[part], q[part], iterations[part],
                    status[part], warm)
            self._solve_path_kernel(self._chain, self._settings, path)
            error = task.error(q[part], targets[part])
            bad = np.flatnonzero(error > self.tol)
            if not bad.size:
                break
            i = done + int(bad[0])
            prev = (start[0] if i == 0 else q[i - 1]) if warm else start[i]
            raw = self._solve(task, targets[i], prev)
            q[i], iterations[i], reasons[i], messages[i] = raw.q, raw.iterations, raw.reason, raw.message
            done = i + 1
            if warm:
                start = q[i][None, :].copy()
        return RawBatch(q, iterations, reasons, None, messages)

    def _solve_batch(self, task, targets, q0):
        q0 = start_rows(q0, len(targets))
        if self._kernel(task):
            return self._kernel_path(task, targets, q0, warm=False)
        return stack_raw([self._solve(task, t, s) for t, s in zip(targets, q0)])

    def _solve_path(self, task, targets, q0):
        """A trajectory: each sample warm-started from the previous answer (the first from q0); with the kernel,
        one compiled call for the samples it solves."""
        if self._kernel(task):
            return self._kernel_path(task, targets, q0[None, :], warm=True)
        return super()._solve_path(task, targets, q0)

