"""Pieces the IK methods share: clipping into the limits, finite-difference task
Hessians, bounded least squares and seeded restarts. :class:`~pinleg.solvers.batch.BatchSolver` is in
:mod:`.batch`, the options in :mod:`.options`, the comfort costs in :mod:`.costs`, the planar kinematics in
:mod:`pinleg.kernels.planar`, the damped least-squares step in :mod:`.lmdls`."""

from __future__ import annotations

import numpy as np

from ..model.leg import Leg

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
    from scipy.optimize import least_squares  # imported by the methods that use it, not with every solver

    leg = task.leg

    fit = least_squares(lambda q: task.fk(q) - target, clip(leg, q0), jac=lambda q: task.jacobian(q),
                        bounds=(leg.lower, leg.upper), xtol=1e-15, ftol=1e-15, gtol=1e-15, method="trf")
    return clip(leg, fit.x), int(fit.nfev)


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
