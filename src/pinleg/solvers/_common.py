"""Pieces the IK methods share: clipping into the limits, the planar levers of a Jacobian, finite-difference task
Hessians, bounded least squares, seeded restarts, option checks, and :class:`BatchSolver`, the base of the methods
that step N targets at once (one call per batch, not per target). The comfort costs are in :mod:`.costs`, the
planar kinematics in :mod:`pinleg.kernels.planar`, the damped least-squares step in :mod:`.lmdls`."""

from __future__ import annotations

import time
import warnings

import numpy as np

from .._checks import is_count
from ..errors import ConfigurationError, OptionError
from ..leg import Leg
from .base import Solver, Task, TrajectoryResult, check_targets

TWO_PI = 2.0 * np.pi


# ---------------------------------------------------------------------------------------------- joint space
def clip(leg: Leg, q: np.ndarray) -> np.ndarray:
    """q projected into the box [lower, upper] (eq. 2's range of motion), any leading shape."""
    return np.clip(q, leg.lower, leg.upper)


def task_hessian_dot(task, q: np.ndarray, v: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """sum_k v_k d^2 f_k / dq^2 at q, (nq, nq): central differences of the analytic (Pinocchio) Jacobian,
    column i = (J(q + h e_i) - J(q - h e_i))^T v / (2 h), symmetrised."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    nq = q.shape[0]
    steps = np.eye(nq) * h
    jp = task.jacobian(q[None, :] + steps)  # (nq, d, nq)
    jm = task.jacobian(q[None, :] - steps)
    cols = np.einsum("idj,d->ji", jp - jm, v) / (2 * h)
    return (cols + cols.T) / 2


def bounded_least_squares(task, target: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, int]:
    """The closest posture inside the limits: min ||FK(q) - target||^2 s.t. q_min <= q <= q_max by scipy's
    ``least_squares`` (trust-region reflective) with the Pinocchio Jacobian, from q0. Returns (q, nfev)."""
    leg = task.leg
    from scipy.optimize import least_squares  # here: importing scipy.optimize costs a cold `pinleg solve` ~0.4 s

    fit = least_squares(lambda q: task.fk(q) - target, clip(leg, q0), jac=lambda q: task.jacobian(q),
                        bounds=(leg.lower, leg.upper), xtol=1e-15, ftol=1e-15, gtol=1e-15, method="trf")
    return clip(leg, fit.x), int(fit.nfev)


# ---------------------------------------------------------------------------------------------- the plane
def perp(u: np.ndarray) -> np.ndarray:
    """u turned by +90 degrees in the plane: (-u_y, u_x); the derivative of R(theta) u."""
    return np.stack([-u[..., 1], u[..., 0]], axis=-1)


def planar_levers(signs: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Vectors from each joint to the tip, (N, nq, 2), read off the planar Jacobian (N, 2, nq): for a joint
    turning about s_j n (``signs`` s_j = +-1, :attr:`Leg.planar_parameters`), column j is s_j perp(r_j), so
    r_j = -s_j perp(J_j)."""
    cols = np.swapaxes(jac, 1, 2)  # (N, nq, 2)
    return -signs[None, :, None] * perp(cols)


# ---------------------------------------------------------------------------------------------- restarts
class Restarts:
    """Deterministic seeded restarts for iterative methods stepping a batch: the k-th restart of every target
    starts from the k-th of ``count`` configurations drawn uniformly inside the limits (eq. 2) with ``seed``, so a
    target gets the same restarts alone or in a batch. Keeps the best (lowest-error) posture seen per target."""

    def __init__(self, leg: Leg, q: np.ndarray, error: np.ndarray, count: int, seed: int):
        self.starts = leg.random_configurations(count, seed=seed) if count else np.empty((0, leg.nq))
        self.used = np.zeros(len(q), dtype=int)
        self.best_q, self.best_error = q.copy(), error.copy()

    def record(self, idx: np.ndarray, q: np.ndarray, error: np.ndarray) -> None:
        """Remember q (len(idx), nq) of targets idx where it beats their best error."""
        better = error < self.best_error[idx]
        self.best_q[idx[better]], self.best_error[idx[better]] = q[better], error[better]

    def take(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Of the targets idx, those with a restart left, and their new starts (consumes one restart each)."""
        left = idx[self.used[idx] < len(self.starts)]
        starts = self.starts[self.used[left]]
        self.used[left] += 1
        return left, starts


# ---------------------------------------------------------------------------------------------- options
def positive(options: dict, name: str, allow_zero: bool = False) -> float:
    """A finite option > 0 (or >= 0), as float, or an OptionError naming it."""
    try:
        value = float(options[name])
    except (TypeError, ValueError):
        raise OptionError(f"option {name!r} must be a number, got {options[name]!r}") from None
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise OptionError(f"option {name!r} must be finite and {'>=' if allow_zero else '>'} 0, got {value}")
    return value


def count(options: dict, name: str, minimum: int = 0) -> int:
    """An integer option >= minimum, or an OptionError naming it."""
    value = options[name]
    if not is_count(value, minimum):
        raise OptionError(f"option {name!r} must be an integer >= {minimum}, got {value!r}")
    return int(value)


# ---------------------------------------------------------------------------------------------- batches
class BatchSolver(Solver):
    """A solver whose core, ``_solve_batch(task, targets (N, d), q0 (N, nq))``, steps N targets at once and
    returns ``(q (N, nq), iterations (N,), reasons list, extra dict of (N,) arrays)``. One target is a batch
    of one, so the per-target and batch paths give the same answers."""

    def _solve_batch(self, task: Task, targets: np.ndarray, q0: np.ndarray):
        raise NotImplementedError

    def _solve(self, task, target, q0):
        q, iterations, reasons, extra = self._solve_batch(task, target[None, :], q0[None, :])
        return q[0], int(iterations[0]), reasons[0], {k: v[0] for k, v in extra.items()}

    def batch_start(self, q0, n: int) -> np.ndarray:
        """Starts (n, nq): q0 None -> the default start for every target; (nq,) -> the same for all; (n, nq)."""
        if q0 is None:
            return np.tile(self.default_start(), (n, 1))
        q0 = self.leg.check_q(q0, "q0")
        if q0.ndim == 1:
            q0 = np.tile(q0, (n, 1))
        elif q0.shape[0] != n:
            raise ConfigurationError(f"q0 must have shape ({self.leg.nq},) or ({n}, {self.leg.nq}), got {q0.shape}")
        if self.respects_limits and not np.all(self.leg.within_limits(q0)):
            warnings.warn("q0 is outside the joint limits: pinleg clips it into them", stacklevel=3)
            q0 = clip(self.leg, q0)
        return np.array(q0, dtype=float)

    def batch_task(self, targets) -> tuple[Task, np.ndarray]:
        targets = check_targets(targets)
        return Task(self.leg, targets.shape[1]), targets

    def solve_many(self, targets, q0=None) -> TrajectoryResult:
        """Independent targets (N, d) stepped together, each from q0 ((nq,), (N, nq) or None: the default)."""
        task, targets = self.batch_task(targets)
        q0 = self.batch_start(q0, len(targets))
        t0 = time.perf_counter()
        q, iterations, reasons, _ = self._solve_batch(task, targets, q0)
        return self.finish_many(task, targets, q, iterations, reasons, time.perf_counter() - t0)

    def finish_many(self, task, targets, q, iterations, reasons, elapsed=0.0) -> TrajectoryResult:
        """The verdict of :meth:`Solver.finish` for a batch: error from FK of q, success within tolerance (and
        inside the limits where the method claims to respect them)."""
        q = np.array(q, dtype=float)
        reasons = list(reasons)
        bad = ~np.all(np.isfinite(q), axis=1)
        if np.any(bad):
            q[bad] = clip(self.leg, np.nan_to_num(q[bad], nan=0.0))
            for i in np.flatnonzero(bad):
                reasons[i] = "diverged (non-finite step)"
        error = task.error(q, targets)
        ok = error <= self.tol
        if self.respects_limits:
            out = ok & ~self.leg.within_limits(q)
            for i in np.flatnonzero(out):
                reasons[i] = "left the joint limits"
            ok &= ~out
        for i in np.flatnonzero(~ok):
            if reasons[i] == "converged":
                reasons[i] = "stopped above tolerance"
        return TrajectoryResult(q=q, error=error, success=ok, iterations=np.asarray(iterations, dtype=int),
                                reasons=reasons, time_s=elapsed, method=self.name, setup_time_s=self.setup_time_s)

