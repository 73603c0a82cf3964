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
C(q) = b(q) + sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2 (:func:`~pinleg.solvers.costs.posture_cost`: the
log barrier of comfort.py plus the range-normalised squared distance to the comfort centre, eq. 3) by a 1-D
search over phi:

1. the breakpoints: the foot angles where a closed-form posture can enter or leave the limits are circle-circle
   intersections (reach and knee limits: the ankle's distance from the hip; hip and ankle limits: the knee's
   position), computed in closed form (:func:`pinleg.kernels.analytical.breakpoints_into`); between two of them
   being in the limits does not change, so the in-limit intervals of phi are exact (no narrow interval is missed);
   neighbouring in-limit intervals are merged;
2. in each in-limit interval and branch, the cost's slope dC/dphi and curvature d2C/dphi2 (exact, by the chain rule
   through the closed form) at ``grid`` equally spaced Chebyshev angles of the interval (denser towards its ends,
   where the barrier rises and where a straight or folded knee makes the closed form a square root); where the
   slope's cubic Hermite interpolant between two of them turns back across zero (a valley hidden between them),
   one more sample there; in every bracket where the slope turns from negative to positive, Newton's method on the
   slope (bisection where a step would leave the bracket), at most ``max_iterations`` evaluations, until the step
   is below 1e-10 (1 + |phi|) rad; its root is looked at for a hidden valley next to it as well;
3. the lowest cost over intervals, valleys and branches. A branch whose knee angle can never be inside the knee's
   limits (the reference leg's backward knee) is not searched.

The search and the theta0-given path run compiled, target by target (:mod:`pinleg.kernels.analytical`: O(1)
memory per target, one log per posture). :meth:`AnalyticalSolver.closed_form` is the same closed form in numpy,
vectorised and broadcast, for callers that choose the foot angle themselves. A target that has no closed-form
answer inside the limits (unreachable, or reachable only outside them) gets the closest posture in the limits by
bounded least squares (:func:`~pinleg.solvers._common.bounded_least_squares`, started from the closest clipped
closed form on a 360-point grid) and ``success=False`` unless that posture reaches it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import OptionError
from ..kernels import analytical as kernel
from . import register
from ._common import TWO_PI, bounded_least_squares, clip
from .base import RawBatch, RawSolution, StopReason, TipCheck
from .batch import BatchSolver
from .costs import posture_cost
from .options import SolverOptions, choice, flag, integer, real


def _reasons(feasible: np.ndarray, otherwise: StopReason) -> list[StopReason]:
    """Per target StopReason.CONVERGED where ``feasible`` (N,) bool, else ``otherwise``, by one indexing of an object
    array (no Python loop over N)."""
    return np.array([otherwise, StopReason.CONVERGED], dtype=object)[feasible.astype(np.intp)].tolist()


def polar(angle: np.ndarray, length=1.0) -> np.ndarray:
    """length (cos angle, sin angle): R(angle) applied to (length, 0), shape (..., 2)."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([length * np.cos(angle), length * np.sin(angle)], axis=-1)


def wrap_near(q: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """q + 2 pi k, the representative of each angle closest to ``centre`` (in [centre - pi, centre + pi))."""
    return centre + np.mod(q - centre + np.pi, TWO_PI) - np.pi


class ClosedForm(NamedTuple):
    """:meth:`AnalyticalSolver.closed_form`'s answer: postures ``q`` (..., 3) rad and ``reachable`` (...) bool."""

    q: np.ndarray
    reachable: np.ndarray


#: Grid of the fallback for targets with no in-limit closed form (the start of the bounded least squares).
_FALLBACK_GRID = 360
#: Nodes per side of the start table (:meth:`AnalyticalSolver.start_table`).
TABLE_NODES = 128
#: Batches of at least this many targets use the start table (a single target or a small batch never makes it).
TABLE_MIN_BATCH = 256
#: A cell is safe where, at each of its corners, the second lowest minimum's cost exceeds the lowest by this much.
TABLE_MARGIN = 0.05
#: ... and the corners' optimal foot angles (same branch) lie within this many rad of each other.
TABLE_SPREAD = 0.2
#: A safe cell's Newton bracket: the corners' foot angles widened by this many rad on each side.
TABLE_PAD = 0.05


class FootAngleTable(NamedTuple):
    """The analytical search's start table of foot angles: the full search's optimal foot angles ``phi`` (G, G) rad
    at the nodes of a square grid, per cell ``cells`` (G - 1, G - 1, 3): (branch, 0 where not safe; bracket low,
    high, rad), and ``grid`` (x0, y0, 1 / spacing) (m, m, 1/m)."""

    phi: np.ndarray
    cells: np.ndarray
    grid: tuple


@dataclass(frozen=True)
class AnalyticalOptions(SolverOptions):
    """Options of ``analytical`` (see :class:`AnalyticalSolver`)."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(60, minimum=1, doc="slope evaluations of each Newton refinement of theta0")
    theta0: float | None = real(None, optional=True, unit="rad", doc="foot orientation (None: chosen by comfort)")
    branch: str | int = choice("best", ("best", 1, -1), doc="the sign of S2 (eq. 11), or the best in-limit one")
    grid: int = integer(5, minimum=3, doc="slope samples of theta0 in each in-limit interval")
    fallback: bool = flag(True, doc="bounded least squares for targets with no in-limit closed form")


@register
class AnalyticalSolver(BatchSolver):
    """Closed-form IK of a planar 3R chain (eqs. 8-15), with the foot orientation given or chosen by comfort.

    Options: ``tol`` (m, success threshold, default 1e-10: the closed form is exact to rounding, ~1e-15 m),
    ``max_iterations`` (slope evaluations of each Newton refinement of theta0, default 60; about 3 are used),
    ``theta0`` (rad, eq. 15's foot orientation, phi = pi/2 - theta0; None: chosen by comfort), ``branch``
    ("best": the in-limit branch of lower comfort cost; +1 or -1: the sign of S2, eq. 11), ``grid`` (slope samples
    of theta0 in each in-limit interval, default 5), ``fallback`` (bounded least squares for targets with no
    in-limit closed form, True).
    ``extra`` holds ``theta0``, ``branch``, ``foot_angle`` and ``q_closed_form`` (the closed-form angles before
    any clipping: for a branch outside the limits, the returned q is clipped into them).
    """

    name = "analytical"
    respects_limits = True
    own_default = True   # a closed form needs no start: q0 None reaches the core as None (a given q0 is checked)
    Options = AnalyticalOptions
    options: AnalyticalOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        o = self.options
        self.branches = np.array([1.0, -1.0] if o.branch == "best" else [float(o.branch)])
        self._chain = self._read_chain(leg)
        self._k = self._constants()
        self._live = tuple(b for b in self.branches if self._branch_can_fit(b))
        self.kernel_constants = self._kernel_constants()
        self._packed = kernel.packed(self.kernel_constants)   # the one-target call's form of them
        self._table: FootAngleTable | None = None
        kernel.warmup(self.kernel_constants)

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
    def closed_form(self, targets: np.ndarray, phi: np.ndarray, branch: np.ndarray) -> ClosedForm:
        """Eqs. 8-15 for given foot angles, vectorised: q (..., 3) rad for tips ``targets`` (..., 2) m, foot angles
        ``phi`` (...) rad (the tip frame's absolute angle, phi = pi/2 - theta0) and branches (...) (+-1, the sign
        of S2), all broadcast (e.g. (N, 2), (N,), (N,)); also the reachability mask |C2| <= 1 (eq. 10), as
        :class:`ClosedForm` (q, reachable). q is not clipped: check ``leg.within_limits``. Unreachable poses use
        C2 clipped into [-1, 1]: the arm straightened or folded towards the target."""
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
        return ClosedForm(wrap_near(q, mid), reachable)

    def candidates(self, targets, phi, branches):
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

    def _kernel_constants(self) -> kernel.Planar3R:
        """The compiled kernels' constants (:class:`pinleg.kernels.analytical.Planar3R`), with, per joint limit, what
        the breakpoints need: radii^2 of the ankle from the hip (:meth:`_knee_radii2`), thigh directions at the hip
        limits (so the knee's place), and the rigid shank-foot vector w (|w|, angle) at the ankle limits; and what
        the in-limit test of :func:`~pinleg.kernels.analytical.inside_fast` needs (:meth:`_inside_constants`)."""
        k, c = self._k, self._chain
        l1, l2, l3 = k["l1"], k["l2"], k["l3"]
        s, ang = [float(v) for v in c["signs"]], [float(v) for v in c["angles"]]
        b1, b2, b3 = float(c["beta1"]), float(c["beta2"]), float(c["beta3"])
        radii2 = self._knee_radii2()
        hip_dirs = [s[0] * lim + ang[0] + b1 for lim in (k["lo"][0], k["hi"][0])]
        ankle_w, ankle_aw = [], []
        for lim in (k["lo"][2], k["hi"][2]):
            cl = b2 - b3 - ang[2] - s[2] * lim
            wx, wy = l3 + l2 * np.cos(cl), l2 * np.sin(cl)
            ankle_w.append(float(np.hypot(wx, wy)))
            ankle_aw.append(float(np.arctan2(wy, wx)))
        lo, hi = self.foot_angle_range()
        full = hi - lo >= TWO_PI
        def tup(values) -> tuple:  # plain floats: one compiled signature for every chain
            return tuple(float(v) for v in np.ravel(values))

        live = tup(self._live) or (float(self.branches[0]),)
        return kernel.Planar3R(
            signs=tup(s), k1=k["k1"], k2=k["k2"], k3=k["k3"], hx=k["hx"], hy=k["hy"], l1=l1, l2=l2, l3=l3,
            beta3=k["beta3"], tip_angle=k["tip"], ll=k["ll"], inv2=k["inv2"], lower=tup(k["lo"]), upper=tup(k["hi"]),
            mid=tup(k["mid"]), centre=tup(k["qc"]), scale=tup(k["scale"]), radii2=tup((radii2 * 4)[:4]),
            n_radii=len(radii2), **self._inside_constants(live),
            hip_knees=tup([[l1 * np.cos(g), l1 * np.sin(g)] for g in hip_dirs]), ankle_w=tup(ankle_w),
            ankle_aw=tup(ankle_aw), branches=(live + live)[:2], n_branches=len(self._live),
            first_branch=float(self.branches[0]),
            lo=-np.pi if full else float(lo), hi=np.pi if full else float(hi), full=bool(full),
            grid=int(self.options.grid), max_evaluations=int(self.max_iterations))

    def _knee_pieces(self, b: float) -> list[tuple[float, float]]:
        """The knee angles kappa in [0, pi] (eq. 12) at which branch b's knee is strictly inside its limits, as
        intervals (lo, hi): q2 = b kappa + K2 taken nearest the middle of the knee's range, inside it where
        cos(b kappa + K2 - mid) > cos(half range)."""
        k = self._k
        mid, half = (k["lo"][1] + k["hi"][1]) / 2, (k["hi"][1] - k["lo"][1]) / 2
        c = k["k2"] - mid
        cuts = sorted({0.0, np.pi} | {b * (e - c + TWO_PI * m) for e in (-half, half) for m in range(-3, 4)})
        cuts = [v for v in cuts if 0.0 <= v <= np.pi]
        pieces: list[tuple[float, float]] = []
        for u, v in zip(cuts[:-1], cuts[1:]):
            if v - u > 1e-12 and np.cos(b * (u + v) / 2 + c) > np.cos(half):
                if pieces and pieces[-1][1] == u:
                    pieces[-1] = (pieces[-1][0], v)
                else:
                    pieces.append((u, v))
        return pieces

    def _knee_radii2(self) -> list[float]:
        """Squared distances |D|^2 = l1^2 + l2^2 + 2 l1 l2 cos kappa of the ankle from the hip where a live branch's
        knee enters or leaves its limits or the reach (the ends of :meth:`_knee_pieces`), without repeats (the
        reference leg's straight knee is its limit and the reach at once): at most 4, else the reach and both knee
        limits (a superset)."""
        k = self._k
        l1, l2, _ = self.link_lengths
        ends = {e for b in self._live for piece in self._knee_pieces(b) for e in piece}
        radii: list[float] = []
        for r2 in sorted(l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(e) for e in ends):
            if not radii or r2 - radii[-1] > 1e-12:
                radii.append(float(r2))
        if not radii or len(radii) > 4:
            radii = [(l1 + l2) ** 2, (l1 - l2) ** 2] + [l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(lim - k["k2"])
                                                        for lim in (k["lo"][1], k["hi"][1])]
        return radii

    def _inside_constants(self, live: tuple) -> dict:
        """What :func:`~pinleg.kernels.analytical.inside_fast` needs: per live branch the range of C2 (eq. 10) where
        its knee is inside the limits (``knee_c2``), the thigh's middle direction and cos of half the hip's range
        (``hip_mid``, ``hip_cos``), the foot's middle angle to the shank and l2 cos of half the ankle's range
        (``ankle_mid``, ``ankle_cos``); ``fast_inside`` False where a knee's range is two pieces or a range is 2 pi
        wide (the test then is :func:`~pinleg.kernels.analytical.inside_at`)."""
        k, c = self._k, self._chain
        pieces = [self._knee_pieces(b) for b in live]
        knee = [(np.cos(p[0][1]), np.cos(p[0][0])) if len(p) == 1 else (1.0, -1.0) for p in pieces]
        mid, half = (np.array(k["lo"]) + np.array(k["hi"])) / 2, (np.array(k["hi"]) - np.array(k["lo"])) / 2
        s = [float(v) for v in c["signs"]]
        hip = s[0] * (k["k1"] + mid[0])
        ankle = k["k3"] - k["beta3"] - s[2] * mid[2]
        fast = all(len(p) == 1 for p in pieces) and half[0] < np.pi and half[2] < np.pi
        return dict(knee_c2=tuple(float(v) for v in np.ravel((knee * 2)[:2])),
                    hip_mid=(float(np.cos(hip)), float(np.sin(hip))), hip_cos=float(np.cos(half[0])),
                    ankle_mid=(float(np.cos(ankle)), float(np.sin(ankle))),
                    ankle_cos=float(k["l2"] * np.cos(half[2])), fast_inside=bool(fast))

    def _branch_can_fit(self, b: float) -> bool:
        """Whether branch b can be strictly inside the knee's limits for some target: q2 = b kappa + K2 with kappa in
        [0, pi] sweeps [K2, K2 + b pi]; the branch is searched only if that interval, modulo 2 pi, meets
        (q_min,2, q_max,2). (For the reference leg the backward knee, b = -1, never does.)"""
        k = self._k
        v0, v1 = sorted((k["k2"], k["k2"] + b * np.pi))
        return any(max(v0, k["lo"][1] + TWO_PI * m) < min(v1, k["hi"][1] + TWO_PI * m) for m in range(-3, 4))

    # ------------------------------------------------------------------ the solve
    def _solve(self, task, target, q0):
        """One target: the compiled search with the verdict's numbers of its answer
        (:func:`~pinleg.kernels.analytical.comfort_search_verdict`, the RawSolution's ``check``), or the closed form
        at the given theta0 (:func:`~pinleg.kernels.analytical.given_foot_angle_packed`); a target with no in-limit
        closed form takes the batch path (its fallback). A closed form needs no start: q0 is not used."""
        if task.dim == 2:
            q, check = np.empty(3), None
            tx, ty = target.tolist()
            if self.options.theta0 is None:   # a planar 3R chain: the task has its verdict constants
                ints, floats = task.verdict_constants
                phi, branch, evaluations, found, error, inside = kernel.comfort_search_verdict(
                    self._packed, ints, floats, self._lower_array, self._upper_array, tx, ty, q)
                check = TipCheck(error, inside)
            else:
                phi, evaluations = np.pi / 2 - self.options.theta0, 0
                branch, found = kernel.given_foot_angle_packed(self._packed, tx, ty, phi, q)
            if found:
                extra = {"theta0": np.pi / 2 - phi, "branch": int(branch), "foot_angle": phi, "q_closed_form": q.copy()}
                return RawSolution(q, int(evaluations), StopReason.CONVERGED, extra, "", check)
        return super()._solve(task, target, q0)

    def _solve_batch(self, task, targets, q0):
        if task.dim != 2:
            raise OptionError("the analytical method solves 2-D sagittal targets only")
        targets = np.ascontiguousarray(targets, dtype=float)
        if self.options.theta0 is not None:
            best_q, q_closed, best_phi, best_branch, feasible = self._given_theta0(targets)
            iterations = np.zeros(len(targets), dtype=int)
            reasons = _reasons(feasible, StopReason.NO_CLOSED_FORM_THETA0)
        else:
            best_q, best_phi, best_branch, feasible, iterations = self._search(targets)
            q_closed = best_q.copy()
            reasons = _reasons(feasible, StopReason.NO_CLOSED_FORM)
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

    def _given_theta0(self, targets):
        """The closed form at phi = pi/2 - theta0 (:func:`~pinleg.kernels.analytical.analytical_given_foot_angle`);
        where no live branch is in the limits, the branch whose clipped posture comes closest, clipped. Returns q,
        the closed-form q before clipping, phi, branch, feasible mask."""
        n = len(targets)
        phi = np.full(n, np.pi / 2 - self.options.theta0)
        q, branch, feasible = np.empty((n, 3)), np.empty(n), np.empty(n, dtype=bool)
        kernel.analytical_given_foot_angle(self.kernel_constants, targets, phi, q, branch, feasible)
        if not np.all(feasible):  # neither branch in limits: the one whose clipped posture is closest
            sub = np.flatnonzero(~feasible)
            qs = np.stack([self.closed_form(targets[sub], phi[sub], np.full(len(sub), b))[0] for b in self.branches],
                          axis=1)                                                              # (n, B, 3)
            kk = np.argmin(self._clipped_errors(targets[sub], qs), axis=1)
            q[sub] = qs[np.arange(len(sub)), kk]
            branch[sub] = self.branches[kk]
        q_closed = q.copy()
        q[~feasible] = clip(self.leg, q[~feasible])
        return q, q_closed, phi, branch, feasible

    def _search(self, targets):
        """Comfort-optimal (phi, branch) per target by the compiled search
        (:func:`~pinleg.kernels.analytical.comfort_search`); targets with no in-limit closed form get the grid point
        whose clipped posture comes closest (the fallback's start). Returns q, phi, branch, feasible mask,
        iterations (evaluations of the winning refinement)."""
        n = len(targets)
        q, phi, branch = np.empty((n, 3)), np.empty(n), np.empty(n)
        evaluations, feasible = np.empty(n, dtype=np.int64), np.empty(n, dtype=bool)
        if n >= TABLE_MIN_BATCH:
            t = self.start_table()
            kernel.analytical_batch_table(self.kernel_constants, t.phi, t.cells, t.grid, targets, q, phi, branch,
                                          evaluations, feasible)
        else:
            kernel.analytical_batch(self.kernel_constants, targets, q, phi, branch, evaluations, feasible)
        none = np.flatnonzero(~feasible)
        if none.size:
            k = self.kernel_constants
            grid = self._grid_chunk(targets[none], k.lo, k.hi, _FALLBACK_GRID, k.full)
            q[none], phi[none], branch[none] = grid["q"], grid["phi"], grid["branch"]
        return q, phi, branch, feasible, evaluations.astype(int)

    # ------------------------------------------------------------------ the start table of batches
    def start_table(self) -> FootAngleTable:
        """The start table of batches (:class:`FootAngleTable`), made on first use by :meth:`_build_table`."""
        if self._table is None:
            self._table = self._build_table()
        return self._table

    def _build_table(self) -> FootAngleTable:
        """The full search at the nodes of a :data:`TABLE_NODES` x :data:`TABLE_NODES` grid over the square around
        the hip that holds the reach (:func:`~pinleg.kernels.analytical.table_nodes`). A cell is safe where all four
        corners have an in-limit optimum of the same branch, their foot angles within :data:`TABLE_SPREAD`, and no
        other minimum within :data:`TABLE_MARGIN` of the optimum's cost (its valley is the one that wins all over
        the cell); its bracket is the corners' foot angles widened by :data:`TABLE_PAD`."""
        reach, g = self.task(2).reach, TABLE_NODES
        x0, y0 = reach.origin[0] - reach.max_m, reach.origin[1] - reach.max_m
        h = 2.0 * reach.max_m / (g - 1)
        ix, iy = np.meshgrid(np.arange(g), np.arange(g), indexing="ij")
        nodes = np.ascontiguousarray(np.stack([x0 + h * ix, y0 + h * iy], axis=-1).reshape(-1, 2))
        phi, branch, cost, second = (np.empty(g * g) for _ in range(4))
        kernel.table_nodes(self.kernel_constants, nodes, phi, branch, cost, second)
        with np.errstate(invalid="ignore"):  # no minimum at all: inf - inf
            ok = np.isfinite(cost) & (second - cost > TABLE_MARGIN)
        cp, cb = (self._corners(a.reshape(g, g)) for a in (phi, branch))
        lo, hi = cp.min(0), cp.max(0)
        safe = self._corners(ok.reshape(g, g)).all(0) & (cb == cb[0]).all(0) & (hi - lo <= TABLE_SPREAD)
        cells = np.stack([np.where(safe, cb[0], 0.0), lo - TABLE_PAD, hi + TABLE_PAD], axis=-1)
        return FootAngleTable(phi.reshape(g, g), np.ascontiguousarray(cells), (float(x0), float(y0), float(1.0 / h)))

    @staticmethod
    def _corners(a: np.ndarray) -> np.ndarray:
        """The values (4, G - 1, G - 1) of a node array (G, G) at each cell's four corners."""
        return np.stack([a[:-1, :-1], a[1:, :-1], a[:-1, 1:], a[1:, 1:]])

    def _clipped_errors(self, targets, q):
        """Tip distances (n, K) of the candidates q (n, K, 3) clipped into the limits, to targets (n, 2)."""
        n, k = q.shape[:2]
        tips = self.leg.fk(clip(self.leg, q).reshape(-1, 3)).reshape(n, k, 2)
        return np.linalg.norm(tips - targets[:, None, :], axis=-1)

    def _grid_chunk(self, targets, lo, hi, points, full):
        n = len(targets)
        phis = np.linspace(lo, hi, points, endpoint=not full)
        step = np.full(n, phis[1] - phis[0])
        q, cost = self.candidates(targets, np.broadcast_to(phis, (n, points)), self.branches)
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

    def _solve_path(self, task, targets, q0):
        """A trajectory's samples are independent for a closed form: the batch path (q0 is not used)."""
        return self._solve_batch(task, targets, q0)
