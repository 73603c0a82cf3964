"""The fast paths equal the paths they replace: the planar kernels equal Pinocchio, the task-space step equals
(J^T J + D)^-1 J^T e, the one-target LMDLS kernel equals the batch and the Pinocchio loop, the trajectory path keeps
its warm start."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.solvers import Solver
from pinleg.solvers._common import PlanarChain, damping, dls_step, dls_step_1
from pinleg.solvers.base import Task
from pinleg.solvers.lmdls import LMDLSSolver


@pytest.fixture(scope="module", params=["reference", "human"])
def chain_leg(request, leg, human_leg):
    return leg if request.param == "reference" else human_leg


def test_planar_kernels_equal_pinocchio(chain_leg):
    leg = chain_leg
    ch = PlanarChain.of(leg)
    assert ch is not None
    q = leg.random_configurations(200, seed=4)
    fk, jac = leg.fk(q, fast=False), leg.jacobian(q, fast=False)        # Pinocchio, row by row
    tip, jb = ch.kin_batch(np.ascontiguousarray(q.T))
    np.testing.assert_allclose(tip.T, fk, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.moveaxis(jb, -1, 0), jac, rtol=0, atol=1e-12)
    kin = ch.compile_kin()
    for qi, fi, ji in zip(q[:50], fk, jac):
        x, y, jx, jy = kin(tuple(qi.tolist()))
        np.testing.assert_allclose([x, y], fi, rtol=0, atol=1e-12)
        np.testing.assert_allclose([jx, jy], ji, rtol=0, atol=1e-12)


def test_a_non_serial_or_non_planar_chain_has_no_kernel(human_leg_3d):
    assert PlanarChain.of(human_leg_3d) is None
    assert LMDLSSolver(human_leg_3d)._kernel is None


def test_task_space_step_is_the_damped_least_squares_step(leg):
    """W J^T (J W J^T + I)^-1 e = (J^T J + D)^-1 J^T e with W = D^-1; a frozen joint (W_jj = 0) is the old
    system with a unit row and column and no right-hand side."""
    rng = np.random.default_rng(0)
    q = leg.random_configurations(64, seed=5)
    jac = leg.jacobian(q)                                               # (N, 2, 3)
    e = rng.normal(0, 0.05, (64, 2))
    lam = rng.uniform(1e-6, 1.0, 1) * damping(leg, q, 1e-2, 2.0, 1e-4)
    jtj = np.swapaxes(jac, 1, 2) @ jac
    g = np.einsum("nji,nj->ni", jac, e)
    want = np.linalg.solve(jtj + lam[:, :, None] * np.eye(3), g[..., None])[..., 0]
    got = dls_step(np.ascontiguousarray(np.moveaxis(jac, 0, -1)), (1 / lam).T.copy(), e.T.copy()).T
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    free = np.ones((64, 3))
    free[:, 1] = 0.0                                                    # the knee frozen
    a = (jtj + lam[:, :, None] * np.eye(3)) * free[:, :, None] * free[:, None, :] + (1 - free)[:, :, None] * np.eye(3)
    want_frozen = np.linalg.solve(a, (g * free)[..., None])[..., 0]
    got_frozen = dls_step(np.ascontiguousarray(np.moveaxis(jac, 0, -1)), (free / lam).T.copy(), e.T.copy()).T
    np.testing.assert_allclose(got_frozen, want_frozen, rtol=1e-9, atol=1e-12)
    assert np.all(got_frozen[:, 1] == 0.0)
    one = dls_step_1(jac[0, 0].tolist(), jac[0, 1].tolist(), (1 / lam[0]).tolist(), e[0, 0], e[0, 1])
    np.testing.assert_allclose(one, got[0], rtol=0, atol=1e-15)
    # the same step in the 3x3 form for 3-D targets (np.linalg.solve of the task-space system)
    j3 = leg.jacobian3(q)
    e3 = rng.normal(0, 0.05, (64, 3))
    want3 = np.linalg.solve(np.swapaxes(j3, 1, 2) @ j3 + lam[:, :, None] * np.eye(3),
                            np.einsum("nji,nj->ni", j3, e3)[..., None])[..., 0]
    got3 = dls_step(np.ascontiguousarray(np.moveaxis(j3, 0, -1)), (1 / lam).T.copy(), e3.T.copy()).T
    np.testing.assert_allclose(got3, want3, rtol=1e-6, atol=1e-10)  # J^T J is singular: the 3x3 form loses digits


def _targets(leg, n=120, seed=9):
    """Reachable targets, targets at and beyond the reach, and targets reached only outside the limits."""
    reach = leg.fk(leg.random_configurations(n, seed=seed))
    far = np.random.default_rng(seed).uniform([-0.2, -0.9], [1.0, 0.9], size=(n // 3, 2))
    return np.vstack([reach, far])


@pytest.mark.parametrize("start", ["default", "limits"])
def test_one_target_kernel_equals_the_batch(chain_leg, start):
    leg = chain_leg
    s = LMDLSSolver(leg)
    assert s._kernel is not None
    targets = _targets(leg)
    q0 = leg.comfort_centre if start == "default" else leg.upper     # at the limits: the freeze branch
    batch = s.solve_many(targets, q0)
    one = [s.solve(t, q0) for t in targets]
    assert np.array_equal([r.success for r in one], batch.success)
    ok = batch.success
    # reached targets: the same iterations (math.cos in the kernel, a half-angle tangent in the batch: rounding apart)
    np.testing.assert_allclose(np.array([r.q for r in one])[ok], batch.q[ok], rtol=0, atol=1e-10)
    assert [r.iterations for r, k in zip(one, ok) if k] == batch.iterations[ok].tolist()
    assert [r.reason for r in one] == batch.reasons
    restarts = s._solve_batch(Task(leg, 2), targets, np.tile(q0, (len(targets), 1)))[3]["restarts"]
    assert [r.extra["restarts"] for r in one] == [int(k) for k in restarts]
    # targets out of reach: the same closest distance (the posture can slide along a flat valley)
    np.testing.assert_allclose([r.error for r in one], batch.error, rtol=1e-6, atol=1e-12)


def test_kernel_equals_the_pinocchio_loop(leg):
    """The unrolled kernel and the loop on pin.computeFrameJacobian take the same steps (rounding apart)."""
    s = LMDLSSolver(leg)
    task = Task(leg, 2)
    targets = _targets(leg, 60, seed=3)
    for t in targets:
        q_k, it_k, why_k = s._solve(task, t, leg.comfort_centre)[:3]
        q_g, it_g, why_g = s._solve_generic(task, t, leg.comfort_centre)[:3]
        e_k, e_g = np.linalg.norm(leg.fk(q_k) - t), np.linalg.norm(leg.fk(q_g) - t)
        if e_k <= s.tol:       # reached: both reach it the same way
            assert e_g <= s.tol and it_k == it_g and why_k == why_g
            np.testing.assert_allclose(q_k, q_g, atol=1e-9)
        else:                  # not reached: the same closest distance
            assert e_g == pytest.approx(e_k, rel=1e-6, abs=1e-9)


def test_generic_path_on_3d_targets(human_leg_3d):
    """The non-planar chain: one target through the Pinocchio loop equals the batch of one."""
    leg = human_leg_3d
    s = LMDLSSolver(leg)
    targets = leg.position(leg.random_configurations(15, seed=2))
    batch = s.solve_many(targets)
    assert batch.success.all()
    for t, q in zip(targets, batch.q):
        r = s.solve(t)
        assert r.success
        np.testing.assert_allclose(r.q, q, atol=1e-8)


def test_trajectory_keeps_the_warm_start(leg):
    """solve_sequence (the kernel loop) equals solving sample by sample from the previous answer."""
    s = LMDLSSolver(leg)
    path = pinleg.paper_trajectory().position[::5]
    fast = pinleg.solve_trajectory(leg, path, solver=s)
    slow = Solver.solve_sequence(s, path)   # the generic loop: one target after another
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    assert fast.iterations.tolist() == slow.iterations.tolist()
    assert fast.success.all() and fast.rmse <= 1e-9
    # unreachable samples in the middle: restarts, and the best start's answer carried to the next sample
    rough = np.vstack([path[:4], [[2.0, 0.0], [0.05, 0.02]], path[4:8]])
    fast = pinleg.solve_trajectory(leg, rough, solver=s)
    slow = Solver.solve_sequence(s, rough)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    assert fast.reasons == slow.reasons and fast.messages == slow.messages and not fast.success[4]
    # a path whose first sample starts at a limit: q0 is honoured
    other = pinleg.solve_trajectory(leg, path[:5], solver=s, q0=leg.lower)
    first = s.solve(path[0], leg.lower)
    np.testing.assert_allclose(other.q[0], first.q, atol=1e-12)


def test_null_motion_takes_the_batch_path(leg):
    s = LMDLSSolver(leg, null_gain=0.05)
    assert s._kernel is None
    targets = _targets(leg, 30, seed=1)[:30]
    batch = s.solve_many(targets)
    one = np.array([s.solve(t).q for t in targets])
    np.testing.assert_allclose(one, batch.q, atol=1e-12)


# ------------------------------------------------------------------------------------------- analytical
def test_analytical_kernel_equals_closed_form_and_posture_cost(chain_leg):
    from pinleg.solvers._common import posture_cost
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    s = AnalyticalSolver(leg)
    targets = leg.fk(leg.random_configurations(60, seed=12))
    phis = np.linspace(-np.pi, np.pi, 50)
    for b in (1.0, -1.0):
        costs, qs = s._kernel(targets[:, :1], targets[:, 1:], phis, (b,), want_q=True)
        q_ref, reach = s.closed_form(targets[:, None, :], phis[None, :], np.full((60, 50), b))
        inside = leg.within_limits(q_ref.reshape(-1, 3), tol=0.0).reshape(60, 50) & reach
        want = np.where(inside, posture_cost(leg, q_ref), np.inf)
        got = costs[0]
        assert np.array_equal(np.isfinite(got), np.isfinite(want))
        fin = np.isfinite(want)
        np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.stack(qs[0], axis=-1)[fin], q_ref[fin], rtol=0, atol=1e-12)


def test_analytical_breakpoints_bound_the_in_limit_intervals(chain_leg):
    """Between two consecutive breakpoints, every sampled foot angle is in the limits or none is."""
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    s = AnalyticalSolver(leg)
    lo, hi = s.foot_angle_range()
    full = hi - lo >= 2 * np.pi
    lo, hi = (-np.pi, np.pi) if full else (lo, hi)
    targets = np.vstack([leg.fk(leg.random_configurations(40, seed=13)),
                         np.random.default_rng(2).uniform(-1.0, 1.0, (20, 2))])
    bp = s._breakpoints(targets, lo, hi, full)
    for t, row in zip(targets, bp):
        row = row[np.isfinite(row)]
        for a, b in zip(row[:-1], row[1:]):
            if b - a < 1e-9:
                continue
            inner = np.linspace(a, b, 41)[1:-1]
            for branch in s._live:
                ok = np.isfinite(s._kernel(t[0], t[1], inner, (branch,))[0])
                assert ok.all() or not ok.any()


def test_analytical_search_is_no_worse_than_a_dense_grid(chain_leg):
    """The comfort search (exact intervals, 12 samples each, Brent) against 20,000 foot angles."""
    from pinleg.solvers._common import posture_cost
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    s = AnalyticalSolver(leg)
    targets = leg.fk(leg.random_configurations(300, seed=21))
    res = s.solve_many(targets)
    assert res.success.all()
    lo, hi = s.foot_angle_range()
    phis = np.linspace(-np.pi, np.pi, 20000) if hi - lo >= 2 * np.pi else np.linspace(lo, hi, 20000)
    best = np.full(len(targets), np.inf)
    for b in s.branches:
        for i in range(0, len(targets), 50):
            c = s._kernel(targets[i:i + 50, :1], targets[i:i + 50, 1:], phis, (b,))[0]
            best[i:i + 50] = np.minimum(best[i:i + 50], c.min(axis=1))
    got = posture_cost(leg, res.q)
    assert np.all(got <= best + 1e-9 * np.abs(best))


def test_analytical_theta0_path_equals_the_candidates(leg):
    from pinleg.solvers.analytical import AnalyticalSolver

    targets = np.vstack([leg.fk(leg.random_configurations(200, seed=5)), [[2.0, 0.0], [0.3, 0.1]]])
    s = AnalyticalSolver(leg, theta0=0.2)
    res = s.solve_many(targets)
    q, cost = s._candidates(targets, np.full((len(targets), 1), np.pi / 2 - 0.2), s.branches)
    q, cost = q[:, 0], cost[:, 0]
    k = np.argmin(cost, axis=1)
    feasible = np.isfinite(cost[np.arange(len(k)), k])
    np.testing.assert_allclose(res.q[feasible], q[np.arange(len(k)), k][feasible], atol=1e-12)
    assert np.array_equal(res.success, feasible & (res.error <= s.tol))
    assert np.all(leg.within_limits(res.q))
