"""The fast paths equal the paths they replace: the task-space step equals (J^T J + D)^-1 J^T e, the compiled
LMDLS kernels (one target, trajectory, batch, with and without the null-space motion) equal the reference loop on
Pinocchio, the trajectory path keeps its warm start."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.kernels.lmdls import candidate_into, damped_step_into, new_work
from pinleg.kernels.planar import planar_fk_jacobian
from pinleg.solvers.base import Task
from pinleg.solvers.lmdls import LMDLSSolver, damping, dls_step


def compiled_step(chain, settings, target, q, mu):
    """One candidate of the compiled iteration (kernels.lmdls.candidate_into) from q at adaptive factor mu."""
    tip, jac = planar_fk_jacobian(chain, q)
    e = target - tip
    work = new_work(len(q))
    candidate_into(settings, q, (e[0], e[1], float(np.linalg.norm(e))), jac, mu, work)
    return work.q_n.copy()


@pytest.fixture(scope="module", params=["reference", "human"])
def chain_leg(request, leg, human_leg):
    return leg if request.param == "reference" else human_leg


def test_task_space_step_is_the_damped_least_squares_step(leg):
    """W J^T (J W J^T + I)^-1 e = (J^T J + D)^-1 J^T e with W = D^-1; a frozen joint (W_jj = 0) is the old
    system with a unit row and column and no right-hand side. Numpy (2-D and 3-D) and the compiled 2x2 form."""
    rng = np.random.default_rng(0)
    q = leg.random_configurations(64, seed=5)
    e = rng.normal(0, 0.05, (64, 2))
    lam = rng.uniform(1e-6, 1.0, (64, 1)) * damping(leg, q, 1e-2, 2.0, 1e-4)
    free = np.ones(3)
    free[1] = 0.0                                                        # the knee frozen
    for qi, ei, li in zip(q, e, lam):
        jac = leg.jacobian(qi)
        want = np.linalg.solve(jac.T @ jac + np.diag(li), jac.T @ ei)
        np.testing.assert_allclose(dls_step(jac, 1 / li, ei), want, rtol=1e-9, atol=1e-12)
        got = np.empty(3)
        damped_step_into(jac, 1 / li, ei[0], ei[1], got)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
        a = (jac.T @ jac + np.diag(li)) * free[:, None] * free[None, :] + np.diag(1 - free)
        want_frozen = np.linalg.solve(a, (jac.T @ ei) * free)
        damped_step_into(jac, free / li, ei[0], ei[1], got)
        np.testing.assert_allclose(got, want_frozen, rtol=1e-9, atol=1e-12)
        assert got[1] == 0.0
        np.testing.assert_allclose(dls_step(jac, free / li, ei), want_frozen, rtol=1e-9, atol=1e-12)
        j3, e3 = leg.jacobian3(qi), rng.normal(0, 0.05, 3)               # 3-D: J^T J is singular, fewer digits
        want3 = np.linalg.solve(j3.T @ j3 + np.diag(li), j3.T @ e3)
        np.testing.assert_allclose(dls_step(j3, 1 / li, e3), want3, rtol=1e-6, atol=1e-10)


def _targets(leg, n=120, seed=9):
    """Reachable targets, targets at and beyond the reach, and targets reached only outside the limits."""
    reach = leg.fk(leg.random_configurations(n, seed=seed))
    far = np.random.default_rng(seed).uniform([-0.2, -0.9], [1.0, 0.9], size=(n // 3, 2))
    return np.vstack([reach, far])


@pytest.mark.parametrize("options", [{"null_gain": 0.0}, {}, {"b": 3.0, "a": 0.1, "null_gain": 0.0}])
def test_compiled_step_equals_the_numpy_step(chain_leg, options):
    """One candidate of the iteration, at random postures (some on a limit: the freeze branch), errors and mu."""
    from pinleg.kernels import planar_chain

    leg = chain_leg
    s = LMDLSSolver(leg, **options)
    chain = planar_chain(leg)
    rng = np.random.default_rng(7)
    q = leg.random_configurations(60, seed=6)
    q[::3, 2] = leg.upper[2]                       # on a limit (not the knee's: straight or folded is singular)
    q[1::3, 0] = leg.lower[0]
    targets = leg.fk(q) + rng.normal(0, 0.05, (60, 2))
    for qi, t, mu in zip(q, targets, 10.0 ** rng.uniform(-8, 2, 60)):
        sv = np.linalg.svd(leg.jacobian(qi), compute_uv=False)
        if sv[1] < 1e-3 * sv[0]:     # near a singular posture (a knee straight or folded) both are rounding
            continue
        got = compiled_step(chain, s.kernel_settings, t, qi, mu)
        want = s.reference_step(qi, t - leg.fk(qi, fast=False), leg.jacobian(qi, fast=False), mu)
        # at mu = 1e-8 the 2x2 system is stiff; on a limit the barrier's gradient is ~1e9 and N z loses digits
        inner = np.clip(qi, leg.lower + 1e-9, leg.upper - 1e-9)
        grad = np.abs(1 / (leg.upper - inner) - 1 / (inner - leg.lower)).max() if s.options.null_gain > 0 else 0.0
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12 + 1e-15 * grad)


@pytest.mark.parametrize("options", [{"null_gain": 0.0}, {}, {"b": 3.0, "a": 0.1, "null_gain": 0.0}])
@pytest.mark.parametrize("start", ["default", "limits"])
def test_kernel_equals_the_pinocchio_loop(chain_leg, options, start):
    """The compiled one-target kernel and the numpy loop on pin.computeFrameJacobian take the same steps
    (rounding apart), from the comfort centre and from the upper limits (the freeze branch)."""
    leg = chain_leg
    s = LMDLSSolver(leg, **options)
    task = Task(leg, 2)
    q0 = leg.comfort_centre if start == "default" else leg.upper
    for t in _targets(leg, 45, seed=3):
        r = s.solve(t, q0)
        q_k, it_k, why_k, ex_k = r.q, r.iterations, r.reason, r.extra
        q_g, it_g, why_g, ex_g = s.solve_reference(task, t, q0)[:4]
        e_k, e_g = np.linalg.norm(leg.fk(q_k) - t), np.linalg.norm(leg.fk(q_g) - t)
        if s.options.null_gain > 0:   # rounding apart can grow over a long null-space run: the same verdict
            assert (e_k <= s.tol) == (e_g <= s.tol)
        elif e_k <= s.tol:     # reached: both reach it the same way
            assert e_g <= s.tol and it_k == it_g and why_k == why_g and ex_k == ex_g
            np.testing.assert_allclose(q_k, q_g, atol=1e-9)
        else:                  # not reached: the same closest distance
            assert e_g == pytest.approx(e_k, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("options", [{"null_gain": 0.0}, {}])
def test_one_target_equals_the_batch(chain_leg, options):
    """The batch kernel runs the one-target loop per target: bit for bit the same answers."""
    leg = chain_leg
    s = LMDLSSolver(leg, **options)
    targets = _targets(leg)
    for q0 in (leg.comfort_centre, leg.upper):
        batch = s.solve_many(targets, q0)
        one = [s.solve(t, q0) for t in targets]
        np.testing.assert_array_equal(np.array([r.q for r in one]), batch.q)
        assert [r.iterations for r in one] == batch.iterations.tolist()
        assert [r.reason for r in one] == batch.reasons
        assert np.array_equal([r.success for r in one], batch.success)
    starts = leg.random_configurations(len(targets), seed=2)
    batch = s.solve_many(targets, starts)
    np.testing.assert_array_equal(np.array([s.solve(t, q).q for t, q in zip(targets, starts)]), batch.q)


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


def sample_by_sample(solver, path):
    """The trajectory one solve after another, each sample from the previous answer (the first, with no q0, from
    its start in the table, as the trajectory takes it)."""
    out = [solver.solve(path[0])]
    for t in path[1:]:
        out.append(solver.solve(t, out[-1].q))
    return out


@pytest.mark.parametrize("options", [{"null_gain": 0.0}, {}])
def test_trajectory_keeps_the_warm_start(leg, options):
    """solve_sequence (the compiled trajectory) equals solving sample by sample from the previous answer; the
    first sample, with no q0, from its start in the table."""
    s = LMDLSSolver(leg, **options)
    path = pinleg.paper_trajectory().position[::5]
    fast = pinleg.solve_trajectory(leg, path, solver=s)
    slow = sample_by_sample(s, path)
    np.testing.assert_array_equal(fast.q, [r.q for r in slow])
    assert fast.iterations.tolist() == [r.iterations for r in slow]
    assert fast.success.all() and fast.rmse <= 1e-9
    # unreachable samples in the middle: restarts, and the best start's answer carried to the next sample
    rough = np.vstack([path[:4], [[2.0, 0.0], [0.05, 0.02]], path[4:8]])
    fast = pinleg.solve_trajectory(leg, rough, solver=s)
    slow = sample_by_sample(s, rough)
    np.testing.assert_array_equal(fast.q, [r.q for r in slow])
    assert fast.reasons == [r.reason for r in slow] and fast.messages == [r.message for r in slow]
    assert not fast.success[4]
    # a path whose first sample starts at a limit: q0 is honoured
    other = pinleg.solve_trajectory(leg, path[:5], solver=s, q0=leg.lower)
    first = s.solve(path[0], leg.lower)
    np.testing.assert_array_equal(other.q[0], first.q)


def test_compiled_null_motion_equals_numpy(chain_leg):
    """The kernel's null-space motion (2x2 inverse of J J^T) equals numpy's pinv form."""
    from pinleg.kernels.lmdls import null_motion_into

    leg = chain_leg
    s = LMDLSSolver(leg, null_gain=0.01)
    rng = np.random.default_rng(4)
    for q in leg.random_configurations(50, seed=8):
        jac = leg.jacobian(q)
        e = rng.normal(0, 2e-3, 2)
        got = np.zeros(3)
        null_motion_into(s.kernel_settings, q, jac, float(np.linalg.norm(e)), got, np.empty(3))
        np.testing.assert_allclose(got, s.null_motion(jac, q, e), rtol=0, atol=1e-13)


# ------------------------------------------------------------------------------------------- analytical
def _numpy_costs(leg, s, targets, phis, branch):
    """The reference: numpy's closed form (AnalyticalSolver.closed_form) and comfort.py's barrier plus the
    range-normalised distance to the comfort centre; +inf out of reach or at a limit. (N, G) for phis (G,)."""
    n, g = len(targets), len(phis)
    q, reach = s.closed_form(targets[:, None, :], phis[None, :], np.full((n, g), branch))
    inside = leg.within_limits(q.reshape(-1, 3), tol=0.0).reshape(n, g) & reach
    offset = 2 * (q - leg.comfort_centre) / (leg.upper - leg.lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        cost = pinleg.barrier(leg, q.reshape(-1, 3)).reshape(n, g) + np.sum(offset**2, axis=-1)
    return q, np.where(inside, cost, np.inf)


def test_analytical_kernel_equals_closed_form_and_posture_cost(chain_leg):
    from pinleg.kernels.analytical import closed_form_into, cost_at
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    s = AnalyticalSolver(leg)
    k = s.kernel_constants
    targets = np.vstack([leg.fk(leg.random_configurations(40, seed=12)), [[2.0, 0.0]]])
    phis = np.linspace(-np.pi, np.pi, 30)
    q = np.empty(3)
    for b in (1.0, -1.0):
        q_ref, want = _numpy_costs(leg, s, targets, phis, b)
        got = np.array([[cost_at(k, t[0], t[1], p, b, q) for p in phis] for t in targets])
        assert np.array_equal(np.isfinite(got), np.isfinite(want))
        fin = np.isfinite(want)
        np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-12)
        qb = np.empty((len(targets), len(phis), 3))
        reach = np.array([[closed_form_into(k, t[0], t[1], p, b, qb[i, g]) for g, p in enumerate(phis)]
                          for i, t in enumerate(targets)])
        np.testing.assert_allclose(qb, q_ref, rtol=0, atol=1e-12)
        assert np.array_equal(reach, s.closed_form(targets[:, None, :], phis[None, :], b).reachable)


def test_analytical_slope_and_curvature_are_the_derivatives_of_the_cost(chain_leg):
    """slope_curvature_at: the slope is a central difference of cost_at and the curvature one of the slope (step
    1e-6 rad), where the posture is inside the limits; nan where cost_at is +inf."""
    from pinleg.kernels.analytical import cost_at, slope_curvature_at
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    k = AnalyticalSolver(leg).kernel_constants
    targets = leg.fk(leg.random_configurations(30, seed=14))
    q, h = np.empty(3), 1e-6
    checked = 0
    for t in targets:
        for b in k.branches[:k.n_branches]:
            for p in np.linspace(k.lo, k.hi, 40):
                g, c = slope_curvature_at(k, t[0], t[1], p, b, q)
                f = cost_at(k, t[0], t[1], p, b, q)
                assert np.isfinite(f) == np.isfinite(g) == np.isfinite(c)
                fp, fm = cost_at(k, t[0], t[1], p + h, b, q), cost_at(k, t[0], t[1], p - h, b, q)
                gp = slope_curvature_at(k, t[0], t[1], p + h, b, q)[0]
                gm = slope_curvature_at(k, t[0], t[1], p - h, b, q)[0]
                if np.isfinite(f) and np.isfinite(fp + fm + gp + gm):
                    assert abs(g - (fp - fm) / (2 * h)) <= 1e-5 * max(1.0, abs(g))
                    assert abs(c - (gp - gm) / (2 * h)) <= 1e-4 * max(1.0, abs(c))
                    checked += 1
    assert checked > 100


def test_analytical_hidden_turn_of_the_slope():
    """hidden_turn flags a valley hidden between two samples of the slope (its Hermite cubic crosses zero twice
    more than the ends show, or turns towards zero within the margin) and no other segment."""
    from pinleg.kernels.analytical import hermite, hidden_turn

    # p(t) = (t - 0.2)(t - 0.5)(t - 0.8): slopes -0.08 and +0.08 at the ends, roots at 0.2, 0.5, 0.8
    p = np.polynomial.Polynomial.fromroots([0.2, 0.5, 0.8])
    gl, gr, ml, mr = p(0.0), p(1.0), p.deriv()(0.0), p.deriv()(1.0)
    np.testing.assert_allclose(hermite(gl, ml, gr, mr), [p.coef[3], p.coef[2], p.coef[1]], atol=1e-15)
    t = hidden_turn(gl, ml, gr, mr, 0.0)                            # one of its two turns, 0.5 -+ sqrt(0.03)
    assert min(abs(t - 0.5 + np.sqrt(0.03)), abs(t - 0.5 - np.sqrt(0.03))) < 1e-12
    q = np.polynomial.Polynomial.fromroots([0.3, 0.6]) + 0.1        # (t - 0.3)(t - 0.6) + 0.1 > 0 throughout
    assert hidden_turn(q(0.0), q.deriv()(0.0), q(1.0), q.deriv()(1.0), 0.0) == -1.0
    t = hidden_turn(q(0.0), q.deriv()(0.0), q(1.0), q.deriv()(1.0), 0.25)   # but within the margin of zero
    assert t == pytest.approx(0.45)
    assert hidden_turn(-1.0, 2.0, 1.0, 2.0, 0.25) == -1.0          # a straight line: no turn
    assert hidden_turn(-1.0, 0.5, -0.5, 0.5, 0.25) == -1.0         # rising, still below zero: no turn


#: Targets (m) whose comfort cost has two valleys in one in-limit interval (found among random reachable targets):
#: next to the straight knee (reference leg), next to the folded knee (human chain), and two nearly equal, flat ones.
TWO_VALLEYS = {
    "reference": [(0.4852896558211504, 0.6542525422118852), (0.5246282527091068, 0.6294110595663482),
                  (0.5309459733224037, 0.6329409873169682), (0.5303993282936715, 0.6327575589643243)],
    "human": [(0.04201694616716796, -0.32491210409643645), (-0.15225234435680368, -0.24979282457744673),
              (-0.12525757213982797, -0.2757504354650745)],
}


def test_analytical_search_finds_the_lower_of_two_valleys(chain_leg, request):
    """On targets with two valleys of the cost (checked on 200,000 foot angles) the search returns the lower one."""
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    name = "reference" if leg is request.getfixturevalue("leg") else "human"
    s = AnalyticalSolver(leg)
    targets = np.array(TWO_VALLEYS[name])
    res = s.solve_many(targets)
    assert res.success.all()
    lo, hi = s.foot_angle_range()
    phis = np.linspace(lo, hi, 200_000)
    offset = 2 * (res.q - leg.comfort_centre) / (leg.upper - leg.lower)
    cost = pinleg.barrier(leg, res.q) + np.sum(offset**2, axis=-1)
    for i, t in enumerate(targets):
        grid = _numpy_costs(leg, s, t[None], phis, 1.0)[1][0]
        valleys = np.flatnonzero((grid[1:-1] < grid[:-2]) & (grid[1:-1] <= grid[2:])) + 1
        assert len(valleys) == 2
        assert cost[i] <= grid.min() + 1e-9 * abs(grid.min())
        assert abs(leg.foot_angle(res.q[i]) - phis[np.argmin(grid)]) < 1e-3


def test_analytical_fast_in_limit_test_equals_the_joint_angles(chain_leg):
    """inside_fast (no inverse trigonometry) says what inside_at says from the closed form's joint angles, on random
    targets (reachable and not) and foot angles; both chains take this path (one range per joint)."""
    from pinleg.kernels.analytical import closed_form_into, inside_at, inside_fast
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    k = AnalyticalSolver(leg).kernel_constants
    assert k.fast_inside
    rng = np.random.default_rng(8)
    targets = np.vstack([leg.fk(leg.random_configurations(300, seed=8)), rng.uniform(-1.0, 1.0, (100, 2))])
    q = np.empty(3)
    verdicts = []
    for t in targets:
        for p in rng.uniform(-np.pi, np.pi, 10):
            want = inside_at(k, t[0], t[1], p, k.branches[0], q)
            closed_form_into(k, t[0], t[1], p, k.branches[0], q)
            if min(np.abs(q - leg.lower).min(), np.abs(q - leg.upper).min()) < 1e-9:
                continue
            assert inside_fast(k, t[0], t[1], p, 0) == want
            verdicts.append(want)
    assert 0.05 < np.mean(verdicts) < 0.95


def test_analytical_breakpoints_bound_the_in_limit_intervals(chain_leg):
    """Between two consecutive breakpoints, every sampled foot angle is in the limits or none is."""
    from pinleg.kernels.analytical import MAX_BREAKPOINTS, breakpoints_into
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    s = AnalyticalSolver(leg)
    targets = np.vstack([leg.fk(leg.random_configurations(40, seed=13)),
                         np.random.default_rng(2).uniform(-1.0, 1.0, (20, 2))])
    bp = np.empty(MAX_BREAKPOINTS)
    for t in targets:
        row = bp[:breakpoints_into(s.kernel_constants, t[0], t[1], bp, np.empty(MAX_BREAKPOINTS))].copy()
        assert np.all(np.diff(row) >= 0)
        for a, b in zip(row[:-1], row[1:]):
            if b - a < 1e-9:
                continue
            inner = np.linspace(a, b, 41)[1:-1]
            for branch in s.kernel_constants.branches:
                ok = np.isfinite(_numpy_costs(leg, s, t[None], inner, branch)[1][0])
                assert ok.all() or not ok.any()


def test_analytical_search_is_no_worse_than_a_dense_grid(chain_leg):
    """The compiled comfort search (exact intervals, slope samples, Newton) against 20,000 foot angles."""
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
        for i in range(0, len(targets), 25):
            best[i:i + 25] = np.minimum(best[i:i + 25], _numpy_costs(leg, s, targets[i:i + 25], phis, b)[1].min(1))
    offset = 2 * (res.q - leg.comfort_centre) / (leg.upper - leg.lower)
    cost = pinleg.barrier(leg, res.q) + np.sum(offset**2, axis=-1)
    assert np.all(cost <= best + 1e-9 * np.abs(best))


def test_analytical_theta0_path_equals_the_candidates(leg):
    from pinleg.solvers.analytical import AnalyticalSolver

    targets = np.vstack([leg.fk(leg.random_configurations(200, seed=5)), [[2.0, 0.0], [0.3, 0.1]]])
    s = AnalyticalSolver(leg, theta0=0.2)
    res = s.solve_many(targets)
    q, cost = s.candidates(targets, np.full((len(targets), 1), np.pi / 2 - 0.2), s.branches)
    q, cost = q[:, 0], cost[:, 0]
    k = np.argmin(cost, axis=1)
    feasible = np.isfinite(cost[np.arange(len(k)), k])
    np.testing.assert_allclose(res.q[feasible], q[np.arange(len(k)), k][feasible], atol=1e-12)
    assert np.array_equal(res.success, feasible & (res.error <= s.tol))
    assert np.all(leg.within_limits(res.q))


@pytest.mark.parametrize("theta0", [None, 0.2])
def test_analytical_one_target_equals_the_batch(chain_leg, theta0):
    """solve (the compiled search called directly) and solve_many give the same answers, fallbacks included."""
    from pinleg.solvers.analytical import AnalyticalSolver

    leg = chain_leg
    s = AnalyticalSolver(leg, theta0=theta0)
    targets = np.vstack([leg.fk(leg.random_configurations(30, seed=4)), [[2.0, 0.0]]])
    batch = s.solve_many(targets)
    for i, t in enumerate(targets):
        r = s.solve(t)
        np.testing.assert_array_equal(r.q, batch.q[i])
        assert (r.success, r.iterations, r.reason) == (batch.success[i], batch.iterations[i], batch.reasons[i])
