"""The analytical method (eqs. 8-15): exact, both branches, theta0 given or chosen by comfort, any planar 3R."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import human_urdf_path
from scipy.optimize import least_squares

import pinleg
from pinleg.errors import OptionError
from pinleg.kernels import analytical as kernel
from pinleg.solvers.analytical import AnalyticalSolver
from pinleg.solvers.costs import posture_cost


def _wrap(a):
    return np.mod(np.asarray(a) + np.pi, 2 * np.pi) - np.pi


def test_lengths_come_from_the_model(leg, human_leg):
    for chain in (leg, human_leg):
        placements = chain.model.jointPlacements
        expected = (np.linalg.norm(placements[2].translation), np.linalg.norm(placements[3].translation),
                    np.linalg.norm(chain.model.frames[chain.tip_id].placement.translation))
        np.testing.assert_allclose(AnalyticalSolver(chain).link_lengths, expected, atol=1e-12)


@pytest.mark.parametrize("which", ["leg", "human_leg"])
def test_reaches_every_random_in_limit_target(which, request):
    chain = request.getfixturevalue(which)
    q = chain.random_configurations(1000, seed=7)
    res = AnalyticalSolver(chain).solve_many(chain.fk(q))
    assert res.success.all()
    assert res.error.max() < 1e-12
    assert np.all(chain.within_limits(res.q))


def test_eq_14_corrected_form_and_eq_15_on_the_reference_leg(leg):
    """theta1 = atan2(Dy, Dx) + atan2(L2 S2, L1 + L2 C2), theta3 = pi/2 - theta1 + theta2 - theta0."""
    l1, l2, l3 = AnalyticalSolver(leg).link_lengths
    for q in leg.random_configurations(20, seed=3):
        phi = q[0] - q[1] + q[2]
        theta0 = np.pi / 2 - phi
        r = AnalyticalSolver(leg, theta0=theta0, branch=1).solve(leg.fk(q))
        e = leg.fk(q)
        d = e - l3 * np.array([np.sin(theta0), np.cos(theta0)])                       # eq. 8
        c2 = (d @ d - l1**2 - l2**2) / (2 * l1 * l2)                                   # eq. 10
        t2 = np.arctan2(np.sqrt(1 - c2**2), c2)                                        # eqs. 11-12, S2 > 0
        t1 = np.arctan2(d[1], d[0]) + np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
        t3 = np.pi / 2 - t1 + t2 - theta0                                              # eq. 15
        np.testing.assert_allclose(r.q, [t1, t2, t3], atol=1e-12)
        np.testing.assert_allclose(r.q, q, atol=1e-9)


@pytest.mark.parametrize("which", ["leg", "human_leg"])
def test_given_theta0_both_branches(which, request):
    chain = request.getfixturevalue(which)
    q = chain.random_configurations(30, seed=5)
    phi = chain.foot_angle(q)
    p = chain.planar_parameters
    beta = np.arctan2(p["offsets"][1:, 1], p["offsets"][1:, 0])
    straight = p["signs"][1] * (beta[0] - beta[1] - p["angles"][1])   # the knee angle of a straight leg
    for qi, ph in zip(q, phi):
        target = chain.fk(qi)
        answers = {}
        for branch in (1, -1):
            r = AnalyticalSolver(chain, theta0=np.pi / 2 - ph, branch=branch).solve(target)
            qc = r.extra["q_closed_form"]
            assert np.linalg.norm(chain.fk(qc) - target) < 1e-12
            assert abs(_wrap(chain.foot_angle(qc) - ph)) < 1e-12          # phi = pi/2 - theta0
            assert r.extra["branch"] == branch
            answers[branch] = qc
        # branch b is the sign of S2 = sin(knee - straight) (eq. 11): the two mirror the knee about the straight leg
        for branch in (1, -1):
            assert np.sign(np.sin(answers[branch][1] - straight)) == branch
        assert _wrap(answers[1][1] - straight) == pytest.approx(-_wrap(answers[-1][1] - straight), abs=1e-9)
        # the in-limit configuration it came from is one of the two branches, and "best" returns it
        assert min(np.abs(_wrap(answers[b] - qi)).max() for b in (1, -1)) < 1e-9
        best = AnalyticalSolver(chain, theta0=np.pi / 2 - ph).solve(target)
        assert best.success and abs(_wrap(chain.foot_angle(best.q) - ph)) < 1e-12
        assert chain.within_limits(best.q)


def test_reference_knee_branch_signs(leg):
    q = np.array([0.4, 0.8, 1.5])
    theta0 = np.pi / 2 - (q[0] - q[1] + q[2])
    plus = AnalyticalSolver(leg, theta0=theta0, branch=1).solve(leg.fk(q))
    minus = AnalyticalSolver(leg, theta0=theta0, branch=-1).solve(leg.fk(q))
    assert plus.success and np.allclose(plus.q, q, atol=1e-12)
    assert minus.extra["q_closed_form"][1] == pytest.approx(-0.8, abs=1e-12)   # S2 < 0: knee bent backwards
    assert not minus.success and leg.within_limits(minus.q)                       # outside the knee's range


def test_comfort_choice_is_the_grid_optimum(leg):
    """theta0 free: no in-limit closed form on a fine theta0 grid has a lower comfort cost."""
    s = AnalyticalSolver(leg)
    for q in leg.random_configurations(10, seed=9):
        target = leg.fk(q)
        r = s.solve(target)
        assert r.success
        phis = np.linspace(-np.pi, np.pi, 20001)
        best = np.inf
        for b in (1, -1):
            qs, ok = s.closed_form(np.tile(target, (len(phis), 1)), phis, np.full(len(phis), b))
            cost = np.where(ok & leg.within_limits(qs), posture_cost(leg, qs), np.inf)
            best = min(best, cost.min())
        assert posture_cost(leg, r.q) <= best + 1e-9
        assert r.extra["theta0"] == pytest.approx(np.pi / 2 - leg.foot_angle(r.q), abs=1e-12)


def test_paper_trajectory(leg):
    tr = pinleg.paper_trajectory()
    s = AnalyticalSolver(leg)
    res = pinleg.solve_trajectory(leg, tr.position, "analytical", solver=s)
    assert res.rmse <= 1e-9
    assert res.success.all() and np.all(leg.within_limits(res.q))
    batch = s.solve_many(tr.position)
    np.testing.assert_allclose(res.q, batch.q, atol=1e-12)   # solve_sequence is the batch path


def test_unreachable_gives_the_closest_in_limit_posture(leg):
    r = AnalyticalSolver(leg).solve([2.0, 0.0])
    assert not r.success and leg.within_limits(r.q)
    best = min(np.linalg.norm(least_squares(lambda q: leg.fk(q) - [2.0, 0.0], q0, bounds=(leg.lower, leg.upper)).fun)
               for q0 in leg.random_configurations(8, seed=1))
    assert r.error <= best + 1e-6
    # with theta0 given and the target out of reach: clipped into the limits, not NaN
    r = AnalyticalSolver(leg, theta0=0.3).solve([2.0, 0.0])
    assert not r.success and np.all(np.isfinite(r.q)) and leg.within_limits(r.q)


def test_not_a_planar_3r_chain_is_an_option_error(human_leg_3d):
    with pytest.raises(OptionError, match="planar 3R"):
        AnalyticalSolver(human_leg_3d)
    two = pinleg.Leg.from_urdf(human_urdf_path(), tip="left_foot", joints=["left_hip_Z", "left_knee_Z"])
    with pytest.raises(OptionError, match="planar 3R"):
        AnalyticalSolver(two)


def test_bad_options(leg):
    for bad in ({"branch": 0}, {"branch": "up"}, {"branch": True}, {"theta0": "x"}, {"theta0": np.inf},
                {"grid": 1}):
        with pytest.raises(OptionError):
            AnalyticalSolver(leg, **bad)
    with pytest.raises(OptionError, match="2-D"):
        AnalyticalSolver(leg).solve_many(np.full((1, 3), 0.3))


def test_closed_form_on_a_chain_with_offsets_and_signs(human_leg):
    """The human chain's links point along -y and its hip is offset: FK(IK(p)) = p from Pinocchio's own FK."""
    s = AnalyticalSolver(human_leg)
    q = human_leg.random_configurations(50, seed=4)
    res = s.solve_many(human_leg.fk(q))
    for qi, target in zip(res.q, human_leg.fk(q)):
        pin.framesForwardKinematics(human_leg.model, human_leg.data, qi)
        np.testing.assert_allclose(human_leg.data.oMf[human_leg.tip_id].translation[:2], target, atol=1e-12)


def _full_search(solver, targets):
    """The full comfort search (no start table) per target: postures (N, 3) and found (N,)."""
    n = len(targets)
    q, found = np.empty((n, 3)), np.empty(n, dtype=bool)
    kernel.analytical_batch(solver.kernel_constants, np.ascontiguousarray(targets), q, np.empty(n), np.empty(n),
                            np.empty(n, dtype=np.int64), found)
    return q, found


@pytest.mark.parametrize("which", ["leg", "human_leg"])
def test_start_table_keeps_the_global_optimum(which, request):
    """A batch (through the start table) finds, on 1e5 seeded targets in the reach and 1e5 anywhere in the square
    around it, the same targets and never a posture of higher comfort cost than the full search."""
    chain = request.getfixturevalue(which)
    s = AnalyticalSolver(chain, fallback=False)          # no least squares for the square's unreachable targets
    reach = s.task(2).reach
    rng = np.random.default_rng(5)
    square = reach.origin[:2] + rng.uniform(-reach.max_m, reach.max_m, (100_000, 2))
    for targets in (chain.fk(chain.random_configurations(100_000, seed=13)), square):
        res = s.solve_many(targets)
        q_full, found = _full_search(s, targets)
        np.testing.assert_array_equal(res.success, found)
        cost, cost_full = posture_cost(chain, res.q[found]), posture_cost(chain, q_full[found])
        assert np.all(cost - cost_full <= 1e-9 * np.maximum(1.0, np.abs(cost_full)))
        assert res.error[found].max() < 1e-12
        assert np.all(chain.within_limits(res.q[found]))
    cells = s.start_table().cells
    assert np.mean(cells[..., 0] != 0.0) > 0.1          # the table is used: many safe cells


def test_start_table_is_made_for_batches_only(leg, monkeypatch):
    s = AnalyticalSolver(leg)
    made = []
    table = s.start_table
    monkeypatch.setattr(s, "start_table", lambda: made.append(1) or table())
    targets = leg.fk(leg.random_configurations(10, seed=4))
    s.solve(targets[0])
    s.solve_many(targets)
    assert not made
    s.solve_many(leg.fk(leg.random_configurations(300, seed=4)))
    assert made


def both_knee_branches_leg() -> pinleg.Leg:
    """The reference leg with a knee that may also bend backwards (limits [-1.0, 2.06] rad): both branches of the
    closed form (the two signs of the knee angle) have in-limit postures for most targets."""
    from pinleg.model.leg import REFERENCE_URDF

    text = REFERENCE_URDF.read_text()
    knee = 'lower="0.0" upper="2.059488517353309"'
    assert text.count(knee) == 1
    return pinleg.Leg.from_urdf(text.replace(knee, 'lower="-1.0" upper="2.059488517353309"'), comfort_share=0.35)


def test_the_comfort_search_weighs_both_live_knee_branches():
    """On a chain whose knee limits allow both branches, the comfort search takes the lower cost of the two: for
    targets whose best posture (on a fine grid of foot angles) bends the knee backwards, the answer does too, and
    no answer costs more than the grid's best over both branches."""
    leg = both_knee_branches_leg()
    s = AnalyticalSolver(leg)
    targets = leg.fk(leg.random_configurations(300, seed=3))
    phis = np.linspace(-np.pi, np.pi, 1441)
    best = {}
    for b in (1.0, -1.0):
        q, reach = s.closed_form(targets[:, None, :], phis[None, :], b)
        inside = leg.within_limits(q.reshape(-1, 3), tol=0.0).reshape(len(targets), -1) & reach
        with np.errstate(divide="ignore", invalid="ignore"):
            cost = posture_cost(leg, q)
        best[b] = np.where(inside, cost, np.inf).min(axis=1)
    backwards = np.flatnonzero(best[-1.0] < best[1.0] - 1e-3)
    forwards = np.flatnonzero(best[1.0] < best[-1.0] - 1e-3)
    assert len(backwards) >= 10 and len(forwards) >= 10          # each branch wins somewhere
    lowest = np.minimum(best[1.0], best[-1.0])
    for i in range(len(targets)):
        one = s.solve(targets[i])
        assert one.success and posture_cost(leg, one.q) <= lowest[i] + 1e-9
        if i in backwards:
            assert one.extra["branch"] == -1
    many = s.solve_many(targets[backwards])
    assert many.success.all() and np.all(posture_cost(leg, many.q) <= lowest[backwards] + 1e-9)
