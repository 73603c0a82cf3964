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
interval between two of them whose midpoint is in the limits (so is all of it; neighbours merged where the other
is too), ``grid`` Chebyshev samples; from each of the two lowest sampled local minima a root of the cost's slope
dC/dphi (closed form, :func:`cost_slope_at`) by safeguarded secant steps (:func:`slope_root`) between the valley and
the neighbour where the slope changes sign, Brent's method (scipy's ``fminbound``, :func:`brent`) where it does not;
the lowest cost over intervals, valleys and live branches.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
#: Brent's absolute tolerance on phi (rad) and the golden ratio's complement.
XATOL = 1e-10
GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))
SQRT_EPS = math.sqrt(2.2e-16)
#: Most breakpoints a target can have: 2 per circle (4 radii, 2 hip limits, 2 ankle limits) and the window's ends.
MAX_BREAKPOINTS = 18
#: Secant points closer than this (rad) give the slope's derivative well enough to stop on a step below tol / 100.
SECANT_CLOSE = 1e-4


class Planar3R(NamedTuple):
    """The closed form's constants (module docstring): ``signs`` (3,), ``k1``, ``k2``, ``k3`` (rad), ``hx``, ``hy``
    (m, the hip), ``l1``, ``l2``, ``l3`` (m), ``beta3``, ``tip_angle`` (rad), ``ll`` = l1^2 + l2^2, ``inv2`` =
    1 / (2 l1 l2); ``lower``, ``upper``, ``mid``, ``centre`` (3,) rad and ``scale`` = 2 / (q_max - q_min); for the
    breakpoints ``radii2`` (4,) m^2, ``hip_knees`` (2, 2) m (the knee relative to the hip at each hip limit),
    ``ankle_w`` (2,) m and ``ankle_aw`` (2,) rad; the search's ``branches`` (B,) (the live ones), ``first_branch``
    (the answer's branch where none fits), the window ``lo``, ``hi`` (rad; ``full``: the whole circle), ``grid``
    samples per interval and ``max_evaluations`` per Brent run."""

    signs: np.ndarray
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
    lower: np.ndarray
    upper: np.ndarray
    mid: np.ndarray
    centre: np.ndarray
    scale: np.ndarray
    radii2: np.ndarray
    hip_knees: np.ndarray
    ankle_w: np.ndarray
    ankle_aw: np.ndarray
    branches: np.ndarray
    first_branch: float
    lo: float
    hi: float
    full: bool
    grid: int
    max_evaluations: int


@njit(cache=True, error_model="numpy")
def _wrap(q, mid):
    """The 2 pi representative of q nearest ``mid`` (rad)."""
    return q - TWO_PI * math.floor((q - mid + math.pi) / TWO_PI)


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def closed_form_into(k, tx, ty, phi, branch, q):
    """The closed-form posture (eqs. 8-15) for tip (tx, ty) m, foot angle phi and branch +-1 into ``q`` (3,) rad.
    Returns whether the target is in reach (|C2| <= 1 + 1e-12); out of reach, C2 is clipped into [-1, 1] (the
    arm straightened or folded towards the target)."""
    a3 = phi - k.tip_angle
    dx = (tx - k.hx) - k.l3 * math.cos(a3 + k.beta3)
    dy = (ty - k.hy) - k.l3 * math.sin(a3 + k.beta3)
    return _posture_into(k, dx, dy, a3, branch, q)


@njit(cache=True, error_model="numpy")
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
def closed_form_rate_into(k, tx, ty, phi, branch, q, dq):
    """:func:`closed_form_into` (q (3,) rad, returns whether in reach) with the posture's rate dq/dphi (3,) into ``dq``
    (1/s^0: rad per rad): with w = a3 + beta3, dD/dphi = l3 (sin w, -cos w), dC2 = 2 D.dD / (2 l1 l2), dkappa =
    -dC2 / S, dtheta = (D x dD) / |D|^2, dpsi/dkappa = l2 (l2 + l1 C2) / |D|^2, dgamma1 = dtheta - sb dpsi;
    dq1 = s1 dgamma1, dq2 = b dkappa, dq3 = s3 (1 - dgamma1 - sb dkappa). At |C2| = 1 the rate is infinite."""
    a3 = phi - k.tip_angle
    cw, sw = math.cos(a3 + k.beta3), math.sin(a3 + k.beta3)
    dx, dy = (tx - k.hx) - k.l3 * cw, (ty - k.hy) - k.l3 * sw
    reach = _posture_into(k, dx, dy, a3, branch, q)
    ddx, ddy = k.l3 * sw, -k.l3 * cw
    r2 = dx * dx + dy * dy
    c2 = min(max((r2 - k.ll) * k.inv2, -1.0), 1.0)
    sb = k.signs[1] * branch
    dkappa = -2.0 * (dx * ddx + dy * ddy) * k.inv2 / math.sqrt(1.0 - c2 * c2)
    dgamma1 = (dx * ddy - dy * ddx) / r2 - sb * k.l2 * (k.l2 + k.l1 * c2) / r2 * dkappa
    dq[0] = k.signs[0] * dgamma1
    dq[1] = branch * dkappa
    dq[2] = k.signs[2] * (1.0 - dgamma1 - sb * dkappa)
    return reach


@njit(cache=True, error_model="numpy")
def cost_slope_at(k, tx, ty, phi, branch, q, dq):
    """The comfort cost at foot angle phi and its slope dC/dphi = sum_j (2 t_j scale_j - (q_max,j + q_min,j - 2 q_j)
    / f_j) dq_j/dphi (t_j, f_j as in :func:`posture_cost`), or (+inf, nan) out of reach or outside the limits; the
    posture is left in ``q``, its rate in ``dq``."""
    if not closed_form_rate_into(k, tx, ty, phi, branch, q, dq):
        return math.inf, math.nan
    cost, prod, slope = 0.0, 1.0, 0.0
    for j in range(3):
        f = (k.upper[j] - q[j]) * (q[j] - k.lower[j])
        if not f > 0.0:
            return math.inf, math.nan
        t = (q[j] - k.centre[j]) * k.scale[j]
        cost += t * t
        prod *= f
        slope += (2.0 * t * k.scale[j] - (k.upper[j] + k.lower[j] - 2.0 * q[j]) / f) * dq[j]
    return cost - math.log(prod), slope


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
def _around(cx, cy, r2, l3, out, n):
    """The foot directions alpha with |C - l3 u(alpha)| = r (circle-circle): cos(alpha - atan2(C)) =
    (|C|^2 + l3^2 - r^2) / (2 l3 |C|); appended to ``out`` from index n, the new count returned."""
    cc = (cx * cx + cy * cy + l3 * l3 - r2) / (2.0 * l3 * math.sqrt(cx * cx + cy * cy))
    if abs(cc) <= 1.0:
        ac, c0 = math.acos(cc), math.atan2(cy, cx)
        out[n], out[n + 1] = c0 + ac, c0 - ac
        return n + 2
    return n


@njit(cache=True, error_model="numpy")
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
    for r2 in k.radii2:                          # circles about P: |C| and atan2(C) shared
        cc = (rp2 + k.l3 * k.l3 - r2) / (2.0 * k.l3 * rp)
        if abs(cc) <= 1.0:
            ac = math.acos(cc)
            alphas[n], alphas[n + 1] = ap + ac, ap - ac
            n += 2
    for i in range(k.hip_knees.shape[0]):
        n = _around(px - k.hip_knees[i, 0], py - k.hip_knees[i, 1], k.l2 * k.l2, k.l3, alphas, n)
    for i in range(k.ankle_w.shape[0]):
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


@njit(cache=True, error_model="numpy")
def _sign1(x):
    """sign(x), with +1 for 0 (scipy's fminbound step direction)."""
    return 1.0 if x >= 0.0 else -1.0


@njit(cache=True, error_model="numpy")
def brent(k, tx, ty, branch, a, b, x0, f0, q):
    """Brent's method (parabolic interpolation safeguarded by golden sections, as scipy's ``fminbound``): the comfort
    cost over phi in [a, b] from the sample x0 (cost f0), at most ``max_evaluations`` evaluations, tolerance
    sqrt(eps) |x| + XATOL / 3. Returns (phi, cost, evaluations) of the best point seen."""
    xf, fx = x0, f0
    nfc, fnfc, fulc, ffulc = xf, fx, xf, fx
    e, rat = 0.0, 0.0
    count = 0
    for _ in range(k.max_evaluations):
        xm = 0.5 * (a + b)
        tol1 = SQRT_EPS * abs(xf) + XATOL / 3.0
        tol2 = 2.0 * tol1
        if not abs(xf - xm) > tol2 - 0.5 * (b - a):
            break
        e, rat = _brent_step(a, b, xm, xf, fx, nfc, fnfc, fulc, ffulc, e, rat, tol1, tol2)
        x = xf + _sign1(rat) * max(abs(rat), tol1)
        fu = cost_at(k, tx, ty, x, branch, q)
        if fu != fu:
            fu = math.inf
        count += 1
        a, b, xf, fx, nfc, fnfc, fulc, ffulc = _brent_update(a, b, x, fu, xf, fx, nfc, fnfc, fulc, ffulc)
    return xf, fx, count


@njit(cache=True, error_model="numpy")
def _brent_step(a, b, xm, xf, fx, nfc, fnfc, fulc, ffulc, e, rat, tol1, tol2):
    """Brent's next step: the parabola through the best point xf and the two before it (nfc, fulc) where it is
    acceptable (inside [a, b], shorter than half the step before last, e), else a golden section into the larger
    part of [a, b]. Returns (e, step)."""
    r = (xf - nfc) * (fx - ffulc)
    qq = (xf - fulc) * (fx - fnfc)
    p = (xf - fulc) * qq - (xf - nfc) * r
    qq = 2.0 * (qq - r)
    if qq > 0.0:
        p = -p
    qq = abs(qq)
    parabola = abs(e) > tol1 and abs(p) < abs(0.5 * qq * e) and p > qq * (a - xf) and p < qq * (b - xf)
    if not parabola:
        egold = a - xf if xf >= xm else b - xf
        return egold, GOLDEN * egold
    prat = p / qq
    xp = xf + prat
    if (xp - a) < tol2 or (b - xp) < tol2:
        prat = tol1 * _sign1(xm - xf)
    return rat, prat


@njit(cache=True, error_model="numpy")
def _brent_update(a, b, x, fu, xf, fx, nfc, fnfc, fulc, ffulc):
    """The bracket [a, b] and the three best points (xf, nfc, fulc, with their costs) after evaluating fu at x.
    Returns (a, b, xf, fx, nfc, fnfc, fulc, ffulc)."""
    if fu <= fx:
        if x >= xf:
            a = xf
        else:
            b = xf
        return a, b, x, fu, xf, fx, nfc, fnfc
    if x < xf:
        a = x
    else:
        b = x
    if fu <= fnfc or nfc == xf:
        return a, b, xf, fx, x, fu, nfc, fnfc
    if fu <= ffulc or fulc == xf or fulc == nfc:
        return a, b, xf, fx, nfc, fnfc, x, fu
    return a, b, xf, fx, nfc, fnfc, fulc, ffulc


@njit(cache=True, error_model="numpy")
def _valleys(cost, m):
    """Indices of the lowest and second-lowest local minima of the samples cost[:m] (an end counts if it is below its
    one neighbour); the second is -1 where there is none."""
    first, second = -1, -1
    for i in range(m):
        left = cost[i - 1] if i > 0 else math.inf
        right = cost[i + 1] if i < m - 1 else math.inf
        if cost[i] <= left and cost[i] <= right and cost[i] < math.inf:
            if first < 0 or cost[i] < cost[first]:
                first, second = i, first
            elif second < 0 or cost[i] < cost[second]:
                second = i
    return first, second


@njit(cache=True, error_model="numpy")
def _in_limit_intervals(k, tx, ty, branch, bp, nb, ends, q):
    """The in-limit intervals of phi for one branch from the breakpoints bp[:nb]: an interval between two of them
    is in the limits where its midpoint is; neighbours both in the limits are merged (the breakpoint between them
    belongs to the other branch, or to a circle this branch only touches there: the search handles a single
    point at a limit, where the cost is +inf, as a high cost). The
    intervals' ends go into ``ends`` (a0, b0, a1, b1, ...); returns their count."""
    count = 0
    for i in range(nb - 1):
        a, b = bp[i], bp[i + 1]
        if not b - a > 1e-12 or not inside_at(k, tx, ty, 0.5 * (a + b), branch, q):
            continue
        if count > 0 and ends[2 * count - 1] == a:
            ends[2 * count - 1] = b
        else:
            ends[2 * count], ends[2 * count + 1] = a, b
            count += 1
    return count


@njit(cache=True, error_model="numpy")
def search_work(m):
    """Scratch for :func:`comfort_search_into` with ``m`` samples per interval: one flat array holding the Chebyshev
    nodes on [0, 1] (m, denser towards the ends: (1 - cos(pi (i + 1/2) / m)) / 2), the samples' phi and cost (m
    each), the breakpoints, the intervals' ends and the breakpoints' scratch; allocated once per batch."""
    work = np.empty(3 * m + 3 * MAX_BREAKPOINTS + 3)
    for i in range(m):
        work[i] = (1.0 - math.cos(math.pi * (i + 0.5) / m)) / 2.0
    return work


@njit(cache=True, error_model="numpy")
def _sample_interval(k, tx, ty, branch, a, b, nodes, ph, cost, q):
    """The comfort cost at the Chebyshev nodes mapped onto [a, b] (phi into ``ph``, cost into ``cost``)."""
    for g in range(nodes.shape[0]):
        ph[g] = a + (b - a) * nodes[g]
        cost[g] = cost_at(k, tx, ty, ph[g], branch, q)


@njit(cache=True, error_model="numpy")
def _secant(xa, ga, xb, gb):
    """The secant step's point xb - gb (xb - xa) / (gb - ga) from (xa, ga), (xb, gb), nan where a slope is infinite or
    both are equal."""
    if math.isfinite(ga) and math.isfinite(gb) and gb != ga:
        return xb - gb * (xb - xa) / (gb - ga)
    return math.nan


@njit(cache=True, error_model="numpy")
def slope_root(k, tx, ty, branch, lo, glo, hi, ghi, x0, f0, q, dq):
    """A root of the cost's slope in [lo, hi] where it changes sign from glo < 0 to ghi > 0 (either may be -inf/+inf:
    an end at a limit): secant steps through the last two points, bisection where a step would leave the bracket,
    steps of at least the tolerance tol = sqrt(eps) |x| + XATOL / 3 (Brent's) until the bracket is within 2 tol, at most
    ``max_evaluations`` evaluations. Returns (phi, cost, evaluations) of the lowest point seen, the sample x0 (cost
    f0) included."""
    best_x, best_f = x0, f0
    xa, ga, xb, gb = (hi, ghi, lo, glo) if x0 == lo else (lo, glo, hi, ghi)
    count = 0
    for _ in range(k.max_evaluations):
        tol = SQRT_EPS * abs(best_x) + XATOL / 3.0
        if hi - lo <= 2.0 * tol:
            break
        x = _secant(xa, ga, xb, gb)
        if abs(x - xb) < 0.01 * tol and abs(xb - xa) < SECANT_CLOSE:   # converged: the next step 1/100 of tol
            break
        if abs(x - xb) < tol:           # a step below the tolerance: one of tol, to bracket the root that closely
            x = xb + math.copysign(tol, x - xb)
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        f, g = cost_slope_at(k, tx, ty, x, branch, q, dq)
        count += 1
        if f < best_f:
            best_x, best_f = x, f
        if not g == g or g == 0.0:
            break
        if g < 0.0:
            lo = x
        else:
            hi = x
        xa, ga, xb, gb = xb, gb, x, g
    return best_x, best_f, count


@njit(cache=True, error_model="numpy")
def _refine(k, tx, ty, branch, a, b, ph, cost, v, q, dq):
    """The comfort minimum near the sampled valley v of [a, b]: the slope at v says on which side of it the minimum
    lies; :func:`slope_root` between v and that neighbour where the slope changes sign there (an interval's end
    counts as -inf at a, +inf at b), else :func:`brent` between the two neighbours. Returns (phi, cost,
    evaluations), the slope evaluations included."""
    m = ph.shape[0]
    left = ph[v - 1] if v > 0 else a
    right = ph[v + 1] if v < m - 1 else b
    g = cost_slope_at(k, tx, ty, ph[v], branch, q, dq)[1]
    if g > 0.0:
        gl = cost_slope_at(k, tx, ty, left, branch, q, dq)[1] if v > 0 else -math.inf
        if gl < 0.0:
            x, f, n = slope_root(k, tx, ty, branch, left, gl, ph[v], g, ph[v], cost[v], q, dq)
            return x, f, n + 1 + (v > 0)
    elif g < 0.0:
        gr = cost_slope_at(k, tx, ty, right, branch, q, dq)[1] if v < m - 1 else math.inf
        if gr > 0.0:
            x, f, n = slope_root(k, tx, ty, branch, ph[v], g, right, gr, ph[v], cost[v], q, dq)
            return x, f, n + 1 + (v < m - 1)
    x, f, n = brent(k, tx, ty, branch, left, right, ph[v], cost[v], q)
    return x, f, n + 2


@njit(cache=True, error_model="numpy")
def comfort_search_into(k, tx, ty, q, work):
    """:func:`comfort_search` with its scratch ``work`` from :func:`search_work` (no allocation per target)."""
    m = k.grid
    nodes, ph, cost = work[:m], work[m:2 * m], work[2 * m:3 * m]
    bp = work[3 * m:3 * m + MAX_BREAKPOINTS]
    ends = work[3 * m + MAX_BREAKPOINTS:3 * m + 2 * MAX_BREAKPOINTS]
    alphas = work[3 * m + 2 * MAX_BREAKPOINTS:3 * m + 3 * MAX_BREAKPOINTS]
    dq = work[3 * m + 3 * MAX_BREAKPOINTS:]
    nb = breakpoints_into(k, tx, ty, bp, alphas)
    best_f, best_x, best_b, best_n = math.inf, 0.0, k.first_branch, 0
    for branch in k.branches:
        for i in range(_in_limit_intervals(k, tx, ty, branch, bp, nb, ends, q)):
            a, b = ends[2 * i], ends[2 * i + 1]
            _sample_interval(k, tx, ty, branch, a, b, nodes, ph, cost, q)
            first, second = _valleys(cost, m)
            for v in (first, second):
                if v < 0:
                    continue
                x, f, count = _refine(k, tx, ty, branch, a, b, ph, cost, v, q, dq)
                if f < best_f:
                    best_f, best_x, best_b, best_n = f, x, branch, count
    if best_f < math.inf:
        closed_form_into(k, tx, ty, best_x, best_b, q)
        return best_x, best_b, best_n, True
    return best_x, best_b, best_n, False


@njit(cache=True, error_model="numpy")
def comfort_search(k, tx, ty, q):
    """The comfort-optimal closed form for tip (tx, ty) m over the foot angle and the live branches (module
    docstring): (phi, branch, evaluations of the winning refinement, found) with the posture in ``q`` (3,); found
    False where no closed form is inside the limits (q then undefined)."""
    return comfort_search_into(k, tx, ty, q, search_work(k.grid))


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
        for b in k.branches:
            c = cost_at(k, targets[i, 0], targets[i, 1], phi[i], b, q)
            if c < best:
                best = c
                branch_out[i] = b
                q_out[i] = q
        found[i] = best < math.inf


def warmup(k: Planar3R) -> None:
    """Compile (or load from numba's disk cache) the solver's analytical kernels (the search and the given foot
    angle, with the functions they call), outside any timed call."""
    t = np.array([[0.5, 0.1]])
    one = np.zeros(1)
    q = np.empty((1, 3))
    analytical_batch(k, t, q, np.empty(1), np.empty(1), np.empty(1, np.int64), np.empty(1, np.bool_))
    analytical_given_foot_angle(k, t, one, q, np.empty(1), np.empty(1, np.bool_))
