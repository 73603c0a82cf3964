"""Levenberg-Marquardt damped least squares (paper, sec. 3.2.2, eqs. 51-54) with the joint limits respected.

Each iteration minimises ||e - J dq||^2 + dq^T D dq (eq. 51 with a plus where the paper prints a minus:
docs/paper-errata.md), e the tip error and J the Pinocchio frame Jacobian's task rows (``Leg.jacobian`` in 2-D,
``Leg.jacobian3`` in 3-D):

    dq = (J^T J + D(lambda))^-1 J^T e                                                        (docs/paper-errata.md)

The paper's J^T (J^T J + lambda I)^-1 does not type-check for J in R^(2x3); with a scalar lambda the form above
equals J^T (J J^T + lambda I)^-1 e. The per-joint damping (eq. 54, corrected: the magnitude, and a floor > 0)

    lambda_i = mu * (a |2 (q_i - q_c,i) / (q_max,i - q_min,i)|^b + floor)

grows towards the limits (q_c the comfort centre, eq. 3); mu is an adaptive Levenberg-Marquardt factor. Around
that step pinleg adds what the paper leaves out to keep every iterate inside the limits and to converge:

- projection: joints at a limit whose step points out of the box are frozen (their rows and columns of the
  system dropped) and the step is solved again on the free joints, then clipped into [q_min, q_max];
- step acceptance: a step is taken only if it lowers the tip error; mu starts at ``mu0`` at each start, is
  multiplied by ``down`` after a taken step (not below ``mu_min``) and by ``up`` after a refused one;
- restarts: a target whose relative error decrease stays below 1e-3 for ``patience`` iterations, or whose
  ``max_iterations`` run out, restarts from the next of ``restarts`` configurations drawn inside the limits with
  ``seed`` (deterministic, the same for every target); the answer is the best posture over all starts.

Comfort (``null_gain`` k, default 0.01; 0 is the paper's iteration): a motion in the null space of J,
k (I - J^+ J) (-grad C(q)) with C the analytical method's posture cost (log barrier + range-normalised distance to
the comfort centre), normalised to at most k rad and faded by min(1, ||e|| / 1 mm)^2; it does not move the tip to
first order and keeps a warm-started path away from the limits (without it the paper path straightens the knee
onto its 0 limit, where the comfort index is infinite; docs/methods-iterative.md measures the default).

The step is computed in its task-space form, the same step by the push-through identity
(J^T J + D) W J^T = J^T (J W J^T + I) with W = D^-1:

    dq = W J^T (J W J^T + I)^-1 e                       (a d x d system: 2x2 in closed form for 2-D targets)

and a frozen joint is W_jj = 0 (its column drops out). Two paths compute the same iterations:

- 2-D targets on a planar chain: the compiled kernels of :mod:`pinleg.kernels.lmdls` (one target, a warm-started
  trajectory, a batch; the same per-target loop in all three, with the null-space motion inside), on the planar
  kinematics of :mod:`pinleg.kernels.planar`;
- any other chain or 3-D targets: the same loop in numpy on ``pin.computeFrameJacobian`` (tip and Jacobian in one
  call), one target at a time (:meth:`LMDLSSolver.solve_reference`), the reference the kernels are tested against.

The restart configurations are drawn once, when the solver is made. :meth:`LMDLSSolver.refine_batch` exposes the
batch to the hybrid nn+lmdls method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..kernels import lmdls as kernel
from . import register
from ._common import clip
from .base import RawBatch, RawSolution, ReasonCodes, StopReason, Task, TipCheck
from .batch import BatchSolver
from .costs import comfort_grad, log_barrier_grad, normalised_offset
from .options import SolverOptions, integer, real

#: Why a target stopped, by the kernels' stop code (0 is not used: every target ends with one of the others).
_REASONS = (StopReason.MAX_ITERATIONS, StopReason.CONVERGED, StopReason.MAX_ITERATIONS, StopReason.STALLED)
#: Nodes per side of the start tables of independent targets (:meth:`LMDLSSolver.start_table`), coarse to fine:
#: each grid holds the nodes of the one before and the midpoints between them; the last is the start table.
TABLE_LEVELS = (33, 65, 129, 257)
TABLE_NODES = TABLE_LEVELS[-1]


@dataclass(frozen=True)
class LMDLSOptions(SolverOptions):
    """Options of ``lmdls`` (see :class:`LMDLSSolver`)."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(100, minimum=1, doc="steps per start")
    a: float = real(1e-2, at_least=0.0, doc="scale of the per-joint damping")
    b: float = real(2.0, at_least=0.0, doc="exponent of the per-joint damping")
    floor: float = real(1e-4, above=0.0, doc="floor of the per-joint damping")
    mu0: float = real(1e-3, above=0.0, doc="adaptive factor at each start")
    mu_min: float = real(1e-8, above=0.0, doc="least adaptive factor")
    up: float = real(10.0, above=1.0, doc="factor of mu after a refused step")
    down: float = real(0.3, above=0.0, below=1.0, doc="factor of mu after a taken step")
    restarts: int = integer(10, minimum=0)
    seed: int = integer(0, minimum=0)
    patience: int = integer(10, minimum=1, doc="iterations without a 1e-3 relative decrease before a restart")
    null_gain: float = real(0.01, at_least=0.0, unit="rad", doc="comfort motion in the null space of J (0: off)")


def damping(leg, q: np.ndarray, a: float, b: float, floor: float) -> np.ndarray:
    """Per-joint damping of the LMDLS method, the diagonal of D(lambda) at mu = 1, (nq,) or (N, nq):
    lambda_i = a |2 (q_i - q_c,i) / (q_max,i - q_min,i)|^b + floor.

    The paper's lambda = a (2 (q - q_c) / (q_max - q_min))^b is negative or complex for q < q_c unless b is an
    even integer: the corrected form takes the magnitude and keeps a floor > 0 so that J^T J + D stays invertible
    for a redundant chain (J^T J is singular for J in R^(2x3))."""
    if b == 2.0:   # the kernels' form: A_i (q_i - q_c,i)^2 with A_i = 4 a / (q_max,i - q_min,i)^2
        return 4.0 * a / (leg.upper - leg.lower) ** 2 * (np.asarray(q) - leg.comfort_centre) ** 2 + floor
    return a * np.abs(normalised_offset(leg, q)) ** b + floor


def dls_step(jac: np.ndarray, w: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The damped least-squares step dq = (J^T J + D)^-1 J^T e in its task-space form
    dq = W J^T (J W J^T + I)^-1 e, W = D^-1 (push-through identity: (J^T J + D) W J^T = J^T (J W J^T + I)); a frozen
    joint has W_jj = 0 (its column drops out, dq_j = 0). jac (d, nq), w (nq,), e (d,); returns dq (nq,)."""
    jw = jac * w[None, :]
    v = np.linalg.solve(jw @ jac.T + np.eye(jac.shape[0]), e)
    return jw.T @ v


@register
class LMDLSSolver(BatchSolver):
    """Levenberg-Marquardt damped least squares with per-joint damping D(lambda), inside the joint limits.

    Options (defaults): ``tol`` (1e-10 m), ``max_iterations`` (100 per start), ``a`` (1e-2), ``b`` (2.0) and ``floor``
    (1e-4) of the damping lambda_i, ``mu0`` (1e-3: at each start), ``mu_min`` (1e-8), ``up`` (10) and ``down`` (0.3) of
    the adaptive factor, ``restarts`` (10), ``seed`` (0), ``patience`` (10 iterations without a 1e-3 relative decrease),
    ``null_gain`` (0.01 rad: a comfort motion in the null space of J of at most that per iteration, see
    :meth:`null_motion`; 0: off, the paper's iteration).
    ``iterations`` counts every step over all starts; ``extra["restarts"]`` the restarts used.
    """

    name = "lmdls"
    respects_limits = True
    own_default = True
    Options = LMDLSOptions
    options: LMDLSOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        # the restart configurations, drawn once (eq. 2): the k-th restart of every target starts from starts[k]
        self.starts = leg.random_configurations(self.options.restarts, seed=self.options.seed)
        self._chain = leg.planar_chain
        self._table: tuple[kernel.StartTable, ...] | None = None
        #: The compiled kernels' constants (:class:`pinleg.kernels.lmdls.LMDLSSettings`), for direct kernel calls.
        self.kernel_settings = kernel.lmdls_settings(leg, self.starts, self.options)
        self._no_table = kernel.no_table(leg.nq)
        if self._chain is not None:
            # the kernels compiled (or loaded) and bound to the records' types; the one-target call's records: a
            # given start (no table) now, the table's once it is made
            self._kernels = kernel.warmup(self._chain, self.kernel_settings, self._lower_array, self._upper_array)
            self._given = kernel.OneTarget(self._chain, self.kernel_settings, self._no_table, self._lower_array,
                                           self._upper_array)
            self._from_table: kernel.OneTarget | None = None
            self._centre_row = np.array(self.default_start()[None], dtype=float)  # the table path's q0 (read only)

    def _compiled(self, task: Task) -> bool:
        """Whether the compiled kernels solve this task: 2-D targets on a planar chain."""
        return self._chain is not None and task.dim == 2

    def refine_batch(self, task: Task, targets: np.ndarray, q0: np.ndarray | None) -> RawBatch:
        """The batch core for other methods (the hybrid nn+lmdls) as a :class:`RawBatch` (the reasons as the
        kernel's codes where it ran; ``extra["restarts"]`` the restarts each target used), for targets (N, d)
        already checked and starts q0 (N, nq) or (1, nq) already inside the limits (None: each target from its
        start in the table)."""
        return self._solve_batch(task, targets, q0)

    # ------------------------------------------------------------------ the reference loop (numpy, Pinocchio)
    def _weights(self, q: np.ndarray, mu: float) -> np.ndarray:
        """W = D(lambda)^-1 per joint (nq,): (1 / mu) / (a |2 (q_i - q_c,i) / (q_max,i - q_min,i)|^b + floor), for
        b = 2 as (1 / mu) / (A_i (q_i - q_c,i)^2 + floor) with A_i = 4 a / (q_max,i - q_min,i)^2."""
        o = self.options
        return (1.0 / mu) / damping(self.leg, q, o.a, o.b, o.floor)

    def reference_step(self, q, e, jac, mu):
        """The next candidate clip(q + dq) (nq,): dq = W J^T (J W J^T + I)^-1 e (:func:`dls_step`, the same step as
        (J^T J + D)^-1 J^T e); joints at a limit that it pushes out of the box get W_jj = 0 and the step is solved
        again on the free joints; plus the null-space motion if on."""
        leg = self.leg
        w = self._weights(q, mu)
        dq = dls_step(jac, w, e)
        blocked = ((q <= leg.lower) & (dq < 0)) | ((q >= leg.upper) & (dq > 0))
        if blocked.any():
            dq = dls_step(jac, np.where(blocked, 0.0, w), e)
        if self.options.null_gain > 0:
            dq = dq + self.null_motion(jac, q, e)
        return np.clip(q + dq, leg.lower, leg.upper)

    def null_motion(self, jac, q, e):
        """The comfort motion in the null space of J (gradient projection, Liegeois 1977), (nq,):
        k f (I - J^+ J) z / max(1, ||(I - J^+ J) z||) with z = -grad C(q), C = b(q) + sum_i (2 (q_i - q_c,i) /
        (q_max,i - q_min,i))^2 (posture_cost), k = null_gain and f = min(1, ||e|| / 1 mm)^2, which fades it as the
        tip converges; a gradient step, at most k rad long, that vanishes at the null-space optimum."""
        leg = self.leg
        inner = np.clip(q, leg.lower + kernel.BARRIER_INSET, leg.upper - kernel.BARRIER_INSET)
        z = -(log_barrier_grad(leg, inner) + comfort_grad(leg, q))
        dn = z - np.linalg.pinv(jac) @ (jac @ z)
        fade = min(1.0, float(np.linalg.norm(e)) / kernel.NULL_FADE_M)
        return dn * (self.options.null_gain * (fade * fade) / max(1.0, float(np.linalg.norm(dn))))

    def solve_reference(self, task, target, q0):
        """One target on any chain, 2-D or 3-D: ``pin.computeFrameJacobian`` (LOCAL_WORLD_ALIGNED) gives the tip and
        the Jacobian in one call; the loop of the compiled kernel (:func:`pinleg.kernels.lmdls.solve_into`) in
        numpy: the path of chains the kernels do not cover, and the reference they are tested against. Returns a
        RawSolution (q, iterations, reason, extra)."""
        leg = self.leg
        model, data, fid = leg.model, leg.data, leg.tip_id
        rows = list(leg.plane) if task.dim == 2 else [0, 1, 2]
        target = np.asarray(target, dtype=float)

        def kin(q):
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
            e = target - data.oMf[fid].translation[rows]
            return e, math.sqrt(float(e @ e)), jac

        q = clip(leg, q0)
        e, err, jac = kin(q)
        mu, it, local, stall, used, code = self.options.mu0, 0, 0, 0, 0, kernel.CONVERGED
        best, best_err = q, math.inf
        while err > self.tol:
            qn = self.reference_step(q, e, jac, mu)
            en, errn, jacn = kin(qn)
            it, local = it + 1, local + 1
            if errn < err:
                stall = stall + 1 if err - errn < 1e-3 * err else 0
                q, e, err, jac = qn, en, errn, jacn
                mu = max(mu * self.options.down, self.options.mu_min)
            else:
                stall += 1
                mu = min(mu * self.options.up, kernel.MU_MAX)
            if (stall >= self.options.patience or local >= self.max_iterations) and err > self.tol:
                if err < best_err:
                    best, best_err = q, err
                if used < len(self.starts):
                    q = self.starts[used].copy()
                    used += 1
                    e, err, jac = kin(q)
                    mu, local, stall = self.options.mu0, 0, 0
                else:
                    code = kernel.MAX_ITERATIONS if local >= self.max_iterations else kernel.STALLED
                    break
        return RawSolution((best if best_err < err else q).copy(), it, _REASONS[code], {"restarts": used})

    # ------------------------------------------------------------------ the core: one target, a batch, a path
    def _solve(self, task, target, q0):
        """One target: the compiled kernel where it applies (q0 None: from its start in the table), else the
        reference loop from q0 (None: the comfort centre, :meth:`solve_reference`)."""
        if self._compiled(task):
            return self._kernel_one(target, q0)
        return self.solve_reference(task, target, self.default_start() if q0 is None else q0)

    def _kernel_one(self, target: np.ndarray, q0: np.ndarray | None) -> RawSolution:
        """One 2-D target (m) from q0 (nq,) rad (None: its start in the table) in one compiled call
        (:func:`pinleg.kernels.lmdls.lmdls_one`: the batch loop on a batch of one, and the verdict's numbers of the
        answer, handed to :meth:`finish` as the RawSolution's ``check``). The answer's array is new at each call: a
        solver shared by threads keeps no scratch."""
        q_out = np.empty((1, self.leg.nq))
        if q0 is None:
            if self._from_table is None:
                self._from_table = self._given._replace(table=self.start_table())
            one, start = self._from_table, self._centre_row
        else:
            one, start = self._given, np.ascontiguousarray(q0[None], dtype=float)
        tx, ty = target.tolist()
        it, code, used, error, inside = self._kernels.one(one, tx, ty, start, q_out)
        return RawSolution(q_out[0], int(it), _REASONS[code], {"restarts": int(used)}, "", TipCheck(error, inside))

    def _solve_path(self, task, targets, q0):
        """A trajectory: each sample warm-started from the previous answer (the first from q0, None: for 2-D
        targets on a planar chain the first sample's start in the table as :meth:`solve` takes it, else the
        comfort centre)."""
        if self._compiled(task):
            return self._kernel_sequence(targets, q0)
        return self._reference_sequence(task, targets, self.default_start() if q0 is None else q0)

    def _kernel_sequence(self, targets: np.ndarray, q: np.ndarray | None) -> RawBatch:
        """The compiled trajectory: targets (n, 2) m from q (nq,) rad (None: the first sample's start in the table),
        in one call."""
        q0 = self._centre_row if q is None else np.array(q, dtype=float)[None]
        b = self._run(targets, q0, True, self.start_table() if q is None else self._no_table)
        return RawBatch(b.q, b.iterations, ReasonCodes(b.codes, _REASONS))

    def _reference_sequence(self, task, targets: np.ndarray, q: np.ndarray) -> RawBatch:
        """The trajectory by :meth:`solve_reference`, each target from the previous answer (the first from q)."""
        q_out, iterations, reasons = [], [], []
        for target in targets:
            q, it, reason = self.solve_reference(task, target, q)[:3]
            q_out.append(q)
            iterations.append(it)
            reasons.append(reason)
        return RawBatch(np.array(q_out, dtype=float), iterations, reasons)

    def _solve_batch(self, task, targets, q0):
        """Independent targets (N, d) from q0 ((1, nq): the same start for all, (N, nq), or None: for 2-D targets on
        a planar chain each target's start in the table (:meth:`start_table`), else the comfort centre): the batch
        kernel in one call (O(nq) scratch per target, no temporaries of size N), else the reference loop target by
        target."""
        if self._compiled(task):
            if q0 is None:
                b = self._run(targets, self._centre_row, False, self.start_table())
            else:
                b = self._run(targets, q0, False, self._no_table)
            return RawBatch(b.q, b.iterations, ReasonCodes(b.codes, _REASONS), {"restarts": b.restarts})
        q0 = self.default_start()[None] if q0 is None else q0
        parts = [self.solve_reference(task, t, q0[0 if len(q0) == 1 else i]) for i, t in enumerate(targets)]
        return RawBatch(np.array([p.q for p in parts]), np.array([p.iterations for p in parts]),
                        [p.reason for p in parts], {"restarts": np.array([p.extra["restarts"] for p in parts])})

    # ------------------------------------------------------------------ independent targets: the start table
    def start_table(self) -> kernel.StartTable:
        """The start of independent targets (2-D, planar chain): the finest of :meth:`start_tables`. A target starts
        from the bilinear interpolation of the answers at the four nodes around it
        (:func:`pinleg.kernels.lmdls.table_start_into`)."""
        return self.start_tables()[-1]

    def start_tables(self) -> tuple[kernel.StartTable, ...]:
        """Answers at the nodes of the grids of :data:`TABLE_LEVELS` (the last, :data:`TABLE_NODES` x
        :data:`TABLE_NODES`, is the start table) over the square around the hip that holds the reach
        (:meth:`table_grid`), made on first use: grown on the coarsest grid and refined level by level
        (:meth:`_grown_table`). A node outside the reach, or never reached within the tolerance, is marked so."""
        if self._table is None:
            tables = [self._grown_table(TABLE_LEVELS[0], None)]
            for g in TABLE_LEVELS[1:]:
                tables.append(self._grown_table(g, tables[-1]))
            self._table = tuple(tables)
        return self._table

    def _grown_table(self, g: int, coarse: kernel.StartTable | None) -> kernel.StartTable:
        """The table on a g x g grid: this solver's iteration without restarts at the nodes in the reach, from
        the comfort centre (``coarse`` None) or from their start in the coarser table, then, for the nodes it did
        not reach, from the answer of a reached neighbour, sweep after sweep until no node is added (the table
        grows from the comfortable answers into the rest of the workspace). On the coarsest grid the nodes still
        unreached next to a reached one are then tried with the restarts, and the sweeps go on from those reached
        (a part of the workspace that the growth cannot enter: beyond the fold where the knee straightens, the
        targets reached only with the knee bent). From a coarser table only the nodes in its cells with a reached
        corner are started there (the others would start from the comfort centre: the sweeps reach them if
        anything does)."""
        nodes, inside, grid = self.table_grid(g)
        table_q = np.tile(self.default_start(), (g, g, 1))
        reached = np.zeros((g, g), dtype=bool)
        first = inside if coarse is None else inside & self._covered(coarse, g)
        self._table_pass(nodes, first, table_q, reached, table_q, coarse)
        self._grow(nodes, inside & ~reached, table_q, reached)
        if coarse is None:
            frontier = self._frontier(reached, inside)
            if self._table_pass(nodes, frontier, table_q, reached, table_q, None, restarts=True):
                self._grow(nodes, inside & ~reached & ~frontier, table_q, reached)
        return kernel.StartTable(table_q, reached, grid)

    def table_grid(self, g: int) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]]:
        """The g x g nodes (g, g, 2) m over the square around the hip that holds the reach, which of them lie in
        the reach, and the grid (x0, y0, 1 / h)."""
        reach = self.task(2).reach
        x0, y0 = reach.origin[0] - reach.max_m, reach.origin[1] - reach.max_m
        h = 2.0 * reach.max_m / (g - 1)
        ix, iy = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
        nodes = np.stack([x0 + h * ix, y0 + h * iy], axis=-1)
        d = np.hypot(nodes[..., 0] - reach.origin[0], nodes[..., 1] - reach.origin[1])
        return nodes, (d >= reach.min_m) & (d <= reach.max_m), (x0, y0, 1.0 / h)

    def _grow(self, nodes, todo, table_q, reached) -> None:
        """The sweeps: the nodes of ``todo`` next to a reached node, from that neighbour's answer, until a sweep
        adds none; ``todo`` loses the nodes tried, ``table_q`` and ``reached`` gain the answers (in place)."""
        while True:
            starts, fresh = self._neighbour_starts(table_q, reached, todo)
            if not fresh.any() or not self._table_pass(nodes, fresh, table_q, reached, starts, None):
                break
            todo &= ~fresh

    @staticmethod
    def _covered(coarse: kernel.StartTable, g: int):
        """The nodes (g, g) of the fine grid (twice as dense) in a cell of the coarse table with a reached corner:
        those that start from a node's answer there (the others, from the comfort centre, are left to the
        sweeps)."""
        r = coarse.reached
        cell = r[:-1, :-1] | r[1:, :-1] | r[:-1, 1:] | r[1:, 1:]
        index = np.minimum(np.arange(g) // 2, len(cell) - 1)
        return cell[np.ix_(index, index)]

    @staticmethod
    def _frontier(reached, inside):
        """The nodes of ``inside`` not reached next to a reached node (4-neighbourhood)."""
        near = np.zeros_like(reached)
        near[1:] |= reached[:-1]
        near[:-1] |= reached[1:]
        near[:, 1:] |= reached[:, :-1]
        near[:, :-1] |= reached[:, 1:]
        return near & inside & ~reached

    @staticmethod
    def _neighbour_starts(table_q, reached, todo):
        """For the nodes still to try next to a reached node (4-neighbourhood): that neighbour's answer as the
        start; (starts (G, G, nq), which nodes)."""
        starts = table_q.copy()
        fresh = np.zeros_like(reached)
        for axis, shift in ((0, 1), (0, -1), (1, 1), (1, -1)):
            near = np.roll(reached, shift, axis=axis)
            edge = [slice(None)] * 2
            edge[axis] = 0 if shift == 1 else -1
            near[tuple(edge)] = False                      # np.roll wraps around: no neighbour across the edge
            new = near & todo & ~reached & ~fresh
            starts[new] = np.roll(table_q, shift, axis=axis)[new]
            fresh |= new
        return starts, fresh

    def _table_pass(self, nodes, which, table_q, reached, starts, coarse: kernel.StartTable | None,
                    restarts: bool = False) -> bool:
        """The iteration (without restarts, unless ``restarts``) at the nodes ``which`` from ``starts`` (G, G, nq),
        or from their start in the table ``coarse``; answers and reached flags in place. Whether any node was
        reached."""
        if not which.any():
            return False
        s = self.kernel_settings if restarts else self.kernel_settings._replace(starts=np.empty((0, self.leg.nq)))
        b = self._run(nodes[which], starts[which], False, self._no_table if coarse is None else coarse, s)
        ok = b.codes == kernel.CONVERGED
        sel = np.argwhere(which)[ok]
        table_q[sel[:, 0], sel[:, 1]] = b.q[ok]
        reached[sel[:, 0], sel[:, 1]] = True
        return bool(ok.any())

    def _run(self, targets, q0, warm: bool, table: kernel.StartTable,
             settings: kernel.LMDLSSettings | None = None) -> kernel.Batch:
        """The compiled loop (:func:`pinleg.kernels.lmdls.lmdls_flat`) on targets (N, 2) from q0 (1 or N, nq),
        warm-started (a trajectory) or not, from the start ``table`` (its first, or every, start) or, with the
        empty table, from q0; ``settings``: the kernel's constants (None: this solver's). The filled
        :class:`~pinleg.kernels.lmdls.Batch`."""
        batch = kernel.new_batch(targets, q0, warm)
        self._kernels.flat(self._chain, self.kernel_settings if settings is None else settings, table, batch)
        return batch
