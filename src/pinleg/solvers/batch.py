""":class:`BatchSolver`, the base of the methods that step N targets at once (one Python iteration per solver
step, not per target): its core is ``_solve_batch``, and one target is a batch of one. The calls, the start policy
and the verdict are :class:`~pinleg.solvers.base.Solver`'s."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .base import RawBatch, RawSolution, Solver, Task, as_reasons


class BatchSolver(Solver):
    """A solver whose core, ``_solve_batch(task, targets (N, d), q0 (1 or N, nq) or None) -> RawBatch``, steps N
    targets at once. One target is a batch of one, so the per-target and batch paths give the same answers."""

    progress_chunk: ClassVar[int] = 4096
    sequence_chunk: ClassVar[int | None] = 4096

    def _solve_batch(self, task: Task, targets: np.ndarray, q0: np.ndarray | None) -> RawBatch:
        raise NotImplementedError

    def _solve(self, task: Task, target: np.ndarray, q0: np.ndarray | None) -> RawSolution:
        raw = self._solve_batch(task, target[None, :], None if q0 is None else q0[None, :])
        return RawSolution(q=raw.q[0], iterations=int(raw.iterations[0]), reason=as_reasons(raw.reasons)[0],
                           extra={k: v[0] for k, v in (raw.extra or {}).items()},
                           message=raw.messages[0] if raw.messages else "")


__all__ = ["BatchSolver", "as_reasons"]
