"""The analytical method's closed form (eqs. 8-15) and its comfort search over the foot angle, compiled with numba.

Constants of a planar 3R chain (:class:`Planar3R`, built by the solver from the Pinocchio model): the hip H, link
lengths l1, l2, l3 (m), joint signs s_j, the foot link's direction beta3 and the tip angle (rad). For a tip E
(m), a foot angle phi (rad, the tip frame's absolute angle) and a branch b = +-1 (the sign of S2, eq. 11):

    a3 = phi - tip_angle,  D = E - H - l3 (cos(a3 + beta3), sin(a3 + beta3))                    (eq. 8)
    C2 = (|D|^2 - l1^2 - l2^2) / (2 l1 l2),  kappa = acos(C2),  S = sqrt(1 - C2^2)             (eqs. 10-12)
    psi = atan2(l2 S, l1 + l2 C2),  theta = atan2(D_y, D_x),  sb = s2 b,  gamma1 = theta - sb psi
    q1 = s1 gamma1 - K1,  q2 = b kappa + K2,  q3 = s3 (a3 + K3) - s3 gamma1 - s3 sb kappa                  (14-15)

with gamma1 computed as one atan2 of D turned by -sb psi (cos psi and sin psi are proportional to l1 + l2 C2 and
l2 S, so no angle psi is needed),

and each angle taken as its 2 pi representative nearest the middle of its range (K1, K2, K3 from the placements;
:meth:`pinleg.solvers.analytical.AnalyticalSolver.closed_form` is the numpy form of the same maths). The comfort
cost of a posture is C(q) = -log prod_j (q_max,j - q_j)(q_j - q_min,j) + sum_j (2 (q_j - q_c,j) / (q_max,j -
q_min,j))^2, +inf where the target is out of reach (|C2| > 1) or a joint is at or beyond a limit.

The search for the comfort-optimal foot angle (:func:`comfort_search`) per target: the breakpoints, foot angles where
a closed-form posture can enter or leave the limits (circle-circle intersections, :func:`breakpoints_into`); in each
interval [a, b] between two of them whose midpoint is in the limits (so is all of it; neighbours merged where the
other is too), the cost's slope and curvature (exact first and second derivatives of the closed form,
:func:`slope_curvature_at`) at ``grid`` equally spaced Chebyshev angles th of phi = a + (b - a) (1 - cos th) / 2 (a
square-root singularity at an end, where the arm is straight or folded, is smooth in th; the slope is -inf at a and
+inf at b, the barrier); where the cubic Hermite interpolant of the slope between two points turns back across zero
(or close to it) the slope is evaluated there too (a valley hidden between the points); in every bracket where the
slope turns from negative to positive, Newton's method on the slope (:func:`newton_root`) from the Hermite's root;
its root becomes a point of the slope in turn, so that a valley hidden next to it is looked for as well; the lowest
cost over intervals, minima and live branches.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .jit import njit
from .planar import packed_floats, tip_verdict_packed

TWO_PI = 2.0 * math.pi
#: Most breakpoints a target can have: 2 per circle (4 radii, 2 hip limits, 2 ankle limits) and the window's ends.
MAX_BREAKPOINTS = 18
#: Newton's method on the slope stops at a step below NEWTON_TOL (1 + |phi|) rad.
NEWTON_TOL = 1e-10
#: Most points the search inserts in one interval where the slope's Hermite cubic shows a hidden valley.
MAX_SPLITS = 8
#: A turn of the slope's Hermite cubic this close to zero (relative to the segment's end slopes) is looked at.
HIDDEN_MARGIN = 0.25
#: Where, after the sample angles (3 grid), :func:`search_work` keeps the cost of a search's second lowest minimum.
SECOND_COST = 3 * MAX_BREAKPOINTS + 4
#: Newton's answer from the start table is taken where |slope| <= TABLE_SLOPE_TOL curvature (1 + |phi|).
TABLE_SLOPE_TOL = 1e-8


class Planar3R(NamedTuple):
    """The closed form's constants (module docstring), tuples of floats rather than arrays (an array member would
    be reference-counted at every call that is not inlined): ``signs`` (3,), ``k1``, ``k2``, ``k3`` (rad), ``hx``,
    ``hy`` (m, the hip), ``l1``, ``l2``, ``l3`` (m), ``beta3``, ``tip_angle`` (rad), ``ll`` = l1^2 + l2^2, ``inv2`` =
    1 / (2 l1 l2); ``lower``, ``upper``, ``mid``, ``centre`` (3,) rad and ``scale`` = 2 / (q_max - q_min); for the
    breakpoints ``radii2`` (4,) m^2 (the first ``n_radii``), ``hip_knees`` (4,) m (the knee (x, y) relative to the
    hip at each hip limit),
    ``ankle_w`` (2,) m and ``ankle_aw`` (2,) rad; for :func:`inside_fast` ``knee_c2`` (4,) (per live branch the
    range of C2 inside the knee's limits), ``hip_mid`` (2,), ``hip_cos``, ``ankle_mid`` (2,), ``ankle_cos`` and
    ``fast_inside`` (whether it applies); the search's ``branches`` (2,) (the live ones first, padded with
    the first), ``n_branches`` (how many are live), ``first_branch``
    (the answer's branch where none fits), the window ``lo``, ``hi`` (rad; ``full``: the whole circle), ``grid``
    slope samples per interval and ``max_evaluations`` per Newton run."""

    signs: tuple
    k1: float
    k2: float
    k3: float
    hx: float
    hy: float
    l1: float
    l2: float
    l3: float
    beta3: float
    tip_angle: float
    ll: float
    inv2: float
    lower: tuple
    upper: tuple
    mid: tuple
    centre: tuple
    scale: tuple
    radii2: tuple
    n_radii: int
    knee_c2: tuple
    hip_mid: tuple
    hip_cos: float
    ankle_mid: tuple
    ankle_cos: float
    fast_inside: bool
    hip_knees: tuple
    ankle_w: tuple
    ankle_aw: tuple
    branches: tuple
    n_branches: int
    first_branch: float
    lo: float
    hi: float
    full: bool
    grid: int
    max_evaluations: int


def packed(k: Planar3R) -> np.ndarray:
    """k's fields in order as one float64 array (a tuple field's members in a row; ints and bools as 0/1 floats):
    the form :func:`comfort_search_packed` takes, one array to cross the call instead of 37 fields (typing the
    named tuple at each call cost several microseconds). :func:`unpacked` gives k back."""
    return packed_floats(k)


@njit(cache=True, error_model="numpy")
def unpacked(a):
    """The :class:`Planar3R` that :func:`packed` made ``a`` from (the sizes of its tuple fields as documented
    there: 3 per joint, radii2, knee_c2 and hip_knees 4, the others 2), its ints and bools restored."""
    return Planar3R((a[0], a[1], a[2]), a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13],
                    a[14], (a[15], a[16], a[17]), (a[18], a[19], a[20]), (a[21], a[22], a[23]),
                    (a[24], a[25], a[26]), (a[27], a[28], a[29]), (a[30], a[31], a[32], a[33]), int(a[34]),
                    (a[35], a[36], a[37], a[38]), (a[39], a[40]), a[41], (a[42], a[43]), a[44], a[45] != 0.0,
                    (a[46], a[47], a[48], a[49]), (a[50], a[51]), (a[52], a[53]), (a[54], a[55]), int(a[56]), a[57],
                    a[58], a[59], a[60] != 0.0, int(a[61]), int(a[62]))


@njit(cache=True, error_model="numpy")
def _wrap(q, mid):
    """The 2 pi representative of q nearest ``mid`` (rad)."""
    return q - TWO_PI * math.floor((q - mid + math.pi) / TWO_PI)


@njit(cache=True, error_model="numpy", inline="always")
def _posture_into(k, dx, dy, a3, branch, q):
    """Eqs. 10-15 from the ankle D = (dx, dy) relative to the hip (m) and a3 = phi - tip_angle (rad) into ``q`` (3,)
    rad; returns whether |C2| <= 1 + 1e-12 (out of reach C2 is clipped into [-1, 1])."""
    c2 = (dx * dx + dy * dy - k.ll) * k.inv2
    reach = abs(c2) <= 1.0 + 1e-12
    c2 = min(max(c2, -1.0), 1.0)
    kappa = math.acos(c2)
    s1, s2, s3 = k.signs[0], k.signs[1], k.signs[2]
    sb = s2 * branch
    # gamma1 = theta - sb psi in one atan2: D turned by -sb psi, with (cos psi, sin psi) ~ (l1 + l2 C2, l2 S)
    pc, ps = k.l1 + k.l2 * c2, sb * (k.l2 * math.sqrt(1.0 - c2 * c2))
    gamma1 = math.atan2(dy * pc - dx * ps, dx * pc + dy * ps)
    q[0] = _wrap(s1 * gamma1 - k.k1, k.mid[0])
    q[1] = _wrap(branch * kappa + k.k2, k.mid[1])
    q[2] = _wrap(s3 * (a3 + k.k3) - s3 * gamma1 - (s3 * sb) * kappa, k.mid[2])
    return reach


@njit(cache=True, error_model="numpy", inline="always")
def closed_form_into(k, tx, ty, phi, branch, q):
    """The closed-form posture (eqs. 8-15) for tip (tx, ty) m, foot angle phi and branch +-1 into ``q`` (3,) rad.
    Returns whether the target is in reach (|C2| <= 1 + 1e-12); out of reach, C2 is clipped into [-1, 1] (the
    arm straightened or folded towards the target)."""
    a3 = phi - k.tip_angle
    dx = (tx - k.hx) - k.l3 * math.cos(a3 + k.beta3)
    dy = (ty - k.hy) - k.l3 * math.sin(a3 + k.beta3)
    return _posture_into(k, dx, dy, a3, branch, q)


@njit(cache=True, error_model="numpy", inline="always")
def posture_cost(k, q):
    """C(q) = -log prod_j (q_max,j - q_j)(q_j - q_min,j) + sum_j (2 (q_j - q_c,j) / (q_max,j - q_min,j))^2, or
    +inf if a joint is at or beyond a limit."""
    cost, prod = 0.0, 1.0
    for j in range(3):
        f = (k.upper[j] - q[j]) * (q[j] - k.lower[j])
        if not f > 0.0:
            return math.inf
        t = (q[j] - k.centre[j]) * k.scale[j]
        cost += t * t
        prod *= f
    return cost - math.log(prod)


@njit(cache=True, error_model="numpy")
def cost_at(k, tx, ty, phi, branch, q):
    """The comfort cost of the closed-form posture at foot angle phi (its posture left in ``q``), +inf out of reach
    or outside the limits."""
    if not closed_form_into(k, tx, ty, phi, branch, q):
        return math.inf
    return posture_cost(k, q)


@njit(cache=True, error_model="numpy")
def _rates(k, dx, dy, ddx, ddy, l3cw, l3sw, sb):
    """First and second derivatives along phi of the chain's angles from the ankle D = (dx, dy) (m, from the hip)
    and its rate dD = (ddx, ddy) (d2D = l3 (cos w, sin w) = (l3cw, l3sw)): returns (dkappa, d2kappa, dgamma1,
    d2gamma1) with kappa = acos(C2) and gamma1 = theta - sb psi (module docstring)."""
    r2 = dx * dx + dy * dy
    c2 = min(max((r2 - k.ll) * k.inv2, -1.0), 1.0)
    inv_s = 1.0 / math.sqrt(1.0 - c2 * c2)
    dr2 = 2.0 * (dx * ddx + dy * ddy)
    d2r2 = 2.0 * (k.l3 * k.l3 + dx * l3cw + dy * l3sw)
    dc2, d2c2 = dr2 * k.inv2, d2r2 * k.inv2
    dkappa = -dc2 * inv_s
    d2kappa = -(d2c2 + c2 * dkappa * dkappa) * inv_s
    inv_r2 = 1.0 / r2
    cross1 = dx * ddy - dy * ddx
    dtheta = cross1 * inv_r2
    d2theta = ((dx * l3sw - dy * l3cw) - cross1 * dr2 * inv_r2) * inv_r2
    h = k.l2 * (k.l2 + k.l1 * c2) * inv_r2
    dh = k.l2 * (k.l1 * dc2 - (k.l2 + k.l1 * c2) * dr2 * inv_r2) * inv_r2
    dgamma1 = dtheta - sb * h * dkappa
    d2gamma1 = d2theta - sb * (dh * dkappa + h * d2kappa)
    return dkappa, d2kappa, dgamma1, d2gamma1


@njit(cache=True, error_model="numpy", inline="always")
def slope_curvature_at(k, tx, ty, phi, branch, q):
    """The comfort cost's slope dC/dphi and curvature d2C/dphi2 at foot angle phi, from the closed form's first and
    second derivatives (:func:`_rates`) and, per joint, c_j' = 2 t_j scale_j + 1/(q_max,j - q_j) - 1/(q_j -
    q_min,j), c_j'' = 2 scale_j^2 + 1/(q_max,j - q_j)^2 + 1/(q_j - q_min,j)^2: C' = sum_j c_j' dq_j, C'' = sum_j
    c_j'' dq_j^2 + c_j' d2q_j. Returns (slope, curvature), (nan, nan) out of reach or outside the limits; the
    posture is left in ``q``."""
    a3 = phi - k.tip_angle
    cw, sw = math.cos(a3 + k.beta3), math.sin(a3 + k.beta3)
    l3cw, l3sw = k.l3 * cw, k.l3 * sw
    dx, dy = (tx - k.hx) - l3cw, (ty - k.hy) - l3sw
    if not _posture_into(k, dx, dy, a3, branch, q):
        return math.nan, math.nan
    sb = k.signs[1] * branch
    dkappa, d2kappa, dgamma1, d2gamma1 = _rates(k, dx, dy, l3sw, -l3cw, l3cw, l3sw, sb)
    s1, s3 = k.signs[0], k.signs[2]
    slope, curvature = 0.0, 0.0
    for j in range(3):
        if j == 0:
            dqj, d2qj = s1 * dgamma1, s1 * d2gamma1
        elif j == 1:
            dqj, d2qj = branch * dkappa, branch * d2kappa
        else:
            dqj, d2qj = s3 * (1.0 - dgamma1 - sb * dkappa), -s3 * (d2gamma1 + sb * d2kappa)
        e, f = k.upper[j] - q[j], q[j] - k.lower[j]
        if not (e > 0.0 and f > 0.0):
            return math.nan, math.nan
        inv = 1.0 / (e * f)
        ie, jf = f * inv, e * inv
        g1 = 2.0 * (q[j] - k.centre[j]) * k.scale[j] * k.scale[j] + ie - jf
        g2 = 2.0 * k.scale[j] * k.scale[j] + ie * ie + jf * jf
        slope += g1 * dqj
        curvature += g2 * dqj * dqj + g1 * d2qj
    return slope, curvature


@njit(cache=True, error_model="numpy")
def inside_at(k, tx, ty, phi, branch, q):
    """Whether the closed-form posture at foot angle phi is in reach and strictly inside the limits (exactly where
    :func:`cost_at` is finite, without the cost's logarithm); the posture is left in ``q``."""
    if not closed_form_into(k, tx, ty, phi, branch, q):
        return False
    for j in range(3):
        if not (k.upper[j] - q[j]) * (q[j] - k.lower[j]) > 0.0:
            return False
    return True


@njit(cache=True, error_model="numpy")
def inside_fast(k, tx, ty, phi, bi):
    """Whether the closed form of branch ``k.branches[bi]`` at foot angle phi is strictly inside the limits, as
    :func:`inside_at` but without the joint angles (one cosine and sine, no inverse trigonometry), for chains whose
    ranges are one piece each (``k.fast_inside``): the knee by C2's range (``knee_c2``), the hip by the thigh's
    direction t = D turned by -sb psi against its middle direction (t . u_mid > |t| cos(half range), |t| = |D|^2
    here), the ankle by the foot's direction u against the shank's v = D - l1 t / |t| turned by the middle angle."""
    a3 = phi - k.tip_angle
    cw, sw = math.cos(a3 + k.beta3), math.sin(a3 + k.beta3)
    dx, dy = (tx - k.hx) - k.l3 * cw, (ty - k.hy) - k.l3 * sw
    r2 = dx * dx + dy * dy
    c2 = (r2 - k.ll) * k.inv2
    if not k.knee_c2[2 * bi] < c2 < k.knee_c2[2 * bi + 1]:
        return False
    pc, ps = k.l1 + k.l2 * c2, k.signs[1] * k.branches[bi] * k.l2 * math.sqrt(1.0 - c2 * c2)
    thx, thy = dx * pc + dy * ps, dy * pc - dx * ps
    if not thx * k.hip_mid[0] + thy * k.hip_mid[1] > r2 * k.hip_cos:
        return False
    vx, vy = dx - k.l1 * thx / r2, dy - k.l1 * thy / r2
    dot, cross = cw * vx + sw * vy, vx * sw - vy * cw
    return dot * k.ankle_mid[0] - cross * k.ankle_mid[1] > k.ankle_cos


@njit(cache=True, error_model="numpy", inline="always")
def _around(cx, cy, r2, l3, out, n):
    """The foot directions alpha with |C - l3 u(alpha)| = r (circle-circle): cos(alpha - atan2(C)) =
    (|C|^2 + l3^2 - r^2) / (2 l3 |C|); appended to ``out`` from index n, the new count returned."""
    cc = (cx * cx + cy * cy + l3 * l3 - r2) / (2.0 * l3 * math.sqrt(cx * cx + cy * cy))
    if abs(cc) <= 1.0:
        ac, c0 = math.acos(cc), math.atan2(cy, cx)
        out[n], out[n + 1] = c0 + ac, c0 - ac
        return n + 2
    return n


@njit(cache=True, error_model="numpy", inline="always")
def breakpoints_into(k, tx, ty, out, alphas):
    """The foot angles phi (rad) where a closed-form posture of either branch can enter or leave the limits, with the
    search window's ends, sorted into ``out`` (>= MAX_BREAKPOINTS,; ``alphas`` (>= MAX_BREAKPOINTS - 2,) is
    scratch); returns their count. Between two of them being in
    the limits does not change. With P = E - H and alpha the foot link's direction, the ankle d = P - l3 u(alpha):
    reach and knee limits are radii of |d| (:attr:`Planar3R.radii2`); the hip limits put the knee at
    K = l1 u(gamma_lim), |P - K - l3 u(alpha)| = l2; the ankle limits make shank and foot a rigid pair w, |P - R(alpha)
    w| = l1."""
    px, py = tx - k.hx, ty - k.hy
    rp2 = px * px + py * py
    rp, ap = math.sqrt(rp2), math.atan2(py, px)
    n = 0
    for i in range(k.n_radii):                   # circles about P: |C| and atan2(C) shared
        r2 = k.radii2[i]
        cc = (rp2 + k.l3 * k.l3 - r2) / (2.0 * k.l3 * rp)
        if abs(cc) <= 1.0:
            ac = math.acos(cc)
            alphas[n], alphas[n + 1] = ap + ac, ap - ac
            n += 2
    for i in range(2):
        n = _around(px - k.hip_knees[2 * i], py - k.hip_knees[2 * i + 1], k.l2 * k.l2, k.l3, alphas, n)
    for i in range(2):
        w, aw = k.ankle_w[i], k.ankle_aw[i]
        cc = (rp2 + w * w - k.l1 * k.l1) / (2.0 * rp * w)
        if abs(cc) <= 1.0:
            ac = math.acos(cc)
            alphas[n], alphas[n + 1] = ap - aw + ac, ap - aw - ac
            n += 2
    base = -math.pi if k.full else k.lo
    m = 0
    out[m] = base
    m += 1
    for i in range(n):
        phi = alphas[i] + (k.tip_angle - k.beta3)
        phi = base + (phi - base) % TWO_PI
        if k.full or phi <= k.hi:
            out[m] = phi
            m += 1
    out[m] = base + TWO_PI if k.full else k.hi
    m += 1
    for i in range(1, m):                       # insertion sort: at most 18 values
        v, j = out[i], i - 1
        while j >= 0 and out[j] > v:
            out[j + 1] = out[j]
            j -= 1
        out[j + 1] = v
    return m


@njit(cache=True, error_model="numpy", inline="always")
def _in_limit_intervals(k, tx, ty, bi, bp, nb, ends, q):
    """The in-limit intervals of phi for branch ``k.branches[bi]`` from the breakpoints bp[:nb]: an interval between
    two of them is in the limits where its midpoint is (:func:`inside_fast`, or :func:`inside_at`); neighbours both
    in the limits are merged (the breakpoint between them belongs to the other branch, or to a circle this branch
    only touches there: the search handles a single point at a limit, where the cost is +inf, as a high cost). The
    intervals' ends go into ``ends`` (a0, b0, a1, b1, ...); returns their count."""
    count = 0
    for i in range(nb - 1):
        a, b = bp[i], bp[i + 1]
        if not b - a > 1e-12:
            continue
        m = 0.5 * (a + b)
        if not (inside_fast(k, tx, ty, m, bi) if k.fast_inside else inside_at(k, tx, ty, m, k.branches[bi], q)):
            continue
        if count > 0 and ends[2 * count - 1] == a:
            ends[2 * count - 1] = b
        else:
            ends[2 * count], ends[2 * count + 1] = a, b
            count += 1
    return count


@njit(cache=True, error_model="numpy")
def search_work(m):
    """Scratch for :func:`comfort_search_into` with ``m`` slope samples per interval, allocated once per batch: one
    flat array holding the sample angles th_i = pi (i + 1/2) / m with their cosines and sines (3 m), the
    breakpoints, the intervals' ends and the breakpoints' scratch (MAX_BREAKPOINTS each), the best minimum (4), a
    posture (3) and the points of the slope (``m + MAX_SPLITS + 2`` rows of 4). After a search, work[SECOND_COST
    + 3 m] holds the cost of its second lowest minimum (+inf where it found one or none)."""
    work = np.empty(3 * m + 3 * MAX_BREAKPOINTS + 8 + 4 * (m + MAX_SPLITS + 2))
    for i in range(m):
        th = math.pi * (i + 0.5) / m
        work[i], work[m + i], work[2 * m + i] = th, math.cos(th), math.sin(th)
    return work


@njit(cache=True, error_model="numpy", inline="always")
def _settle(k, tx, ty, branch, x, g, h, xn, count, q):
    """Newton's answer (:func:`newton_root`): the posture at its last step xn (slope estimated g + h (xn - x)) where
    it is in reach, else at x (slope g, curvature h), into ``q``. Returns (phi, slope, curvature, count)."""
    if xn != x and closed_form_into(k, tx, ty, xn, branch, q):
        return xn, g + h * (xn - x), h, count
    closed_form_into(k, tx, ty, x, branch, q)
    return x, g, h, count


@njit(cache=True, error_model="numpy", inline="always")
def newton_root(k, tx, ty, branch, lo, hi, x, q):
    """A root of the cost's slope in the bracket [lo, hi] (slope < 0 at lo, > 0 at hi) by Newton's method on the
    slope with its exact derivative (:func:`slope_curvature_at`) from the first guess x, bisection where a step
    would leave the bracket or the curvature is not positive. It stops when the next step is below NEWTON_TOL (1 +
    |x|) rad (x then is within about that of the root: the steps shrink quadratically) or the bracket is that
    narrow, or takes a step s as the last one, with the closed form alone, where s^3 / s_before^2 (the error it
    leaves, the steps shrinking quadratically) is below that; at most ``max_evaluations`` evaluations. Returns
    (phi, slope, curvature, evaluations) with its posture in ``q``; phi nan where the first guess is outside the
    limits."""
    count, before, fresh, last = 0, 0.0, False, False
    xn, g, h = x, math.nan, math.nan
    for _ in range(k.max_evaluations):
        gn, hn = slope_curvature_at(k, tx, ty, xn, branch, q)
        count += 1
        if gn != gn:                    # rounding put xn outside the limits: next to an end, not the minimum
            if count == 1:
                return math.nan, math.nan, math.nan, count
            fresh = False
            if xn > x:
                hi = xn
            else:
                lo = xn
        else:
            fresh = True
            if gn < 0.0:
                lo = xn
            else:
                hi = xn
            x, g, h = xn, gn, hn
        tol = NEWTON_TOL * (1.0 + abs(x))
        step = -g / h if h > 0.0 else math.nan
        if abs(step) <= tol or hi - lo <= tol:
            break
        xn = x + step
        # a last step: the steps shrink quadratically, s_next ~ s^2 / s_before * (s / s_before), so x + step is
        # within about |s|^3 / s_before^2 of the root; below tol that posture is all that is needed (no derivatives)
        if abs(step) ** 3 <= tol * before * before and lo < xn < hi:
            last = True
            break
        before = abs(step)
        if not lo < xn < hi:
            xn, before = 0.5 * (lo + hi), 0.0
    if last or not fresh:
        return _settle(k, tx, ty, branch, x, g, h, xn if last else x, count, q)
    return x, g, h, count


@njit(cache=True, error_model="numpy")
def hermite(gl, ml, gr, mr):
    """Coefficients (a, b, c) of the cubic Hermite interpolant p(t) = ((a t + b) t + c) t + gl on [0, 1] of the
    slope with p(0) = gl, p'(0) = ml, p(1) = gr, p'(1) = mr."""
    return 2.0 * gl + ml - 2.0 * gr + mr, -3.0 * gl - 2.0 * ml + 3.0 * gr - mr, ml


@njit(cache=True, error_model="numpy")
def hidden_turn(gl, ml, gr, mr, margin):
    """Between two points with slopes gl, gr (rates ml, mr on [0, 1]): where the slope's Hermite cubic has more
    roots in (0, 1) than the ends show (two more: a valley and a hump between them), the t in (0, 1) of its turn
    furthest across zero; else, where it turns towards zero and comes within ``margin`` max(|gl|, |gr|) of it, the
    t of that turn; else -1."""
    a, b, c = hermite(gl, ml, gr, mr)
    # p'(t) = 3 a t^2 + 2 b t + c = 0
    if a == 0.0:
        t1, t2 = (-c / (2.0 * b) if b != 0.0 else -1.0), -1.0
    else:
        disc = b * b - 3.0 * a * c
        if disc < 0.0:
            return -1.0
        r = math.sqrt(disc)
        t1, t2 = (-b - r) / (3.0 * a), (-b + r) / (3.0 * a)
        if t1 > t2:
            t1, t2 = t2, t1
    v1 = ((a * t1 + b) * t1 + c) * t1 + gl if 0.0 < t1 < 1.0 else math.nan
    v2 = ((a * t2 + b) * t2 + c) * t2 + gl if 0.0 < t2 < 1.0 else math.nan
    changes, last = 0, gl
    for v in (v1, v2, gr):
        if v == v:
            changes += (v > 0.0) != (last > 0.0)
            last = v
    if changes > ((gl > 0.0) != (gr > 0.0)):     # two roots more: the turn that crosses furthest
        if v1 == v1 and (v1 > 0.0) != (gl > 0.0) and not (v2 == v2 and abs(v2) > abs(v1) and (v2 > 0.0) != (gr > 0.0)):
            return t1
        return t2
    # no extra crossing, but a turn towards zero (a maximum below it, a minimum above it) within ``margin`` times
    # the end slopes: the cubic is only a guess, the slope may cross there
    best_t, best_v = -1.0, margin * max(abs(gl), abs(gr))
    for t, v in ((t1, v1), (t2, v2)):
        if v == v and (v < 0.0) == (3.0 * a * t + b < 0.0) and abs(v) < best_v:
            best_t, best_v = t, abs(v)
    return best_t


@njit(cache=True, error_model="numpy")
def _root_guess(xl, gl, hl, xr, gr, hr):
    """A first guess of the slope's root in [xl, xr] (gl < 0 < gr, curvatures hl, hr; an interval's end has an
    infinite slope): the root of the Hermite cubic where both ends are finite (Newton steps on the cubic from the
    secant point, kept in the bracket), else the Newton step from the finite end, the bracket's middle where that
    step leaves it."""
    w = xr - xl
    if math.isfinite(gl) and math.isfinite(gr):
        a, b, c = hermite(gl, hl * w, gr, hr * w)
        lo, hi = 0.0, 1.0
        t = gl / (gl - gr)
        for _ in range(6):
            v = ((a * t + b) * t + c) * t + gl
            if v < 0.0:
                lo = t
            else:
                hi = t
            d = (3.0 * a * t + 2.0 * b) * t + c
            t = t - v / d if d != 0.0 else math.nan
            if not lo < t < hi:
                t = 0.5 * (lo + hi)
        return xl + t * w
    x = xl - gl / hl if math.isfinite(gl) else xr - gr / hr
    return x if xl < x < xr else 0.5 * (xl + xr)


@njit(cache=True, error_model="numpy", inline="always")
def _insert(pts, n, j, x, g, h):
    """Insert the point (x, g, h) as row j of pts[:n] (rows (angle, slope, curvature, 1 for a node / 0 for an
    inserted point), sorted by angle); returns n + 1."""
    for i in range(n, j, -1):
        pts[i, 0], pts[i, 1], pts[i, 2], pts[i, 3] = pts[i - 1, 0], pts[i - 1, 1], pts[i - 1, 2], pts[i - 1, 3]
    pts[j, 0], pts[j, 1], pts[j, 2], pts[j, 3] = x, g, h, 0.0
    return n + 1


@njit(cache=True, error_model="numpy", inline="always")
def _slope_in_angle(k, tx, ty, branch, a, b, cth, sth, q):
    """The slope and curvature of the cost in the angle th in [0, pi] (cos th = ``cth``, sin th = ``sth``) of phi =
    a + (b - a) (1 - cos th) / 2 (the Chebyshev angle: a square-root singularity of the closed form at an end,
    where the arm is straight or folded, is smooth in it): (dC/dth, d2C/dth2), nan outside the limits."""
    half = 0.5 * (b - a)
    g, h = slope_curvature_at(k, tx, ty, a + half * (1.0 - cth), branch, q)
    rate = half * sth
    return g * rate, h * rate * rate + g * half * cth


@njit(cache=True, error_model="numpy", inline="always")
def _split_hidden(k, tx, ty, branch, a, b, pts, n, q):
    """One look for a valley hidden between two neighbouring points of pts[:n] (rows: angle th, dC/dth,
    d2C/dth2): where the slope's Hermite cubic has two roots more than the points show (:func:`hidden_turn`), the
    slope is evaluated at its turn and the point inserted. Returns the new count (n where no segment needs it)."""
    for j in range(n - 1):
        gl, gr = pts[j, 1], pts[j + 1, 1]
        if not (math.isfinite(gl) and math.isfinite(gr)):
            continue
        w = pts[j + 1, 0] - pts[j, 0]
        margin = HIDDEN_MARGIN if pts[j, 3] > 0.0 and pts[j + 1, 3] > 0.0 else 0.0
        t = hidden_turn(gl, pts[j, 2] * w, gr, pts[j + 1, 2] * w, margin)
        if t > 0.0:
            th = pts[j, 0] + t * w
            g, h = _slope_in_angle(k, tx, ty, branch, a, b, math.cos(th), math.sin(th), q)
            if g == g:
                return _insert(pts, n, j + 1, th, g, h)
    return n


@njit(cache=True, error_model="numpy", inline="always")
def _sample_slopes(k, tx, ty, branch, a, b, nodes, pts, q):
    """The slope and curvature in the Chebyshev angle (:func:`_slope_in_angle`) at its ends (0: slope -inf, pi:
    +inf) and the m = ``grid`` equally spaced angles th_i = pi (i + 1/2) / m between (``nodes``: (3, m), th_i and
    their cosines and sines), then at the hidden valleys' points (:func:`_split_hidden`), into the rows of ``pts``
    (th, dC/dth, d2C/dth2, 1 for a sample); returns their count."""
    pts[0, 0], pts[0, 1], pts[0, 2], pts[0, 3] = 0.0, -math.inf, math.nan, 1.0
    n = 1
    for i in range(nodes.shape[1]):
        g, h = _slope_in_angle(k, tx, ty, branch, a, b, nodes[1, i], nodes[2, i], q)
        if g == g:
            pts[n, 0], pts[n, 1], pts[n, 2], pts[n, 3] = nodes[0, i], g, h, 1.0
            n += 1
    pts[n, 0], pts[n, 1], pts[n, 2], pts[n, 3] = math.pi, math.inf, math.nan, 1.0
    return _grow(k, tx, ty, branch, a, b, pts, n + 1, q)


@njit(cache=True, error_model="numpy")
def _grow(k, tx, ty, branch, a, b, pts, n, q):
    """:func:`_split_hidden` until no segment of pts[:n] shows a hidden valley or ``pts`` is full; returns the count
    (one compiled copy of the slope's evaluation for all the looks)."""
    while n < pts.shape[0]:
        grown = _split_hidden(k, tx, ty, branch, a, b, pts, n, q)
        if grown == n:
            break
        n = grown
    return n


@njit(cache=True, error_model="numpy", inline="always")
def _refine_bracket(k, tx, ty, branch, a, b, pts, j, q):
    """Newton's method (:func:`newton_root`, in phi) in the bracket between rows j and j + 1 of ``pts`` (slope < 0 <
    slope), from :func:`_root_guess`. Returns (phi, slope, curvature, evaluations), phi nan where the first guess
    fell outside the limits; the posture in ``q``."""
    half = 0.5 * (b - a)
    tl, tr = pts[j, 0], pts[j + 1, 0]
    t0 = _root_guess(tl, pts[j, 1], pts[j, 2], tr, pts[j + 1, 1], pts[j + 1, 2])
    xl, xr = a + half * (1.0 - math.cos(tl)), a + half * (1.0 - math.cos(tr))
    return newton_root(k, tx, ty, branch, xl, xr, a + half * (1.0 - math.cos(t0)), q)


@njit(cache=True, error_model="numpy")
def _as_point(a, b, x, g, h):
    """A point of the slope in phi (x, slope g, curvature h) in the Chebyshev angle of [a, b] (th, dC/dth,
    d2C/dth2; :func:`_slope_in_angle`)."""
    half = 0.5 * (b - a)
    th = math.acos(min(max(1.0 - (x - a) / half, -1.0), 1.0))
    rate = half * math.sin(th)
    return th, g * rate, h * rate * rate + g * half * math.cos(th)


@njit(cache=True, error_model="numpy", inline="always")
def _turn_beside(pts, j):
    """Whether the slope's Hermite cubic on either segment next to row j of ``pts`` (a root just inserted; margin 0
    next to it) shows a hidden valley (:func:`hidden_turn`), as :func:`_split_hidden` would find."""
    for i in (j - 1, j):
        gl, gr = pts[i, 1], pts[i + 1, 1]
        if math.isfinite(gl) and math.isfinite(gr):
            w = pts[i + 1, 0] - pts[i, 0]
            if hidden_turn(gl, pts[i, 2] * w, gr, pts[i + 1, 2] * w, 0.0) > 0.0:
                return True
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _search_interval(k, target, branch, a, b, nodes, pts, q, best, best_q):
    """The comfort minima of one in-limit interval [a, b]: the slopes at ``grid`` Chebyshev angles (``nodes``) and
    at hidden valleys' points (:func:`_sample_slopes`); in every bracket where the slope turns from negative to
    positive, Newton's method (:func:`_refine_bracket`), its root then a point (row flag 2) of the slope as well, so
    that a valley hidden next to it is looked for (:func:`_turn_beside`, :func:`_grow`) and refined in turn.
    ``best`` (5,): (cost, phi, branch, evaluations) of the lowest minimum so far, with its posture in ``best_q``
    (3,), and the cost of the second lowest minimum, updated in place. ``target`` = (tx, ty) m."""
    tx, ty = target
    n = _sample_slopes(k, tx, ty, branch, a, b, nodes, pts, q)
    j = 0
    while j < n - 1:
        if not (pts[j, 1] < 0.0 and pts[j + 1, 1] > 0.0) or pts[j, 3] == 2.0 or pts[j + 1, 3] == 2.0:
            j += 1
            continue
        x, g, h, count = _refine_bracket(k, tx, ty, branch, a, b, pts, j, q)
        if x != x:
            j += 1
            continue
        f = posture_cost(k, q)
        if f < best[0]:
            best[4] = best[0]
            best[0], best[1], best[2], best[3] = f, x, branch, count
            best_q[0], best_q[1], best_q[2] = q[0], q[1], q[2]
        elif f < best[4]:
            best[4] = f
        if n + 1 >= pts.shape[0]:
            break
        th, gt, ht = _as_point(a, b, x, g, h)
        if not pts[j, 0] < th < pts[j + 1, 0]:
            j += 1
            continue
        n = _insert(pts, n, j + 1, th, gt, ht)
        pts[j + 1, 3] = 2.0
        if _turn_beside(pts, j + 1):      # only the two new segments can show a valley the others did not
            n = _grow(k, tx, ty, branch, a, b, pts, n, q)
        j = 0


@njit(cache=True, error_model="numpy")
def comfort_search_into(k, tx, ty, q, work):
    """:func:`comfort_search` with its scratch ``work`` from :func:`search_work` (no allocation per target)."""
    m = k.grid
    nodes = work[:3 * m].reshape((3, m))
    rest = work[3 * m:]
    bp = rest[:MAX_BREAKPOINTS]
    ends = rest[MAX_BREAKPOINTS:2 * MAX_BREAKPOINTS]
    alphas = rest[2 * MAX_BREAKPOINTS:3 * MAX_BREAKPOINTS]
    best = rest[3 * MAX_BREAKPOINTS:3 * MAX_BREAKPOINTS + 5]
    scratch = rest[3 * MAX_BREAKPOINTS + 5:3 * MAX_BREAKPOINTS + 8]
    pts = rest[3 * MAX_BREAKPOINTS + 8:].reshape((-1, 4))
    nb = breakpoints_into(k, tx, ty, bp, alphas)
    best[0], best[1], best[2], best[3], best[4] = math.inf, 0.0, k.first_branch, 0.0, math.inf
    for bi in range(k.n_branches):
        branch = k.branches[bi]
        for i in range(_in_limit_intervals(k, tx, ty, bi, bp, nb, ends, scratch)):
            _search_interval(k, (tx, ty), branch, ends[2 * i], ends[2 * i + 1], nodes, pts, scratch, best, q)
    return best[1], best[2], int(best[3]), best[0] < math.inf


@njit(cache=True, error_model="numpy")
def comfort_search(k, tx, ty, q):
    """The comfort-optimal closed form for tip (tx, ty) m over the foot angle and the live branches (module
    docstring): (phi, branch, evaluations of the winning refinement, found) with the posture in ``q`` (3,); found
    False where no closed form is inside the limits (q then undefined)."""
    return comfort_search_into(k, tx, ty, q, search_work(k.grid))


@njit(cache=True, error_model="numpy")
def comfort_search_packed(a, tx, ty, q):
    """:func:`comfort_search` on the constants :func:`packed` into ``a``: the one-target call (one array and two
    floats cross it)."""
    return comfort_search(unpacked(a), tx, ty, q)


@njit(cache=True, error_model="numpy")
def comfort_search_verdict(a, ints, floats, lower, upper, tx, ty, q):
    """:func:`comfort_search_packed` and, where a closed form is inside the limits, the verdict's numbers of its
    posture (:func:`pinleg.kernels.planar.tip_verdict_packed` on the chain ``ints``, ``floats`` and the limits
    ``lower``, ``upper``), in one call: (phi, branch, evaluations, found, tip error m, inside); error NaN and
    inside False where none is found."""
    phi, branch, evaluations, found = comfort_search_packed(a, tx, ty, q)
    error, inside = math.nan, False
    if found:
        error, inside = tip_verdict_packed(ints, floats, q, tx, ty, lower, upper)
    return phi, branch, evaluations, found, error, inside


@njit(cache=True, error_model="numpy")
def given_foot_angle_packed(a, tx, ty, phi, q):
    """At the foot angle phi (rad), the live branch of lower comfort cost (:func:`cost_at`) on the constants
    :func:`packed` into ``a``, its posture into q (3,): (branch, found: whether any live branch is inside the
    limits; where none is, q is not set and branch is the first)."""
    k = unpacked(a)
    best, branch, qb = math.inf, k.first_branch, np.empty(3)
    for i in range(k.n_branches):
        c = cost_at(k, tx, ty, phi, k.branches[i], qb)
        if c < best:
            best, branch = c, k.branches[i]
            q[0], q[1], q[2] = qb[0], qb[1], qb[2]
    return branch, best < math.inf


@njit(cache=True, error_model="numpy")
def analytical_batch(k, targets, q_out, phi_out, branch_out, evaluations, found):
    """:func:`comfort_search` for targets (N, 2) m: postures q_out (N, 3) rad, foot angles phi_out (N,) rad, branches
    (N,), evaluations of the winning refinement (N,), found (N,) (False: no closed form inside the limits)."""
    work = search_work(k.grid)
    for i in range(targets.shape[0]):
        phi_out[i], branch_out[i], evaluations[i], found[i] = comfort_search_into(k, targets[i, 0], targets[i, 1],
                                                                                  q_out[i], work)


@njit(cache=True, error_model="numpy")
def analytical_given_foot_angle(k, targets, phi, q_out, branch_out, found):
    """The closed form at given foot angles phi (N,) rad for targets (N, 2) m: per target the live branch of lower
    comfort cost, its posture into q_out (N, 3) rad and branch_out (N,); found False where neither is in reach and
    inside the limits (branch_out then ``first_branch``, q_out undefined)."""
    q = np.empty(3)
    for i in range(targets.shape[0]):
        best = math.inf
        branch_out[i] = k.first_branch
        for bi in range(k.n_branches):
            b = k.branches[bi]
            c = cost_at(k, targets[i, 0], targets[i, 1], phi[i], b, q)
            if c < best:
                best = c
                branch_out[i] = b
                for j in range(3):
                    q_out[i, j] = q[j]
        found[i] = best < math.inf


@njit(cache=True, error_model="numpy")
def table_nodes(k, targets, phi_out, branch_out, cost_out, second_out):
    """The full search (:func:`comfort_search`) at the start table's nodes, targets (N, 2) m: the optimal foot angle
    phi_out (N,) rad and branch (N,), its cost and the cost of the second lowest minimum (N,) (+inf: none; cost
    +inf where no closed form is inside the limits)."""
    work, q = search_work(k.grid), np.empty(3)
    for i in range(targets.shape[0]):
        phi_out[i], branch_out[i], _, found = comfort_search_into(k, targets[i, 0], targets[i, 1], q, work)
        cost_out[i] = posture_cost(k, q) if found else math.inf
        second_out[i] = work[3 * k.grid + SECOND_COST]


@njit(cache=True, error_model="numpy", inline="always")
def _table_newton(k, phi_nodes, cells, grid, tx, ty, q):
    """Newton's method on the slope from the start table (:class:`pinleg.solvers.analytical.FootAngleTable`) for tip
    (tx, ty) m: in a safe cell (branch != 0), from the bilinear interpolation of the nodes' optimal foot angles,
    within the cell's bracket. Returns (phi, branch, evaluations), phi nan where the cell is not safe or Newton did
    not converge strictly inside the bracket to a minimum inside the limits; the posture in ``q``."""
    fx, fy = (tx - grid[0]) * grid[2], (ty - grid[1]) * grid[2]
    i, j = int(math.floor(fx)), int(math.floor(fy))
    if not (0 <= i < cells.shape[0] and 0 <= j < cells.shape[1]) or cells[i, j, 0] == 0.0:
        return math.nan, 0.0, 0
    u, v = fx - i, fy - j
    phi0 = ((1.0 - u) * ((1.0 - v) * phi_nodes[i, j] + v * phi_nodes[i, j + 1])
            + u * ((1.0 - v) * phi_nodes[i + 1, j] + v * phi_nodes[i + 1, j + 1]))
    branch, lo, hi = cells[i, j, 0], cells[i, j, 1], cells[i, j, 2]
    x, g, h, count = newton_root(k, tx, ty, branch, lo, hi, phi0, q)
    if not (lo < x < hi and h > 0.0 and abs(g) <= TABLE_SLOPE_TOL * h * (1.0 + abs(x))):
        return math.nan, 0.0, count
    if not posture_cost(k, q) < math.inf:
        return math.nan, 0.0, count
    return x, branch, count


@njit(cache=True, error_model="numpy")
def analytical_batch_table(k, phi_nodes, cells, grid, targets, q_out, phi_out, branch_out, evaluations, found):
    """:func:`analytical_batch` with the start table: per target Newton's method from the table
    (:func:`_table_newton`) where its cell is safe and Newton converges there, else the full search."""
    work = search_work(k.grid)
    for i in range(targets.shape[0]):
        tx, ty = targets[i, 0], targets[i, 1]
        x, b, count = _table_newton(k, phi_nodes, cells, grid, tx, ty, q_out[i])
        if x == x:
            phi_out[i], branch_out[i], evaluations[i], found[i] = x, b, count, True
        else:
            phi_out[i], branch_out[i], evaluations[i], found[i] = comfort_search_into(k, tx, ty, q_out[i], work)


def warmup(k: Planar3R) -> None:
    """Compile (or load from numba's disk cache) the solver's analytical kernels (the search and the given foot
    angle, with the functions they call), outside any timed call."""
    t = np.array([[0.5, 0.1]])
    one = np.zeros(1)
    q = np.empty((1, 3))
    analytical_batch(k, t, q, np.empty(1), np.empty(1), np.empty(1, np.int64), np.empty(1, np.bool_))
    analytical_given_foot_angle(k, t, one, q, np.empty(1), np.empty(1, np.bool_))
    comfort_search_packed(packed(k), 0.5, 0.1, q[0])
    given_foot_angle_packed(packed(k), 0.5, 0.1, 0.0, q[0])
