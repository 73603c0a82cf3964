"""NSGA-II (pymoo) on the tip error and the log barrier (sec. 3.2.4)."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.comfort import barrier
from pinleg.errors import OptionError
from pinleg.solvers.moga import MOGASolver


def test_paper_path_within_a_millimetre_inside_the_limits(leg):
    """The paper's path at 101 samples (5 ms steps: larger warm-start jumps than the 501-sample default)."""
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory(101).position, "moga")
    assert res.rmse <= 1e-3
    assert np.all(res.error[res.success] <= 5e-4)
    assert res.success.mean() >= 0.99
    assert leg.within_limits(res.q).all()


def test_random_reachable_targets_from_a_uniform_population(leg):
    q = leg.random_configurations(10, seed=8)
    res = pinleg.solve_many(leg, leg.fk(q), "moga")
    assert res.success.mean() >= 0.9
    assert leg.within_limits(res.q).all()


def test_same_seed_same_numbers_and_another_seed_differs(leg):
    target = leg.fk(np.radians([30.0, 40.0, 95.0]))
    a = MOGASolver(leg, seed=3).solve(target)
    b = MOGASolver(leg, seed=3).solve(target)
    c = MOGASolver(leg, seed=4).solve(target)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.iterations == b.iterations
    assert not np.array_equal(a.q, c.q)


def test_front_on_request_and_the_answer_is_its_least_barrier_member_within_tolerance(leg):
    target = leg.fk(np.radians([50.0, 70.0, 90.0]))
    s = MOGASolver(leg, return_front=True)
    r = s.solve(target)
    front = r.extra["front"]
    assert front["q"].shape == (len(front["error"]), leg.nq)
    np.testing.assert_allclose(front["error"], np.linalg.norm(leg.fk(front["q"]) - target, axis=1))
    within = front["error"] <= s.tol
    assert r.success and within.any()
    assert barrier(leg, r.q) == pytest.approx(front["barrier"][within].min(), rel=1e-9)
    # non-dominated: no member is better in both objectives than another
    e, b = front["error"], front["barrier"]
    dominated = (e[:, None] <= e[None]) & (b[:, None] <= b[None]) & ((e[:, None] < e[None]) | (b[:, None] < b[None]))
    assert not dominated.any()
    assert "front" not in MOGASolver(leg).solve(target).extra


def test_polish_is_reported(leg):
    target = leg.fk(np.radians([20.0, 30.0, 100.0]))
    r = MOGASolver(leg, polish=True).solve(target)
    assert r.extra["polished"] and r.error < 1e-9 and r.success


def test_unreachable_target(leg):
    r = MOGASolver(leg, max_iterations=60).solve([2.0, 0.0])
    assert not r.success
    assert np.all(np.isfinite(r.q)) and leg.within_limits(r.q)
    assert 0.9 < r.error < 1.0


def test_human_model_chain(human_leg):
    q = human_leg.random_configurations(4, seed=12)
    res = pinleg.solve_many(human_leg, human_leg.fk(q), "moga")
    assert res.success.mean() >= 0.75
    assert human_leg.within_limits(res.q).all()
    assert np.median(res.error) <= 5e-4


def test_bad_options(leg):
    for bad in ({"pop_size": 2}, {"sigma": 0}, {"error_cap": -1.0}, {"seed": -1}, {"generations": 3}):
        with pytest.raises(OptionError):
            MOGASolver(leg, **bad)


def test_3d_targets_of_a_chain_that_is_not_planar(human_leg_3d):
    q = human_leg_3d.random_configurations(2, seed=6, margin=0.1)
    res = pinleg.solve_many(human_leg_3d, human_leg_3d.position(q), "moga")
    assert res.success.all()
    assert human_leg_3d.within_limits(res.q).all()
