"""Cyclic coordinate descent: ankle-to-hip sweeps inside the limits, 2-D and 3-D."""

from __future__ import annotations

import numpy as np

import pinleg
from pinleg.kernels import ccd as kernel
from pinleg.solvers.ccd import CCDSolver, planar_levers


def test_levers_from_the_jacobian_are_joint_to_tip_vectors(leg, human_leg):
    for chain in (leg, human_leg):
        q = chain.random_configurations(5, seed=1)
        levers = planar_levers(chain.planar_parameters["signs"], chain.jacobian(q))
        for qi, r in zip(q, levers):
            pts = chain.joint_positions(qi)[:, list(chain.plane)]
            np.testing.assert_allclose(r, pts[-1] - pts[:-1], atol=1e-12)


def test_paper_trajectory_inside_the_limits(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "ccd", solver=CCDSolver(leg))
    assert res.rmse <= 1e-9            # the paper's accuracy goal (tol is 1e-9 m)
    assert res.success.all()
    assert np.degrees(np.abs(np.diff(res.q, axis=0)).max()) < 5   # continuous: no restart jumps mid-path
    assert np.all(leg.within_limits(res.q))


def test_trajectory_kernel_equals_one_target_solves(leg):
    """The compiled sequence gives the numbers of warm-started one-target solves through the front door."""
    path = pinleg.paper_trajectory().position[::50]
    res = pinleg.solve_trajectory(leg, path, "ccd")
    q = leg.comfort_centre
    for i, target in enumerate(path):
        one = pinleg.solve(leg, target, "ccd", q0=q)
        np.testing.assert_array_equal(one.q, res.q[i])
        assert one.iterations == res.iterations[i] and one.reason == res.reasons[i]
        q = one.q
    many = pinleg.solve_many(leg, path, "ccd")
    for i, target in enumerate(path):
        np.testing.assert_array_equal(pinleg.solve(leg, target, "ccd").q, many.q[i])


def _reference_sweep(chain, q, target):
    """One CCD sweep on Pinocchio's joint positions, joint by joint from the ankle (the method's definition)."""
    signs = chain.planar_parameters["signs"]
    plane = list(chain.plane)
    q = q.copy()
    for j in reversed(range(chain.nq)):
        pts = chain.joint_positions(q)[:, plane]
        r, w = pts[-1] - pts[j], target - pts[j]
        if np.linalg.norm(r) < 1e-12:    # the tip on the joint (the human chain's ankle): no turn moves it
            continue
        turn = signs[j] * np.arctan2(r[0] * w[1] - r[1] * w[0], r @ w)
        q[j] = np.clip(q[j] + turn, chain.lower[j], chain.upper[j])
    return q


def test_kernel_sweep_equals_the_reference_and_never_increases_the_error(leg, human_leg):
    for chain in (leg, human_leg):
        planar = kernel.serial_chain(chain)
        q = chain.random_configurations(20, seed=3)
        targets = chain.fk(chain.random_configurations(20, seed=4))
        for qi, target in zip(q, targets):
            levers, d = np.empty((chain.nq, 2)), np.empty(2)
            tip = kernel.tip_and_levers(planar, qi, levers, np.empty((chain.nq, 3)), np.empty((2, chain.nq)))
            pts = chain.joint_positions(qi)[:, list(chain.plane)]
            np.testing.assert_allclose(tip, pts[-1], atol=1e-12)             # FK equal to Pinocchio
            np.testing.assert_allclose(levers, pts[-1] - pts[:-1], atol=1e-12)
            d[:] = target - np.array(tip)
            error = np.linalg.norm(d)
            qk = qi.copy()
            for _ in range(30):
                expected = _reference_sweep(chain, qk, target)
                new = kernel.sweep(planar.signs, chain.lower, chain.upper, qk, levers, d)
                np.testing.assert_allclose(qk, expected, atol=1e-10)
                np.testing.assert_allclose(new, np.linalg.norm(chain.fk(qk) - target), atol=1e-12)  # carried levers
                assert new <= error + 1e-12 and chain.within_limits(qk)
                error = new


def test_same_seed_same_numbers(leg):
    q = leg.random_configurations(60, seed=29)
    targets = leg.fk(q)
    a = CCDSolver(leg, seed=3, max_iterations=50).solve_many(targets)
    b = CCDSolver(leg, seed=3, max_iterations=50).solve_many(targets)
    c = CCDSolver(leg, seed=4, max_iterations=50).solve_many(targets)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)            # the restarts are drawn from the seed


def test_plain_ccd_without_restarts_stays_in_limits(leg):
    q = leg.random_configurations(100, seed=17)
    res = CCDSolver(leg, restarts=0).solve_many(leg.fk(q))
    assert np.all(leg.within_limits(res.q))
    assert res.success.mean() >= 0.9
    stuck = [r for r, ok in zip(res.reasons, res.success) if not ok]
    assert all("stalled" in r or "max_iterations" in r for r in stuck)
