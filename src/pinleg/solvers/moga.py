"""The multi-objective genetic algorithm (paper, sec. 3.2.4): NSGA-II on two objectives.

For a target p_d the GA minimises, over q in the joint box [q_min, q_max] (Table 2),

    F1(q) = ||FK(q) - p_d||          tip position error (m), FK of eq. 1 (2-D sagittal) or the 3-D position,
    F2(q) = b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i))    the log barrier of sec. 3.2.3 (eq. 28),

the "same objective function and constraints" as the optimisation method (sec. 4), with the target turned into an
objective. b is evaluated 1e-6 rad inside the box so that it stays finite on it. Choices the paper leaves open:

- NSGA-II (Deb et al. 2002) with SBX crossover (prob 0.9, eta 5: wider children than the usual 15, which stalled
  near 1 mm on some targets of the human model), polynomial mutation (eta 20), binary tournament on dominance and
  crowding, population ``pop_size`` = 40. 2-D targets on a serial planar chain run the compiled NSGA-II of
  :mod:`pinleg.kernels.nsga2` (the same operators as pymoo's ``NSGA2``; one target, a warm-started trajectory or
  independent targets in one compiled call); 3-D targets and other chains run
  ``pymoo.algorithms.moo.nsga2.NSGA2``.
- Initial population: uniform in the box (eq. 2) when q0 is None; around q0 (q0 itself and Gaussian draws of
  standard deviation ``sigma`` times each joint's range, clipped) when a start is given, e.g. the previous sample
  of a trajectory.
- F1 enters the GA as log(F1 + 1e-15): dominance is unchanged (a monotone map), but crowding distances, measured
  per objective, then spread the front over decades of error, so more of it lies near the target.
- An inequality constraint F1 <= ``error_cap`` (1 cm) keeps the front near the target; pymoo's constraint domination
  ranks infeasible members by violation, so far-off starts still move in.
- Stop when a front member is within ``tol`` (after at least 5 generations) or after ``max_iterations``
  generations (400).
- Answer: among the final non-dominated set, the member with the least barrier among those within ``tol``, else
  the one with the least error. ``polish=True`` (off by default) then runs a bounded least-squares fit from it; that
  step is not part of the GA and is reported in ``extra["polished"]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM

from ..analysis.comfort import barrier
from ..kernels import nsga2 as kernel
from ..kernels.ccd import serial_chain
from . import register
from ._common import bounded_least_squares
from .base import RawBatch, RawSolution, StopReason, start_rows
from .batch import BatchSolver
from .costs import interior
from .options import SolverOptions, flag, integer, real

#: Generations run at least before the stop on reaching the tolerance is checked.
MIN_GENERATIONS = kernel.MIN_GENERATIONS

#: SBX and polynomial-mutation distribution indices.
ETA_CROSSOVER, ETA_MUTATION = 5.0, 20.0


class _IKProblem(Problem):
    """Vectorised objectives of one target: the population (pop, nq) goes through one batched FK call."""

    def __init__(self, task, target, cap):
        leg = task.leg
        super().__init__(n_var=leg.nq, n_obj=2, n_ieq_constr=1, xl=leg.lower, xu=leg.upper)
        self.task, self.target, self.cap = task, target, cap

    def objectives(self, X):
        """(error (pop,) m, barrier (pop,)) of the configurations X (pop, nq)."""
        leg = self.task.leg
        return self.task.error(X, self.target), barrier(leg, interior(leg, X))

    def _evaluate(self, X, out, *args, **kwargs):
        error, bar = self.objectives(X)
        out["F"] = np.column_stack([np.log(error + 1e-15), bar])
        out["G"] = (error - self.cap)[:, None]


@dataclass(frozen=True)
class MOGAOptions(SolverOptions):
    """Options of ``moga`` (see :class:`MOGASolver`)."""

    tol: float = real(1e-4, above=0.0, unit="m", doc="success threshold and selection radius on the front")
    max_iterations: int = integer(400, minimum=1, doc="generations")
    pop_size: int = integer(40, minimum=4)
    sigma: float = real(0.005, above=0.0, doc="spread of a warm-started population, share of each joint's range")
    error_cap: float = real(0.01, above=0.0, unit="m")
    seed: int = integer(0, minimum=0)
    return_front: bool = flag(False)
    polish: bool = flag(False)


@register
class MOGASolver(BatchSolver):
    """NSGA-II over (tip error, log barrier) in the joint box; see the module docstring.

    Options: ``tol`` (m, 1e-4: success threshold and the selection radius on the front), ``max_iterations``
    (generations, 400), ``pop_size`` (40), ``sigma`` (0.005: spread of a warm-started population, as a share of
    each joint's range), ``error_cap`` (m, 0.01), ``seed`` (0: the same seed gives the same numbers),
    ``return_front`` (False: True puts the final non-dominated set in ``extra["front"]``), ``polish`` (False).
    """

    name = "moga"
    respects_limits = True
    own_default = True
    Options = MOGAOptions
    options: MOGAOptions
    _settings: kernel.GASettings                         # the box and the GA's constants, the kernels' record

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        self._chain = serial_chain(leg)       # the compiled kernel's chain, None where it does not apply
        o = self.options
        self._settings = kernel.GASettings(np.ascontiguousarray(leg.lower, dtype=float),
                                           np.ascontiguousarray(leg.upper, dtype=float), int(o.pop_size),
                                           float(o.sigma), float(o.error_cap), float(o.tol), int(o.max_iterations),
                                           float(ETA_CROSSOVER), float(ETA_MUTATION), int(o.seed))
        if self._chain is not None:            # compile or load the kernels here, never in a timed call
            self._solve_path_kernel = kernel.warmup(self._chain, self._settings)

    def _kernel(self, task) -> bool:
        return self._chain is not None and task.dim == 2

    def _reason(self, converged) -> StopReason:
        return StopReason.CONVERGED if converged else StopReason.GENERATION_CAP

    def _population(self, q0):
        leg = self.leg
        if q0 is None:
            return leg.random_configurations(self.options.pop_size, seed=self.options.seed)
        rng = np.random.default_rng(self.options.seed)
        pop = q0 + self.options.sigma * (leg.upper - leg.lower) * rng.standard_normal((self.options.pop_size, leg.nq))
        pop[0] = q0
        return np.clip(pop, leg.lower, leg.upper)

    def _solve(self, task, target, q0):
        if self._kernel(task):
            return self._solve_kernel(task, target, q0)
        leg = self.leg
        problem = _IKProblem(task, target, self.options.error_cap)
        algorithm = NSGA2(pop_size=self.options.pop_size, sampling=self._population(q0), crossover=SBX(prob=0.9, eta=5),
                          mutation=PM(eta=20), eliminate_duplicates=False)
        algorithm.setup(problem, termination=("n_gen", self.max_iterations), seed=self.options.seed, verbose=False)
        reason = StopReason.GENERATION_CAP
        while algorithm.has_next():
            algorithm.next()
            error = np.exp(algorithm.opt.get("F")[:, 0]) - 1e-15
            if algorithm.n_gen >= MIN_GENERATIONS and error.min() <= self.tol:
                reason = StopReason.CONVERGED
                break
        X = np.clip(np.asarray(algorithm.opt.get("X"), dtype=float), leg.lower, leg.upper)
        error, bar = problem.objectives(X)
        within = np.flatnonzero(error <= self.tol)
        best = within[np.argmin(bar[within])] if within.size else int(np.argmin(error))
        q = X[best]
        extra = {"generations": int(algorithm.n_gen), "evaluations": int(algorithm.evaluator.n_eval),
                 "barrier": float(bar[best]), "polished": False}
        if self.options.return_front:
            extra["front"] = {"q": X, "error": error, "barrier": bar}
        q, reason = self._polish(task, target, q, float(error[best]), reason, extra)
        return RawSolution(q, int(algorithm.n_gen), reason, extra)

    def _polish(self, task, target, q, error, reason, extra):
        """``polish=True``: bounded least squares from the GA's answer, kept when it is closer (not part of the GA)."""
        if self.options.polish:
            q_ls, _ = bounded_least_squares(task, target, q)
            if task.error(q_ls, target) < error:
                q, extra["polished"] = q_ls, True
                reason = StopReason.CONVERGED if task.error(q, target) <= self.tol else reason
        return q, reason

    # ------------------------------------------------------------------ the compiled NSGA-II (2-D, serial chain)
    def _solve_kernel(self, task, target, q0):
        pop = np.empty((self.options.pop_size, self.leg.nq))
        start = self.leg.comfort_centre if q0 is None else np.asarray(q0, dtype=float)
        best, generations, converged, error, bar, rank = kernel.solve_one(
            self._chain, self._settings, np.ascontiguousarray(target, dtype=float), np.ascontiguousarray(start),
            q0 is not None, pop)
        q = pop[best].copy()
        extra = {"generations": int(generations), "evaluations": int(generations) * self.options.pop_size,
                 "barrier": float(bar[best]), "polished": False}
        if self.options.return_front:
            front = rank == 0                  # the non-dominated feasible members of the final population
            extra["front"] = {"q": pop[front].copy(), "error": error[front], "barrier": bar[front]}
        q, reason = self._polish(task, target, q, float(error[best]), self._reason(converged), extra)
        return RawSolution(q, int(generations), reason, extra)

    def _kernel_path(self, targets, q0, sequence: bool):
        """The kernel on targets (N, 2): a trajectory (``sequence``, from q0 (1, nq) or None) or independent targets
        (q0 (N, nq) or None). Returns (q (N, nq), generations (N,), reasons)."""
        n = len(targets)
        start = np.tile(self.leg.comfort_centre, (1 if sequence else n, 1)) if q0 is None else q0
        path = kernel.new_path(targets, start, q0 is not None, sequence)
        self._solve_path_kernel(self._chain, self._settings, path)
        q, generations, converged = path.q, path.generations, path.converged
        reasons = [self._reason(c) for c in converged.tolist()]
        if self.options.polish:
            task = self.task(2)
            for i in range(n):
                q[i], reasons[i] = self._polish(task, targets[i], q[i], float(task.error(q[i], targets[i])),
                                                reasons[i], {})
        return q, generations, reasons

    def _solve_batch(self, task, targets, q0):
        q0 = None if q0 is None else start_rows(q0, len(targets))
        if self._kernel(task):
            return RawBatch(*self._kernel_path(targets, q0, sequence=False))
        out = [self._solve(task, t, None if q0 is None else q0[i]) for i, t in enumerate(targets)]
        return RawBatch(np.array([o.q for o in out]), np.array([o.iterations for o in out]), [o.reason for o in out])

    def _solve_path(self, task, targets, q0):
        """A trajectory: each sample's first population around the previous answer (the first sample's uniform in
        the box for q0 None, else around q0); with the kernel, one compiled call."""
        if self._kernel(task):
            return RawBatch(*self._kernel_path(targets, None if q0 is None else q0[None, :], sequence=True))
        return super()._solve_path(task, targets, q0)
