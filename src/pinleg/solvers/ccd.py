"""Cyclic coordinate descent (paper, sec. 3.2.1).

One iteration is a sweep from the joint nearest the tip (the ankle) back to the root (the hip). Joint j is turned by
the angle that aligns the vector from the joint to the tip, r_j = e - p_j, with the vector from the joint to the
target, w_j = t - p_j = r_j + (t - e), and the result is clipped into [q_min,j, q_max,j]:

- in the sagittal plane (2-D task): dq_j = s_j atan2(r_j x w_j, r_j . w_j), s_j the sign of the joint axis along
  the plane normal. r_j is read off the planar Pinocchio Jacobian (column j = s_j perp(r_j));
- in 3-D (any chain): with a_j the joint's world axis (angular rows of ``pin.computeFrameJacobian``,
  LOCAL_WORLD_ALIGNED), r and w are projected on the plane normal to a_j, r_perp = -a_j x J_j (J_j the linear
  column, a_j x r_j) and w_perp = r_perp + (t - e) - a_j (a_j . (t - e)); dq_j = atan2(a_j . (r_perp x w_perp),
  r_perp . w_perp). A prismatic joint moves by u_j . (t - e) along its axis u_j.

Each turn minimises the tip distance over that one joint (the rotation of r_perp onto the direction of w_perp), so
the error never increases; the iteration stops when the tip error <= ``tol`` or after ``max_iterations`` sweeps,
or when a sweep improves it by less than ``stall`` m (a limit or a singular point blocks it: with the knee straight
and pointing at a nearer target every turn is zero). A stalled target restarts from seeded random configurations
inside the limits (``restarts``); the answer is the best posture found.

2-D targets on a serial planar chain run in the compiled kernel :mod:`pinleg.kernels.ccd` (one target, a
warm-started trajectory or independent targets, each a loop in compiled code): the levers come from the planar
kinematics of the model's joint placements and are carried from turn to turn (and sweep to sweep, recomputed every
25 sweeps) by the planar rotations, so a sweep costs no kinematics call. Other chains and 3-D targets sweep all
targets of a batch together with numpy (2-D: the same lever updates on a planar Jacobian; 3-D: Pinocchio).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kernels import ccd as kernel
from . import register
from ._common import Restarts
from .base import RawBatch, RawSolution, StopReason, start_rows
from .batch import BatchSolver
from .options import SolverOptions, integer, real

#: Sweeps between two fresh planar Jacobians (the levers are carried by exact rotations in between).
_REFRESH = kernel.REFRESH

#: The kernel's status codes as reasons.
_REASONS = {kernel.CONVERGED: StopReason.CONVERGED, kernel.MAX_ITERATIONS: StopReason.MAX_ITERATIONS,
            kernel.STALLED: StopReason.STALLED_BLOCKED}


def perp(u: np.ndarray) -> np.ndarray:
    """u turned by +90 degrees in the plane: (-u_y, u_x); the derivative of R(theta) u."""
    return np.stack([-u[..., 1], u[..., 0]], axis=-1)


def planar_levers(signs: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Vectors from each joint to the tip, (N, nq, 2), read off the planar Jacobian (N, 2, nq): for a joint
    turning about s_j n (``signs`` s_j = +-1, :attr:`Leg.planar_parameters`), column j is s_j perp(r_j), so
    r_j = -s_j perp(J_j)."""
    cols = np.swapaxes(jac, 1, 2)  # (N, nq, 2)
    return -signs[None, :, None] * perp(cols)



@dataclass(frozen=True)
class CCDOptions(SolverOptions):
    """Options of ``ccd`` (see :class:`CCDSolver`)."""

    tol: float = real(1e-9, above=0.0, unit="m")
    max_iterations: int = integer(5000, minimum=1, doc="sweeps over all joints per start")
    stall: float = real(1e-15, at_least=0.0, unit="m", doc="a sweep improving the error by less ends the start")
    restarts: int = integer(5, minimum=0)
    seed: int = integer(0, minimum=0)
    restart_above: float = real(1e-4, at_least=0.0, unit="m")


@register
class CCDSolver(BatchSolver):
    """Cyclic coordinate descent, ankle to hip, clipped to the joint limits.

    Options: ``tol`` (m, default 1e-9), ``max_iterations`` (sweeps over all joints per start, default 5000),
    ``stall`` (m: a sweep that improves the error by less than this ends the start, default 1e-15),
    ``restarts`` (deterministic restarts from ``seed``-drawn in-limit configurations after a stall, or when the
    sweeps run out with the error still above ``restart_above`` m (default 1e-4), default 5; 0 is the plain
    method). The answer is the best posture over all starts; ``iterations`` counts all sweeps.
    """

    name = "ccd"
    respects_limits = True
    Options = CCDOptions
    options: CCDOptions
    _limits: tuple[np.ndarray, np.ndarray]               # (nq,) lower and upper joint limits [rad]
    _scalars: tuple[float, int, float, float]            # tol [m], max sweeps, stall [m], restart_above [m]

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        p = leg.planar_parameters
        if p is not None:
            self._root = p["offsets"][0]       # the first joint's position in the plane (its parent is fixed)
            self._signs = p["signs"]
        self._chain = kernel.serial_chain(leg)   # the compiled kernel's chain, None where it does not apply
        self._chain_fields = None if self._chain is None else tuple(self._chain)   # the one-target call's form
        o = self.options
        self._starts = leg.random_configurations(o.restarts, seed=o.seed)   # the k-th restart of every target
        self._limits = (np.ascontiguousarray(leg.lower, dtype=float), np.ascontiguousarray(leg.upper, dtype=float))
        self._scalars = (o.tol, o.max_iterations, o.stall, o.restart_above)
        self._settings = kernel.CCDSettings(*self._limits, np.ascontiguousarray(self._starts, dtype=float),
                                            float(o.tol), int(o.max_iterations), float(o.stall),
                                            float(o.restart_above))
        if self._chain is not None:            # compile or load the kernels here, never in a timed call
            self._solve_path_kernel = kernel.warmup(self._chain, self._settings)

    # ------------------------------------------------------------------ the compiled kernel (2-D, serial chain)
    def _kernel_path(self, targets: np.ndarray, q0: np.ndarray, warm: bool):
        """The kernel on targets (N, 2): a trajectory (``warm``, q0 (1, nq)) or independent targets (q0 (N, nq)).
        Returns (q (N, nq), iterations (N,), reasons, restarts used (N,))."""
        path = kernel.new_path(targets, q0, warm)
        self._solve_path_kernel(self._chain, self._settings, path)
        return path.q, path.iterations, [_REASONS[c] for c in path.status.tolist()], path.used

    def _solve(self, task, target, q0):
        if self._chain is None or task.dim != 2:
            return super()._solve(task, target, q0)
        q = np.array(q0, dtype=float)
        iterations, status, used = kernel.solve_one_fields(self._chain_fields, *self._limits,
                                                           np.ascontiguousarray(target), q, self._starts,
                                                           *self._scalars)
        return RawSolution(q, iterations, _REASONS[status], {"restarts": used})

    def _solve_path(self, task, targets, q0):
        """A trajectory: each sample warm-started from the previous answer (the first from q0); with the kernel,
        the whole sequence is one compiled call."""
        if self._chain is None or task.dim != 2:
            return super()._solve_path(task, targets, q0)   # 3-D targets or a chain the kernel does not take
        q, iterations, reasons, _ = self._kernel_path(targets, q0[None, :], warm=True)
        return RawBatch(q, iterations, reasons)

    def _levers(self, task, q, targets):
        """Planar levers r_j = tip - p_j (n, nq, 2) from one Jacobian, and d = target - tip (n, 2), the tip being
        the first joint's fixed position plus r_1."""
        r = planar_levers(self._signs, task.jacobian(q))
        return r, targets - (self._root + r[:, 0])

    def _sweep2(self, q, r, d):
        """One planar sweep, ankle back to hip, of q (n, nq); q, the levers r and d = target - tip are updated in
        place (turning joint j by alpha moves the tip by R(alpha) r_j - r_j, which shifts the levers of joints
        nearer the root, and turns the levers of the joints beyond j by alpha). Returns the tip errors."""
        leg = self.leg
        rx, ry, dx, dy = r[..., 0], r[..., 1], d[:, 0], d[:, 1]   # components: fewer numpy calls per turn
        for j in reversed(range(leg.nq)):
            x, y = rx[:, j].copy(), ry[:, j].copy()
            wx, wy = x + dx, y + dy
            turn = self._signs[j] * np.arctan2(x * wy - y * wx, x * wx + y * wy)
            turn[(x == 0) & (y == 0)] = 0.0       # the tip on the joint's axis: no turn moves it
            new = np.minimum(np.maximum(q[:, j] + turn, leg.lower[j]), leg.upper[j])
            alpha = self._signs[j] * (new - q[:, j])
            q[:, j] = new
            c, sn = np.cos(alpha), np.sin(alpha)
            sx, sy = (c - 1) * x - sn * y, sn * x + (c - 1) * y      # R(alpha) r_j - r_j
            rx[:, :j + 1] += sx[:, None]
            ry[:, :j + 1] += sy[:, None]
            if j + 1 < leg.nq:
                bx, by = rx[:, j + 1:].copy(), ry[:, j + 1:]
                rx[:, j + 1:] = c[:, None] * bx - sn[:, None] * by
                ry[:, j + 1:] = sn[:, None] * bx + c[:, None] * by
            dx -= sx
            dy -= sy
        return np.hypot(dx, dy)

    def _sweep3(self, task, q, targets):
        """One 3-D sweep, ankle back to hip, of q (n, nq) (in place); returns the tip errors."""
        leg = self.leg
        for j in reversed(range(leg.nq)):
            q[:, j] = np.clip(q[:, j] + self._turn3(task, q, targets, j), leg.lower[j], leg.upper[j])
        return task.error(q, targets)

    def _turn3(self, task, q, targets, j):
        """The CCD move of joint j in 3-D for configurations q (n, nq) towards targets (n, 3)."""
        leg = self.leg
        d = targets - task.fk(q)
        jac = np.array([pin.computeFrameJacobian(leg.model, leg.data, qi, leg.tip_id, pin.LOCAL_WORLD_ALIGNED)[:, j]
                        for qi in q])                                    # (n, 6)
        lin, axis = jac[:, :3], jac[:, 3:]
        prismatic = np.linalg.norm(axis, axis=1) < 1e-12
        r = -np.cross(axis, lin)
        w = r + d - axis * np.sum(axis * d, axis=1, keepdims=True)
        angle = np.arctan2(np.sum(axis * np.cross(r, w), axis=1), np.sum(r * w, axis=1))
        return np.where(prismatic, np.sum(lin * d, axis=1), angle)

    def _solve_batch(self, task, targets, q0):
        q0 = start_rows(q0, len(targets))
        if self._chain is not None and task.dim == 2:
            q, iterations, reasons, used = self._kernel_path(targets, q0, warm=False)
            return RawBatch(q, iterations, reasons, {"restarts": used})
        return self._numpy_batch(task, targets, q0)

    def _numpy_batch(self, task, targets, q0):
        """All targets (n, d) from q0 (n, nq) by numpy sweeps of the still active ones, with restarts."""
        leg = self.leg
        q = np.clip(q0, leg.lower, leg.upper)
        n = len(q)
        iterations = np.zeros(n, dtype=int)   # sweeps over all starts
        local = np.zeros(n, dtype=int)        # sweeps since the last (re)start
        reasons = [StopReason.MAX_ITERATIONS] * n
        error = task.error(q, targets)
        restarts = Restarts(leg, q, error, self.options.restarts, self.options.seed)
        levers = self._levers(task, q, targets) if task.dim == 2 else None   # (levers, gap), carried in 2-D
        active = np.arange(n)
        sweep = 0
        while active.size:
            done = error[active] <= self.tol
            for i in active[done]:
                reasons[i] = StopReason.CONVERGED
            active = active[~done]
            if not active.size:
                break
            qa = q[active]
            new = self._sweep_active(task, qa, targets, active, levers, sweep)
            sweep += 1
            stalled = (error[active] - new < self.options.stall) & (new > self.tol)
            q[active], error[active] = qa, new
            iterations[active] += 1
            local[active] += 1
            restarts.record(active, qa, new)
            ended = self._end_or_restart(task, targets, active, new, stalled, (q, error, local), levers, restarts)
            if ended.size:
                for i in ended:
                    reasons[i] = (StopReason.MAX_ITERATIONS if local[i] >= self.max_iterations else
                                  StopReason.STALLED_BLOCKED)
                active = np.setdiff1d(active, ended)
        best = restarts.best_error < error
        q[best] = restarts.best_q[best]
        extra = {"restarts": restarts.used}
        return RawBatch(q, iterations, reasons, extra)

    def _sweep_active(self, task, qa, targets, active, levers, sweep):
        """One sweep of the active configurations qa (in place); returns their tip errors. In 2-D the carried
        (levers, gap) of the active rows are updated, and refreshed from a Jacobian every ``_REFRESH`` sweeps
        against drift."""
        if levers is None:
            return self._sweep3(task, qa, targets[active])
        lever, gap = levers
        if sweep and sweep % _REFRESH == 0:
            lever[active], gap[active] = self._levers(task, qa, targets[active])
        ra, da = lever[active], gap[active]
        new = self._sweep2(qa, ra, da)
        lever[active], gap[active] = ra, da
        return new

    def _end_or_restart(self, task, targets, active, new, stalled, state, levers, restarts):
        """The active targets whose start ends after this sweep (errors ``new``): a stalled one, or one whose
        sweeps ran out far off (> restart_above), restarts while restarts remain (its row of the state (q, error,
        local sweeps) and levers reset); one whose sweeps ran out close to its target keeps its posture (a restart
        would jump away on a warm-started trajectory). Returns the indices that end for good."""
        q, error, local = state
        out = (local[active] >= self.max_iterations) & (new > self.tol) & ~stalled
        capped = active[out & (new <= self.options.restart_above)]
        stuck = active[stalled | (out & (new > self.options.restart_above))]
        if not (capped.size or stuck.size):
            return capped
        again, starts = restarts.take(stuck)
        if again.size:
            q[again], error[again], local[again] = starts, task.error(starts, targets[again]), 0
            if levers is not None:
                levers[0][again], levers[1][again] = self._levers(task, starts, targets[again])
        return np.union1d(np.setdiff1d(stuck, again), capped)
