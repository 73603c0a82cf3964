"""Moore-Penrose pseudo-inverse Newton-Raphson (eq. 50): exact, no limits, bounded step at singularities."""

from __future__ import annotations

import numpy as np

import pinleg
from pinleg.kernels import mppi as kernel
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


def test_batch_stops_each_target_on_its_own(leg):
    q = leg.random_configurations(10, seed=4)
    targets = leg.fk(q)
    q0 = q.copy()
    q0[5:] += 0.3          # the first five start on their targets
    res = MPPISolver(leg).solve_many(targets, q0=q0)
    assert np.all(res.iterations[:5] == 0) and np.all(res.iterations[5:] > 0)
    assert res.reasons.count("converged") == 10


def test_kernel_step_is_numpys_pinv(leg):
    """The kernel's J^+ e equals numpy.linalg.pinv(J, rcond) @ e: random, nearly singular, rank-1 and zero J."""
    rng = np.random.default_rng(5)
    cases = [rng.standard_normal((2, 3)) for _ in range(50)]
    u = rng.standard_normal(3)
    cases += [np.array([u, 2 * u]), np.array([u, 2 * u + 1e-6 * rng.standard_normal(3)]), np.zeros((2, 3)),
              np.array([u, np.zeros(3)]), np.array([np.zeros(3), u])]
    cases += list(leg.jacobian(leg.random_configurations(20, seed=6)))
    cases.append(leg.jacobian(np.array([0.3, 0.0, 0.0])))          # the straight leg
    for rcond in (1e-10, 1e-3):
        for jac in cases:
            e = rng.standard_normal(2)
            dq = np.empty(3)
            kernel.pinv_step(np.ascontiguousarray(jac), e[0], e[1], rcond, dq)
            np.testing.assert_allclose(dq, np.linalg.pinv(jac, rcond=rcond) @ e, atol=1e-9 * (1 + np.abs(dq).max()))


def test_trajectory_kernel_equals_one_target_solves(leg):
    path = pinleg.paper_trajectory().position[::25]
    res = pinleg.solve_trajectory(leg, path, "mppi")
    q = leg.comfort_centre
    for i, target in enumerate(path):
        one = pinleg.solve(leg, target, "mppi", q0=q)
        np.testing.assert_array_equal(one.q, res.q[i])
        assert one.iterations == res.iterations[i]
        q = one.q
    three_d = MPPISolver(leg).solve(leg.position(res.q[3]), q0=res.q[2])    # the numpy path (3-D targets)
    np.testing.assert_allclose(leg.fk(three_d.q), path[3], atol=1e-10)
