"""The contracts every method shares: the verdict on its answers (a stub method handing answers exactly on the
verdict's edges), out-of-reach targets, the stop reasons, the options dataclasses, the front doors' solver cache,
lazy imports, progress and the advice on transposed targets."""

from __future__ import annotations

import dataclasses
import gc
import json
import subprocess
import sys
import weakref

import numpy as np
import pytest

import pinleg
from pinleg import METHODS, StopReason, TrajectoryResult
from pinleg.errors import OptionError, TargetError
from pinleg.solvers import SOLVERS_PER_LEG, RawBatch, RawSolution, Solver, cached_solver, solver_class
from pinleg.solvers.batch import BatchSolver
from pinleg.solvers.options import SolverOptions, integer, real

TOL = 1e-3


# ------------------------------------------------------------------------------------------- stub methods
class Stub(Solver):
    """Hands the verdict the answer ``answers[tuple(target)]``: (q, reason)."""

    name = "stub"

    def __init__(self, leg, answers, respects=True, **options):
        super().__init__(leg, **options)
        self.answers, self.respects_limits = answers, respects

    def _solve(self, task, target, q0):
        q, reason = self.answers[tuple(target.tolist())]
        return RawSolution(np.array(q, dtype=float), 7, reason, {"stub": True}, "the stub's note")


class BatchStub(BatchSolver):
    """The same answers through the batch verdict (finish_many)."""

    name = "batch-stub"

    def __init__(self, leg, answers, respects=True, **options):
        super().__init__(leg, **options)
        self.answers, self.respects_limits = answers, respects

    def _solve_batch(self, task, targets, q0):
        out = [self.answers[tuple(t.tolist())] for t in targets]
        return RawBatch(np.array([q for q, _ in out], dtype=float), np.full(len(out), 7), [r for _, r in out],
                        None, ["the stub's note"] * len(out))


def _away(leg, q, distance):
    """A target ``distance`` m from FK(q), along +x."""
    return tuple((leg.fk(np.asarray(q, dtype=float)) + [distance, 0.0]).tolist())


@pytest.fixture(scope="module")
def edges(leg):
    """target -> (q, reason, expected success, expected reason) on the verdict's edges, with tol = 1 mm."""
    centre = leg.comfort_centre
    past_upper = leg.upper + 1e-6                                 # outside the limits by a micro-radian
    in_tolerance = leg.upper + 1e-10                              # within Leg.within_limits' 1e-9 rad
    nan_q = np.array([np.nan, centre[1], centre[2]])
    far = (2.0, 0.0)                                              # beyond the reference leg's 1.125 m
    cases = {
        _away(leg, centre, 0.999 * TOL): (centre, StopReason.CONVERGED, True, StopReason.CONVERGED),
        _away(leg, centre, 1.001 * TOL): (centre, StopReason.CONVERGED, False, StopReason.ABOVE_TOL),
        _away(leg, centre, 1.9 * TOL): (centre, StopReason.MAX_ITERATIONS, False, StopReason.MAX_ITERATIONS),
        _away(leg, past_upper, 0.0): (past_upper, StopReason.CONVERGED, False, StopReason.LEFT_LIMITS),
        _away(leg, in_tolerance, 0.0): (in_tolerance, StopReason.CONVERGED, True, StopReason.CONVERGED),
        _away(leg, centre, 0.05): (nan_q, StopReason.CONVERGED, False, StopReason.DIVERGED),
        far: (centre, StopReason.CONVERGED, False, StopReason.OUT_OF_REACH),
        (0.0, 0.0): (centre, StopReason.STALLED, False, StopReason.STALLED),  # at the hip: inside the reach
    }
    return cases


def _answers(edges):
    return {t: (q, reason) for t, (q, reason, _, _) in edges.items()}


def test_the_verdict_on_its_edges(leg, edges):
    """One target at a time (finish) and all at once (finish_many) give the same verdict, edge by edge: a doubled
    tolerance, a switched-off limit check or a lost non-finite check each fails here."""
    targets = np.array(list(edges))
    one = Stub(leg, _answers(edges), tol=TOL)
    many = BatchStub(leg, _answers(edges), tol=TOL).solve_many(targets)
    for i, (target, (_, _, success, reason)) in enumerate(edges.items()):
        r = one.solve(target)
        assert (r.success, r.reason) == (success, reason), target
        assert (bool(many.success[i]), many.reasons[i]) == (success, reason), target
        assert type(r.reason) is StopReason and type(many.reasons[i]) is StopReason
        assert np.all(np.isfinite(r.q)) and r.error == pytest.approx(np.linalg.norm(leg.fk(r.q) - target), abs=1e-15)
        np.testing.assert_array_equal(r.q, many.q[i])
        assert r.error == pytest.approx(many.error[i], abs=1e-15) and r.message == many.messages[i]
        assert r.iterations == many.iterations[i] == 7
    # the non-finite answer is replaced by the clip of its finite part, inside the limits
    nan_case = [i for i, v in enumerate(edges.values()) if v[3] == StopReason.DIVERGED][0]
    assert leg.within_limits(many.q[nan_case])


def test_a_method_that_does_not_claim_the_limits_may_leave_them(leg, edges):
    past = [t for t, v in edges.items() if v[3] == StopReason.LEFT_LIMITS]
    r = Stub(leg, _answers(edges), respects=False, tol=TOL).solve(past[0])
    assert r.success and r.reason == StopReason.CONVERGED
    res = BatchStub(leg, _answers(edges), respects=False, tol=TOL).solve_many(np.array(past))
    assert res.success.all()


def test_out_of_reach_says_how_far(leg, edges):
    r = Stub(leg, _answers(edges), tol=TOL).solve([2.0, 0.0])
    reach = sum(solver_class("analytical")(leg).link_lengths)       # the straight leg: 1.125 m
    hip = leg.planar_parameters["offsets"][0]
    assert not r.success and r.reason == "out of reach"
    assert r.message.startswith(f"target is {np.hypot(2.0 - hip[0], -hip[1]):.3f} m from the hip; "
                                f"this leg reaches {reach:.3f} m")
    assert "the stub's note" in r.message                           # the method's own detail is kept
    # a failure inside the reach keeps the method's reason and message
    near = Stub(leg, _answers(edges), tol=TOL).solve([0.0, 0.0])
    assert near.reason == StopReason.STALLED and near.message == "the stub's note"


@pytest.mark.parametrize("method", ["analytical", "ccd", "mppi", "lmdls", "optimization", "human"])
def test_every_method_reports_out_of_reach(leg, method):
    res = pinleg.solve_many(leg, [[2.0, 0.1], [0.8, 0.1]], method)
    assert isinstance(res, TrajectoryResult) and not res.success[0]
    assert res.reasons[0] == StopReason.OUT_OF_REACH and "this leg reaches 1.125 m" in res.messages[0]
    assert res.reasons[1] != StopReason.OUT_OF_REACH and res.messages[1] == ""
    one = pinleg.solve(leg, [2.0, 0.1], method)
    assert one.reason == StopReason.OUT_OF_REACH and one.message == res.messages[0]


def test_the_reach_bounds_every_posture(human_leg_3d):
    """The reach is a true bound: no posture's tip is farther from the hip (3-D chain, any q in the box)."""
    from pinleg.model.reach import chain_reach

    leg = human_leg_3d
    reach = chain_reach(leg, 3)
    tips = leg.position(leg.random_configurations(2000, seed=4))
    d = np.linalg.norm(tips - np.array(reach.origin), axis=1)
    assert np.all(d <= reach.max_m + 1e-12) and np.all(d >= reach.min_m - 1e-12)
    assert d.max() > 0.9 * reach.max_m                               # and not a loose one


# ------------------------------------------------------------------------------------------- stop reasons
def test_stop_reasons_are_their_strings():
    values = [r.value for r in StopReason]
    assert len(set(values)) == len(values)
    for r in StopReason:
        assert r == r.value and str(r) == r.value and f"{r}" == r.value
        assert json.dumps({"reason": r}) == json.dumps({"reason": r.value})
        assert StopReason(r.value) is r
    assert pinleg.StopReason is StopReason


def test_results_carry_reasons_and_messages(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory(20).position, "lmdls")
    assert len(res.reasons) == len(res.messages) == len(res) == 20
    assert all(type(r) is StopReason for r in res.reasons)


# ------------------------------------------------------------------------------------------- options
def test_options_are_frozen_hashable_and_normalised(leg):
    s = pinleg.make_solver(leg, "lmdls", tol=np.float64(1e-9), restarts=np.int64(3))
    o = s.options
    assert type(o.tol) is float and type(o.restarts) is int and o.restarts == 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.tol = 1.0
    same = pinleg.make_solver(leg, "lmdls", tol=1e-9, restarts=3).options
    assert o == same and hash(o) == hash(same)
    assert o.as_dict()["restarts"] == 3 and s.tol == 1e-9


@pytest.mark.parametrize("method", METHODS)
def test_each_method_declares_its_options(method):
    cls = solver_class(method)
    assert issubclass(cls.Options, SolverOptions) and cls.Options is not SolverOptions
    assert dict(cls.defaults) == cls.Options.defaults()
    assert {"tol", "max_iterations"} <= set(cls.defaults)
    hash(cls.Options())


def test_a_new_method_declares_options_as_a_dataclass(leg):
    @dataclasses.dataclass(frozen=True)
    class MyOptions(SolverOptions):
        tol: float = real(1e-6, above=0.0, unit="m")
        steps: int = integer(5, minimum=2)

    class Mine(Solver):
        name = "mine"
        Options = MyOptions

    assert Mine(leg, steps=7).options.steps == 7
    with pytest.raises(OptionError, match=r"option 'steps' of method 'mine' must be an integer >= 2, got 1"):
        Mine(leg, steps=1)
    with pytest.raises(OptionError, match=r"unknown option\(s\) \['step'\] for method 'mine'; options are: "
                                          r"\['max_iterations', 'steps', 'tol'\]"):
        Mine(leg, step=7)
    with pytest.raises(TypeError, match="Options dataclass"):
        class Old(Solver):  # noqa: F841
            name = "old"
            defaults = {"tol": 1e-3}


# ------------------------------------------------------------------------------------------- the solver cache
def test_the_front_door_reuses_solvers_per_leg_method_and_options(leg):
    a = cached_solver(leg, "ccd", {})
    assert cached_solver(leg, "ccd", {}) is a
    assert cached_solver(leg, "ccd", {"tol": 1e-8}) is not a
    assert cached_solver(leg, "ccd", {"restarts": 1}) is cached_solver(leg, "ccd", {"restarts": 1})
    with pytest.raises(OptionError, match="'restarts'"):
        pinleg.solve(leg, [0.8, 0.1], "ccd", restarts=True)
    first = cached_solver(leg, "mppi", {"tol": 1e-3})
    for k in range(SOLVERS_PER_LEG):
        cached_solver(leg, "mppi", {"tol": 2e-3 + 1e-4 * k})   # never the first one's 1e-3
    assert cached_solver(leg, "mppi", {"tol": 1e-3}) is not first          # least recently used: dropped


@pytest.mark.parametrize("method", ["analytical", "ccd", "mppi", "lmdls", "optimization"])
def test_a_reused_solver_carries_nothing_from_call_to_call(leg, method):
    targets = leg.fk(leg.random_configurations(6, seed=8))
    starts = [None, leg.lower, None, leg.upper, leg.comfort_centre, None]
    front = [pinleg.solve(leg, t, method, q0=q0) for t, q0 in zip(targets, starts)]
    fresh = [pinleg.make_solver(leg, method).solve(t, q0) for t, q0 in zip(targets, starts)]
    for a, b in zip(front, fresh):
        np.testing.assert_array_equal(a.q, b.q)
        assert (a.success, a.iterations, a.reason) == (b.success, b.iterations, b.reason)


def test_dropping_the_leg_frees_its_solvers():
    leg = pinleg.Leg.from_urdf()
    pinleg.solve(leg, [0.8, 0.1], "mppi")
    solver = weakref.ref(cached_solver(leg, "mppi", {}))
    gone = weakref.ref(leg)
    del leg
    gc.collect()
    assert gone() is None and solver() is None


# ------------------------------------------------------------------------------------------- imports
def _modules_after(code: str) -> set:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys; print(' '.join(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_import_and_one_solve_import_only_what_they_need():
    heavy = {"sklearn", "matplotlib", "pymoo", "meshcat", "scipy.optimize"}
    assert not heavy & _modules_after("import pinleg; pinleg.methods()")
    after = _modules_after("import pinleg; pinleg.solve(pinleg.Leg.from_urdf(), [0.8, 0.1])")
    assert not heavy & after and "pinleg.solvers.lmdls" in after
    assert not {f"pinleg.solvers.{m}" for m in ("ccd", "moga", "nn", "optimization")} & after


# ------------------------------------------------------------------------------------------- targets, progress
def test_transposed_targets_get_the_advice(leg):
    targets = leg.fk(leg.random_configurations(50, seed=1))
    for call in (pinleg.solve_many, pinleg.solve_trajectory):
        with pytest.raises(TargetError, match=r"targets\.T, of shape \(50, 2\)"):
            call(leg, targets.T)


@pytest.mark.parametrize("call, method", [(pinleg.solve_many, "lmdls"), (pinleg.solve_trajectory, "lmdls"),
                                          (pinleg.solve_trajectory, "ccd"), (pinleg.solve_many, "stub"),
                                          (pinleg.solve_trajectory, "stub")])
def test_progress_callback_and_the_same_answers(leg, call, method):
    """Batch methods report per chunk, one-target methods per target; the answers are those without progress."""
    n = 9000 if method != "stub" else 5
    targets = pinleg.paper_trajectory(n).position
    kw = {"solver": Stub(leg, {tuple(t): (leg.comfort_centre, StopReason.CONVERGED) for t in targets.tolist()})} \
        if method == "stub" else {"method": method}
    seen = []
    res = call(leg, targets, progress=lambda done, total: seen.append((done, total)), **kw)
    assert seen[-1] == (n, n) and all(a < b for (a, _), (b, _) in zip(seen, seen[1:]))
    assert len(seen) == (n if method == "stub" else 3)
    plain = call(leg, targets, **kw)
    np.testing.assert_array_equal(res.q, plain.q)
    assert res.reasons == plain.reasons and res.iterations.tolist() == plain.iterations.tolist()


def test_progress_true_off_a_terminal_prints_plain_lines(leg, capsys):
    pinleg.solve_trajectory(leg, pinleg.paper_trajectory(30).position, "mppi", progress=True)
    err = capsys.readouterr().err
    assert "mppi: solving: 30/30 targets (100 %)" in err and "\r" not in err and "\x1b" not in err
    assert err.count("30/30") == 1
    with pytest.raises(OptionError, match="progress must be"):
        pinleg.solve_many(leg, [[0.8, 0.1]], progress="yes")
