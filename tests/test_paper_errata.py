"""The paper's formulas that pinleg does not use as printed (docs/paper-errata.md): each printed form fails, and
the corrected one holds. Every check goes through the public API on the reference leg."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg


def _lengths(leg: pinleg.Leg) -> tuple[float, float, float]:
    """L1, L2, L3 (m) read from FK (eq. 1): x(0, 90 deg, 0) = L1, y(0, 0, 90 deg) = L3, x(0, 0, 0) = L1+L2+L3."""
    total = leg.fk(np.zeros(3))[0]
    l1 = leg.fk(np.array([0.0, np.pi / 2, 0.0]))[0]
    l3 = leg.fk(np.array([0.0, 0.0, np.pi / 2]))[1]
    return float(l1), float(total - l1 - l3), float(l3)


def _theta1(d: np.ndarray, t2: float, l1: float, l2: float, printed: bool) -> float:
    """Hip angle from the ankle D and the knee angle: eq. 14 as printed, or corrected."""
    inner = np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    if printed:
        return float(np.arctan2(d[0], d[1]) - inner)       # atan2(Ex - L3 S0, Ey - L3 C0) - atan2(L2 S2, ...)
    return float(np.arctan2(d[1], d[0]) + inner)


def test_eq_14_as_printed_misses_the_target_and_the_corrected_form_reaches_it(leg):
    l1, l2, l3 = _lengths(leg)
    misses = []
    for q in leg.random_configurations(50, seed=11):
        theta0 = np.pi / 2 - leg.foot_angle(q)                                      # eq. 15
        e = leg.fk(q)
        d = e - l3 * np.array([np.sin(theta0), np.cos(theta0)])                     # eq. 8
        c2 = (d @ d - l1**2 - l2**2) / (2 * l1 * l2)                                # eq. 10
        t2 = float(np.arctan2(np.sqrt(max(0.0, 1 - c2**2)), c2))                   # eqs. 11-12, S2 >= 0
        for printed in (False, True):
            t1 = _theta1(d, t2, l1, l2, printed)
            t3 = np.pi / 2 - t1 + t2 - theta0                                       # eq. 15
            miss = np.linalg.norm(leg.fk(np.array([t1, t2, t3])) - e)
            if printed:
                misses.append(miss)
            else:
                assert miss < 1e-12
    assert np.median(misses) > 0.05                     # printed: centimetres to decimetres off, not rounding


def test_eq_51_with_a_minus_sign_has_no_minimum_and_the_damped_step_minimises_the_plus_form(leg):
    q = leg.comfort_centre + np.array([0.1, -0.2, 0.1])
    jac = leg.jacobian(q)                                                           # (2, 3)
    e = np.array([0.01, -0.02])
    lam = 0.05
    null = np.linalg.svd(jac)[2][-1]                                                # J null = 0
    printed = [np.sum((e - jac @ (t * null)) ** 2) - lam**2 * np.sum((t * null) ** 2) for t in (0.0, 10.0, 100.0)]
    assert printed[0] > printed[1] > printed[2] and printed[2] < -1.0              # unbounded below
    step = np.linalg.solve(jac.T @ jac + lam**2 * np.eye(3), jac.T @ e)
    grad = -2 * jac.T @ (e - jac @ step) + 2 * lam**2 * step                        # of ||e - J dq||^2 + lam^2 ||dq||^2
    np.testing.assert_allclose(grad, 0.0, atol=1e-12)


def test_damped_pseudo_inverse_as_printed_does_not_type_check_and_the_two_corrected_forms_agree(leg):
    jac = leg.jacobian(leg.comfort_centre)
    e = np.array([0.01, 0.02])
    lam = 1e-3
    with pytest.raises(ValueError):
        jac.T @ np.linalg.inv(jac.T @ jac + lam * np.eye(3)) @ e                    # (3, 2) @ (3, 3)
    joint_space = np.linalg.solve(jac.T @ jac + lam * np.eye(3), jac.T @ e)
    task_space = jac.T @ np.linalg.solve(jac @ jac.T + lam * np.eye(2), e)
    np.testing.assert_allclose(joint_space, task_space, atol=1e-12)


def test_eq_54_as_printed_is_negative_or_undefined_below_the_comfort_centre(leg):
    q = leg.comfort_centre - 0.2                                                    # every joint below q_c
    x = 2 * (q - leg.comfort_centre) / (leg.upper - leg.lower)
    with np.errstate(invalid="ignore"):
        assert np.all(0.1 * x**1.0 < 0)                                             # odd b: negative damping
        assert np.all(np.isnan(0.1 * x**0.5))                                       # b not an integer: undefined
    # pinleg's magnitude-and-floor damping solves such targets with any exponent, inside the limits
    target = leg.fk(q)
    for b in (1.0, 0.5):
        r = pinleg.solve(leg, target, "lmdls", b=b)
        assert r.success and r.error < 1e-9 and leg.within_limits(r.q)


def test_optimisation_objective_as_printed_vanishes_away_from_the_target(leg):
    """f(q) = |sqrt(xd^2 + yd^2) - r2| is zero on the whole circle of radius |target| about the hip."""
    q = leg.comfort_centre
    target = leg.fk(q)
    turned = leg.fk(q + np.array([0.3, 0.0, 0.0]))                                 # the leg turned about the hip
    f = abs(np.hypot(*target) - np.hypot(*turned))
    assert f < 1e-12 and np.linalg.norm(turned - target) > 0.1
    r = pinleg.solve(leg, target, "optimization")                                   # FK(q) = target as constraints
    assert r.success and r.error < 1e-9


def test_table_2_hip_comfort_zone_is_not_35_percent_of_the_range(leg):
    share = (leg.comfort_upper - leg.comfort_lower) / (leg.upper - leg.lower)
    np.testing.assert_allclose(share, [0.17, 0.335, 0.336], atol=1e-3)
