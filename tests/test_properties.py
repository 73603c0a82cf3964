"""Property tests (hypothesis) over random targets inside and outside the workspace, seeds and starts, for every
method of pinleg.METHODS: the answer is finite, inside the limits where the method claims so (``respects_limits``),
``error`` is the distance from FK(q) to the target and ``success`` is exactly ``error <= tol`` (and inside the
limits where claimed).

Repeatable: derandomized, no example database. The slow methods (optimization, moga) get few examples and small
options; the network trains once on a small set in a temporary cache.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pinleg
from pinleg import METHODS
from pinleg.errors import TargetError
from pinleg.solvers import solver_class
from pinleg.solvers.human import MIN_SAMPLES

#: Examples per method: the slow ones get few.
EXAMPLES = {"optimization": 6, "moga": 8}
DEFAULT_EXAMPLES = 30
SMALL = {"moga": {"pop_size": 12, "max_iterations": 12}, "optimization": {"restarts": 1, "max_iterations": 60}}
NN_SMALL = {"samples": 800, "max_iter": 60}


def settings_for(method: str, scale: float = 1.0):
    return settings(max_examples=max(3, int(EXAMPLES.get(method, DEFAULT_EXAMPLES) * scale)), deadline=None,
                    derandomize=True, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def networks(leg, tmp_path_factory):
    """The two network methods, trained once (small set, temporary cache)."""
    cache = tmp_path_factory.mktemp("nn-cache")
    return {m: pinleg.make_solver(leg, m, cache_dir=cache, **NN_SMALL) for m in ("nn", "nn+lmdls")}


def make(leg, networks, method, seed):
    """A solver for one example: the seed goes to the methods that draw at random (the networks keep theirs)."""
    if method in networks:
        return networks[method]
    opts = dict(SMALL.get(method, {}))
    if "seed" in solver_class(method).defaults:
        opts["seed"] = seed
    return pinleg.make_solver(leg, method, **opts)


def coordinates():
    # metres around the hip: the workspace (about 0.3 to 0.95 m from the hip, below it) and well beyond
    return st.floats(-1.5, 1.5, allow_nan=False, allow_infinity=False)


@st.composite
def targets(draw, leg):
    """Half FK of a configuration inside the limits (reachable), half anywhere in a 3 m box (often not)."""
    if draw(st.booleans()):
        q = [draw(st.floats(lo, hi)) for lo, hi in zip(leg.lower, leg.upper)]
        return leg.fk(np.array(q))
    return np.array([draw(coordinates()), draw(coordinates())])


@st.composite
def starts(draw, leg):
    """None (the method's default start), or a configuration up to 0.5 rad beyond the limits (clipped, warned)."""
    if draw(st.booleans()):
        return None
    return np.array([draw(st.floats(lo - 0.5, hi + 0.5)) for lo, hi in zip(leg.lower, leg.upper)])


def assert_honest(leg, solver, target, result, fk=None):
    fk = fk or leg.fk
    q = np.asarray(result.q)
    assert q.shape == (leg.nq,) and np.all(np.isfinite(q))
    assert np.isfinite(result.error)
    assert result.error == pytest.approx(float(np.linalg.norm(fk(q) - target)), rel=1e-9, abs=1e-13)
    inside = bool(leg.within_limits(q))
    if solver.respects_limits:
        assert inside
    assert result.success == (result.error <= solver.tol and (inside or not solver.respects_limits))


def solve_quietly(solver, target, q0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # q0 outside the limits: "pinleg clips it into them"
        return solver.solve(target, q0)


@pytest.mark.parametrize("method", METHODS)
def test_one_target(leg, networks, method):
    @settings_for(method)
    @given(target=targets(leg), q0=starts(leg), seed=st.integers(0, 2**31 - 1))
    def check(target, q0, seed):
        solver = make(leg, networks, method, seed)
        assert_honest(leg, solver, target, solve_quietly(solver, target, q0))

    check()


@pytest.mark.parametrize("method", METHODS)
def test_batch_paths(leg, networks, method):
    """solve_many (the batch overrides) and solve_trajectory (the solve_sequence overrides) keep the same verdict."""
    @settings_for(method, scale=0.3)
    @given(batch=st.lists(targets(leg), min_size=1, max_size=4), q0=starts(leg), seed=st.integers(0, 2**31 - 1))
    def check(batch, q0, seed):
        solver = make(leg, networks, method, seed)
        batch = np.array(batch)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            results = [pinleg.solve_many(leg, batch, q0=q0, solver=solver)]
            if method == "human":  # its path features need MIN_SAMPLES: shorter is a TargetError naming it
                with pytest.raises(TargetError, match=f"at least {MIN_SAMPLES} samples"):
                    pinleg.solve_trajectory(leg, batch, q0=q0, solver=solver)
                path = np.tile(batch, (-(-MIN_SAMPLES // len(batch)), 1))
            else:
                path = batch
            results.append(pinleg.solve_trajectory(leg, path, q0=q0, solver=solver))
        for res, asked in zip(results, (batch, path)):
            assert res.q.shape == (len(asked), leg.nq) and np.all(np.isfinite(res.q))
            np.testing.assert_allclose(res.error, np.linalg.norm(leg.fk(res.q) - asked, axis=1), rtol=1e-9,
                                       atol=1e-13)
            inside = leg.within_limits(res.q)
            if solver.respects_limits:
                assert np.all(inside)
            assert np.array_equal(res.success, (res.error <= solver.tol) & (inside | (not solver.respects_limits)))

    check()


@pytest.mark.parametrize("method", ["ccd", "mppi", "lmdls"])
def test_3d_targets_on_the_human_leg(human_leg_3d, method):
    """The non-planar 5-joint chain of example-robot-data's human model, 3-D targets near and far."""
    leg = human_leg_3d

    @settings(max_examples=12, deadline=None, derandomize=True, database=None)
    @given(reach=st.booleans(), u=st.lists(st.floats(0, 1), min_size=leg.nq, max_size=leg.nq),
           far=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3), seed=st.integers(0, 1000))
    def check(reach, u, far, seed):
        target = leg.position(leg.lower + np.array(u) * (leg.upper - leg.lower)) if reach else np.array(far)
        opts = {"seed": seed} if "seed" in solver_class(method).defaults else {}
        if method == "ccd":  # 3-D sweeps go joint by joint through Pinocchio: a smaller budget keeps this quick
            opts.update(max_iterations=300, restarts=1)
        solver = pinleg.make_solver(leg, method, **opts)
        assert_honest(leg, solver, target, solver.solve(target), fk=leg.position)

    check()
