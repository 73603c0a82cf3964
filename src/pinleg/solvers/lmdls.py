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
- step acceptance: a step is taken only if it lowers the tip error; mu is multiplied by ``down`` after a taken
  step (not below ``mu_min``) and by ``up`` after a refused one;
- restarts: a target whose relative error decrease stays below 1e-3 for ``patience`` iterations, or whose
  ``max_iterations`` run out, restarts from the next of ``restarts`` configurations drawn inside the limits with
  ``seed`` (deterministic, the same for every target); the answer is the best posture over all starts.

Optional (``null_gain`` k > 0, off by default): a comfort motion in the null space of J, k (I - J^+ J) (-grad C(q))
with C the analytical method's posture cost (log barrier + range-normalised distance to the comfort centre),
normalised to at most k rad and faded by min(1, ||e|| / 1 mm); it does not move the tip to first order and keeps a
warm-started path away from the limits.

The step is computed in its task-space form, the same step by the push-through identity
(J^T J + D) W J^T = J^T (J W J^T + I) with W = D^-1:

    dq = W J^T (J W J^T + I)^-1 e                       (a d x d system: 2x2 in closed form for 2-D targets)

and a frozen joint is W_jj = 0 (its column drops out). Three paths compute the same iterations:

- one 2-D target on a serial planar chain (``solve``, and ``solve_trajectory`` sample by sample, each from the
  previous answer): an unrolled kernel on Python floats generated from the Pinocchio model's joint placements
  (:class:`~pinleg.solvers._common.PlanarChain`), with no numpy or Pinocchio call in the loop;
- one target on any other chain or in 3-D: the same loop on ``pin.computeFrameJacobian`` (tip and Jacobian in one
  call), inputs validated once at entry;
- a batch (``solve_many``, ``refine_many``): joint-major numpy arrays (nq, N), finished targets masked and the
  working set compacted when it has shrunk to 70 %, in chunks of 32,768 targets.

The restart configurations are drawn once, when the solver is made. :meth:`LMDLSSolver.refine_many` exposes the
batch core to the hybrid nn+lmdls method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ConfigurationError
from . import register
from ._common import (
    PlanarChain,
    clip,
    comfort_grad,
    compile_source,
    dls_step,
    log_barrier_grad,
)
from .base import RawBatch, RawSolution, StopReason, Task, TrajectoryResult, check_targets
from .batch import BatchSolver
from .options import SolverOptions, integer, real

#: Cap of the adaptive factor: keeps D finite whatever ``patience`` is.
_MU_MAX = 1e12
#: The batch compacts its working set when the unfinished targets fall to this share of it.
_COMPACT = 0.7
#: Targets per chunk of the batch path.
_CHUNK = 32768
#: Why a target stopped, by code (0 is not used: every target ends with one of the others).
_REASONS = (StopReason.MAX_ITERATIONS, StopReason.CONVERGED, StopReason.MAX_ITERATIONS, StopReason.STALLED)


@dataclass(frozen=True)
class LMDLSOptions(SolverOptions):
    """Options of ``lmdls`` (see :class:`LMDLSSolver`)."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(100, minimum=1, doc="steps per start")
    a: float = real(1e-2, at_least=0.0, doc="scale of the per-joint damping")
    b: float = real(2.0, at_least=0.0, doc="exponent of the per-joint damping")
    floor: float = real(1e-4, above=0.0, doc="floor of the per-joint damping")
    mu_min: float = real(1e-8, above=0.0, doc="least adaptive factor")
    up: float = real(10.0, above=1.0, doc="factor of mu after a refused step")
    down: float = real(0.3, above=0.0, below=1.0, doc="factor of mu after a taken step")
    restarts: int = integer(10, minimum=0)
    seed: int = integer(0, minimum=0)
    patience: int = integer(10, minimum=1, doc="iterations without a 1e-3 relative decrease before a restart")
    null_gain: float = real(0.0, at_least=0.0, unit="rad", doc="comfort motion in the null space of J (0: off)")


@register
class LMDLSSolver(BatchSolver):
    """Levenberg-Marquardt damped least squares with per-joint damping D(lambda), inside the joint limits.

    Options (defaults): ``tol`` (1e-10 m), ``max_iterations`` (100 per start), ``a`` (1e-2), ``b`` (2.0) and
    ``floor`` (1e-4) of the damping lambda_i, ``mu_min`` (1e-8), ``up`` (10) and ``down`` (0.3) of the adaptive
    factor, ``restarts`` (10), ``seed`` (0), ``patience`` (10 iterations without a 1e-3 relative decrease),
    ``null_gain`` (0: off, the paper's method; k > 0 adds a comfort motion in the null space of J of at most k
    rad per iteration, see :meth:`_null_motion`).
    ``iterations`` counts every step over all starts; ``extra["restarts"]`` the restarts used.
    """

    name = "lmdls"
    respects_limits = True
    Options = LMDLSOptions
    options: LMDLSOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        o = self.options  # short names for the loops below (read-only copies of the frozen options)
        self.a, self.b, self.floor, self.mu_min, self.up, self.down = o.a, o.b, o.floor, o.mu_min, o.up, o.down
        self.restarts, self.seed, self.patience, self.null_gain = o.restarts, o.seed, o.patience, o.null_gain
        # the restart configurations, drawn once (eq. 2): the k-th restart of every target starts from starts[k]
        self.starts = leg.random_configurations(self.restarts, seed=self.seed)
        self._range = leg.upper - leg.lower
        self._a4 = 4.0 * self.a / self._range**2
        self._centre_l, self._range_l, self._a4_l = (v.tolist() for v in (leg.comfort_centre, self._range, self._a4))
        self._chain = PlanarChain.of(leg)
        self._kernel = self._planar_kernel() if self._chain is not None and self.null_gain == 0 else None

    def refine_many(self, task: Task | None, targets, q0):
        """The batch core for other methods (the hybrid nn+lmdls): targets (N, d) from starts q0 (N, nq) (or
        (nq,)), clipped silently into the limits. ``task`` None builds it from the targets' dimension.
        Returns q (N, nq), iterations (N,), reasons (list of N str)."""
        targets = check_targets(targets)
        if task is None:
            task = self.task(targets.shape[1])
        q0 = self.leg.check_q(q0, "q0")
        q0 = clip(self.leg, np.tile(q0, (len(targets), 1)) if q0.ndim == 1 else q0)
        if q0.shape[0] != len(targets):
            raise ConfigurationError(f"q0 must have {len(targets)} rows, one per target, got {q0.shape[0]}")
        raw = self._solve_batch(task, targets, q0)
        return raw.q, raw.iterations, raw.reasons

    # ------------------------------------------------------------------ the step
    def _weights(self, q: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """W = D(lambda)^-1 per joint, joint-major (nq, N) for q (nq, N) and mu (N,):
        (1 / mu) / (a |2 (q_i - q_c,i) / (q_max,i - q_min,i)|^b + floor), for b = 2 as
        (1 / mu) / (A_i (q_i - q_c,i)^2 + floor) with A_i = 4 a / (q_max,i - q_min,i)^2 (the one-target kernel's
        operations, in its order)."""
        u = q - self.leg.comfort_centre[:, None]
        if self.b == 2.0:
            d = self._a4[:, None] * (u * u) + self.floor
        else:
            d = self.a * np.abs(2.0 * u / self._range[:, None]) ** self.b + self.floor
        return (1.0 / mu) / d

    def _dq(self, q, e, jac, mu):
        """The projected step (nq, N), joint-major: dq = W J^T (J W J^T + I)^-1 e (:func:`dls_step`, the same step as
        (J^T J + D)^-1 J^T e); joints at a limit that it pushes out of the box get W_jj = 0 and the step is solved
        again on the free joints."""
        leg = self.leg
        w = self._weights(q, mu)
        dq = dls_step(jac, w, e)
        blocked = ((q <= leg.lower[:, None]) & (dq < 0)) | ((q >= leg.upper[:, None]) & (dq > 0))
        rows = np.flatnonzero(blocked.any(axis=0))
        if rows.size:
            dq[:, rows] = dls_step(jac[:, :, rows], np.where(blocked[:, rows], 0.0, w[:, rows]), e[:, rows])
        return dq

    def _candidates(self, q, e, jac, mu):
        """The clipped configurations q + dq of :meth:`_dq` (and the null-space motion if on), (nq, N): the
        projection is worked out only for the targets whose step reaches or crosses a limit (a blocked joint sits
        at a limit with its step pointing out, so its target is among them); the others need no clipping."""
        leg = self.leg
        lo, hi = leg.lower[:, None], leg.upper[:, None]
        if self.null_gain > 0:
            dq = self._dq(q, e, jac, mu) + self._null_motion(np.moveaxis(jac, -1, 0), q.T, e.T).T
            return np.clip(q + dq, lo, hi)
        w = self._weights(q, mu)
        dq = dls_step(jac, w, e)
        qn = q + dq
        rows = np.flatnonzero(((qn <= lo) | (qn >= hi)).any(axis=0))
        if rows.size:
            qr, dr = q[:, rows], dq[:, rows]
            blocked = ((qr <= lo) & (dr < 0)) | ((qr >= hi) & (dr > 0))
            sub = np.flatnonzero(blocked.any(axis=0))
            if sub.size:
                r = rows[sub]
                dr[:, sub] = dls_step(jac[:, :, r], np.where(blocked[:, sub], 0.0, w[:, r]), e[:, r])
            qn[:, rows] = np.clip(qr + dr, lo, hi)
        return qn

    def _step(self, task, q, e, mu):
        """The projected damped least-squares step for configurations q (n, nq), tip errors e (n, d) and adaptive
        factors mu (n,): the new (clipped) configurations (n, nq)."""
        jac = np.ascontiguousarray(np.moveaxis(task.jacobian(q), 0, -1))       # (d, nq, n)
        dq = self._dq(q.T, e.T, jac, mu)
        if self.null_gain > 0:
            dq += self._null_motion(np.moveaxis(jac, -1, 0), q, e).T
        return clip(self.leg, q + dq.T)

    def _null_motion(self, jac, q, e):
        """Optional comfort motion in the null space of J (gradient projection, Liegeois 1977):
        k f (I - J^+ J) z / max(1, ||(I - J^+ J) z||) with z = -grad C(q), C = b(q) + sum_i (2 (q_i - q_c,i) /
        (q_max,i - q_min,i))^2 (posture_cost), k = null_gain and f = min(1, ||e|| / 1 mm), which fades it as the
        tip converges; it is a gradient step, at most k rad long, that vanishes at the null-space optimum."""
        leg = self.leg
        inner = np.clip(q, leg.lower + 1e-9, leg.upper - 1e-9)   # the barrier's gradient is finite inside
        z = -(log_barrier_grad(leg, inner) + comfort_grad(leg, q))
        null = np.eye(leg.nq) - np.linalg.pinv(jac) @ jac
        dn = np.einsum("nij,nj->ni", null, z)
        fade = np.minimum(1.0, np.linalg.norm(e, axis=1) / 1e-3)
        return dn * (self.null_gain * fade / np.maximum(1.0, np.linalg.norm(dn, axis=1)))[:, None]

    # ------------------------------------------------------------------ one target
    def _planar_kernel(self):
        """The whole one-target solve for a serial planar chain, unrolled Python on floats (no numpy, no Pinocchio
        in the loop: :meth:`PlanarChain.kin_lines`), the operations of the batch path in its order:
        ``kernel(tx, ty, q, state) -> (q, iterations, code, restarts, state)``, q a tuple of nq floats, codes as in
        :data:`_REASONS`; ``state`` (tip and Jacobian at the returned q, or None) lets the next sample of a
        trajectory, which starts there, skip recomputing them."""
        ch, leg, n = self._chain, self.leg, self.leg.nq
        lit = repr
        qs = [f"q{j}" for j in range(n)]
        ns = [f"n{j}" for j in range(n)]
        lo, hi = [float(v) for v in leg.lower], [float(v) for v in leg.upper]
        tup = ", ".join
        jxs, jys = [f"jx{j}" for j in range(n)], [f"jy{j}" for j in range(n)]
        state = f"(tipx, tipy, {tup(jxs)}, {tup(jys)})"

        def indent(lines, k=1):
            return ["    " * k + ln for ln in lines]

        def start(prefix):  # tip and Jacobian rows at q from the model's placements
            return ch.kin_lines(qs, "") + [f"    {prefix}tipx = x{n}", f"    {prefix}tipy = y{n}"] + ch.jac_lines("")

        # the solve of one target (core, at indent 1): from q*, tipx, tipy, jx*, jy* and the target (tx, ty) to the
        # answer in q* (best over the starts), it, code, used and ``fresh`` (tip and Jacobian belong to q*)
        core = ["    ex = tx - tipx", "    ey = ty - tipy", "    err = sqrt(ex * ex + ey * ey)", "    mu = 1.0",
                "    it = 0", "    local = 0", "    stall = 0", "    used = 0", f"    best = ({tup(qs)},)",
                "    best_err = inf", "    code = 1", f"    while err > {lit(self.tol)}:", "        inv = 1.0 / mu"]
        body = []
        for j in range(n):
            body.append(f"u = q{j} - {lit(self._centre_l[j])}")
            if self.b == 2.0:
                body.append(f"w{j} = inv / ({lit(self._a4_l[j])} * (u * u) + {lit(self.floor)})")
            else:
                body.append(f"w{j} = inv / ({lit(self.a)} * abs(2.0 * u / {lit(self._range_l[j])}) ** {lit(self.b)}"
                            f" + {lit(self.floor)})")
            body += [f"wx{j} = w{j} * jx{j}", f"wy{j} = w{j} * jy{j}"]
        solve = ["a11 = 1.0 + (" + " + ".join(f"wx{j} * jx{j}" for j in range(n)) + ")",
                 "a12 = " + " + ".join(f"wx{j} * jy{j}" for j in range(n)),
                 "a22 = 1.0 + (" + " + ".join(f"wy{j} * jy{j}" for j in range(n)) + ")",
                 "det = a11 * a22 - a12 * a12", "v1 = (a22 * ex - a12 * ey) / det", "v2 = (a11 * ey - a12 * ex) / det"]
        body += solve
        body += [f"d{j} = wx{j} * v1 + wy{j} * v2" for j in range(n)] + [f"n{j} = q{j} + d{j}" for j in range(n)]
        # on or beyond a limit (rare): the exact projection of the batch path (freeze a blocked joint, else clip)
        edge = " or ".join(f"n{j} <= {lit(lo[j])} or n{j} >= {lit(hi[j])}" for j in range(n))
        body += [f"if {edge}:"]
        for j in range(n):  # blocked: at a limit with the step pointing out: W_jj = 0, solved again, then clipped
            body.append(f"    b{j} = (q{j} <= {lit(lo[j])} and d{j} < 0.0) or (q{j} >= {lit(hi[j])} and d{j} > 0.0)")
        body.append(f"    if {' or '.join(f'b{j}' for j in range(n))}:")
        for j in range(n):
            body += [f"        if b{j}:", f"            wx{j} = 0.0", f"            wy{j} = 0.0"]
        body += ["        " + ln for ln in solve]
        body += [f"        n{j} = q{j} + (wx{j} * v1 + wy{j} * v2)" for j in range(n)]
        for j in range(n):
            body.append(f"    n{j} = {lit(lo[j])} if n{j} < {lit(lo[j])} else ({lit(hi[j])} if n{j} > {lit(hi[j])} "
                        f"else n{j})")
        body += [ln[4:] for ln in ch.kin_lines(ns, "n")]
        body += [f"nex = tx - nx{n}", f"ney = ty - ny{n}", "nerr = sqrt(nex * nex + ney * ney)",
                 "it += 1", "local += 1", "if nerr < err:",
                 "    stall = stall + 1 if err - nerr < 1e-3 * err else 0",
                 f"    {tup(qs)} = {tup(ns)}", "    ex, ey, err = nex, ney, nerr", f"    tipx, tipy = nx{n}, ny{n}"]
        for j in range(n):
            sx, sy = ("-", "") if ch.signs[j] > 0 else ("", "-")
            body += [f"    jx{j} = {sx}(ny{n} - ny{j})", f"    jy{j} = {sy}(nx{n} - nx{j})"]
        body += [f"    mu = mu * {lit(self.down)}", f"    if mu < {lit(self.mu_min)}:",
                 f"        mu = {lit(self.mu_min)}",
                 "else:", "    stall += 1", f"    mu = mu * {lit(self.up)}", f"    if mu > {lit(_MU_MAX)}:",
                 f"        mu = {lit(_MU_MAX)}",
                 f"if (stall >= {self.patience} or local >= {self.max_iterations}) and err > {lit(self.tol)}:",
                 "    if err < best_err:", f"        best = ({tup(qs)},)", "        best_err = err",
                 f"    if used < {len(self.starts)}:", f"        {tup(qs)}, = starts[used]", "        used += 1"]
        body += indent(start(""), 1) + ["        ex = tx - tipx", "        ey = ty - tipy",
                                        "        err = sqrt(ex * ex + ey * ey)", "        mu = 1.0",
                                        "        local = 0", "        stall = 0", "    else:",
                                        f"        code = 2 if local >= {self.max_iterations} else 3", "        break"]
        core += indent(body, 2)
        core += ["    fresh = True", "    if best_err < err:", f"        {tup(qs)}, = best", "        fresh = False"]
        src = ["def kernel(tx, ty, q, state):", f"    {tup(qs)}, = q", "    if state is None:"]
        src += indent(start(""), 1) + ["    else:", f"        {state} = state"] + core
        src += [f"    return ({tup(qs)},), it, code, used, {state} if fresh else None", ""]
        # a trajectory: the same core per sample, each from the previous answer (its tip and Jacobian reused)
        src += ["def trajectory(targets, q):", f"    {tup(qs)}, = q", "    out_q = []", "    out_it = []",
                "    out_code = []"] + start("")
        src += ["    for tx, ty in targets:"] + indent(core, 1)
        src += [f"        out_q.append(({tup(qs)},))", "        out_it.append(it)", "        out_code.append(code)",
                "        if not fresh:"] + indent(start(""), 2)
        src += ["    return out_q, out_it, out_code"]
        starts = tuple(tuple(float(v) for v in row) for row in self.starts)
        scope = dict(inf=math.inf, starts=starts)
        self._trajectory_kernel = compile_source("\n".join(src), "trajectory", **scope)
        return compile_source("\n".join(src), "kernel", **scope)

    def _solve(self, task, target, q0):
        """One target: the unrolled planar kernel where it applies (2-D targets, a serial planar chain, no null-space
        motion), else the same loop on Pinocchio's frame Jacobian (:meth:`_solve_generic`)."""
        if self._kernel is not None and task.dim == 2:
            q, it, code, used, _ = self._kernel(float(target[0]), float(target[1]), tuple(clip(self.leg, q0).tolist()),
                                                None)
            return RawSolution(np.array(q), it, _REASONS[code], {"restarts": used})
        if self.null_gain > 0:
            return super()._solve(task, target, q0)
        return self._solve_generic(task, target, q0)

    def _solve_generic(self, task, target, q0):
        """One target on any chain, 2-D or 3-D: ``pin.computeFrameJacobian`` (LOCAL_WORLD_ALIGNED) gives the tip and
        the Jacobian in one call; the loop of the batch path for a batch of one, without its bookkeeping."""
        leg = self.leg
        model, data, fid = leg.model, leg.data, leg.tip_id
        rows = list(leg.plane) if task.dim == 2 else [0, 1, 2]
        target = np.asarray(target, dtype=float)

        def kin(q):
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[rows][:, :, None]
            e = (target - data.oMf[fid].translation[rows])[:, None]
            return e, math.sqrt(float(e[:, 0] @ e[:, 0])), jac

        q = clip(leg, q0)
        e, err, jac = kin(q)
        mu, it, local, stall, used, code = 1.0, 0, 0, 0, 0, 1
        best, best_err = q, math.inf
        while err > self.tol:
            qn = np.clip(q + self._dq(q[:, None], e, jac, np.array([mu]))[:, 0], leg.lower, leg.upper)
            en, errn, jacn = kin(qn)
            it, local = it + 1, local + 1
            if errn < err:
                stall = stall + 1 if err - errn < 1e-3 * err else 0
                q, e, err, jac = qn, en, errn, jacn
                mu = max(mu * self.down, self.mu_min)
            else:
                stall += 1
                mu = min(mu * self.up, _MU_MAX)
            if (stall >= self.patience or local >= self.max_iterations) and err > self.tol:
                if err < best_err:
                    best, best_err = q, err
                if used < len(self.starts):
                    q = self.starts[used].copy()
                    used += 1
                    e, err, jac = kin(q)
                    mu, local, stall = 1.0, 0, 0
                else:
                    code = 2 if local >= self.max_iterations else 3
                    break
        return RawSolution((best if best_err < err else q).copy(), it, _REASONS[code], {"restarts": used})

    def solve_sequence(self, targets, q0=None) -> TrajectoryResult:
        """A trajectory: each sample warm-started from the previous answer (the first from q0, None: the default
        start), one-target solves without per-call checks (targets and q0 are checked once by the caller,
        :func:`pinleg.solve_trajectory`), the verdict for all samples at the end (:meth:`finish_many`)."""
        targets = check_targets(targets)
        task = self.task(targets.shape[1])
        q = self.default_start() if q0 is None else clip(self.leg, self.leg.check_q(q0, "q0"))
        out_q, out_it, out_reason = [], [], []
        if self._kernel is not None and task.dim == 2:
            out_q, out_it, codes = self._trajectory_kernel(targets.tolist(), tuple(q.tolist()))
            out_reason = [_REASONS[c] for c in codes]
        else:
            for target in targets:
                q, it, reason, _, _ = self._solve(task, target, q)
                out_q.append(q)
                out_it.append(it)
                out_reason.append(reason)
        return self.finish_many(task, targets, RawBatch(np.array(out_q, dtype=float), out_it, out_reason))

    # ------------------------------------------------------------------ the batch
    def _kinematics(self, task):
        """``kin(q (nq, N)) -> (tips (d, N), Jacobians (d, nq, N))``: the planar kernel for 2-D targets on a serial
        planar chain, else Pinocchio row by row (``Leg.fk``/``jacobian`` or ``position``/``jacobian3``)."""
        if self._chain is not None and task.dim == 2:
            return self._chain.kin_batch

        def kin(q):
            rows = np.ascontiguousarray(q.T)
            return (np.ascontiguousarray(task.fk(rows).T),
                    np.ascontiguousarray(np.moveaxis(task.jacobian(rows).reshape(len(rows), task.dim, -1), 0, -1)))
        return kin

    def _solve_batch(self, task, targets, q0):
        """The batch in chunks of at most ``_CHUNK`` targets (independent targets: the same answers, arrays that
        stay in cache, and bounded memory for a million targets)."""
        if len(targets) <= _CHUNK:
            return self._solve_chunk(task, targets, q0)
        parts = [self._solve_chunk(task, targets[i:i + _CHUNK], q0[i:i + _CHUNK])
                 for i in range(0, len(targets), _CHUNK)]
        reasons = [r for part in parts for r in part.reasons]
        return RawBatch(np.concatenate([p.q for p in parts]), np.concatenate([p.iterations for p in parts]), reasons,
                        {"restarts": np.concatenate([p.extra["restarts"] for p in parts])})

    def _solve_chunk(self, task, targets, q0):
        """All targets stepped together, joint-major arrays (nq, N); finished targets are masked and the working
        set is compacted when it has shrunk to ``_COMPACT`` (70 %) of its size."""
        leg = self.leg
        n, nq = len(q0), leg.nq
        kin = self._kinematics(task)
        q = np.ascontiguousarray(clip(leg, q0).T)                         # (nq, N)
        tgt = np.ascontiguousarray(targets.T)                             # (d, N)
        tip, jac = kin(q)
        e = tgt - tip
        err = np.sqrt((e * e).sum(axis=0))
        mu = np.ones(n)
        it, local, stall, used = (np.zeros(n, dtype=int) for _ in range(4))
        idx = np.arange(n)
        alive = np.ones(n, dtype=bool)
        out_q, out_err, out_it, out_used = np.empty((nq, n)), np.empty(n), np.empty(n, dtype=int), np.empty(n, int)
        code = np.zeros(n, dtype=np.int8)
        best_q, best_err = None, None                                     # only targets that restart need them
        nstarts = len(self.starts)
        while True:
            alive &= err > self.tol
            left = np.count_nonzero(alive)
            if left == 0:
                break
            if left <= _COMPACT * len(idx):                               # compact the working set
                dead = ~alive
                out_q[:, idx[dead]], out_err[idx[dead]] = q[:, dead], err[dead]
                out_it[idx[dead]], out_used[idx[dead]] = it[dead], used[dead]
                idx, q, e, jac = idx[alive], q[:, alive], e[:, alive], jac[:, :, alive]
                err, tgt = err[alive], tgt[:, alive]
                mu, it, local, stall, used = mu[alive], it[alive], local[alive], stall[alive], used[alive]
                alive = np.ones(left, dtype=bool)
            qn = self._candidates(q, e, jac, mu)
            tipn, jacn = kin(qn)
            en = tgt - tipn
            errn = np.sqrt(np.einsum("ij,ij->j", en, en))
            take = alive & (errn < err)
            slow = (err - np.where(take, errn, err)) < 1e-3 * err
            np.copyto(q, qn, where=take)
            np.copyto(e, en, where=take)
            np.copyto(jac, jacn, where=take)
            err = np.where(take, errn, err)
            mu = np.where(take, np.maximum(mu * self.down, self.mu_min), np.minimum(mu * self.up, _MU_MAX))
            stall = np.where(slow, stall + 1, 0)
            it += alive
            local += alive
            stuck = alive & ((stall >= self.patience) | (local >= self.max_iterations)) & (err > self.tol)
            if stuck.any():
                s = np.flatnonzero(stuck)
                if best_q is None:
                    best_q, best_err = np.empty((nq, n)), np.full(n, np.inf)
                g = idx[s]
                better = err[s] < best_err[g]
                best_q[:, g[better]], best_err[g[better]] = q[:, s[better]], err[s[better]]
                more = used[s] < nstarts
                again, ended = s[more], s[~more]
                if again.size:
                    start = np.ascontiguousarray(self.starts[used[again]].T)
                    tip0, jac0 = kin(start)
                    q[:, again], jac[:, :, again] = start, jac0
                    e[:, again] = tgt[:, again] - tip0
                    err[again] = np.sqrt((e[:, again] ** 2).sum(axis=0))
                    mu[again], local[again], stall[again] = 1.0, 0, 0
                    used[again] += 1
                if ended.size:
                    code[idx[ended]] = np.where(local[ended] >= self.max_iterations, 2, 3)
                    alive[ended] = False
        out_q[:, idx], out_err[idx], out_it[idx], out_used[idx] = q, err, it, used
        code[out_err <= self.tol] = 1
        if best_q is not None:
            better = best_err < out_err
            out_q[:, better] = best_q[:, better]
        reasons = np.array(_REASONS, dtype=object)[code].tolist()
        return RawBatch(np.ascontiguousarray(out_q.T), out_it, reasons, {"restarts": out_used})
