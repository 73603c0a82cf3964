"""What every IK method shares: the result types, the stop reasons, the task (2-D sagittal or 3-D position), and
the honest final verdict (``error`` is the distance from FK of the returned q to the target).

The contract between a method and this module:

- a method's options are a frozen dataclass (:mod:`pinleg.solvers.options`), set as the class attribute
  ``Options``; the solver reads them as ``self.options.tol``, ``self.options.max_iterations``, ...;
- its core, ``_solve(task, target, q0) -> RawSolution``, answers one target (a :class:`RawSolution`: q, the
  iterations, a :class:`StopReason`, method data in ``extra`` and an optional ``message``);
- :meth:`Solver.finish` (one target) and :meth:`~pinleg.solvers.batch.BatchSolver.finish_many` (N targets) turn
  raw answers into results: the error from FK of q, ``success`` only within ``tol`` (and inside the limits for a
  method that claims to respect them), and the reason corrected where the answer says otherwise (non-finite q,
  out of the limits, above tolerance, a target beyond the leg's reach);
- :meth:`Solver.solve_many` and :meth:`Solver.solve_sequence` return a :class:`TrajectoryResult` for every method.

A solver keeps no state from one call to the next (everything a call needs is made in ``__init__`` or local to the
call): :func:`pinleg.solve` reuses solvers per leg, method and options.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ..analysis.workspace import MAX_TARGET_M, check_target
from ..errors import ConfigurationError, TargetError
from ..kernels.planar import Bounds, Checks, bound, planar_fk, tip_errors_into, tip_verdict_packed, verdict_constants
from ..model.leg import Leg, check_leg
from ..model.reach import Reach, chain_reach
from .options import SolverOptions, build_options


class StopReason(str, Enum):
    """Why a method stopped on a target. The values are the strings the results and files carry (a member
    compares equal to its value: ``StopReason.CONVERGED == "converged"``); details such as an unreachable
    target's distance go in the result's ``message``."""

    CONVERGED = "converged"
    OUT_OF_REACH = "out of reach"
    MAX_ITERATIONS = "max_iterations reached"
    STALLED = "stalled at a joint limit or a local minimum of the error"
    STALLED_BLOCKED = "stalled (a joint limit or a singular point blocks the descent)"
    STALLED_SINGULAR = "stalled: the error is outside the range of J (singular configuration)"
    LEFT_LIMITS = "left the joint limits"
    ABOVE_TOL = "stopped above tolerance"
    DIVERGED = "diverged (non-finite step)"
    NO_CLOSED_FORM = "no closed-form solution inside the limits"
    NO_CLOSED_FORM_THETA0 = "no closed-form solution inside the limits for this theta0"
    CLOSEST_BY_LEAST_SQUARES = "no closed-form solution inside the limits: closest posture by bounded least squares"
    CONSTRAINTS_NOT_MET = "constraints not met: closest point by bounded least squares"
    OPTIMIZER_ABOVE_TOL = "the interior point stopped above tolerance"
    GENERATION_CAP = "generation cap reached"
    NETWORK_ABOVE_TOL = "network answer above tolerance"
    FIT_CONVERGED_GRADIENT = "converged (gradient)"
    FIT_CONVERGED_STEP = "converged (step)"
    FIT_ITERATION_LIMIT = "iteration limit"

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return self.value.__format__(spec)


class TipCheck(NamedTuple):
    """The verdict's numbers of one answer: ``error`` (m) from FK of q (NaN where q has a non-finite angle) and
    ``inside`` (whether lower <= q <= upper, to 1e-9 rad)."""

    error: float
    inside: bool


class BatchCheck(NamedTuple):
    """The verdict's numbers of N answers in one compiled pass (:meth:`Task.tip_errors`): ``error`` (N,) m,
    ``inside`` (N,) bool, ``ok`` (N,) bool (error <= tol and, for a method that respects the limits, inside),
    ``non_finite`` (rows with a non-finite angle: their error NaN, not ok) and ``failed`` (answers not ok)."""

    error: np.ndarray
    inside: np.ndarray
    ok: np.ndarray
    non_finite: int
    failed: int


class RawSolution(NamedTuple):
    """A method's answer for one target, before the verdict: ``q`` (nq,) rad, ``iterations``, ``reason``,
    ``extra`` (method data, or None), ``message`` (details of the stop, or ""), ``check`` (the verdict's numbers of
    q where the method's kernel computed them with its answer, a :class:`TipCheck`, or None)."""

    q: Any
    iterations: int
    reason: StopReason
    extra: dict | None = None
    message: str = ""
    check: TipCheck | None = None


class ReasonCodes(NamedTuple):
    """N stop reasons as small integers: reason i is ``table[codes[i]]`` (``codes`` (N,) ints, ``table`` a tuple
    of :class:`StopReason`), the form a compiled kernel reports them in; :meth:`as_list` gives the list."""

    codes: Any
    table: tuple

    def as_list(self) -> list:
        """The N reasons as a list of :class:`StopReason`, in O(N) list operations plus one Python step per
        target whose reason is not the first target's."""
        codes = np.asarray(self.codes)
        if not len(codes):
            return []
        first = int(codes[0])
        out = [StopReason(self.table[first])] * len(codes)
        other = np.flatnonzero(codes != first)
        if other.size:
            members = [StopReason(r) for r in self.table]
            for i, c in zip(other.tolist(), codes[other].tolist()):
                out[i] = members[c]
        return out


class RawBatch(NamedTuple):
    """A method's answers for N targets, before the verdict: ``q`` (N, nq), ``iterations`` (N,), ``reasons``
    (N StopReasons, or their :class:`ReasonCodes`), ``extra`` (name -> (N,) arrays, or None), ``messages`` (N
    strings, or None: all "")."""

    q: Any
    iterations: Any
    reasons: list | ReasonCodes
    extra: dict | None = None
    messages: list | None = None


@dataclass
class IKResult:
    """One IK answer. ``q`` (nq,) rad; ``success`` True when ``error`` <= the method's tolerance (and, for a
    method that claims to respect limits, q is inside them); ``iterations``; ``error``: tip distance to the
    target (m) of FK(q); ``reason``: why it stopped (a :class:`StopReason`, equal to its string);
    ``extra``: method-specific data (e.g. a Pareto front); ``message``: details of the stop (for a target out of
    reach: its distance from the hip and the leg's reach), or ""."""

    q: np.ndarray
    success: bool
    iterations: int
    error: float
    reason: StopReason
    method: str = ""
    extra: dict = field(default_factory=dict)
    message: str = ""

    def __bool__(self) -> bool:
        return bool(self.success)


@dataclass
class TrajectoryResult:
    """IK over N targets. ``q`` (N, nq) rad, ``error`` (N,) m, ``success`` (N,), ``iterations`` (N,),
    ``reasons`` (N :class:`StopReason`), ``time_s``: wall time of the solve loop (training and set-up excluded),
    ``setup_time_s``: solver set-up (for ``nn``: training or loading the network), ``messages`` (N strings:
    details of each stop, "" where there are none)."""

    q: np.ndarray
    error: np.ndarray
    success: np.ndarray
    iterations: np.ndarray
    reasons: list
    time_s: float
    method: str = ""
    setup_time_s: float = 0.0
    messages: list = field(default_factory=list)

    @property
    def rmse(self) -> float:
        return float(np.sqrt(np.mean(self.error**2)))

    def __len__(self) -> int:
        return len(self.q)

    @classmethod
    def of(cls, results: list[IKResult], time_s: float = 0.0, method: str = "", setup_time_s: float = 0.0):
        """The results of N one-target solves as one TrajectoryResult."""
        return cls(q=np.array([r.q for r in results], dtype=float), error=np.array([r.error for r in results]),
                   success=np.array([r.success for r in results], dtype=bool),
                   iterations=np.array([r.iterations for r in results], dtype=int),
                   reasons=[r.reason for r in results], time_s=time_s, method=method, setup_time_s=setup_time_s,
                   messages=[r.message for r in results])

    @classmethod
    def concatenate(cls, parts: list[TrajectoryResult]) -> TrajectoryResult:
        """Consecutive parts of one run as one result (times added)."""
        first = parts[0]
        return cls(q=np.concatenate([p.q for p in parts]), error=np.concatenate([p.error for p in parts]),
                   success=np.concatenate([p.success for p in parts]),
                   iterations=np.concatenate([p.iterations for p in parts]),
                   reasons=[r for p in parts for r in p.reasons], time_s=sum(p.time_s for p in parts),
                   method=first.method, setup_time_s=first.setup_time_s,
                   messages=[m for p in parts for m in (p.messages or [""] * len(p.q))])


class Task:
    """The target space of a chain: 2-D sagittal (``dim=2``, Leg.fk/jacobian) or 3-D (Leg.position/jacobian3)."""

    def __init__(self, leg: Leg, dim: int):
        if dim == 2 and leg.plane is None:
            raise TargetError("this chain is not planar: give 3-D targets")
        self.leg, self.dim = leg, dim
        self.fk: Callable[..., np.ndarray]
        self.jacobian: Callable[..., np.ndarray]
        if dim == 2:
            self.fk, self.jacobian = leg.fk, leg.jacobian
        else:
            self.fk, self.jacobian = leg.position, leg.jacobian3
        self.reach = chain_reach(leg, dim)
        self._planar = leg.planar_chain if dim == 2 else None
        c = self._planar
        # the batch verdict's kernel, bound to the chain's record (no per-call typing of it)
        self._tip_errors = None if c is None else bound(
            tip_errors_into, c, np.zeros((1, leg.nq)), np.zeros((1, 2)),
            Bounds(np.zeros(leg.nq), np.zeros(leg.nq), 0.0, True),
            Checks(np.empty(1), np.empty(1, dtype=bool), np.empty(1, dtype=bool)))
        #: The chain as :func:`pinleg.kernels.planar.verdict_constants` packs it for the one-target verdict (None: not
        #: a planar 2-D task).
        self.verdict_constants = None if c is None else verdict_constants(c)

    def error(self, q, target) -> np.ndarray:
        """|FK(q) - target| (m): (N,) for q (N, nq) and targets (N, d), a float array () for one; the square
        root of the sum of squared components, in order (as :meth:`error_one`)."""
        d = self.fk(q) - target
        return np.sqrt(np.einsum("...i,...i->...", d, d))

    def tip_errors(self, q: np.ndarray, targets: np.ndarray, lower: np.ndarray, upper: np.ndarray, tol: float,
                   limits: bool) -> BatchCheck | None:
        """On a planar chain with 2-D targets, the verdict's numbers in one compiled pass
        (:func:`pinleg.kernels.planar.tip_errors_into`) as a :class:`BatchCheck` (``ok``: error <= tol and, where
        ``limits``, inside; rows with a non-finite angle, answers not ok). None elsewhere."""
        q = np.ascontiguousarray(q, dtype=float)
        targets = np.ascontiguousarray(targets, dtype=float)
        if self._tip_errors is None or q.shape != (len(targets), self.leg.nq) or targets.shape[1:] != (2,):
            return None
        n = len(q)
        out = Checks(np.empty(n), np.empty(n, dtype=bool), np.empty(n, dtype=bool))
        bounds = Bounds(np.ascontiguousarray(lower, dtype=float), np.ascontiguousarray(upper, dtype=float), float(tol),
                        bool(limits))
        bad, failed = self._tip_errors(self._planar, q, targets, bounds, out)
        return BatchCheck(out.error, out.inside, out.ok, bad, failed)

    def verdict_one(self, q: np.ndarray, target: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> TipCheck | None:
        """On a planar chain with a 2-D target, the verdict's numbers for one contiguous float q (nq,) in one compiled
        call (:func:`pinleg.kernels.planar.tip_verdict_packed`, the same values as :meth:`tip_errors`) as a
        :class:`TipCheck` (the error NaN where q has a non-finite angle). None elsewhere."""
        if self.verdict_constants is None:
            return None
        tx, ty = target.tolist()
        ints, floats = self.verdict_constants
        return TipCheck._make(tip_verdict_packed(ints, floats, q, tx, ty, lower, upper))   # _make: no unpacking

    def error_one(self, q: np.ndarray, target: np.ndarray) -> float:
        """|FK(q) - target| (m) for one contiguous float q (nq,) and target (d,): on a planar chain the compiled
        FK (:func:`pinleg.kernels.planar.planar_fk`, tested equal to Pinocchio to 1e-12 m), else :meth:`error`."""
        if self._planar is not None:
            x, y = planar_fk(self._planar, q).tolist()
            tx, ty = target.tolist()
            dx, dy = x - tx, y - ty
            return math.sqrt(dx * dx + dy * dy)
        return float(self.error(q, target))


class Solver:
    """Base of every method: it owns the three calls (:meth:`solve`, :meth:`solve_many`, :meth:`solve_sequence`),
    the one start policy (:meth:`check_start`) and the one verdict (:meth:`finish`, :meth:`finish_many`). A method
    sets ``name``, ``respects_limits`` and ``Options`` (a frozen :class:`~pinleg.solvers.options.SolverOptions`
    dataclass: the documented tolerance ``tol`` in m, iteration cap ``max_iterations`` and the method's options)
    and supplies its core:

    - ``_solve(task, target, q0) -> RawSolution``: one target;
    - ``_solve_batch(task, targets, q0) -> RawBatch``: N independent targets (default: ``_solve`` on each);
    - ``_solve_path(task, targets, q0) -> RawBatch``: a trajectory, each sample from the previous answer (default:
      ``_solve`` sample by sample).

    ``q0`` reaches the core checked: an (nq,) array (a batch: (1, nq) shared or (N, nq)), or None where the method
    has a default start of its own per target (``own_default`` True); else None is :meth:`default_start`.
    ``defaults`` (read-only, derived from ``Options``) maps each option to its default."""

    name: ClassVar[str] = ""
    respects_limits: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = SolverOptions
    defaults: ClassVar[MappingProxyType] = MappingProxyType(SolverOptions.defaults())
    #: True: q0 None reaches the core as None (the method starts each target its own way: a start table, a
    #: random population, no start at all); False: as :meth:`default_start`.
    own_default: ClassVar[bool] = False
    #: Targets a progress report covers at most (``solve_many`` with ``progress``), and samples of a trajectory
    #: (``solve_trajectory``; None: a method whose answer depends on the whole path reports once, at the end).
    progress_chunk: ClassVar[int] = 1
    sequence_chunk: ClassVar[int | None] = 1

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "defaults" in cls.__dict__:
            raise TypeError(f"{cls.__name__}: declare options as an Options dataclass (pinleg.solvers.options), "
                            "not a defaults dict")
        own = {"solve", "solve_many", "solve_sequence", "finish", "finish_many", "check_start"} & set(cls.__dict__)
        if own:
            raise TypeError(f"{cls.__name__}: a method supplies _solve, _solve_batch or _solve_path; the base owns "
                            f"{', '.join(sorted(own))}")
        cls.defaults = MappingProxyType(cls.Options.defaults())

    def __init__(self, leg: Leg, **options):
        check_leg(leg)
        self.leg = leg
        self.options = build_options(self.Options, self.name, options)
        self.setup_time_s = 0.0
        self._tasks: dict[int, Task] = {}
        self._lower_array, self._upper_array = leg.lower - 1e-9, leg.upper + 1e-9
        self._lower, self._upper = self._lower_array.tolist(), self._upper_array.tolist()

    @property
    def tol(self) -> float:
        """The success threshold on the tip error (m): ``options.tol``."""
        return self.options.tol

    @property
    def max_iterations(self) -> int:
        """``options.max_iterations``."""
        return self.options.max_iterations

    # ------------------------------------------------------------------ what a method supplies
    def _solve(self, task: Task, target: np.ndarray, q0: np.ndarray | None) -> RawSolution:
        raise NotImplementedError

    def _solve_batch(self, task: Task, targets: np.ndarray, q0: np.ndarray | None) -> RawBatch:
        """N independent targets: :meth:`_solve` on each (from q0's row, or its one row for all)."""
        rows = None if q0 is None else start_rows(q0, len(targets))
        return stack_raw([self._solve(task, t, None if rows is None else rows[i]) for i, t in enumerate(targets)])

    def _solve_path(self, task: Task, targets: np.ndarray, q0: np.ndarray | None) -> RawBatch:
        """A trajectory: :meth:`_solve` on each sample from the previous answer (the first from q0)."""
        out, q = [], q0
        for t in targets:
            out.append(self._solve(task, t, q))
            q = np.array(out[-1].q, dtype=float)
        return stack_raw(out)

    def default_start(self) -> np.ndarray:
        """The start used when q0 is None: the comfort centre (eq. 3)."""
        return self.leg.comfort_centre.copy()

    # ------------------------------------------------------------------ the start policy
    def check_start(self, q0, n: int | None = None) -> np.ndarray | None:
        """The one start policy. q0 None: None for a method with its own default (``own_default``), else
        :meth:`default_start` ((nq,), or (1, nq) for a batch). Else q0 as a float array, checked once: (nq,) (for a
        batch of ``n`` targets, (nq,) becomes (1, nq), or (n, nq) one per target), clipped into the limits with one
        warning for a method that respects them; any other shape or a non-finite angle, a
        :class:`ConfigurationError`."""
        if q0 is None:
            if self.own_default:
                return None
            return self.default_start() if n is None else self.default_start()[None]
        q0 = self.leg.check_q(q0, "q0")
        if n is not None and q0.ndim == 1:
            q0 = q0[None]
        if (n is None and q0.ndim != 1) or (n is not None and q0.shape[0] not in (1, n)):
            shapes = f"({self.leg.nq},)" + ("" if n is None else f" or ({n}, {self.leg.nq})")
            raise ConfigurationError(f"q0 must have shape {shapes}, got {q0.shape}")
        if self.respects_limits and not np.all(self.leg.within_limits(q0)):
            warnings.warn("q0 is outside the joint limits: pinleg clips it into them", stacklevel=3)
            q0 = np.clip(q0, self.leg.lower, self.leg.upper)
        return np.array(q0, dtype=float)

    def task(self, dim: int) -> Task:
        """The task of ``dim``-D targets on this solver's leg (made once per dimension)."""
        task = self._tasks.get(dim)
        if task is None:
            task = self._tasks[dim] = Task(self.leg, dim)
        return task

    def task_for(self, target) -> tuple[Task, np.ndarray]:
        """One target checked (:func:`~pinleg.analysis.workspace.check_target`) and its task."""
        target = check_target(target)
        return self.task(target.shape[0]), target

    # ------------------------------------------------------------------ the calls
    def solve(self, target, q0=None) -> IKResult:
        """One target (d,) (m, in R0) from q0 (None: the method's default start)."""
        task, target = self.task_for(target)
        return self.finish(task, target, self._solve(task, target, self.check_start(q0)))

    def solve_many(self, targets, q0=None) -> TrajectoryResult:
        """Independent targets (N, d), each from q0 ((nq,) for all, (N, nq) one each, or None: the method's
        default), stepped together where the method has a batch core."""
        targets = check_targets(targets)
        task = self.task(targets.shape[1])
        q0 = self.check_start(q0, len(targets))
        t0 = time.perf_counter()
        raw = self._solve_batch(task, targets, q0)
        return self.finish_many(task, targets, raw, time.perf_counter() - t0)

    def solve_sequence(self, targets, q0=None) -> TrajectoryResult:
        """Targets (N, d) in order, each from the previous answer (the first from q0, None: the default start)."""
        targets = check_targets(targets)
        task = self.task(targets.shape[1])
        q0 = self.check_start(q0)
        t0 = time.perf_counter()
        raw = self._solve_path(task, targets, q0)
        return self.finish_many(task, targets, raw, time.perf_counter() - t0)

    # ------------------------------------------------------------------ the verdict
    def finish(self, task: Task, target: np.ndarray, raw: RawSolution) -> IKResult:
        """The verdict on one raw answer: error from FK of q; success only within tolerance (and inside the limits
        where the method claims to respect them); the reason corrected where the answer contradicts it: a
        non-finite q (replaced by the start's clip: never NaN) is DIVERGED, an answer outside the limits
        LEFT_LIMITS, a "converged" above tolerance ABOVE_TOL, and any failure on a target beyond the leg's reach
        OUT_OF_REACH (the message gives the distance and the reach, then the method's own reason). ``raw.check``:
        the numbers of :meth:`Task.verdict_one` for raw.q where a method's kernel computed them with its answer."""
        q = np.ascontiguousarray(raw.q, dtype=float)
        reason = raw.reason if type(raw.reason) is StopReason else StopReason(raw.reason)
        check = raw.check or task.verdict_one(q, target, self._lower_array, self._upper_array)
        if check is None or check.error != check.error:  # not a planar 2-D task, or a non-finite q (error NaN)
            q, check, diverged = self._python_check(task, target, q)
            reason = StopReason.DIVERGED if diverged else reason
        ok = check.error <= self.options.tol
        if ok and self.respects_limits and not check.inside:
            ok, reason = False, StopReason.LEFT_LIMITS
        message = raw.message
        if not ok:
            reason, message = failure(task.reach, task.reach.distance(target), reason, message)
        return IKResult(q, ok, int(raw.iterations), check.error, reason, self.name, raw.extra or {}, message)

    def _python_check(self, task: Task, target: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, TipCheck, bool]:
        """The verdict's numbers in Python, on any task: a non-finite q replaced by its clip (NaN as 0), then the
        error by :meth:`Task.error_one` and the limits as ``Leg.within_limits``; (q, numbers, whether q was
        replaced)."""
        values = q.tolist()
        diverged = not all(map(math.isfinite, values))
        if diverged:
            q = np.clip(np.nan_to_num(q, nan=0.0), self.leg.lower, self.leg.upper)
            values = q.tolist()
        inside = all(lo <= v <= hi for lo, v, hi in zip(self._lower, values, self._upper))
        return q, TipCheck(task.error_one(q, target), inside), diverged

    def finish_many(self, task: Task, targets: np.ndarray, raw: RawBatch, elapsed: float = 0.0) -> TrajectoryResult:
        """The verdict of :meth:`finish` for a batch, target by target the same: error from FK of q, success within
        tolerance (and inside the limits where the method claims to respect them), the reasons corrected as there
        (DIVERGED, LEFT_LIMITS, ABOVE_TOL, OUT_OF_REACH with its message)."""
        q = np.array(raw.q, dtype=float)
        reasons = as_reasons(raw.reasons)
        messages = list(raw.messages) if raw.messages is not None else [""] * len(q)
        check = task.tip_errors(q, targets, self._lower_array, self._upper_array, self.options.tol,
                                self.respects_limits)
        if check is not None and not check.non_finite and not check.failed:   # nothing to correct
            return self._result(q, check.error, check.ok, raw, reasons, messages, elapsed)
        error, inside = self._errors_and_limits(task, q, targets, reasons, check)
        ok = error <= self.options.tol
        if self.respects_limits and not inside.all():
            for i in np.flatnonzero(ok & ~inside).tolist():
                reasons[i] = StopReason.LEFT_LIMITS
            ok &= inside
        _failures(task, targets, ok, reasons, messages)
        return self._result(q, error, ok, raw, reasons, messages, elapsed)

    def _result(self, q, error, ok, raw: RawBatch, reasons: list, messages: list, elapsed: float) -> TrajectoryResult:
        return TrajectoryResult(q=q, error=error, success=ok, iterations=np.asarray(raw.iterations, dtype=int),
                                reasons=reasons, time_s=elapsed, method=self.name, setup_time_s=self.setup_time_s,
                                messages=messages)

    def _errors_and_limits(self, task: Task, q: np.ndarray, targets: np.ndarray, reasons: list,
                           check: BatchCheck | None):
        """The tip errors (N,) m of the answers q and whether each is inside the limits (to 1e-9 rad, as
        ``Leg.within_limits``): the compiled pass's where it ran on finite answers; else a non-finite q is first
        replaced, in place, by its clip into the limits (NaN as 0) and its reason set to DIVERGED."""
        if check is not None and not check.non_finite:
            return check.error, check.inside
        bad = ~np.all(np.isfinite(q), axis=1)
        if np.any(bad):
            q[bad] = np.clip(np.nan_to_num(q[bad], nan=0.0), self.leg.lower, self.leg.upper)
            for i in np.flatnonzero(bad):
                reasons[i] = StopReason.DIVERGED
        inside = self.leg.within_limits(q) if self.respects_limits else np.ones(len(q), dtype=bool)
        return task.error(q, targets), inside


def _failures(task: Task, targets: np.ndarray, ok: np.ndarray, reasons: list, messages: list) -> None:
    """:func:`failure` for every failed target, in place (the distances in one pass)."""
    if ok.all():
        return
    fail = np.flatnonzero(~ok)
    d = targets[fail] - np.asarray(task.reach.origin)
    for i, distance in zip(fail.tolist(), np.sqrt(np.einsum("ij,ij->i", d, d)).tolist()):
        reasons[i], messages[i] = failure(task.reach, distance, reasons[i], messages[i])


def as_reasons(reasons) -> list:
    """``reasons`` (a sequence, or :class:`ReasonCodes`) as a new list of :class:`StopReason` members (their values
    are accepted, any other string is a ValueError); one conversion per distinct value, not per target."""
    if isinstance(reasons, ReasonCodes):
        return reasons.as_list()
    kinds = set(reasons)
    if all(type(k) is StopReason for k in kinds):
        return list(reasons)
    member = {k: StopReason(k) for k in kinds}
    return [member[r] for r in reasons]


def start_rows(q0: np.ndarray, n: int) -> np.ndarray:
    """Checked starts (1, nq) or (n, nq) as (n, nq): the one row repeated for every target."""
    return np.tile(q0, (n, 1)) if len(q0) == 1 and n != 1 else q0


def stack_raw(raws: list[RawSolution]) -> RawBatch:
    """One-target answers as a batch (their ``extra`` dropped: a batch carries per-target arrays only)."""
    return RawBatch(np.array([r.q for r in raws], dtype=float), np.array([r.iterations for r in raws], dtype=int),
                    [r.reason for r in raws], None, [r.message for r in raws])


def failure(reach: Reach, distance: float, reason: StopReason, message: str) -> tuple[StopReason, str]:
    """The reason and message of a failed target ``distance`` m from the hip: OUT_OF_REACH beyond the reach (the
    message gives the distance and the reach, then the method's own reason and message), else ABOVE_TOL for a
    "converged" that is not, else the method's own."""
    if reach.outside(distance):
        why = "; ".join(m for m in (str(reason) if reason != StopReason.CONVERGED else "", message) if m)
        return StopReason.OUT_OF_REACH, reach.message(distance) + (f" (the method: {why})" if why else "")
    if reason == StopReason.CONVERGED:
        return StopReason.ABOVE_TOL, message
    return reason, message


def check_targets(targets) -> np.ndarray:
    """Targets as a float array (N, 2) or (N, 3), N >= 1, all finite, or a :class:`TargetError`; a (2, N) or
    (3, N) array (one target per column) is refused with the advice to pass its transpose."""
    try:
        arr = np.asarray(targets, dtype=float)
    except (TypeError, ValueError):
        raise TargetError("targets must be an array of shape (N, 2) or (N, 3)") from None
    if arr.ndim == 2 and arr.shape[0] in (2, 3) and arr.shape[1] not in (2, 3):
        raise TargetError(f"targets must have shape (N, 2) or (N, 3), got {arr.shape}: one target per column? "
                          f"give targets.T, of shape {arr.shape[::-1]}")
    if arr.ndim != 2 or arr.shape[1] not in (2, 3) or arr.shape[0] < 1:
        raise TargetError(f"targets must have shape (N, 2) or (N, 3) with N >= 1, got {arr.shape}")
    if -MAX_TARGET_M <= arr.min() and arr.max() <= MAX_TARGET_M:   # two passes; NaN fails both comparisons
        return arr
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        raise TargetError(f"targets have NaN or infinite values at rows {bad[:10].tolist()}")
    if np.max(np.abs(arr)) > MAX_TARGET_M:
        bad = np.flatnonzero(np.max(np.abs(arr), axis=1) > MAX_TARGET_M)
        raise TargetError(f"targets at rows {bad[:10].tolist()} have a coordinate beyond +-{MAX_TARGET_M:g} m")
    return arr

