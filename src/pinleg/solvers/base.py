"""What every IK method shares: the result types, the task (2-D sagittal or 3-D position), option checks,
and the honest final verdict (``error`` is the distance from FK of the returned q to the target)."""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigurationError, OptionError, TargetError
from ..leg import Leg, check_leg
from ..workspace import MAX_TARGET_M, check_target


@dataclass
class IKResult:
    """One IK answer. ``q`` (nq,) rad; ``success`` True when ``error`` <= the method's tolerance (and, for a
    method that claims to respect limits, q is inside them); ``iterations``; ``error``: tip distance to the
    target (m) of FK(q); ``reason``: why it stopped; ``extra``: method-specific data (e.g. a Pareto front)."""

    q: np.ndarray
    success: bool
    iterations: int
    error: float
    reason: str
    method: str = ""
    extra: dict = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(self.success)


@dataclass
class TrajectoryResult:
    """IK over N targets. ``q`` (N, nq) rad, ``error`` (N,) m, ``success`` (N,), ``iterations`` (N,),
    ``reasons`` (N,), ``time_s``: wall time of the solve loop (training and set-up excluded),
    ``setup_time_s``: solver set-up (for ``nn``: training or loading the network)."""

    q: np.ndarray
    error: np.ndarray
    success: np.ndarray
    iterations: np.ndarray
    reasons: list
    time_s: float
    method: str = ""
    setup_time_s: float = 0.0

    @property
    def rmse(self) -> float:
        return float(np.sqrt(np.mean(self.error**2)))


class Task:
    """The target space of a chain: 2-D sagittal (``dim=2``, Leg.fk/jacobian) or 3-D (Leg.position/jacobian3)."""

    def __init__(self, leg: Leg, dim: int):
        if dim == 2 and leg.plane is None:
            raise TargetError("this chain is not planar: give 3-D targets")
        self.leg, self.dim = leg, dim
        if dim == 2:
            self.fk, self.jacobian = leg.fk, leg.jacobian
        else:
            self.fk, self.jacobian = leg.position, leg.jacobian3

    def error(self, q, target) -> np.ndarray:
        return np.linalg.norm(self.fk(q) - target, axis=-1)


class Solver:
    """Base of every method. Subclasses set ``name``, ``respects_limits`` and ``defaults`` (the documented
    tolerance ``tol`` in m, iteration cap ``max_iterations`` and method options), and implement ``_solve``."""

    name = ""
    respects_limits = True
    defaults: dict = {"tol": 1e-10, "max_iterations": 100}

    def __init__(self, leg: Leg, **options):
        check_leg(leg)
        unknown = set(options) - set(self.defaults)
        if unknown:
            raise OptionError(f"unknown option(s) {sorted(unknown)} for method {self.name!r}; "
                              f"options are: {sorted(self.defaults)}")
        self.leg = leg
        self.options = {**self.defaults, **options}
        for key, value in options.items():
            check_option_type(self.name, key, value, self.defaults[key])
        self.tol = float(self.options["tol"])
        self.max_iterations = int(self.options["max_iterations"])
        if not self.tol > 0:
            raise OptionError(f"option 'tol' of method {self.name!r} must be > 0 (m), got {self.options['tol']!r}")
        if self.max_iterations < 1:
            raise OptionError(f"option 'max_iterations' of method {self.name!r} must be >= 1, "
                              f"got {self.options['max_iterations']!r}")
        if isinstance(self.options.get("seed"), numbers.Integral) and self.options["seed"] < 0:
            raise OptionError(f"option 'seed' of method {self.name!r} must be an integer >= 0, "
                              f"got {self.options['seed']!r}")
        self.setup_time_s = 0.0

    # subclasses: return (q, iterations, reason, extra)
    def _solve(self, task: Task, target: np.ndarray, q0: np.ndarray):
        raise NotImplementedError

    def default_start(self) -> np.ndarray:
        """The start used when q0 is None: the comfort centre (eq. 3)."""
        return self.leg.comfort_centre.copy()

    def check_start(self, q0) -> np.ndarray:
        if q0 is None:
            return self.default_start()
        q0 = self.leg.check_q(q0, "q0")
        if q0.ndim != 1:
            raise ConfigurationError(f"q0 must have shape ({self.leg.nq},), got {q0.shape}")
        if self.respects_limits and not self.leg.within_limits(q0):
            warnings.warn("q0 is outside the joint limits: pinleg clips it into them", stacklevel=3)
            q0 = np.clip(q0, self.leg.lower, self.leg.upper)
        return q0

    def task_for(self, target) -> tuple[Task, np.ndarray]:
        target = check_target(target)
        return Task(self.leg, target.shape[0]), target

    def solve(self, target, q0=None) -> IKResult:
        task, target = self.task_for(target)
        q0 = self.check_start(q0)
        q, iterations, reason, extra = self._solve(task, target, q0)
        return self.finish(task, target, q, iterations, reason, extra)

    def finish(self, task, target, q, iterations, reason, extra=None) -> IKResult:
        """The verdict: error from FK of q; success only within tolerance (and limits where claimed)."""
        q = np.asarray(q, dtype=float)
        if not np.all(np.isfinite(q)):  # never hand back NaN: fall back to the start's clip
            q = np.clip(np.nan_to_num(q, nan=0.0), self.leg.lower, self.leg.upper)
            reason = "diverged (non-finite step)"
        error = float(task.error(q, target))
        ok = error <= self.tol
        if ok and self.respects_limits and not self.leg.within_limits(q):
            ok, reason = False, "left the joint limits"
        if not ok and reason == "converged":
            reason = "stopped above tolerance"
        return IKResult(q=q, success=bool(ok), iterations=int(iterations), error=error, reason=reason,
                        method=self.name, extra=extra or {})

    def solve_many(self, targets, q0=None) -> list[IKResult]:
        """Independent targets (N, d), each from q0 (None: the default start). Methods that step all targets at
        once override this."""
        targets = check_targets(targets)
        if q0 is not None:  # checked (and clipped with one warning) once for all targets
            q0 = self.check_start(q0)
        return [self.solve(t, q0) for t in targets]


def check_option_type(method: str, key: str, value, default) -> None:
    """An option given to a method has the type of its default, or an :class:`OptionError` naming it: True/False
    where the default is a bool, an integer (not a bool) where it is an int, a finite real number where it is a
    float. Options whose default is None or a string are checked by their method."""
    where = f"option {key!r} of method {method!r}"
    if isinstance(default, (bool, np.bool_)):
        if not isinstance(value, (bool, np.bool_)):
            raise OptionError(f"{where} must be True or False, got {value!r}")
    elif isinstance(default, numbers.Integral):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise OptionError(f"{where} must be an integer, got {value!r}")
    elif isinstance(default, numbers.Real):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise OptionError(f"{where} must be a finite number, got {value!r}")


def check_targets(targets) -> np.ndarray:
    """Targets as a float array (N, 2) or (N, 3), N >= 1, all finite, or a :class:`TargetError`."""
    try:
        arr = np.asarray(targets, dtype=float)
    except (TypeError, ValueError):
        raise TargetError("targets must be an array of shape (N, 2) or (N, 3)") from None
    if arr.ndim != 2 or arr.shape[1] not in (2, 3) or arr.shape[0] < 1:
        raise TargetError(f"targets must have shape (N, 2) or (N, 3) with N >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        raise TargetError(f"targets have NaN or infinite values at rows {bad[:10].tolist()}")
    if np.max(np.abs(arr)) > MAX_TARGET_M:
        bad = np.flatnonzero(np.max(np.abs(arr), axis=1) > MAX_TARGET_M)
        raise TargetError(f"targets at rows {bad[:10].tolist()} have a coordinate beyond +-{MAX_TARGET_M:g} m")
    return arr
