"""The interior-point optimisation method (sec. 3.2.3): min b(q) s.t. FK(q) = target and the limits, by the compiled
Newton-KKT kernel (2-D, planar chains) or trust-constr (3-D); the kernel tested against trust-constr."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pinleg
from pinleg.analysis.comfort import barrier
from pinleg.errors import OptionError
from pinleg.kernels import barrier as kernel
from pinleg.kernels.planar import fk_jacobian_into, planar_chain
from pinleg.solvers.optimization import OptimizationSolver


def test_paper_trajectory_within_a_nanometre_inside_the_limits(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "optimization")
    assert res.rmse <= 1e-9
    assert res.success.all()
    assert leg.within_limits(res.q).all()
    assert np.degrees(np.abs(np.diff(res.q, axis=0)).max()) < 1     # a smooth path: no jump between branches


def _trust_constr(leg, target, start, comfort):
    """The reference: scipy's trust-constr on the same problem (the method before the kernel)."""
    from scipy.optimize import Bounds, NonlinearConstraint, minimize

    span, centre = leg.upper - leg.lower, leg.comfort_centre
    if comfort:
        fun = lambda q: np.sum((2 * (q - centre) / span) ** 2)  # noqa: E731
        jac, hess = (lambda q: 8 * (q - centre) / span**2), (lambda q: np.diag(8 / span**2))
    else:
        fun = lambda q: barrier(leg, q)  # noqa: E731
        jac = lambda q: 1 / (leg.upper - q) - 1 / (q - leg.lower)  # noqa: E731
        hess = lambda q: np.diag(1 / (leg.upper - q) ** 2 + 1 / (q - leg.lower) ** 2)  # noqa: E731
    con = NonlinearConstraint(leg.fk, target, target, jac=leg.jacobian)
    with warnings.catch_warnings():   # trust-constr's quasi-Newton constraint Hessian notes "delta_grad == 0.0"
        warnings.simplefilter("ignore")
        res = minimize(fun, np.clip(start, leg.lower + 1e-6, leg.upper - 1e-6), method="trust-constr", jac=jac,
                       hess=hess, constraints=[con], bounds=Bounds(leg.lower, leg.upper, keep_feasible=True),
                       options={"maxiter": 500, "gtol": 1e-12, "xtol": 1e-14})
    return res.x


def test_kernel_equals_trust_constr_on_the_same_problem(leg):
    path = pinleg.paper_trajectory().position
    for comfort, atol in ((False, 1e-6), (True, 1e-4)):   # comfort: the kernel's b/k at k = 1e10 stays in C's optimum
        solver = OptimizationSolver(leg, objective="comfort" if comfort else "barrier")
        for i in (0, 150, 320):
            start = leg.comfort_centre if i == 0 else pinleg.solve(leg, path[i - 1], "optimization").q
            r = solver.solve(path[i], q0=start)
            assert r.success and r.error <= 1e-12
            np.testing.assert_allclose(r.q, _trust_constr(leg, path[i], start, comfort), atol=atol)


def test_kernel_pieces_constraint_hessian_and_linear_solve(leg, human_leg):
    rng = np.random.default_rng(8)
    for chain in (leg, human_leg):
        planar = planar_chain(chain)
        for q in chain.random_configurations(5, seed=9):
            lam, h = rng.standard_normal(2), 1e-6
            frames, tip, jac = np.empty((chain.nq, 3)), np.empty(2), np.empty((2, chain.nq))
            fk_jacobian_into(planar, q, frames, tip, jac)
            out = np.empty((chain.nq, chain.nq))
            kernel.constraint_hessian(planar.signs, frames, tip, lam, out)
            steps = np.eye(chain.nq) * h        # central differences of Pinocchio's Jacobian
            fd = np.array([lam @ (chain.jacobian(q + e) - chain.jacobian(q - e)) / (2 * h) for e in steps])
            np.testing.assert_allclose(out, fd, atol=1e-7)
    for n in (2, 5, 7):
        a, b, x = rng.standard_normal((n, n)), rng.standard_normal(n), np.empty(n)
        assert kernel.solve_linear(a.copy(), b.copy(), x)
        np.testing.assert_allclose(x, np.linalg.solve(a, b), atol=1e-10)
    assert not kernel.solve_linear(np.zeros((3, 3)), np.ones(3), x[:3])


def test_same_seed_same_numbers(leg):
    targets = leg.fk(leg.random_configurations(20, seed=47))
    a = pinleg.solve_many(leg, targets, "optimization", seed=3)
    b = pinleg.solve_many(leg, targets, "optimization", seed=3)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.success.all()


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
