"""The common interface of the analytical, ccd, mppi and lmdls solvers: registration, options, bad input,
batch == per-target, warm-started sequences, unreachable targets, the straight-knee singularity."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import pinleg
from pinleg.errors import ConfigurationError, OptionError, TargetError
from pinleg.solvers import solve_many, solve_trajectory, solver_class
from pinleg.solvers.analytical import AnalyticalSolver
from pinleg.solvers.base import TrajectoryResult
from pinleg.solvers.ccd import CCDSolver
from pinleg.solvers.lmdls import LMDLSSolver
from pinleg.solvers.mppi import MPPISolver

SOLVERS = [AnalyticalSolver, CCDSolver, MPPISolver, LMDLSSolver]


@pytest.mark.parametrize("cls", SOLVERS)
def test_registered_with_documented_defaults(cls):
    assert solver_class(cls.name) is cls
    assert {"tol", "max_iterations"} <= set(cls.defaults)
    assert cls.defaults["tol"] > 0 and cls.defaults["max_iterations"] >= 1
    assert cls.__doc__ and "tol" in cls.__doc__


@pytest.mark.parametrize("cls", SOLVERS)
def test_bad_options_and_input(cls, leg):
    with pytest.raises(OptionError, match="unknown option"):
        cls(leg, nonsense=1)
    s = cls(leg)
    with pytest.raises(TargetError):
        s.solve([np.nan, 0.0])
    with pytest.raises(TargetError):
        s.solve_many(np.zeros((3, 4)))
    with pytest.raises(ConfigurationError):
        s.solve([0.8, 0.1], q0=[0.1, 0.2])
    with pytest.raises(ConfigurationError):
        s.solve_many(np.array([[0.8, 0.1], [0.8, 0.2]]), q0=np.zeros((3, 3)))


@pytest.mark.parametrize("cls", SOLVERS)
def test_batch_equals_per_target(cls, leg):
    q = leg.random_configurations(25, seed=11)
    targets = leg.fk(q)
    s = cls(leg)
    batch = s.solve_many(targets)
    assert isinstance(batch, TrajectoryResult) and batch.q.shape == (25, 3)
    for i, t in enumerate(targets):
        one = s.solve(t)
        np.testing.assert_allclose(one.q, batch.q[i], atol=1e-9)
        assert one.success == batch.success[i]
        assert one.iterations == batch.iterations[i]
    # the module-level entry point gives the same batch
    again = solve_many(leg, targets, solver=s)
    np.testing.assert_allclose(again.q, batch.q, atol=1e-12)


@pytest.mark.parametrize("cls", [CCDSolver, MPPISolver, LMDLSSolver])
def test_warm_started_sequence_is_the_previous_answer(cls, leg):
    targets = pinleg.paper_trajectory().position[:40]
    s = cls(leg)
    res = solve_trajectory(leg, targets, solver=s)
    q = None
    for i, t in enumerate(targets):
        r = s.solve(t, q)
        np.testing.assert_allclose(res.q[i], r.q, atol=1e-12)
        q = r.q
    assert res.success.all()


@pytest.mark.parametrize("cls", SOLVERS)
def test_unreachable_target_is_a_finite_failure(cls, leg):
    s = cls(leg)
    r = s.solve([2.0, 0.0])
    reach = 0.42875 + 0.4305 + 0.266  # generous: the straight leg's reach
    assert not r.success
    assert np.all(np.isfinite(r.q)) and np.isfinite(r.error)
    assert 2.0 - reach - 1e-9 <= r.error < 2.0 - reach + 0.1  # the closest posture points at the target
    if cls.respects_limits:
        assert leg.within_limits(r.q)


@pytest.mark.parametrize("cls", SOLVERS)
def test_straight_knee_singularity_never_raises(cls, leg):
    s = cls(leg)
    lengths = AnalyticalSolver(leg).link_lengths
    full = sum(lengths) * np.array([np.cos(0.3), np.sin(0.3)])   # reachable only with all three links aligned
    straight = np.array([0.3, 0.0, 0.0])                          # rank-1 Jacobian (the ankle is out of limits)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                           # q0 outside the limits is clipped by some
        for q0 in (None, straight):
            r = s.solve(full, q0=q0)
            assert np.all(np.isfinite(r.q)) and np.isfinite(r.error)
            if cls.respects_limits:
                assert leg.within_limits(r.q)
        # a straight knee inside the limits, solved from there and from the default start
        q_in = np.array([0.3, 0.0, 1.2])
        for q0 in (None, q_in):
            r = s.solve(leg.fk(q_in), q0=q0)
            assert np.all(np.isfinite(r.q)) and r.error < 1e-6
    if not cls.respects_limits:  # mppi reaches the aligned pose
        assert s.solve(full, q0=straight + [0.0, 0.05, 0.05]).error < 1e-6


@pytest.mark.parametrize("cls", SOLVERS)
def test_human_chain(cls, human_leg):
    q = human_leg.random_configurations(150, seed=21)
    res = cls(human_leg).solve_many(human_leg.fk(q))
    assert np.all(np.isfinite(res.q))
    need = {"analytical": 1.0, "lmdls": 0.99, "mppi": 0.99, "ccd": 0.85}[cls.name]
    assert res.success.mean() >= need
    if cls.respects_limits:
        assert np.all(human_leg.within_limits(res.q))


@pytest.mark.parametrize("cls", [MPPISolver, LMDLSSolver, CCDSolver])
def test_3d_targets_on_a_non_planar_chain(cls, human_leg_3d):
    leg = human_leg_3d
    assert not leg.planar
    q = leg.random_configurations(12, seed=2)
    targets = leg.position(q)
    options = {"max_iterations": 300, "restarts": 2} if cls is CCDSolver else {}
    s = cls(leg, **options)
    res = s.solve_many(targets)
    assert res.q.shape == (12, 5)
    need = 0.75 if cls is CCDSolver else 1.0
    assert res.success.mean() >= need
    np.testing.assert_allclose(leg.position(res.q[res.success]), targets[res.success], atol=1e-8)
    if cls.respects_limits:
        assert np.all(leg.within_limits(res.q))
    one = s.solve(targets[0])
    np.testing.assert_allclose(one.q, res.q[0], atol=1e-9)
    with pytest.raises(TargetError):
        s.solve([0.5, 0.1])  # a non-planar chain has no 2-D task


def test_registry_lists_every_method_in_the_papers_order():
    from pinleg.solvers import lmdls  # noqa: F401  (a direct import first must not change the order)

    assert tuple(pinleg.solvers.methods()) == pinleg.METHODS


def test_reason_codes_as_a_list():
    """A kernel's stop codes turn into the StopReason list the verdict works on, whatever the mix."""
    from pinleg.solvers.base import ReasonCodes, StopReason
    from pinleg.solvers.batch import as_reasons

    table = (StopReason.MAX_ITERATIONS, StopReason.CONVERGED, StopReason.MAX_ITERATIONS, StopReason.STALLED)
    codes = np.array([1, 1, 3, 1, 2, 0, 1], dtype=np.int8)
    want = [table[c] for c in codes]
    assert as_reasons(ReasonCodes(codes, table)) == want
    assert all(type(r) is StopReason for r in ReasonCodes(codes, table).as_list())
    assert ReasonCodes(codes[:0], table).as_list() == []
    assert as_reasons(ReasonCodes(np.zeros(3, np.int8), ("converged",))) == [StopReason.CONVERGED] * 3
    with pytest.raises(ValueError):
        as_reasons(ReasonCodes(np.array([0, 1]), ("converged", "no such reason")))


def test_the_base_owns_the_three_calls_and_the_verdict():
    """No method defines solve, solve_many, solve_sequence (nor the start policy or the verdict): it supplies
    _solve, _solve_batch or _solve_path; a subclass that defines one is refused when it is declared."""
    from pinleg.solvers import Solver, methods
    from pinleg.solvers.batch import BatchSolver

    owned = {"solve", "solve_many", "solve_sequence", "finish", "finish_many", "check_start"}
    for name in methods():
        mro = solver_class(name).__mro__
        for klass in mro[:mro.index(Solver)]:
            assert not owned & set(vars(klass)), (name, klass)
    with pytest.raises(TypeError, match="the base owns solve_sequence"):
        type("Bad", (BatchSolver,), {"solve_sequence": lambda self, targets, q0=None: None})


@pytest.mark.parametrize("cls", SOLVERS)
def test_the_batch_verdict_fails_an_answer_just_above_the_tolerance(cls, leg):
    """An all-finite batch of exact answers but one, whose error is 1.5 times the tolerance (inside ten times
    it): that one fails (above tolerance), in the batch verdict as in the one-target verdict, and no other."""
    from pinleg.solvers.base import RawBatch, RawSolution

    s = cls(leg)
    task = s.task(2)
    q = leg.random_configurations(20, seed=11)
    targets = leg.fk(q)
    targets[7] += np.array([0.6, 0.8]) * 1.5 * s.tol        # the answer q[7] misses its target by 1.5 tol
    raw = RawBatch(q, np.ones(20, dtype=int), ["converged"] * 20)
    res = s.finish_many(task, targets, raw)
    assert np.all(np.isfinite(res.error)) and res.error[7] == pytest.approx(1.5 * s.tol, rel=1e-3)
    assert res.success.tolist() == [i != 7 for i in range(20)]
    assert res.reasons[7] == "stopped above tolerance" and res.reasons[6] == "converged"
    one = s.finish(task, targets[7], RawSolution(q[7], 1, "converged"))
    assert not one.success and one.reason == res.reasons[7]
