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
- eq. 14, corrected (NOTES.md): gamma1 = atan2(Dy - Hy, Dx - Hx) - atan2(l2 sin delta, l1 + l2 cos delta) with
  delta = gamma2 - gamma1 = s2 kappa the angle between the link directions; for the reference leg (s2 = -1,
  delta = -theta2) this is theta1 = atan2(Dy, Dx) + atan2(L2 sin t2, L1 + L2 cos t2). The printed eq. 14 swaps
  the atan2 arguments and the knee sign; FK(IK(p)) = p holds to rounding only with the corrected form;
- eq. 15: the ankle from phi: q3 = s3 (A3 - A2 - a2), i.e. theta3 = pi/2 - theta1 + theta2 - theta0.

Each angle is taken as its 2 pi representative nearest the middle of its range.

When theta0 is not given, the foot angle and branch are chosen inside the limits by the comfort objective
C(q) = b(q) + sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2 (:func:`~pinleg.solvers._common.posture_cost`: the
log barrier of comfort.py plus the range-normalised squared distance to the comfort centre, eq. 3) by a 1-D
search over phi: a dense grid (``grid`` points over the foot angles the limits allow) for both branches, then a
vectorised golden-section refinement (``max_iterations`` steps) in the grid cell around the best point; samples
with no in-limit point on the grid are searched again on a grid ``fine`` times denser. A target that still has
no closed-form answer inside the limits (unreachable, or reachable only outside them) gets the closest posture in
the limits by bounded least squares (:func:`~pinleg.solvers._common.bounded_least_squares`) and
``success=False`` unless that posture reaches it.
"""

from __future__ import annotations

import numpy as np

from ..errors import OptionError
from . import register
from ._common import TWO_PI, BatchSolver, bounded_least_squares, clip, count, polar, positive, posture_cost, wrap_near
from .base import check_targets

_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


@register
class AnalyticalSolver(BatchSolver):
    """Closed-form IK of a planar 3R chain (eqs. 8-15), with the foot orientation given or chosen by comfort.

    Options: ``tol`` (m, success threshold, default 1e-10: the closed form is exact to rounding, ~1e-15 m),
    ``max_iterations`` (golden-section steps refining theta0, default 60, interval shrinks by 0.618 per step),
    ``theta0`` (rad, eq. 15's foot orientation, phi = pi/2 - theta0; None: chosen by comfort), ``branch``
    ("best": the in-limit branch of lower comfort cost; +1 or -1: the sign of S2, eq. 11), ``grid`` (points of
    the theta0 grid, default 360), ``fine`` (refinement factor of the second grid for samples the first one
    misses, default 25), ``fallback`` (bounded least squares for targets with no in-limit closed form, True).
    ``extra`` holds ``theta0``, ``branch``, ``foot_angle`` and ``q_closed_form`` (the closed-form angles before
    any clipping: for a branch outside the limits, the returned q is clipped into them).
    """

    name = "analytical"
    respects_limits = True
    defaults = {"tol": 1e-10, "max_iterations": 60, "theta0": None, "branch": "best", "grid": 360, "fine": 25,
                "fallback": True}

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        o = self.options
        if o["theta0"] is not None:
            try:
                self.theta0 = float(o["theta0"])
            except (TypeError, ValueError):
                raise OptionError(f"theta0 must be an angle in rad or None, got {o['theta0']!r}") from None
            if not np.isfinite(self.theta0):
                raise OptionError(f"theta0 must be finite, got {self.theta0}")
        else:
            self.theta0 = None
        branch = o["branch"]
        if isinstance(branch, str) and branch == "best":
            self.branches = np.array([1.0, -1.0])
        elif not isinstance(branch, bool) and branch in (1, -1):
            self.branches = np.array([float(branch)])
        else:
            raise OptionError(f"branch must be 'best', +1 or -1 (the sign of S2, eq. 11), got {branch!r}")
        self.grid = count(o, "grid", 3)
        self.fine = count(o, "fine", 1)
        positive(o, "tol")
        self._chain = self._read_chain(leg)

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

    # ------------------------------------------------------------------ the solve
    def _solve_batch(self, task, targets, q0):
        if task.dim != 2:
            raise OptionError("the analytical method solves 2-D sagittal targets only")
        n = len(targets)
        if self.theta0 is not None:
            phi = np.full((n, 1), np.pi / 2 - self.theta0)
            q, cost = self._candidates(targets, phi, self.branches)
            q, cost = q[:, 0], cost[:, 0]                                      # (N, B, 3), (N, B)
            k = np.argmin(cost, axis=1)
            rows = np.arange(n)
            best_q, best_phi, best_branch = q[rows, k], phi[:, 0], self.branches[k]
            feasible = np.isfinite(cost[rows, k])
            iterations = np.zeros(n, dtype=int)
            q_closed = best_q.copy()
            if not np.all(feasible):  # neither branch in limits: the one whose clipped posture is closest
                errs = self._clipped_errors(targets[~feasible], q[~feasible])
                kk = np.argmin(errs, axis=1)
                sub = np.flatnonzero(~feasible)
                q_closed[sub] = q[sub, kk]
                best_q[sub] = clip(self.leg, q[sub, kk])
                best_branch[sub] = self.branches[kk]
            reasons = ["converged" if f else "no closed-form solution inside the limits for this theta0"
                       for f in feasible]
        else:
            best_q, best_phi, best_branch, feasible, iterations = self._search(targets)
            q_closed = best_q.copy()
            reasons = ["converged" if f else "" for f in feasible]
            for i in np.flatnonzero(~feasible):
                reasons[i] = "no closed-form solution inside the limits"
                if self.options["fallback"]:
                    q_ls, nfev = bounded_least_squares(task, targets[i], clip(self.leg, best_q[i]))
                    if task.error(q_ls, targets[i]) < task.error(clip(self.leg, best_q[i]), targets[i]):
                        best_q[i] = q_ls
                        reasons[i] = "no closed-form solution inside the limits: closest posture by bounded " \
                                     "least squares"
                        iterations[i] += nfev
                best_q[i] = clip(self.leg, best_q[i])
                best_phi[i] = self.leg.foot_angle(best_q[i])
        extra = {"theta0": np.pi / 2 - best_phi, "branch": best_branch.astype(int), "foot_angle": best_phi,
                 "q_closed_form": q_closed}
        return best_q, iterations, reasons, extra

    def _search(self, targets):
        """Comfort-optimal (phi, branch) per target: grid over phi, finer grid where nothing was found, then a
        golden-section refinement of the best cell. Returns q, phi, branch, feasible mask, iterations."""
        n = len(targets)
        lo, hi = self.foot_angle_range()
        full = hi - lo >= TWO_PI
        if full:
            lo, hi = -np.pi, np.pi
        best = self._grid(targets, lo, hi, self.grid, full)
        c = self._chain
        within_reach = np.linalg.norm(targets - c["hip"], axis=1) <= c["l1"] + c["l2"] + c["l3"] + 1e-12
        missing = ~np.isfinite(best["cost"]) & within_reach   # beyond the straight chain's reach: no second grid
        if np.any(missing) and self.fine > 1:
            again = self._grid(targets[missing], lo, hi, self.grid * self.fine, full)
            for key in best:
                best[key][missing] = again[key]
        feasible = np.isfinite(best["cost"])
        iterations = np.zeros(n, dtype=int)
        if np.any(feasible):
            idx = np.flatnonzero(feasible)
            q, phi, it = self._golden(targets[idx], best["phi"][idx] - best["step"][idx],
                                      best["phi"][idx] + best["step"][idx], best["branch"][idx],
                                      best["phi"][idx], best["cost"][idx], best["q"][idx])
            best["q"][idx], best["phi"][idx] = q, phi
            iterations[idx] = it
        return best["q"], best["phi"], best["branch"], feasible, iterations

    def _clipped_errors(self, targets, q):
        """Tip distances (n, K) of the candidates q (n, K, 3) clipped into the limits, to targets (n, 2)."""
        n, k = q.shape[:2]
        tips = self.leg.fk(clip(self.leg, q).reshape(-1, 3)).reshape(n, k, 2)
        return np.linalg.norm(tips - targets[:, None, :], axis=-1)

    def _grid(self, targets, lo, hi, points, full, budget: int = 400_000):
        """The best grid point per target, in chunks of at most ``budget`` candidate postures per branch."""
        rows = max(1, budget // points)
        parts = [self._grid_chunk(targets[i:i + rows], lo, hi, points, full) for i in range(0, len(targets), rows)]
        return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}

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

    def _golden(self, targets, a, b, branch, phi0, cost0, q0):
        """Vectorised golden-section search of the comfort cost over phi in [a, b] per target, keeping the best
        point seen (the grid's point included)."""
        def evaluate(phi):
            q, reachable = self.closed_form(targets, phi, branch)
            cost = np.where(reachable & self.leg.within_limits(q), posture_cost(self.leg, q), np.inf)
            return q, cost

        best_phi, best_cost, best_q = phi0.copy(), cost0.copy(), q0.copy()
        x1, x2 = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
        (q1, f1), (q2, f2) = evaluate(x1), evaluate(x2)
        iterations = 0
        for _ in range(self.max_iterations):
            for x, fx, qx in ((x1, f1, q1), (x2, f2, q2)):
                better = fx < best_cost
                best_phi[better], best_cost[better], best_q[better] = x[better], fx[better], qx[better]
            iterations += 1
            if np.max(b - a) < 1e-12:
                break
            left = f1 < f2  # the minimum is in [a, x2]: drop (x2, b]; else drop [a, x1)
            b, a = np.where(left, x2, b), np.where(left, a, x1)
            new = np.where(left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
            qn, fn = evaluate(new)
            lq = left[:, None]
            x1, x2 = np.where(left, new, x2), np.where(left, x1, new)
            f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
            q1, q2 = np.where(lq, qn, q2), np.where(lq, q1, qn)
        return best_q, best_phi, iterations

    def solve_sequence(self, targets, q0=None):
        """A trajectory's samples are independent for a closed form: the batch path (q0 is not used)."""
        return self.solve_many(check_targets(targets), q0)
