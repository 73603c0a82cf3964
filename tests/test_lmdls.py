"""Levenberg-Marquardt damped least squares with per-joint damping, inside the limits."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.errors import OptionError
from pinleg.kernels import planar_chain
from pinleg.kernels.lmdls import candidate_into, new_work
from pinleg.kernels.planar import planar_fk_jacobian
from pinleg.solvers.base import Task
from pinleg.solvers.lmdls import LMDLSSolver, damping


def compiled_step(chain, settings, target, q, mu):
    """One candidate of the compiled iteration (kernels.lmdls.candidate_into) from q at adaptive factor mu."""
    tip, jac = planar_fk_jacobian(chain, q)
    e = target - tip
    work = new_work(len(q))
    candidate_into(settings, q, (e[0], e[1], float(np.linalg.norm(e))), jac, mu, work)
    return work.q_n.copy()


def test_damping_is_positive_for_any_exponent(leg):
    q = np.array([leg.lower + 0.01, leg.comfort_centre, leg.upper - 0.01])
    for b in (1.0, 2.0, 3.0, 0.5):
        lam = damping(leg, q, a=0.1, b=b, floor=1e-4)
        expected = 0.1 * np.abs(2 * (q - leg.comfort_centre) / (leg.upper - leg.lower)) ** b + 1e-4
        np.testing.assert_allclose(lam, expected)
        assert np.all(lam >= 1e-4)
    np.testing.assert_allclose(damping(leg, leg.comfort_centre, 0.1, 2.0, 1e-4), 1e-4)


def _first_step_cases(leg):
    """Off-centre starts (where the per-joint damping term differs from the floor) and a target near each."""
    rng = np.random.default_rng(17)
    q0 = leg.random_configurations(12, seed=23, margin=0.15)
    q0[0] = leg.comfort_centre + 0.6 * (leg.upper - leg.comfort_centre)          # far towards the upper limits
    targets = leg.fk(q0 + rng.normal(0.0, 0.04, q0.shape))
    return q0, targets


def _expected_first_step(leg, s, q0, target, jac, tip):
    """q0 + (J^T J + D(lambda))^-1 J^T e, the corrected eq. 52 of docs/paper-errata.md, with
    D = mu0 diag(a |2 (q - q_c) / range|^b + floor) (the first iteration: the adaptive factor at its start mu0)."""
    d = s.options.mu0 * np.diag(damping(leg, q0, s.options.a, s.options.b, s.options.floor))
    e = target - tip
    return q0 + np.linalg.solve(jac.T @ jac + d, jac.T @ e)


@pytest.mark.parametrize("b", [2.0, 3.0])
def test_first_step_is_the_damped_least_squares_step(leg, b):
    """One iteration (max_iterations=1, no restarts) from off-centre starts, through every path: one target, the
    batch, the trajectory and the compiled step itself. The per-joint term a |2 (q - q_c) / range|^b is far from
    zero there (dropping it changes the step by more than the tolerance)."""
    s = LMDLSSolver(leg, max_iterations=1, restarts=0, b=b, a=0.5, null_gain=0.0, mu0=1.0)
    q0, targets = _first_step_cases(leg)
    lam = damping(leg, q0, s.options.a, s.options.b, s.options.floor)
    assert np.all(lam.max(axis=1) > 20 * s.options.floor)                             # the term matters at these starts
    chain = planar_chain(leg)
    want = np.array([_expected_first_step(leg, s, q, t, leg.jacobian(q), leg.fk(q)) for q, t in zip(q0, targets)])
    assert np.all(leg.within_limits(want, tol=0.0))                           # no projection involved
    floor_only = np.array([q + np.linalg.solve(leg.jacobian(q).T @ leg.jacobian(q) + s.options.floor * np.eye(3),
                                               leg.jacobian(q).T @ (t - leg.fk(q))) for q, t in zip(q0, targets)])
    assert np.abs(floor_only - want).max() > 1e-3
    one = np.array([s.solve(t, q).q for q, t in zip(q0, targets)])
    batch = s.solve_many(targets, q0).q
    step = np.array([compiled_step(chain, s.kernel_settings, t, q, s.options.mu0) for q, t in zip(q0, targets)])
    for got in (one, batch, step):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # a trajectory of one sample from each start
    for q, t, w in zip(q0[:3], targets[:3], want[:3]):
        np.testing.assert_allclose(pinleg.solve_trajectory(leg, t[None], solver=s, q0=q).q[0], w, atol=1e-12)


def test_first_step_of_the_pinocchio_loop(human_leg_3d):
    """The reference loop on pin.computeFrameJacobian (3-D targets), one iteration from off-centre starts."""
    leg = human_leg_3d
    s = LMDLSSolver(leg, max_iterations=1, restarts=0, a=0.5, null_gain=0.0, mu0=0.5)
    q0 = leg.random_configurations(6, seed=3, margin=0.2)
    targets = leg.position(q0 + np.random.default_rng(1).normal(0, 0.03, q0.shape))
    for q, t in zip(q0, targets):
        want = _expected_first_step(leg, s, q, t, leg.jacobian3(q), leg.position(q))
        want = np.clip(want, leg.lower, leg.upper)
        np.testing.assert_allclose(s.solve(t, q).q, want, rtol=0, atol=1e-10)
        np.testing.assert_allclose(s.solve_many(t[None], q).q[0], want, rtol=0, atol=1e-10)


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


def test_refine_batch(leg):
    """The batch core that nn+lmdls refines its guesses with: every guess (inside the limits) refined to the
    tolerance, the same with a given task as with the solver's own."""
    s = LMDLSSolver(leg)
    q = leg.random_configurations(40, seed=8)
    targets = leg.fk(q)
    guesses = np.clip(q + np.random.default_rng(0).normal(0, 0.05, q.shape), leg.lower, leg.upper)
    raw = s.refine_batch(s.task(2), targets, guesses)
    out, iterations = raw.q, np.asarray(raw.iterations)
    assert out.shape == (40, 3) and iterations.shape == (40,) and len(raw.reasons.as_list()) == 40
    assert np.all(leg.within_limits(out))
    assert np.all(np.linalg.norm(leg.fk(out) - targets, axis=1) <= s.tol)
    assert iterations.mean() < 10      # close guesses converge in a few steps
    np.testing.assert_array_equal(out, s.refine_batch(Task(leg, 2), targets, guesses).q)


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
    """null_gain > 0: the extra motion lies in the null space of J and keeps the paper path off the limits; the
    default is comfortable (a finite comfort index on the paper path)."""
    s = LMDLSSolver(leg, null_gain=0.003)
    q = leg.random_configurations(20, seed=6)
    e = np.array([0.01, 0.01])
    for qi in q:
        jac = leg.jacobian(qi)
        dn = s.null_motion(jac, qi, e)
        np.testing.assert_allclose(jac @ dn, 0.0, atol=1e-12)
        assert np.linalg.norm(dn) <= 0.003 + 1e-15
    tr = pinleg.paper_trajectory()
    plain = pinleg.solve_trajectory(leg, tr.position, solver=LMDLSSolver(leg, null_gain=0.0))
    comfy = pinleg.solve_trajectory(leg, tr.position, solver=s)
    assert comfy.rmse <= 1e-9 and comfy.success.all()
    assert np.isinf(pinleg.barrier(leg, plain.q)).any()          # the plain path straightens the knee onto 0
    assert np.all(np.isfinite(pinleg.barrier(leg, comfy.q)))     # the comfort motion keeps it off every limit
    default = pinleg.solve_trajectory(leg, tr.position, "lmdls")
    assert default.rmse <= 1e-9 and np.isfinite(pinleg.comfort_index(leg, default.q, tr.t).value)


def test_start_table_answers_reach_their_nodes(leg):
    """The start table holds, at each reached node, an answer inside the limits that reaches that node; each
    level keeps every node the coarser one reached (every other node of a level is a node of the one before)."""
    from pinleg.solvers.lmdls import TABLE_LEVELS, TABLE_NODES

    s = LMDLSSolver(leg)
    table = s.start_table()
    assert table.q.shape == (TABLE_NODES, TABLE_NODES, leg.nq) and TABLE_LEVELS[-1] == TABLE_NODES
    assert all(2 * (a - 1) == b - 1 for a, b in zip(TABLE_LEVELS, TABLE_LEVELS[1:]))
    nodes, inside, _ = s.table_grid(TABLE_NODES)
    q = table.q[table.reached]
    assert table.reached.sum() > 0.2 * inside.sum() and not (table.reached & ~inside).any()
    assert np.all(leg.within_limits(q))
    assert np.linalg.norm(leg.fk(q) - nodes[table.reached], axis=1).max() <= s.tol
    levels = s.start_tables()
    assert [len(t.q) for t in levels] == list(TABLE_LEVELS) and levels[-1] is table
    for coarse, fine in zip(levels, levels[1:]):
        assert np.all(fine.reached[::2, ::2][coarse.reached])


def test_start_table_reaches_the_bent_knee_side_of_the_fold(leg):
    """Near the fold of the workspace (targets about 0.72 m from the hip, the knee straight and the ankle at its
    limit) the growth from the comfortable answers cannot pass to the targets reached only with the knee bent;
    the nodes next to the grown part are tried with the restarts, and the table grows on from them: on 20,000
    random reachable targets fewer than 0.2 % need a restart, every one solved."""
    s = LMDLSSolver(leg)
    targets = leg.fk(leg.random_configurations(20_000, seed=20240501))
    res = s.solve_many(targets)
    assert res.success.all() and res.error.max() <= s.tol
    restarted = s.refine_batch(s.task(2), targets, None).extra["restarts"] > 0   # each from its table start
    assert restarted.mean() < 0.002


def table_start(s, target) -> np.ndarray:
    """The start (nq,) of one target in the solver's start table, by the kernel's rule."""
    from pinleg.kernels.lmdls import table_start_into

    table, start = s.start_table(), np.empty(s.leg.nq)
    table_start_into(table, s.leg.comfort_centre, float(target[0]), float(target[1]), start)
    return start


def test_edge_cell_targets_equal_the_reference_loop_from_their_table_start(leg):
    """Targets in cells of the table with a corner not reached start from the nearest reached corner's answer:
    the compiled batch equals the numpy loop on Pinocchio from that start."""
    s = LMDLSSolver(leg, null_gain=0.0)
    table = s.start_table()
    x0, y0, inv_h = table.grid
    targets = leg.fk(leg.random_configurations(20_000, seed=4))
    i = np.floor((targets[:, 0] - x0) * inv_h).astype(int)
    k = np.floor((targets[:, 1] - y0) * inv_h).astype(int)
    corners = table.reached[i, k] & table.reached[i + 1, k] & table.reached[i, k + 1] & table.reached[i + 1, k + 1]
    edge = targets[~corners][:30]
    assert len(edge) == 30
    batch = s.solve_many(edge)
    task = Task(leg, 2)
    cells = zip(i[~corners][:30], k[~corners][:30])
    for t, q, it, (a, b) in zip(edge, batch.q, batch.iterations, cells):
        start = table_start(s, t)
        answers = [table.q[c] for c in ((a, b), (a + 1, b), (a, b + 1), (a + 1, b + 1)) if table.reached[c]]
        assert any(np.array_equal(start, c) for c in answers)      # a reached corner's answer
        ref = s.solve_reference(task, t, start)
        np.testing.assert_allclose(q, ref.q, atol=1e-9)
        assert it == ref.iterations
