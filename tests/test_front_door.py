"""The one-target path (``pinleg.solve`` on a cached solver) gives what the general paths give: the compiled verdict
of :meth:`Solver.finish` equals its Python form and the batch verdict, the one-target LMDLS kernel call equals the
batch kernel's row, answers do not share memory, and bad targets raise the same errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pinleg
from pinleg.errors import TargetError
from pinleg.solvers.base import RawBatch, RawSolution, StopReason

METHODS = ["lmdls", "analytical", "ccd", "mppi"]
#: Reachable, beyond the reach, inside the hole around the hip, and at the straight leg's edge (m).
TARGETS = [(0.3, -0.7), (2.0, 0.0), (0.0, 0.0), (0.05, -1.12), (0.6, 0.4), (-0.5, -0.5)]


def same_result(a, b) -> None:
    """Two IKResults field by field, exactly (q bit for bit, the error as the same float)."""
    np.testing.assert_array_equal(a.q, b.q)
    assert (a.success, a.iterations, a.reason, a.method, a.message) == (b.success, b.iterations, b.reason,
                                                                         b.method, b.message)
    assert a.error == b.error or (math.isnan(a.error) and math.isnan(b.error))
    assert type(a.reason) is StopReason and type(a.success) is bool
    assert a.extra.keys() == b.extra.keys()


@pytest.fixture(scope="module")
def raw_answers(leg):
    """Raw answers that test every branch of the verdict: inside and outside the limits, non-finite, tiny and large
    errors, each reason a method gives."""
    rng = np.random.default_rng(7)
    q = list(leg.random_configurations(20, seed=4))
    q += [leg.upper + 0.2, leg.lower - 1e-10, leg.lower - 1e-8, np.array([np.nan, 0.1, 0.2]),
          np.array([np.inf, -np.inf, 0.0]), np.array([1e6, -2e5, 3.0])]
    reasons = [StopReason.CONVERGED, StopReason.MAX_ITERATIONS, StopReason.STALLED, "converged"]
    out = []
    for i, qi in enumerate(q):
        exact = leg.fk(qi if np.all(np.isfinite(qi)) else np.clip(np.nan_to_num(qi, nan=0.0), leg.lower, leg.upper))
        for target in (exact, exact + rng.normal(0, 1e-3, 2), np.array([2.0, 0.5])):
            out.append((np.ascontiguousarray(target, dtype=float),
                        RawSolution(np.array(qi, dtype=float), i, reasons[i % len(reasons)], {"k": i},
                                    "a note" if i % 3 == 0 else "")))
    return out


def python_verdict(leg, target, raw, tol, limits):
    """The verdict of one raw answer computed here, from Leg.fk and Leg.within_limits: (q, error, success, DIVERGED
    or the method's own reason, LEFT_LIMITS where it applies)."""
    q = np.array(raw.q, dtype=float)
    reason = StopReason(raw.reason)
    if not np.all(np.isfinite(q)):
        q, reason = np.clip(np.nan_to_num(q, nan=0.0), leg.lower, leg.upper), StopReason.DIVERGED
    error = float(np.linalg.norm(leg.fk(q) - target))
    ok = error <= tol
    if ok and limits and not leg.within_limits(q):
        ok, reason = False, StopReason.LEFT_LIMITS
    return q, error, ok, reason


@pytest.mark.parametrize("method", METHODS)
def test_compiled_verdict_equals_the_python_verdict_and_the_batch(leg, method, raw_answers):
    """finish (one compiled call) = the verdict from Leg.fk and Leg.within_limits = finish_many's row."""
    s = pinleg.solvers.cached_solver(leg, method, {})
    task = s.task(2)
    for target, raw in raw_answers:
        fast = s.finish(task, target, raw)
        q, error, ok, reason = python_verdict(leg, target, raw, s.tol, s.respects_limits)
        np.testing.assert_array_equal(fast.q, q)
        assert fast.error == pytest.approx(error, rel=1e-12, abs=1e-12) and fast.success == ok
        if ok or reason in (StopReason.DIVERGED, StopReason.LEFT_LIMITS):
            assert fast.reason in (reason, StopReason.OUT_OF_REACH)
        batch = s.finish_many(task, target[None], RawBatch(raw.q[None], [raw.iterations], [raw.reason], None,
                                                           [raw.message]))
        np.testing.assert_array_equal(batch.q[0], fast.q)
        assert (bool(batch.success[0]), batch.reasons[0], batch.messages[0]) == (fast.success, fast.reason,
                                                                                  fast.message)
        assert batch.error[0] == fast.error
        assert np.all(np.isfinite(fast.q))
    # every branch was taken: success, a failure of each kind, the non-finite replacement
    kinds = {s.finish(task, t, r).reason for t, r in raw_answers}
    assert {StopReason.CONVERGED, StopReason.OUT_OF_REACH, StopReason.DIVERGED, StopReason.ABOVE_TOL} <= kinds
    if s.respects_limits:
        assert StopReason.LEFT_LIMITS in kinds


@pytest.mark.parametrize("method", METHODS)
def test_front_door_equals_the_batch_of_one(leg, method):
    """pinleg.solve, a solver's solve and solve_many on one target: the same answer (unreachable ones included:
    success False, the reason, the closest posture)."""
    s = pinleg.make_solver(leg, method)
    for t in TARGETS:
        front = pinleg.solve(leg, t, method)
        same_result(front, s.solve(np.array(t)))
        many = pinleg.solve_many(leg, [t], method)
        np.testing.assert_allclose(many.q[0], front.q, atol=1e-12)
        assert (bool(many.success[0]), many.reasons[0]) == (front.success, front.reason)
        assert many.error[0] == pytest.approx(front.error, abs=1e-12)
    far = pinleg.solve(leg, (2.0, 0.0), method)
    assert not far.success and far.reason == StopReason.OUT_OF_REACH and "reach" in far.message
    assert np.all(np.isfinite(far.q)) and 2.0 - 1.1255 <= far.error < 1.0  # no nearer than the reach allows


@pytest.mark.parametrize("start", [None, "given"])
def test_lmdls_one_target_kernel_call_equals_the_batch_row(leg, start):
    """solve (the one-target kernel call, which hands its verdict's numbers to finish) = solve_many's row, and its
    error is that of Task.verdict_one on its answer."""
    s = pinleg.make_solver(leg, "lmdls")
    task = s.task(2)
    targets = np.array(TARGETS + [tuple(p) for p in leg.fk(leg.random_configurations(30, seed=9))])
    q0 = None if start is None else leg.random_configurations(1, seed=2)[0]
    batch = s.solve_many(targets, q0)
    for i, t in enumerate(targets):
        one = s.solve(t, q0)
        check = task.verdict_one(one.q, t, leg.lower - 1e-9, leg.upper + 1e-9)
        assert one.error == check.error
        if q0 is None:
            same_result(pinleg.solve(leg, t), one)
        np.testing.assert_array_equal(one.q, batch.q[i])
        assert (one.iterations, one.reason, one.success, one.error) == (
            batch.iterations[i], batch.reasons[i], bool(batch.success[i]), batch.error[i])


@pytest.mark.parametrize("method", METHODS)
def test_answers_do_not_share_memory(leg, method):
    """A later call does not change an earlier answer (no scratch is handed out)."""
    a = pinleg.solve(leg, TARGETS[0], method)
    kept = a.q.copy()
    b = pinleg.solve(leg, TARGETS[4], method)
    assert not np.shares_memory(a.q, b.q)
    np.testing.assert_array_equal(a.q, kept)


BAD = [([np.nan, 0.1], "NaN"), ([0.1, -np.inf], "NaN or infinite"), ([0.8], "shape"), ([[0.8, 0.1]], "shape"),
       ("ab", "vector of numbers"), ([1e9 + 1e3, 0.0], "beyond"), (np.array([0.8, np.nan]), "NaN")]


@pytest.mark.parametrize("method", METHODS)
def test_bad_targets_through_the_front_door(leg, method):
    for target, match in BAD:
        with pytest.raises(TargetError, match=match):
            pinleg.solve(leg, target, method)
    # coordinates whose magnitudes add up beyond the bound, each within it: a target (far out of reach)
    far = pinleg.solve(leg, [6e8, 6e8], method)
    assert not far.success and far.reason == StopReason.OUT_OF_REACH
    # a non-contiguous float view is a target like any other
    view = np.array([[0.3, 9.0], [-0.7, 9.0]])[:, 0]
    assert not view.flags.c_contiguous
    same_result(pinleg.solve(leg, view, method), pinleg.solve(leg, view.copy(), method))


@pytest.mark.parametrize("which", ["reference", "human"])
def test_analytical_packed_constants_are_the_constants(leg, human_leg, which):
    """The one-target search takes the constants packed in one array: unpacked they are the named tuple (values
    and numba types), and the search on them gives comfort_search's answer bit for bit."""
    from numba import typeof

    from pinleg.kernels import analytical as kernel

    chain = leg if which == "reference" else human_leg
    k = pinleg.make_solver(chain, "analytical").kernel_constants
    back = kernel.unpacked(kernel.packed(k))
    assert back == k and typeof(back) == typeof(k)
    for t in list(chain.fk(chain.random_configurations(20, seed=1))) + [np.array([2.0, 0.0])]:
        q1, q2 = np.zeros(3), np.zeros(3)
        a = kernel.comfort_search(k, float(t[0]), float(t[1]), q1)
        b = kernel.comfort_search_packed(kernel.packed(k), float(t[0]), float(t[1]), q2)
        assert a == b
        if a[3]:
            np.testing.assert_array_equal(q1, q2)


@pytest.mark.parametrize("theta0", [None, 0.3])
def test_analytical_one_target_call_and_its_verdict(leg, theta0):
    """The one-target call (the search hands back the verdict's numbers of its answer: the error of Task.verdict_one
    on it) and the given foot angle's call give what the batch gives, the fallback for a target with no closed
    form included."""
    s = pinleg.make_solver(leg, "analytical", theta0=theta0)
    task = s.task(2)
    targets = np.array(TARGETS + [tuple(p) for p in leg.fk(leg.random_configurations(20, seed=6))])
    batch = s.solve_many(targets)
    for i, t in enumerate(targets):
        one = s.solve(t)
        assert one.error == task.verdict_one(one.q, t, leg.lower - 1e-9, leg.upper + 1e-9).error
        np.testing.assert_allclose(one.q, batch.q[i], atol=1e-12)
        assert (one.success, one.reason) == (bool(batch.success[i]), batch.reasons[i])
