""":class:`BatchSolver`, the base of the methods that step N targets at once (one Python iteration per solver
step, not per target), and the batch form of the verdict, :meth:`BatchSolver.finish_many`."""

from __future__ import annotations

import time
import warnings
from typing import ClassVar

import numpy as np

from ..errors import ConfigurationError
from .base import (
    RawBatch,
    RawSolution,
    ReasonCodes,
    Solver,
    StopReason,
    Task,
    TrajectoryResult,
    check_targets,
    failure,
)


def as_reasons(reasons) -> list:
    """``reasons`` (a sequence, or :class:`~pinleg.solvers.base.ReasonCodes`) as a new list of :class:`StopReason`
    members (their values are accepted, any other string is a ValueError); one conversion per distinct value, not
    per target."""
    if isinstance(reasons, ReasonCodes):
        return reasons.as_list()
    kinds = set(reasons)
    if all(type(k) is StopReason for k in kinds):
        return list(reasons)
    member = {k: StopReason(k) for k in kinds}
    return [member[r] for r in reasons]


class BatchSolver(Solver):
    """A solver whose core, ``_solve_batch(task, targets (N, d), q0 (N, nq)) -> RawBatch``, steps N targets at
    once. One target is a batch of one, so the per-target and batch paths give the same answers."""

    progress_chunk: ClassVar[int] = 4096
    sequence_chunk: ClassVar[int | None] = 4096

    def _solve_batch(self, task: Task, targets: np.ndarray, q0: np.ndarray) -> RawBatch:
        raise NotImplementedError

    def _solve(self, task, target, q0) -> RawSolution:
        raw = self._solve_batch(task, target[None, :], q0[None, :])
        return RawSolution(q=raw.q[0], iterations=int(raw.iterations[0]), reason=as_reasons(raw.reasons)[0],
                           extra={k: v[0] for k, v in (raw.extra or {}).items()},
                           message=raw.messages[0] if raw.messages else "")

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
            q0 = np.clip(q0, self.leg.lower, self.leg.upper)
        return np.array(q0, dtype=float)

    def batch_task(self, targets) -> tuple[Task, np.ndarray]:
        targets = check_targets(targets)
        return self.task(targets.shape[1]), targets

    def solve_many(self, targets, q0=None) -> TrajectoryResult:
        """Independent targets (N, d) stepped together, each from q0 ((nq,), (N, nq) or None: the default)."""
        task, targets = self.batch_task(targets)
        q0 = self.batch_start(q0, len(targets))
        t0 = time.perf_counter()
        raw = self._solve_batch(task, targets, q0)
        return self.finish_many(task, targets, raw, time.perf_counter() - t0)

    def finish_many(self, task: Task, targets: np.ndarray, raw: RawBatch, elapsed: float = 0.0) -> TrajectoryResult:
        """The verdict of :meth:`Solver.finish` for a batch, target by target the same: error from FK of q,
        success within tolerance (and inside the limits where the method claims to respect them), the reasons
        corrected as there (DIVERGED, LEFT_LIMITS, ABOVE_TOL, OUT_OF_REACH with its message)."""
        q = np.array(raw.q, dtype=float)
        reasons = as_reasons(raw.reasons)
        messages = list(raw.messages) if raw.messages is not None else [""] * len(q)
        fast = task.tip_errors(q, targets, self._lower_array, self._upper_array, self.options.tol,
                               self.respects_limits)
        if fast is not None and not fast[3] and not fast[4]:      # all finite and all successful: nothing to correct
            return self._result(q, fast[0], fast[2], raw, reasons, messages, elapsed)
        error, inside = self._errors_and_limits(task, q, targets, reasons, fast)
        ok = error <= self.options.tol
        if self.respects_limits and not inside.all():
            out = ok & ~inside
            for i in np.flatnonzero(out).tolist():
                reasons[i] = StopReason.LEFT_LIMITS
            ok &= inside
        self._failures(task, targets, ok, reasons, messages)
        return self._result(q, error, ok, raw, reasons, messages, elapsed)

    def _result(self, q, error, ok, raw: RawBatch, reasons: list, messages: list, elapsed: float) -> TrajectoryResult:
        return TrajectoryResult(q=q, error=error, success=ok, iterations=np.asarray(raw.iterations, dtype=int),
                                reasons=reasons, time_s=elapsed, method=self.name, setup_time_s=self.setup_time_s,
                                messages=messages)

    def _errors_and_limits(self, task: Task, q: np.ndarray, targets: np.ndarray, reasons: list, fast):
        """The tip errors (N,) m of the answers q and whether each is inside the limits (to 1e-9 rad, as
        ``Leg.within_limits``): one compiled pass on a planar chain; a non-finite q is first replaced, in place,
        by its clip into the limits (NaN as 0) and its reason set to DIVERGED. ``fast``: the compiled pass's
        numbers (:meth:`~pinleg.solvers.base.Task.tip_errors`), or None."""
        if fast is not None and not fast[3]:
            return fast[0], fast[1]
        bad = ~np.all(np.isfinite(q), axis=1)
        if np.any(bad):
            q[bad] = np.clip(np.nan_to_num(q[bad], nan=0.0), self.leg.lower, self.leg.upper)
            for i in np.flatnonzero(bad):
                reasons[i] = StopReason.DIVERGED
        inside = self.leg.within_limits(q) if self.respects_limits else np.ones(len(q), dtype=bool)
        return task.error(q, targets), inside

    @staticmethod
    def _failures(task: Task, targets: np.ndarray, ok: np.ndarray, reasons: list, messages: list) -> None:
        """:func:`~pinleg.solvers.base.failure` for every failed target, in place (the distances in one pass)."""
        if ok.all():
            return
        fail = np.flatnonzero(~ok)
        d = targets[fail] - np.asarray(task.reach.origin)
        for i, distance in zip(fail.tolist(), np.sqrt(np.einsum("ij,ij->i", d, d)).tolist()):
            reasons[i], messages[i] = failure(task.reach, distance, reasons[i], messages[i])
