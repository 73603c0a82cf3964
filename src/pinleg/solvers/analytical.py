"""The analytical method (paper, sec. 3.1, eqs. 8-15) for any planar 3R chain.

Geometry read from the Pinocchio model (:attr:`pinleg.Leg.planar_parameters`), never retyped: with absolute
angles A1 = a0 + s1 q1, A2 = A1 + a1 + s2 q2, A3 = A2 + a2 + s3 q3 (a_j the placement angles, s_j = +-1 the axis
signs), the links are l1 R(A1) u1, l2 R(A2) u2 and the foot l3 R(A3) u3 with u_j = (cos beta_j, sin beta_j) the
link directions in their joint frames (beta = 0 for the reference leg, -pi/2 for the human model's links that
point along -y). The foot's absolute angle is phi = A3 + tip_angle = pi/2 - theta0 (eq. 15; phi = t1 - t2 + t3
for the reference leg).

Given the tip E and theta0 (so phi):

- eq. 8, the ankle: D = E - l3 (cos(A3 + beta3), sin(A3 + beta3)); for the reference leg D = E - L3 (S0, C0);
- eq. 10: C = (|D - H|^2 - l1^2 - l2^2) / (2 l1 l2), H the hip;
- eqs. 11-12: the knee angle from straight, kappa = +-acos(C) = atan2(S2, C2) with S2 = +-sqrt(1 - C2^2);
  ``branch`` is the sign of S2 (+1: kappa > 0, the reference leg's flexed knee);
- eq. 14, corrected (docs/paper-errata.md):
  gamma1 = atan2(Dy - Hy, Dx - Hx) - atan2(l2 sin delta, l1 + l2 cos delta) with
  delta = gamma2 - gamma1 = s2 kappa the angle between the link directions; for the reference leg (s2 = -1,
  delta = -theta2) this is theta1 = atan2(Dy, Dx) + atan2(L2 sin t2, L1 + L2 cos t2). The printed eq. 14 swaps
  the atan2 arguments and the knee sign; FK(IK(p)) = p holds to rounding only with the corrected form;
- eq. 15: the ankle from phi: q3 = s3 (A3 - A2 - a2), i.e. theta3 = pi/2 - theta1 + theta2 - theta0.

Each angle is taken as its 2 pi representative nearest the middle of its range.

When theta0 is not given, the foot angle and branch are chosen inside the limits by the comfort objective
C(q) = b(q) + sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2 (:func:`~pinleg.solvers._common.posture_cost`: the
log barrier of comfort.py plus the range-normalised squared distance to the comfort centre, eq. 3) by a 1-D
search over phi:

1. the breakpoints: the foot angles where a closed-form posture can enter or leave the limits are circle-circle
   intersections (reach and knee limits: the ankle's distance from the hip; hip and ankle limits: the knee's
   position), computed in closed form (:meth:`AnalyticalSolver._breakpoints`); between two of them being in the
   limits does not change, so the in-limit intervals of phi are exact (no narrow interval is missed);
2. in each in-limit interval and branch, ``grid`` samples (Chebyshev nodes, denser towards the ends where the
   barrier rises), and Brent's method (parabolic steps safeguarded by golden sections, scipy's ``fminbound``
   vectorised) from each of the two lowest sampled local minima, at most ``max_iterations`` evaluations each;
3. the lowest cost over intervals, valleys and branches. A branch whose knee angle can never be inside the knee's
   limits (the reference leg's backward knee) is not searched.

The cost is evaluated by a lean kernel (:meth:`AnalyticalSolver._kernel`: both branches from the same
transcendentals, one log per posture, no per-call validation), in chunks of at most 65,536 targets. A target that
has no closed-form answer inside the limits (unreachable, or reachable only outside them) gets the closest posture
in the limits by bounded least squares (:func:`~pinleg.solvers._common.bounded_least_squares`, started from the
closest clipped closed form on a 360-point grid) and ``success=False`` unless that posture reaches it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from ..leg import cos_sin
from . import register
from ._common import TWO_PI, bounded_least_squares, clip, polar, posture_cost, wrap_near
from .base import RawBatch, StopReason, check_targets
from .batch import BatchSolver
from .options import SolverOptions, choice, flag, integer, real

#: Targets per chunk of the comfort search (bounded memory for a million targets).
_CHUNK = 8192
#: Grid of the fallback for targets with no in-limit closed form (the start of the bounded least squares).
_FALLBACK_GRID = 360


@dataclass(frozen=True)
class AnalyticalOptions(SolverOptions):
    """Options of ``analytical`` (see :class:`AnalyticalSolver`)."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(60, minimum=1, doc="cost evaluations of each Brent refinement of theta0")
    theta0: float | None = real(None, optional=True, unit="rad", doc="foot orientation (None: chosen by comfort)")
    branch: str | int = choice("best", ("best", 1, -1), doc="the sign of S2 (eq. 11), or the best in-limit one")
    grid: int = integer(12, minimum=3, doc="samples of theta0 in each in-limit interval")
    fallback: bool = flag(True, doc="bounded least squares for targets with no in-limit closed form")


@register
class AnalyticalSolver(BatchSolver):
    """Closed-form IK of a planar 3R chain (eqs. 8-15), with the foot orientation given or chosen by comfort.

    Options: ``tol`` (m, success threshold, default 1e-10: the closed form is exact to rounding, ~1e-15 m),
    ``max_iterations`` (cost evaluations of each Brent refinement of theta0, default 60; about 9 are used),
    ``theta0`` (rad, eq. 15's foot orientation, phi = pi/2 - theta0; None: chosen by comfort), ``branch``
    ("best": the in-limit branch of lower comfort cost; +1 or -1: the sign of S2, eq. 11), ``grid`` (samples of
    theta0 in each in-limit interval, default 12), ``fallback`` (bounded least squares for targets with no
    in-limit closed form, True).
    ``extra`` holds ``theta0``, ``branch``, ``foot_angle`` and ``q_closed_form`` (the closed-form angles before
    any clipping: for a branch outside the limits, the returned q is clipped into them).
    """

    name = "analytical"
    respects_limits = True
    Options = AnalyticalOptions
    options: AnalyticalOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        o = self.options
        self.theta0, self.grid = o.theta0, o.grid
        self.branches = np.array([1.0, -1.0] if o.branch == "best" else [float(o.branch)])
        self._chain = self._read_chain(leg)
        self._k = self._constants()
        self._live = tuple(b for b in self.branches if self._branch_can_fit(b))
        self._breakpoint_constants()

    # ------------------------------------------------------------------ geometry from the model
    @staticmethod
    def _read_chain(leg) -> dict:
        p = leg.planar_parameters
        if p is None or leg.nq != 3:
            raise OptionError(f"the analytical method needs a planar 3R chain; {leg!r} has {leg.nq} joint(s)"
                              f"{'' if p is not None else ' and is not planar'}")
        if list(p["parents"]) != [0, 1, 2] or p["tip_joint"] != 3:
            raise OptionError("the analytical method needs a serial 3R chain ending at the tip frame")
        lengths = np.linalg.norm(p["offsets"][1:], axis=1)
        if np.any(lengths <= 1e-9):
            raise OptionError(f"the analytical method needs non-zero thigh and shank lengths, got {lengths} m")
        l3 = float(np.linalg.norm(p["tip_offset"]))
        betas = np.arctan2(p["offsets"][1:, 1], p["offsets"][1:, 0])
        beta3 = float(np.arctan2(p["tip_offset"][1], p["tip_offset"][0])) if l3 > 0 else 0.0
        return dict(hip=p["offsets"][0], angles=p["angles"], signs=p["signs"], l1=lengths[0], l2=lengths[1],
                    l3=l3, beta1=betas[0], beta2=betas[1], beta3=beta3, tip_angle=float(p["tip_angle"]))

    @property
    def link_lengths(self) -> tuple[float, float, float]:
        """L1, L2, L3 (m) as read from the model."""
        c = self._chain
        return float(c["l1"]), float(c["l2"]), float(c["l3"])

    def foot_angle_range(self) -> tuple[float, float]:
        """The interval of foot angles phi the joint limits allow (rad); width >= 2 pi means the whole circle."""
        c, leg = self._chain, self.leg
        base = float(np.sum(c["angles"])) + c["tip_angle"]
        ends = np.stack([c["signs"] * leg.lower, c["signs"] * leg.upper])
        return base + float(ends.min(0).sum()), base + float(ends.max(0).sum())

    # ------------------------------------------------------------------ eqs. 8-15
    def closed_form(self, targets: np.ndarray, phi: np.ndarray, branch: np.ndarray):
        """Closed-form q (..., 3) for tips ``targets`` (..., 2), foot angles ``phi`` (...) and branches (...)
        (+-1, the sign of S2), all broadcast; also the reachability mask |C2| <= 1 (eq. 10). Unreachable
        poses use C2 clipped into [-1, 1]: the arm straightened or folded towards the target."""
        c = self._chain
        phi, branch = np.asarray(phi, dtype=float), np.asarray(branch, dtype=float)
        a3 = phi - c["tip_angle"]
        ankle = targets - polar(a3 + c["beta3"], c["l3"])                           # eq. 8
        d = ankle - c["hip"]
        l1, l2 = c["l1"], c["l2"]
        c2 = (np.sum(d * d, axis=-1) - l1**2 - l2**2) / (2 * l1 * l2)               # eq. 10
        reachable = np.abs(c2) <= 1 + 1e-12
        kappa = branch * np.arccos(np.clip(c2, -1.0, 1.0))                          # eqs. 11-12
        delta = c["signs"][1] * kappa
        g1 = np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(l2 * np.sin(delta), l1 + l2 * np.cos(delta))  # eq. 14
        a1 = g1 - c["beta1"]
        a2 = g1 + delta - c["beta2"]
        s, ang = c["signs"], c["angles"]
        q = np.stack([s[0] * (a1 - ang[0]), s[1] * (a2 - a1 - ang[1]), s[2] * (a3 - a2 - ang[2])], axis=-1)  # eq. 15
        mid = (self.leg.lower + self.leg.upper) / 2
        return wrap_near(q, mid), reachable

    def _candidates(self, targets, phi, branches):
        """q (N, G, B, 3), cost (N, G, B) (+inf where unreachable or outside the limits) for foot angles phi (N, G)."""
        q, reachable = self.closed_form(targets[:, None, None, :], phi[:, :, None], branches[None, None, :])
        shape = q.shape[:-1]
        inside = self.leg.within_limits(q.reshape(-1, 3)).reshape(shape)
        cost = np.where(np.broadcast_to(reachable, shape) & inside, posture_cost(self.leg, q), np.inf)
        return q, cost

    # ------------------------------------------------------------------ the lean kernel
    def _constants(self) -> dict:
        """What the kernel needs per joint and per chain, computed once. With S = sqrt(1 - C2^2), psi =
        atan2(l2 S, l1 + l2 C2) and theta = atan2(Dy - Hy, Dx - Hx), the closed form of branch b (sb = s2 b) is
        q1 = s1 (theta - sb psi) - K1, q2 = b kappa + K2, q3 = s3 (a3 + beta2 - a2) - s3 theta + s3 sb (psi - kappa)
        (eqs. 11-15 with gamma1 = theta - sb psi, delta = sb kappa; the same angles as :meth:`closed_form`)."""
        c, leg = self._chain, self.leg
        s, ang = [float(v) for v in c["signs"]], [float(v) for v in c["angles"]]
        b1, b2 = float(c["beta1"]), float(c["beta2"])
        return dict(s=s, k1=s[0] * (b1 + ang[0]), k2=s[1] * (b1 - b2 - ang[1]), k3=b2 - ang[2],
                    hx=float(c["hip"][0]), hy=float(c["hip"][1]), l1=float(c["l1"]), l2=float(c["l2"]),
                    l3=float(c["l3"]), beta3=float(c["beta3"]), tip=float(c["tip_angle"]),
                    ll=float(c["l1"]) ** 2 + float(c["l2"]) ** 2, inv2=1.0 / (2.0 * float(c["l1"]) * float(c["l2"])),
                    lo=leg.lower.tolist(), hi=leg.upper.tolist(), mid=((leg.lower + leg.upper) / 2).tolist(),
                    qc=leg.comfort_centre.tolist(), scale=(2.0 / (leg.upper - leg.lower)).tolist())

    def _kernel(self, tx, ty, phi, branches, want_q: bool = False):
        """Comfort costs of the closed-form postures (eqs. 8-15) for tips (tx, ty) and foot angles phi, broadcast
        together (e.g. (n, 1) and (G,)), for each branch in ``branches``: a list of cost arrays (+inf where the
        target is out of reach or the posture touches a limit), and with ``want_q`` the postures (3 arrays each).
        The cost is :func:`~pinleg.solvers._common.posture_cost`, C(q) = -log prod_i (q_max,i - q_i)(q_i - q_min,i)
        + sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2, computed inline: one log per posture, no checks."""
        k = self._k
        a3 = phi - k["tip"]
        c3, s3_ = cos_sin(a3 + k["beta3"])
        dx = (tx - k["hx"]) - k["l3"] * c3                                   # eq. 8
        dy = (ty - k["hy"]) - k["l3"] * s3_
        c2 = (dx * dx + dy * dy - k["ll"]) * k["inv2"]                       # eq. 10
        reach = np.abs(c2) <= 1 + 1e-12
        c2 = np.clip(c2, -1.0, 1.0)
        kappa = np.arccos(c2)                                                # eqs. 11-12
        psi = np.arctan2(k["l2"] * np.sqrt(1.0 - c2 * c2), k["l1"] + k["l2"] * c2)
        theta = np.arctan2(dy, dx)
        s1, s2, s3 = k["s"]
        base1 = s1 * theta - k["k1"]
        base3 = s3 * (a3 + k["k3"]) - s3 * theta
        costs, qs = [], []
        for b in branches:
            sb = s2 * b
            q = (base1 - (s1 * sb) * psi, b * kappa + k["k2"], base3 + (s3 * sb) * (psi - kappa))   # eqs. 14-15
            q = tuple(self._wrap(qj, j) for j, qj in enumerate(q))
            cost = prod = low = None
            for j, qj in enumerate(q):
                f = (k["hi"][j] - qj) * (qj - k["lo"][j])   # <= 0 exactly when joint j is at or beyond a limit
                t = (qj - k["qc"][j]) * k["scale"][j]
                if cost is None:
                    cost, prod, low = t * t, f, f
                else:
                    cost, prod, low = cost + t * t, prod * f, np.minimum(low, f)
            ok = reach & (low > 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                cost = np.where(ok, cost - np.log(np.where(ok, prod, 1.0)), np.inf)
            costs.append(cost)
            qs.append(q)
        return (costs, qs) if want_q else costs

    def _breakpoint_constants(self):
        """Per joint limit, what :meth:`_breakpoints` needs: radii^2 of the ankle from the hip (reach, knee
        limits), thigh directions at the hip limits, and the rigid shank-foot vector w (|w|, angle) at the ankle
        limits."""
        k = self._k
        l1, l2, l3 = k["l1"], k["l2"], k["l3"]
        c = self._chain
        s, ang = [float(v) for v in c["signs"]], [float(v) for v in c["angles"]]
        b1, b2, b3 = float(c["beta1"]), float(c["beta2"]), float(c["beta3"])
        self._radii2 = [(l1 + l2) ** 2, (l1 - l2) ** 2] + [l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(lim - k["k2"])
                                                           for lim in (k["lo"][1], k["hi"][1])]
        self._hip_dirs = [s[0] * lim + ang[0] + b1 for lim in (k["lo"][0], k["hi"][0])]
        self._ankle_ws = []
        for lim in (k["lo"][2], k["hi"][2]):
            cl = b2 - b3 - ang[2] - s[2] * lim
            wx, wy = l3 + l2 * np.cos(cl), l2 * np.sin(cl)
            self._ankle_ws.append((float(np.hypot(wx, wy)), float(np.arctan2(wy, wx))))

    def _branch_can_fit(self, b: float) -> bool:
        """Whether branch b can be strictly inside the knee's limits for some target: q2 = b kappa + K2 with kappa in
        [0, pi] sweeps [K2, K2 + b pi]; the branch is searched only if that interval, modulo 2 pi, meets
        (q_min,2, q_max,2). (For the reference leg the backward knee, b = -1, never does.)"""
        k = self._k
        v0, v1 = sorted((k["k2"], k["k2"] + b * np.pi))
        return any(max(v0, k["lo"][1] + TWO_PI * m) < min(v1, k["hi"][1] + TWO_PI * m) for m in range(-3, 4))

    def _wrap(self, q, j):
        """The 2 pi representative of q nearest the middle of joint j's range."""
        mid = self._k["mid"][j]
        return q - TWO_PI * np.floor((q - mid + np.pi) / TWO_PI)

    # ------------------------------------------------------------------ the solve
    def _solve_batch(self, task, targets, q0):
        if task.dim != 2:
            raise OptionError("the analytical method solves 2-D sagittal targets only")
        n = len(targets)
        if self.theta0 is not None:
            best_phi = np.full(n, np.pi / 2 - self.theta0)
            best_q, best_branch, feasible = np.empty((n, 3)), np.empty(n), np.empty(n, dtype=bool)
            for i in range(0, n, _CHUNK):
                t = targets[i:i + _CHUNK]
                costs, qs = self._kernel(t[:, 0], t[:, 1], best_phi[i:i + _CHUNK], self._live, want_q=True)
                cost, branch = np.full(len(t), np.inf), np.full(len(t), self.branches[0])
                q = np.zeros((len(t), 3))
                for b, cb, qb in zip(self._live, costs, qs):
                    better = cb < cost
                    cost[better], branch[better] = cb[better], b
                    q[better] = np.stack(qb, axis=-1)[better]
                best_q[i:i + _CHUNK], best_branch[i:i + _CHUNK] = q, branch
                feasible[i:i + _CHUNK] = np.isfinite(cost)
            iterations = np.zeros(n, dtype=int)
            q_closed = best_q.copy()
            if not np.all(feasible):  # neither branch in limits: the one whose clipped posture is closest
                sub = np.flatnonzero(~feasible)
                _, qs = self._kernel(targets[sub, 0], targets[sub, 1], best_phi[sub], self.branches, want_q=True)
                q = np.stack([np.stack(qb, axis=-1) for qb in qs], axis=1)     # (n, B, 3)
                kk = np.argmin(self._clipped_errors(targets[sub], q), axis=1)
                q_closed[sub] = q[np.arange(len(sub)), kk]
                best_q[sub] = clip(self.leg, q_closed[sub])
                best_branch[sub] = self.branches[kk]
            reasons = [StopReason.CONVERGED if f else StopReason.NO_CLOSED_FORM_THETA0 for f in feasible]
        else:
            best_q, best_phi, best_branch, feasible, iterations = self._search(targets)
            q_closed = best_q.copy()
            reasons = [StopReason.CONVERGED if f else StopReason.NO_CLOSED_FORM for f in feasible]
            for i in np.flatnonzero(~feasible):
                if self.options.fallback:
                    q_ls, nfev = bounded_least_squares(task, targets[i], clip(self.leg, best_q[i]))
                    if task.error(q_ls, targets[i]) < task.error(clip(self.leg, best_q[i]), targets[i]):
                        best_q[i] = q_ls
                        reasons[i] = StopReason.CLOSEST_BY_LEAST_SQUARES
                        iterations[i] += nfev
                best_q[i] = clip(self.leg, best_q[i])
                best_phi[i] = self.leg.foot_angle(best_q[i])
        extra = {"theta0": np.pi / 2 - best_phi, "branch": best_branch.astype(int), "foot_angle": best_phi,
                 "q_closed_form": q_closed}
        return RawBatch(best_q, iterations, reasons, extra)

    def _search(self, targets):
        """Comfort-optimal (phi, branch) per target, in chunks of at most ``_CHUNK`` targets
        (:meth:`_search_chunk`). Returns q, phi, branch, feasible mask, iterations (Brent evaluations)."""
        n = len(targets)
        lo, hi = self.foot_angle_range()
        full = hi - lo >= TWO_PI
        if full:
            lo, hi = -np.pi, np.pi
        out = dict(q=np.empty((n, 3)), phi=np.empty(n), branch=np.empty(n), feasible=np.empty(n, dtype=bool),
                   iterations=np.zeros(n, dtype=int))
        for i in range(0, n, _CHUNK):
            part = self._search_chunk(targets[i:i + _CHUNK], lo, hi, full)
            for key, value in zip(("q", "phi", "branch", "feasible", "iterations"), part):
                out[key][i:i + _CHUNK] = value
        return out["q"], out["phi"], out["branch"], out["feasible"], out["iterations"]

    def _search_chunk(self, targets, lo, hi, full):
        """One chunk of :meth:`_search`: the exact in-limit intervals of phi between the breakpoints
        (:meth:`_breakpoints`), ``grid`` Chebyshev samples in each for each live branch, Brent's method around the
        best sample of each interval, and the best over intervals and branches."""
        n = len(targets)
        tx, ty = targets[:, 0], targets[:, 1]
        bp = self._breakpoints(targets, lo, hi, full)
        a, b = bp[:, :-1], bp[:, 1:]
        valid = np.isfinite(a) & np.isfinite(b) & (b - a > 1e-12)
        mid = np.where(valid, 0.5 * (a + b), lo)
        ti, lo_i, hi_i, br = [], [], [], []
        for branch in self._live:   # an interval is in the limits where its midpoint is (nothing changes inside)
            ok = valid & np.isfinite(self._kernel(tx[:, None], ty[:, None], mid, (branch,))[0])
            t, k = np.nonzero(ok)
            ti.append(t), lo_i.append(a[t, k]), hi_i.append(b[t, k]), br.append(np.full(len(t), branch))
        ti, lo_i, hi_i, br = (np.concatenate(v) if v else np.empty(0) for v in (ti, lo_i, hi_i, br))
        ti = ti.astype(int)
        q, phi = np.empty((n, 3)), np.zeros(n)
        branch_out, iterations = np.full(n, self.branches[0]), np.zeros(n, dtype=int)
        feasible = np.zeros(n, dtype=bool)
        if ti.size:
            m = self.grid
            nodes = (1.0 - np.cos(np.pi * (np.arange(m) + 0.5) / m)) / 2.0   # denser towards the ends
            ph = lo_i[:, None] + (hi_i - lo_i)[:, None] * nodes
            cost = self._kernel(tx[ti, None], ty[ti, None], ph, (br[:, None],))[0]
            # the two lowest local minima of the samples in each interval (the cost can have two valleys)
            pad = np.pad(cost, ((0, 0), (1, 1)), constant_values=np.inf)
            local = np.where((cost <= pad[:, :-2]) & (cost <= pad[:, 2:]), cost, np.inf)
            k = np.argmin(local, axis=1)
            rows = np.arange(len(ti))
            local[rows, k] = np.inf
            k2 = np.argmin(local, axis=1)
            second = np.flatnonzero(np.isfinite(local[rows, k2]))
            ti, lo_i, hi_i, br = (np.concatenate([v, v[second]]) for v in (ti, lo_i, hi_i, br))
            ph = np.concatenate([ph, ph[second]])
            cost = np.concatenate([cost, cost[second]])
            k = np.concatenate([k, k2[second]])
            rows = np.arange(len(ti))
            x0, f0 = ph[rows, k], cost[rows, k]
            left = np.where(k > 0, ph[rows, np.maximum(k - 1, 0)], lo_i)
            right = np.where(k < m - 1, ph[rows, np.minimum(k + 1, m - 1)], hi_i)
            x, fx, count = self._brent(targets[ti], left, right, br, x0, f0)
            order = np.lexsort((fx, ti))                       # per target, its best interval first
            first = order[np.r_[True, ti[order][1:] != ti[order][:-1]]]
            first = first[np.isfinite(fx[first])]
            t = ti[first]
            phi[t], branch_out[t], iterations[t], feasible[t] = x[first], br[first], count[first], True
            _, qs = self._kernel(tx[t], ty[t], phi[t], (branch_out[t],), want_q=True)
            q[t] = np.stack(qs[0], axis=-1)
        none = np.flatnonzero(~feasible)
        if none.size:  # no in-limit closed form: the grid point whose clipped posture comes closest
            grid = self._grid_chunk(targets[none], lo, hi, _FALLBACK_GRID, full)
            q[none], phi[none], branch_out[none] = grid["q"], grid["phi"], grid["branch"]
        return q, phi, branch_out, feasible, iterations

    def _breakpoints(self, targets, lo, hi, full):
        """The foot angles phi (n, m), sorted (NaN last), where a closed-form posture of either branch can enter or
        leave the limits, with the search window's ends: between two of them, being in the limits does not change.
        Each is a circle-circle intersection, with P = E - H and alpha = phi - tip_angle + beta3 the foot link's
        direction, the ankle d = P - l3 u(alpha) on a circle of radius l3 around P:

        - reach and knee limits (q2 depends on |d| only): |d| = l1 + l2, |l1 - l2|, and the knee's limit radii
          |d|^2 = l1^2 + l2^2 + 2 l1 l2 cos(q2,lim - K2) (eq. 10);
        - hip limits: the knee at K = l1 u(gamma_lim), |P - K - l3 u(alpha)| = l2;
        - ankle limits: shank and foot form a rigid pair, K = P - R(alpha) w with w = l3 u(0) + l2 u(c_lim),
          |K| = l1.

        A breakpoint that does not bound the feasible set (the other branch's, say) only splits an interval."""
        k = self._k
        l1, l2, l3 = k["l1"], k["l2"], k["l3"]
        px, py = targets[:, 0] - k["hx"], targets[:, 1] - k["hy"]
        rp2 = px * px + py * py
        rp = np.sqrt(rp2)
        ap = np.arctan2(py, px)
        alphas = []
        with np.errstate(divide="ignore", invalid="ignore"):
            def around(cx, cy, r2):  # |C - l3 u(alpha)| = r: cos(alpha - atan2(C)) = (|C|^2 + l3^2 - r^2) / (2 l3 |C|)
                cc = (cx * cx + cy * cy + l3 * l3 - r2) / (2.0 * l3 * np.sqrt(cx * cx + cy * cy))
                ac = np.arccos(np.where(np.abs(cc) <= 1.0, cc, np.nan))
                c0 = np.arctan2(cy, cx)
                return [c0 + ac, c0 - ac]

            for r2 in self._radii2:
                alphas += around(px, py, r2)
            for g in self._hip_dirs:
                alphas += around(px - l1 * np.cos(g), py - l1 * np.sin(g), l2 * l2)
            for w, aw in self._ankle_ws:
                cc = (rp2 + w * w - l1 * l1) / (2.0 * rp * w)
                ac = np.arccos(np.where(np.abs(cc) <= 1.0, cc, np.nan))
                alphas += [ap - aw + ac, ap - aw - ac]
        phi = np.stack(alphas, axis=1) + (k["tip"] - k["beta3"])
        base = -np.pi if full else lo
        phi = base + np.mod(phi - base, TWO_PI)
        if not full:
            phi[phi > hi] = np.nan
        n = len(targets)
        bp = np.concatenate([np.full((n, 1), base), phi, np.full((n, 1), base + TWO_PI if full else hi)], axis=1)
        bp.sort(axis=1)
        return bp

    def _brent(self, targets, a, b, branch, x0, f0, xatol: float = 1e-10):
        """Brent's method (parabolic interpolation safeguarded by golden sections, as scipy's ``fminbound``),
        vectorised over targets: the comfort cost over phi in [a, b] per target, from the grid point x0 (cost
        f0), at most ``max_iterations`` evaluations. Returns (phi, cost, evaluations) of the best point seen."""
        gm = 0.5 * (3.0 - np.sqrt(5.0))
        sqrt_eps = np.sqrt(2.2e-16)
        tx, ty = targets[:, 0], targets[:, 1]
        xf, fx = x0.copy(), f0.copy()
        nfc, fnfc, fulc, ffulc = xf.copy(), fx.copy(), xf.copy(), fx.copy()
        e, rat = np.zeros_like(xf), np.zeros_like(xf)
        count = np.zeros(len(xf), dtype=int)
        act = np.ones(len(xf), dtype=bool)
        idx = np.arange(len(xf))                     # the working set (compacted as targets converge)
        out_x, out_f, out_n = xf.copy(), fx.copy(), count.copy()
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            for _ in range(self.max_iterations):
                xm = 0.5 * (a + b)
                tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
                tol2 = 2.0 * tol1
                act &= np.abs(xf - xm) > tol2 - 0.5 * (b - a)
                left = np.count_nonzero(act)
                if left == 0:
                    break
                if left <= len(idx) // 2:
                    done = ~act
                    out_x[idx[done]], out_f[idx[done]], out_n[idx[done]] = xf[done], fx[done], count[done]
                    idx, tx, ty, branch = idx[act], tx[act], ty[act], branch[act]
                    a, b, xf, fx, nfc, fnfc, fulc, ffulc, e, rat, count, xm, tol1, tol2 = (
                        v[act] for v in (a, b, xf, fx, nfc, fnfc, fulc, ffulc, e, rat, count, xm, tol1, tol2))
                    act = np.ones(left, dtype=bool)
                r = (xf - nfc) * (fx - ffulc)
                qq = (xf - fulc) * (fx - fnfc)
                p = (xf - fulc) * qq - (xf - nfc) * r
                qq = 2.0 * (qq - r)
                p = np.where(qq > 0.0, -p, p)
                qq = np.abs(qq)
                parabola = ((np.abs(e) > tol1) & (np.abs(p) < np.abs(0.5 * qq * e)) & (p > qq * (a - xf))
                            & (p < qq * (b - xf)))
                prat = p / qq
                xp = xf + prat
                edge = ((xp - a) < tol2) | ((b - xp) < tol2)
                d = xm - xf
                prat = np.where(edge, tol1 * (np.sign(d) + (d == 0)), prat)
                egold = np.where(xf >= xm, a - xf, b - xf)
                e = np.where(act, np.where(parabola, rat, egold), e)
                rat = np.where(act, np.where(parabola, prat, gm * egold), rat)
                x = xf + (np.sign(rat) + (rat == 0)) * np.maximum(np.abs(rat), tol1)
                fu = self._kernel(tx, ty, x, (branch,))[0]
                fu = np.where(np.isnan(fu), np.inf, fu)
                count += act
                down = act & (fu <= fx)
                up = act & ~down
                right = x >= xf
                a = np.where(down & right, xf, np.where(up & ~right, x, a))
                b = np.where(down & ~right, xf, np.where(up & right, x, b))
                shift1 = up & ((fu <= fnfc) | (nfc == xf))
                shift2 = up & ~shift1 & ((fu <= ffulc) | (fulc == xf) | (fulc == nfc))
                fulc, ffulc = (np.where(down | shift1, nfc, np.where(shift2, x, fulc)),
                               np.where(down | shift1, fnfc, np.where(shift2, fu, ffulc)))
                nfc, fnfc = np.where(down, xf, np.where(shift1, x, nfc)), np.where(down, fx, np.where(shift1, fu, fnfc))
                xf, fx = np.where(down, x, xf), np.where(down, fu, fx)
        out_x[idx], out_f[idx], out_n[idx] = xf, fx, count
        xf, fx, count = out_x, out_f, out_n
        return xf, fx, count

    def _clipped_errors(self, targets, q):
        """Tip distances (n, K) of the candidates q (n, K, 3) clipped into the limits, to targets (n, 2)."""
        n, k = q.shape[:2]
        tips = self.leg.fk(clip(self.leg, q).reshape(-1, 3)).reshape(n, k, 2)
        return np.linalg.norm(tips - targets[:, None, :], axis=-1)

    def _grid_chunk(self, targets, lo, hi, points, full):
        n = len(targets)
        phis = np.linspace(lo, hi, points, endpoint=not full)
        step = np.full(n, phis[1] - phis[0])
        q, cost = self._candidates(targets, np.broadcast_to(phis, (n, points)), self.branches)
        flat = cost.reshape(n, -1)
        k = np.argmin(flat, axis=1)
        g, b = np.unravel_index(k, cost.shape[1:])
        rows = np.arange(n)
        best_cost = flat[rows, k]
        # unreachable everywhere: the grid point whose closed form (clipped into the limits) comes closest
        none = ~np.isfinite(best_cost)
        if np.any(none):
            sub = np.flatnonzero(none)
            errs = self._clipped_errors(targets[sub], q[sub].reshape(len(sub), -1, 3))
            kk = np.argmin(errs, axis=1)
            g[sub], b[sub] = np.unravel_index(kk, cost.shape[1:])
        return {"q": q[rows, g, b], "phi": phis[g].astype(float), "branch": self.branches[b].copy(),
                "cost": best_cost, "step": step}

    def solve_sequence(self, targets, q0=None):
        """A trajectory's samples are independent for a closed form: the batch path (q0 is not used)."""
        return self.solve_many(check_targets(targets), q0)
