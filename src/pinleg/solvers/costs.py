"""The comfort costs the IK methods minimise, with their derivatives: the log barrier of the joint limits and the
range-normalised squared distance to the comfort centre (eq. 3), and their sum, the posture cost of the analytical
method. Angles in rad; q of shape (..., nq)."""

from __future__ import annotations

import numpy as np

from ..analysis.comfort import barrier
from ..model.leg import Leg


def normalised_offset(leg: Leg, q: np.ndarray) -> np.ndarray:
    """2 (q - q_c) / (q_max - q_min) per joint, with q_c the comfort centre (eq. 3): 0 at the centre, about
    +-1 at the limits."""
    return 2.0 * (q - leg.comfort_centre) / (leg.upper - leg.lower)


def posture_cost(leg: Leg, q: np.ndarray) -> np.ndarray:
    """The analytical method's comfort objective, (...,) for q (..., nq):
    C(q) = b(q) + sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2,
    the log barrier b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i)) of comfort.py (+inf at or beyond a
    limit) plus the squared distance to the comfort centre (eq. 3) normalised by each joint's range."""
    q = np.asarray(q, dtype=float)
    flat = q.reshape(-1, leg.nq)
    cost = barrier(leg, flat) + np.sum(normalised_offset(leg, flat) ** 2, axis=-1)
    return cost.reshape(q.shape[:-1])


def interior(leg: Leg, q: np.ndarray, margin: float = 1e-6) -> np.ndarray:
    """q clipped ``margin`` rad inside the limits, where the log barrier is finite."""
    return np.clip(q, leg.lower + margin, leg.upper - margin)


def log_barrier(leg: Leg, q: np.ndarray) -> np.ndarray:
    """b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i)) (the paper's eq. 28, docs/paper-errata.md)."""
    return barrier(leg, q)


def log_barrier_grad(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Gradient of b: 1 / (q_max - q) - 1 / (q - q_min) per joint."""
    q = np.asarray(q, dtype=float)
    return 1.0 / (leg.upper - q) - 1.0 / (q - leg.lower)


def log_barrier_hess(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Hessian of b (diagonal): diag(1 / (q_max - q)^2 + 1 / (q - q_min)^2)."""
    q = np.asarray(q, dtype=float)
    return np.diag(1.0 / (leg.upper - q) ** 2 + 1.0 / (q - leg.lower) ** 2)


def comfort_cost(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Squared range-scaled distance to the comfort centre (eq. 3): sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2,
    (...,) for q (..., nq). Smooth and bounded on the box."""
    return np.sum(normalised_offset(leg, np.asarray(q, dtype=float)) ** 2, axis=-1)


def comfort_grad(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Gradient of :func:`comfort_cost`: 8 (q - q_c) / (q_max - q_min)^2."""
    return 8.0 * (np.asarray(q, dtype=float) - leg.comfort_centre) / (leg.upper - leg.lower) ** 2


def comfort_hess(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Hessian of :func:`comfort_cost` (constant, diagonal): diag(8 / (q_max - q_min)^2)."""
    return np.diag(8.0 / (leg.upper - leg.lower) ** 2)
