"""Moore-Penrose pseudo-inverse Newton-Raphson (eq. 50): exact, no limits, bounded step at singularities."""

from __future__ import annotations

import numpy as np

import pinleg
from pinleg.solvers.base import Task
from pinleg.solvers.mppi import MPPISolver


def test_paper_trajectory(leg):
    s = MPPISolver(leg)
    assert s.respects_limits is False
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "mppi", solver=s)
    assert res.rmse <= 1e-9
    assert res.success.all()


def test_random_targets(leg):
    q = leg.random_configurations(500, seed=23)
    res = MPPISolver(leg).solve_many(leg.fk(q))
    assert res.success.all()
    assert res.error.max() <= 1e-10


def test_step_is_eq_50_and_bounded(leg):
    """One iteration is q + J^+ e, scaled down to max_step at the rank-1 straight configuration."""
    q0 = np.array([0.4, 0.6, 1.4])
    target = leg.fk(q0 + 0.01)
    one = MPPISolver(leg, max_iterations=1).solve(target, q0=q0)
    expected = q0 + np.linalg.pinv(leg.jacobian(q0)) @ (target - leg.fk(q0))
    np.testing.assert_allclose(one.q, expected, atol=1e-12)
    straight = np.array([0.3, 0.0, 0.0])
    for max_step in (0.5, 0.05):
        r = MPPISolver(leg, max_iterations=1, max_step=max_step).solve([0.2, 0.3], q0=straight)
        assert np.linalg.norm(r.q - straight) <= max_step + 1e-12
        assert np.all(np.isfinite(r.q))


def test_full_extension_from_the_singular_pose(leg):
    """Target at the straight leg's full reach, start exactly straight (J of rank 1): finite, no NaN."""
    reach = np.linalg.norm(leg.fk(np.array([0.3, 0.0, 0.0])))
    full = reach * np.array([np.cos(0.5), np.sin(0.5)])
    r = MPPISolver(leg).solve(full, q0=np.array([0.3, 0.0, 0.0]))
    assert np.all(np.isfinite(r.q)) and np.isfinite(r.error)
    assert r.error < 1e-6


def test_batch_core_stops_each_target_on_its_own(leg):
    s, task = MPPISolver(leg), Task(leg, 2)
    q = leg.random_configurations(10, seed=4)
    targets = leg.fk(q)
    q0 = q.copy()
    q0[5:] += 0.3          # the first five start on their targets
    out, iterations, reasons = s._solve_batch(task, targets, q0)[:3]
    assert np.all(iterations[:5] == 0) and np.all(iterations[5:] > 0)
    assert reasons.count("converged") == 10
