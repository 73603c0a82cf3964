"""Cyclic coordinate descent: ankle-to-hip sweeps inside the limits, 2-D and 3-D."""

from __future__ import annotations

import numpy as np

import pinleg
from pinleg.solvers._common import planar_levers
from pinleg.solvers.ccd import CCDSolver


def test_levers_from_the_jacobian_are_joint_to_tip_vectors(leg, human_leg):
    for chain in (leg, human_leg):
        q = chain.random_configurations(5, seed=1)
        levers = planar_levers(chain.planar_parameters["signs"], chain.jacobian(q))
        for qi, r in zip(q, levers):
            pts = chain.joint_positions(qi)[:, list(chain.plane)]
            np.testing.assert_allclose(r, pts[-1] - pts[:-1], atol=1e-12)


def test_paper_trajectory_inside_the_limits(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "ccd", solver=CCDSolver(leg))
    assert res.rmse <= 1e-3
    assert res.rmse <= 1e-6            # far below the 1e-3 bound (tol is 1e-9 m)
    assert np.degrees(np.abs(np.diff(res.q, axis=0)).max()) < 5   # continuous: no restart jumps mid-path
    assert np.all(leg.within_limits(res.q))


def test_random_targets_from_the_comfort_centre(leg):
    q = leg.random_configurations(300, seed=13)
    res = CCDSolver(leg).solve_many(leg.fk(q))
    assert res.success.mean() >= 0.97
    assert np.all(leg.within_limits(res.q))


def test_error_never_increases_and_carried_levers_stay_exact(leg):
    from pinleg.solvers.base import Task

    s, task = CCDSolver(leg), Task(leg, 2)
    q = np.tile(leg.comfort_centre, (50, 1))
    targets = leg.fk(leg.random_configurations(50, seed=3))
    levers, gap = s._levers(task, q, targets)
    err = task.error(q, targets)
    for _ in range(30):
        new = s._sweep2(q, levers, gap)
        np.testing.assert_allclose(new, task.error(q, targets), atol=1e-12)   # tracked error == FK error
        fresh_levers, fresh_gap = s._levers(task, q, targets)                 # carried levers == a new Jacobian
        np.testing.assert_allclose(levers, fresh_levers, atol=1e-12)
        np.testing.assert_allclose(gap, fresh_gap, atol=1e-12)
        assert np.all(new <= err + 1e-12)
        assert np.all(leg.within_limits(q))
        err = new


def test_plain_ccd_without_restarts_stays_in_limits(leg):
    q = leg.random_configurations(100, seed=17)
    res = CCDSolver(leg, restarts=0).solve_many(leg.fk(q))
    assert np.all(leg.within_limits(res.q))
    assert res.success.mean() >= 0.9
    stuck = [r for r, ok in zip(res.reasons, res.success) if not ok]
    assert all("stalled" in r or "max_iterations" in r for r in stuck)
