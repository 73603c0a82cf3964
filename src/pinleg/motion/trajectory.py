"""Minimum-jerk trajectories (eqs. 4-6) and the paper's foot path (Table 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._checks import is_count
from ..errors import TrajectoryError

#: Table 3: initial and final toe position (m), velocity (m/s) and acceleration (m/s^2), x then y; 0.5 s.
PAPER_START = (0.824628, -0.0668736)
PAPER_END = (0.772227, 0.481004)
PAPER_VELOCITY = (1.33, 1.33)
PAPER_DURATION_S = 0.5
#: 1 ms steps over 0.5 s (the paper gives no sample count; docs/paper-errata.md)
PAPER_SAMPLES = 501
#: Durations accepted by :func:`min_jerk` (s): T^5 in eq. 6 stays well inside double precision.
MIN_DURATION_S, MAX_DURATION_S = 1e-6, 1e6


@dataclass(frozen=True)
class Trajectory:
    """A sampled path: ``t`` (N,) in s; ``position``, ``velocity``, ``acceleration``, ``jerk`` (N, d) in
    m, m/s, m/s^2, m/s^3; ``coefficients`` (d, 6) are s0..s5 of eq. 5 per axis, t measured from t0."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    coefficients: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return len(self.t)


def _vector(name, value, dim):
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise TrajectoryError(f"{name} must be a number or a vector of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise TrajectoryError(f"{name} must be a non-empty vector, got shape {arr.shape}")
    if dim is not None and arr.shape != (dim,):
        raise TrajectoryError(f"{name} must have {dim} components, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TrajectoryError(f"{name} has NaN or infinite values")
    return arr


def quintic_coefficients(x0, xf, v0, vf, a0, af, duration) -> np.ndarray:
    """Coefficients s0..s5 of eq. 5 from the boundary conditions, by the linear system of eq. 6 (t0 = 0)."""
    T = float(duration)
    A = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
                  [1, T, T**2, T**3, T**4, T**5], [0, 1, 2 * T, 3 * T**2, 4 * T**3, 5 * T**4],
                  [0, 0, 2, 6 * T, 12 * T**2, 20 * T**3]])
    return np.linalg.solve(A, np.array([x0, v0, a0, xf, vf, af], dtype=float))


def min_jerk(start, end, duration: float, samples: int = PAPER_SAMPLES, start_velocity=0.0, end_velocity=0.0,
             start_acceleration=0.0, end_acceleration=0.0, t0: float = 0.0) -> Trajectory:
    """The minimum-jerk quintic of eqs. 4-6 on each axis, sampled at ``samples`` evenly spaced times.

    ``start``/``end`` are positions (m) of any dimension d; velocities and accelerations are scalars or
    d-vectors. The quintic minimises J = 1/2 int_0^T (d^3x/dt^3)^2 dt (eq. 4) among paths with these six
    boundary values.
    """
    start = _vector("start", start, None)
    d = start.size
    end = _vector("end", end, d)
    v0, vf, a0, af = (np.broadcast_to(_vector(n, v, None), (d,)) if np.size(v) == 1 else _vector(n, v, d)
                      for n, v in (("start_velocity", start_velocity), ("end_velocity", end_velocity),
                                   ("start_acceleration", start_acceleration), ("end_acceleration", end_acceleration)))
    try:
        duration = float(duration)
    except (TypeError, ValueError):
        raise TrajectoryError(f"duration must be a number of seconds, got {duration!r}") from None
    if not math.isfinite(duration) or duration <= 0:
        raise TrajectoryError(f"duration must be positive and finite, got {duration}")
    if not MIN_DURATION_S <= duration <= MAX_DURATION_S:
        raise TrajectoryError(f"duration must be between {MIN_DURATION_S:g} and {MAX_DURATION_S:g} s (eq. 6 is "
                              f"singular in double precision outside), got {duration:g}")
    if not is_count(samples, 2):
        raise TrajectoryError(f"samples must be an integer >= 2, got {samples!r}")
    try:
        t0 = float(t0)
    except (TypeError, ValueError):
        raise TrajectoryError(f"t0 must be a number of seconds, got {t0!r}") from None
    if not math.isfinite(t0):
        raise TrajectoryError(f"t0 must be finite, got {t0}")
    coeffs = np.array([quintic_coefficients(start[i], end[i], v0[i], vf[i], a0[i], af[i], duration)
                       for i in range(d)])
    tau = np.linspace(0.0, duration, int(samples))
    powers = np.vander(tau, 6, increasing=True)  # (N, 6): 1, t, ..., t^5
    k = np.arange(6)
    d1 = np.zeros_like(powers)
    d1[:, 1:] = powers[:, :-1] * k[1:]
    d2 = np.zeros_like(powers)
    d2[:, 2:] = powers[:, :-2] * (k[2:] * (k[2:] - 1))
    d3 = np.zeros_like(powers)
    d3[:, 3:] = powers[:, :-3] * (k[3:] * (k[3:] - 1) * (k[3:] - 2))
    return Trajectory(t=tau + t0, position=powers @ coeffs.T, velocity=d1 @ coeffs.T, acceleration=d2 @ coeffs.T,
                      jerk=d3 @ coeffs.T, coefficients=coeffs)


def paper_trajectory(samples: int = PAPER_SAMPLES) -> Trajectory:
    """Table 3: from push-off (0.825, -0.067) m to heel strike (0.772, 0.481) m in 0.5 s, 1.33 m/s at both ends."""
    return min_jerk(PAPER_START, PAPER_END, PAPER_DURATION_S, samples, start_velocity=PAPER_VELOCITY,
                    end_velocity=PAPER_VELOCITY)


def jerk_cost(coefficients: np.ndarray, duration: float) -> float:
    """J of eq. 4 for polynomials with coefficients (d, K) in increasing powers, summed over axes (exact)."""
    total = 0.0
    for c in np.atleast_2d(coefficients):
        p3 = np.polynomial.polynomial.polyder(c, 3)
        sq: np.ndarray = np.polynomial.polynomial.polymul(p3, p3)
        integral = np.polynomial.polynomial.polyint(sq)
        total += 0.5 * np.polynomial.polynomial.polyval(duration, integral)
    return float(total)
