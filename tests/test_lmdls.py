"""Levenberg-Marquardt damped least squares with per-joint damping, inside the limits."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.errors import ConfigurationError, OptionError
from pinleg.solvers._common import damping
from pinleg.solvers.base import Task
from pinleg.solvers.lmdls import LMDLSSolver


def test_damping_is_positive_for_any_exponent(leg):
    q = np.array([leg.lower + 0.01, leg.comfort_centre, leg.upper - 0.01])
    for b in (1.0, 2.0, 3.0, 0.5):
        lam = damping(leg, q, a=0.1, b=b, floor=1e-4)
        expected = 0.1 * np.abs(2 * (q - leg.comfort_centre) / (leg.upper - leg.lower)) ** b + 1e-4
        np.testing.assert_allclose(lam, expected)
        assert np.all(lam >= 1e-4)
    np.testing.assert_allclose(damping(leg, leg.comfort_centre, 0.1, 2.0, 1e-4), 1e-4)


def test_first_step_is_the_damped_least_squares_step(leg):
    """dq = (J^T J + D(lambda))^-1 J^T e, the corrected eq. 52 of docs/paper-errata.md, away from the limits."""
    s = LMDLSSolver(leg)
    q0 = leg.comfort_centre
    target = leg.fk(q0 + [0.05, 0.05, -0.05])
    e = target - leg.fk(q0)
    jac = leg.jacobian(q0)
    d = np.diag(damping(leg, q0, s.a, s.b, s.floor))
    expected = q0 + np.linalg.solve(jac.T @ jac + d, jac.T @ e)
    got = s._step(Task(leg, 2), q0[None], e[None], np.ones(1))[0]
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_thousand_random_reachable_targets_from_the_default_start(leg):
    q = leg.random_configurations(1000, seed=31)
    res = LMDLSSolver(leg).solve_many(leg.fk(q))
    assert res.success.mean() >= 0.99
    assert np.all(leg.within_limits(res.q))
    assert res.error[res.success].max() <= 1e-10


def test_paper_trajectory(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "lmdls", solver=LMDLSSolver(leg))
    assert res.rmse <= 1e-9
    assert res.success.all()
    assert np.all(leg.within_limits(res.q))


def test_refine_many(leg):
    s = LMDLSSolver(leg)
    q = leg.random_configurations(40, seed=8)
    targets = leg.fk(q)
    guesses = q + np.random.default_rng(0).normal(0, 0.05, q.shape)   # some fall outside the limits: clipped
    out, iterations, reasons = s.refine_many(None, targets, guesses)
    assert out.shape == (40, 3) and iterations.shape == (40,) and len(reasons) == 40
    assert np.all(leg.within_limits(out))
    assert np.all(np.linalg.norm(leg.fk(out) - targets, axis=1) <= s.tol)
    assert iterations.mean() < 10      # close guesses converge in a few steps
    same, _, _ = s.refine_many(Task(leg, 2), targets, guesses)
    np.testing.assert_array_equal(out, same)
    with pytest.raises(ConfigurationError):
        s.refine_many(None, targets, guesses[:5])


def test_restarts_are_deterministic_and_used_when_stuck(leg):
    a = LMDLSSolver(leg, seed=3).solve([2.0, 0.0])
    b = LMDLSSolver(leg, seed=3).solve([2.0, 0.0])
    np.testing.assert_array_equal(a.q, b.q)
    assert a.extra["restarts"] == 10 and not a.success
    none = LMDLSSolver(leg, restarts=0).solve([2.0, 0.0])
    assert none.extra["restarts"] == 0 and none.iterations < a.iterations


def test_bad_options(leg):
    for bad in ({"floor": 0.0}, {"a": -1.0}, {"up": 0.5}, {"down": 2.0}, {"restarts": -1}, {"seed": 1.5},
                {"patience": 0}):
        with pytest.raises(OptionError):
            LMDLSSolver(leg, **bad)


def test_null_space_comfort_motion(leg):
    """null_gain > 0: the extra motion lies in the null space of J and keeps the paper path off the limits."""
    s = LMDLSSolver(leg, null_gain=0.003)
    q = leg.random_configurations(20, seed=6)
    e = np.full((20, 2), 0.01)
    jac = leg.jacobian(q)
    dn = s._null_motion(jac, q, e)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", jac, dn), 0.0, atol=1e-12)
    assert np.all(np.linalg.norm(dn, axis=1) <= 0.003 + 1e-15)
    tr = pinleg.paper_trajectory()
    plain = pinleg.solve_trajectory(leg, tr.position, solver=LMDLSSolver(leg))
    comfy = pinleg.solve_trajectory(leg, tr.position, solver=s)
    assert comfy.rmse <= 1e-9 and comfy.success.all()
    assert np.isinf(pinleg.barrier(leg, plain.q)).any()          # the plain path straightens the knee onto 0
    assert np.all(np.isfinite(pinleg.barrier(leg, comfy.q)))     # the comfort motion keeps it off every limit
