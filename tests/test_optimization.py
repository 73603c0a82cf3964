"""The interior-point optimisation method (sec. 3.2.3): trust-constr on b(q) s.t. FK(q) = target and the limits."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.comfort import barrier
from pinleg.errors import OptionError
from pinleg.solvers.optimization import OptimizationSolver


def test_paper_trajectory_within_a_micrometre_inside_the_limits(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "optimization")
    assert res.rmse <= 1e-6
    assert res.success.all()
    assert leg.within_limits(res.q).all()


def test_random_reachable_targets_from_the_default_start(leg):
    q = leg.random_configurations(100, seed=41)
    res = pinleg.solve_many(leg, leg.fk(q), "optimization")
    assert res.success.mean() >= 0.99
    assert leg.within_limits(res.q).all()
    assert np.all(res.error[res.success] <= 1e-9)


def test_answer_minimises_the_barrier_on_the_self_motion_curve(leg):
    """Among postures that reach the target, the answer has the least barrier: compare with a 1-D scan of the
    analytical solutions over the foot angle."""
    target = leg.fk(np.radians([40.0, 50.0, 95.0]))
    r = OptimizationSolver(leg).solve(target)
    assert r.success
    scan = pinleg.make_solver(leg, "analytical", theta0=None)
    best = scan.solve(target)  # comfort-resolved: another objective; both must reach the target
    assert best.success
    phis = np.linspace(-1.5, 1.5, 601)
    qs = np.array([pinleg.make_solver(leg, "analytical", theta0=float(t)).solve(target).q for t in phis])
    reach = leg.within_limits(qs) & (np.linalg.norm(leg.fk(qs) - target, axis=1) < 1e-9)
    assert reach.sum() > 10
    assert barrier(leg, r.q) <= barrier(leg, qs[reach]).min() + 1e-6


def test_comfort_objective_is_closer_to_the_comfort_centre(leg):
    target = leg.fk(np.radians([60.0, 80.0, 70.0]))
    rb = OptimizationSolver(leg, objective="barrier").solve(target)
    rc = OptimizationSolver(leg, objective="comfort").solve(target)
    assert rb.success and rc.success
    z = lambda q: np.sum(((q - leg.comfort_centre) / (leg.upper - leg.lower)) ** 2)  # noqa: E731
    assert z(rc.q) <= z(rb.q) + 1e-12


def test_unreachable_target_gives_the_closest_finite_posture(leg):
    r = OptimizationSolver(leg).solve([2.0, 0.0])
    assert not r.success
    assert np.all(np.isfinite(r.q)) and leg.within_limits(r.q)
    # the leg at full reach points at (2, 0): the error is the distance beyond the longest reach
    reach = np.linalg.norm(leg.fk(leg.random_configurations(20000, seed=2)), axis=1).max()
    assert r.error == pytest.approx(2.0 - reach, abs=2e-3)
    assert r.extra["fallback"]


def test_human_model_chain_2d_and_3d(human_leg, human_leg_3d):
    q = human_leg.random_configurations(12, seed=5)
    res = pinleg.solve_many(human_leg, human_leg.fk(q), "optimization")
    assert res.success.mean() >= 11 / 12
    assert human_leg.within_limits(res.q).all()
    q3 = human_leg_3d.random_configurations(3, seed=6, margin=0.1)
    res3 = pinleg.solve_many(human_leg_3d, human_leg_3d.position(q3), "optimization")
    assert res3.success.all()
    assert human_leg_3d.within_limits(res3.q).all()


def test_bad_options(leg):
    with pytest.raises(OptionError):
        OptimizationSolver(leg, objective="energy")
    with pytest.raises(OptionError):
        OptimizationSolver(leg, gtol=0)
    with pytest.raises(OptionError):
        OptimizationSolver(leg, restarts=-1)
