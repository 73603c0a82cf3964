"""The Monte Carlo workspace (eq. 2) and reachability of a target."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import is_count
from ..errors import TargetError
from ..model.leg import Leg, check_leg

#: The paper's Monte Carlo sample count.
PAPER_WORKSPACE_SAMPLES = 127_282
_FLOAT64 = np.dtype(np.float64)
#: Largest target coordinate accepted (m): far beyond any chain, small enough that squared errors stay finite.
MAX_TARGET_M = 1e9


@dataclass(frozen=True)
class Workspace:
    """Samples q (N, nq) drawn by eq. 2 and their tip positions (N, 2) in the sagittal plane (m)."""

    q: np.ndarray
    points: np.ndarray
    seed: int

    def nearest(self, target) -> tuple[float, np.ndarray]:
        """Distance (m) from a 2-D target to the nearest sample, and that sample's configuration."""
        target = check_target(target, 2)
        tree = self.__dict__.get("_tree")
        if tree is None:
            from scipy.spatial import cKDTree  # here, not at import: a plain solve does not need it

            tree = cKDTree(self.points)
            object.__setattr__(self, "_tree", tree)
        d, i = tree.query(target)
        return float(d), self.q[i]


def sample_workspace(leg: Leg, n: int = PAPER_WORKSPACE_SAMPLES, seed: int = 0) -> Workspace:
    """q = q_min + rho (q_max - q_min), rho ~ U[0, 1] per joint (eq. 2), and the tip of each sample."""
    check_leg(leg)
    if not is_count(n, 1):
        raise TargetError(f"n must be a positive integer, got {n!r}")
    q = leg.random_configurations(int(n), seed=seed)
    return Workspace(q=q, points=leg.fk(q), seed=seed)


def check_target(target, dim: int | None = None) -> np.ndarray:
    """A target as a float array of shape (dim,), or a :class:`TargetError` that says what is wrong."""
    if type(target) is np.ndarray and target.dtype is _FLOAT64:   # the fast path of a loop of solves
        arr = target
    else:
        try:
            arr = np.asarray(target, dtype=float)
        except (TypeError, ValueError):
            raise TargetError(f"target must be a vector of numbers, got {target!r}") from None
    if arr.ndim != 1 or (dim is not None and arr.shape[0] != dim) or arr.shape[0] not in (2, 3):
        want = f"({dim},)" if dim else "(2,) or (3,)"
        raise TargetError(f"target must have shape {want}, got {arr.shape}")
    values = arr.tolist()
    if sum(map(abs, values)) <= MAX_TARGET_M:  # every coordinate finite and within bounds (NaN fails it): done
        return arr
    if not all(map(math.isfinite, values)):
        raise TargetError(f"target has NaN or infinite values: {arr}")
    if max(map(abs, values)) > MAX_TARGET_M:
        raise TargetError(f"target {arr} m has a coordinate beyond +-{MAX_TARGET_M:g} m: not a position a leg "
                          "can approach (its error would overflow)")
    return arr


def is_reachable(leg: Leg, target, tol: float = 1e-6) -> bool:
    """Whether a 2-D target is reachable inside the joint limits: a bounded least-squares fit from several
    starts (scipy's ``least_squares``, trust-region reflective) that reaches it within ``tol`` m."""
    from scipy.optimize import least_squares

    check_leg(leg)
    target = check_target(target, 2)
    starts = [leg.comfort_centre] + list(leg.random_configurations(16, seed=1))
    for q0 in starts:
        fit = least_squares(lambda q: leg.fk(q) - target, np.clip(q0, leg.lower, leg.upper),
                            jac=lambda q: leg.jacobian(q), bounds=(leg.lower, leg.upper), xtol=1e-15,
                            ftol=1e-15, gtol=1e-15)
        if np.linalg.norm(fit.fun) <= tol:
            return True
    return False
