"""Comfort: the log barrier, D_CoM and the comfort index I_c (eq. 55).

I_c = mean_t( xi * sum_i |d^3 theta_i/dt^3| + mu * D_CoM + beta * b(q) ), with the log barrier
b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i)) (the paper's eq. 28, its signs simplified:
docs/paper-errata.md), which is +inf at a limit. The paper gives no values for xi, mu, beta: the defaults below
make each term of order one on the paper trajectory solved by the analytical method (see docs/model.md).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from ..model.leg import Leg, check_leg

#: Default weights of eq. 55: xi in (rad/s^3)^-1, mu in m^-1, beta dimensionless. On the paper trajectory solved
#: by the analytical method (mean sum|jerk| 6.7e3 rad/s^3, mean D_CoM 0.370 m, mean barrier 0.79) they give terms
#: of 1.01, 0.92 and 0.79.
XI = 1.5e-4
MU = 2.5
BETA = 1.0


def barrier(leg: Leg, q) -> np.ndarray:
    """Log barrier b(q) summed over joints: (,) or (N,). +inf at or beyond a limit."""
    q = check_leg(leg).check_q(q)
    with np.errstate(divide="ignore", invalid="ignore"):
        up, lo = leg.upper - q, q - leg.lower
        terms = -(np.log(np.where(up > 0, up, 0.0)) + np.log(np.where(lo > 0, lo, 0.0)))
    return terms.sum(axis=-1)


def comfort_zones(leg: Leg, rule_35: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Comfort zone bounds (rad). ``rule_35=True``: 35 % of each range around its middle (the paper's text)."""
    if rule_35:
        mid, half = (leg.lower + leg.upper) / 2, 0.35 * (leg.upper - leg.lower) / 2
        return mid - half, mid + half
    return leg.comfort_lower.copy(), leg.comfort_upper.copy()


def comfort_centre(leg: Leg, rule_35: bool = False) -> np.ndarray:
    """Centre of the comfort zone, eq. 3 with the home position at the zone's lower edge (rad)."""
    lo, hi = comfort_zones(leg, rule_35)
    return lo + (hi - lo) / 2


def in_comfort(leg: Leg, q) -> np.ndarray:
    """True per joint where q is inside its comfort zone: (nq,) or (N, nq)."""
    q = check_leg(leg).check_q(q)
    return (q >= leg.comfort_lower) & (q <= leg.comfort_upper)


#: Local fit behind :func:`joint_jerk`: a least-squares polynomial of this degree over this many samples.
JERK_FIT_DEGREE = 5
JERK_FIT_WINDOW = 9


def joint_jerk(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Third time derivative of each joint angle on the (possibly uneven) grid t, rad/s^3, shape (N, nq).

    At each sample, a least-squares polynomial of degree ``JERK_FIT_DEGREE`` in (t - t_i) is fitted over the
    ``JERK_FIT_WINDOW`` nearest samples (shifted inwards at the ends) and 6 c_3 is taken: exact for polynomials up
    to that degree on any grid, and without the edge errors of repeated finite differences.
    """
    q = np.asarray(q, dtype=float)
    t = np.asarray(t, dtype=float)
    if q.ndim != 2 or t.ndim != 1 or len(t) != len(q):
        raise OptionError(f"q must be (N, nq) and t (N,), got {q.shape} and {t.shape}")
    w = JERK_FIT_WINDOW
    if len(t) < w or np.any(np.diff(t) <= 0):
        raise OptionError(f"the time grid needs at least {w} strictly increasing samples to take jerk")
    n = len(t)
    first = np.clip(np.arange(n) - w // 2, 0, n - w)
    idx = first[:, None] + np.arange(w)  # (N, w) window of each sample
    dt = t[idx] - t[:, None]
    scale = np.abs(dt).max(axis=1, keepdims=True)  # conditioning: fit in dimensionless time
    vander = (dt / scale)[..., None] ** np.arange(JERK_FIT_DEGREE + 1)  # (N, w, deg+1)
    coeffs = np.linalg.pinv(vander) @ q[idx]  # (N, deg+1, nq)
    return 6.0 * coeffs[:, 3, :] / scale**3


@dataclass(frozen=True)
class ComfortIndex:
    """I_c (eq. 55) and its three mean terms: energy (xi sum |jerk|), D_CoM (mu D_CoM), barrier (beta b)."""

    value: float
    energy: float
    com: float
    barrier: float


def comfort_index(leg: Leg, q, t, xi: float = XI, mu: float = MU, beta: float = BETA) -> ComfortIndex:
    """Comfort index of eq. 55 over a joint trajectory q (N, nq) sampled at times t (N,) in s.

    +inf when any sample touches or passes a joint limit (the barrier is infinite there), as Table 5's CCD row.
    """
    q = check_leg(leg).check_q(q)
    if q.ndim != 2:
        raise OptionError("comfort_index needs a trajectory q of shape (N, nq)")
    for name, w in (("xi", xi), ("mu", mu), ("beta", beta)):
        if isinstance(w, bool) or not isinstance(w, numbers.Real) or not np.isfinite(w) or w < 0:
            raise OptionError(f"{name} must be a finite non-negative weight, got {w}")
    energy = xi * float(np.mean(np.abs(joint_jerk(q, t)).sum(axis=1)))
    com = mu * float(np.mean(leg.d_com(q)))
    bar = beta * float(np.mean(barrier(leg, q)))
    return ComfortIndex(value=energy + com + bar, energy=energy, com=com, barrier=bar)
