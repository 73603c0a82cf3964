"""The optimisation method (paper, sec. 3.2.3): an interior-point solve of the constrained problem.

The paper writes the objective f(q) = |sqrt(xd^2 + yd^2) - r2| (eq. 26 in the printed order), the barrier form
B_k(q) = f(q) + b(q)/k (eq. 27) with the log barrier b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i))
(eq. 28), and the constraints x = xd, y = yd (eq. 29). With the target enforced as equality constraints
(docs/paper-errata.md), f vanishes on the whole feasible set, so on that set B_k reduces to b(q)/k and its
minimiser does not depend on k. pinleg therefore solves

    min_q  b(q)          subject to  FK(q) = target  (eq. 1; 2-D sagittal or 3-D),  q_min <= q <= q_max,

with scipy's ``minimize(method="trust-constr")``, whose inequality/bound handling is itself an interior-point
(barrier) method (Byrd, Hribar and Nocedal's trust-region interior point). The redundant leg has a one-dimensional
self-motion manifold through every reachable target; b(q) picks the posture on it farthest from the limits in the
barrier's sense. ``objective="comfort"`` uses instead the squared, range-scaled distance to the comfort centre
(eq. 3), a smooth and bounded alternative.

Derivatives: the constraint Jacobian is the Pinocchio frame Jacobian (``Leg.jacobian`` / ``jacobian3``), the
objective's gradient and (diagonal) Hessian are exact, and the constraints' Hessian is a central difference of the
analytic Jacobian (:func:`~pinleg.solvers._common.task_hessian_dot`), which cut the iterations from ~55 (BFGS
updates) to ~13 per trajectory sample. Bounds are kept feasible throughout (``keep_feasible=True``) so the barrier
stays finite; starts are moved 1e-6 rad inside the limits.

An unreachable target makes the equality constraints infeasible: when trust-constr ends above tolerance, a bounded
least-squares fit (:func:`~pinleg.solvers._common.bounded_least_squares`) from its answer gives the closest
reachable posture, reported with ``success=False`` (``extra["fallback"]`` says so).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, NonlinearConstraint, minimize

from . import register
from ._common import (
    bounded_least_squares,
    comfort_cost,
    comfort_grad,
    comfort_hess,
    interior,
    log_barrier,
    log_barrier_grad,
    log_barrier_hess,
    task_hessian_dot,
)
from .base import RawSolution, Solver, StopReason
from .options import SolverOptions, choice, integer, real

_OBJECTIVES = ("barrier", "comfort")


@dataclass(frozen=True)
class OptimizationOptions(SolverOptions):
    """Options of ``optimization`` (see :class:`OptimizationSolver`)."""

    tol: float = real(1e-9, above=0.0, unit="m")
    max_iterations: int = integer(200, minimum=1, doc="trust-constr's maxiter")
    objective: str = choice("barrier", _OBJECTIVES)
    gtol: float = real(1e-10, above=0.0, doc="trust-constr's tolerance on the Lagrangian gradient")
    xtol: float = real(1e-12, above=0.0, doc="trust-constr's tolerance on the trust radius")
    restarts: int = integer(8, minimum=0)
    seed: int = integer(0, minimum=0)


@register
class OptimizationSolver(Solver):
    """Interior-point optimisation (sec. 3.2.3): min b(q) (or the comfort distance) s.t. FK(q) = target and the
    joint limits, by ``scipy.optimize.minimize(method="trust-constr")``.

    Options: ``tol`` (m, success threshold on the tip error, default 1e-9), ``max_iterations`` (trust-constr's
    ``maxiter``, 200), ``objective`` ("barrier" or "comfort"), ``gtol`` and ``xtol`` (trust-constr's stopping
    tolerances on the Lagrangian gradient and the trust radius), ``restarts`` (8) and ``seed`` (0): when the first
    solve ends above tolerance, bounded least squares from the answer and from ``restarts`` seeded random
    configurations looks for a feasible point to restart from; the closest of these fits is the answer when none
    reaches the target.
    """

    name = "optimization"
    respects_limits = True
    Options = OptimizationOptions
    options: OptimizationOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        leg = self.leg
        if self.options.objective == "barrier":
            self._f = (lambda q: float(log_barrier(leg, q)), lambda q: log_barrier_grad(leg, q),
                       lambda q: log_barrier_hess(leg, q))
        else:
            self._f = (lambda q: float(comfort_cost(leg, q)), lambda q: comfort_grad(leg, q),
                       lambda q: comfort_hess(leg, q))

    def _minimize(self, task, target, start):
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
        return RawSolution(q, iterations, StopReason.OPTIMIZER_ABOVE_TOL, extra, f"trust-constr: {extra['message']}")
