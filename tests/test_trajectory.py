"""Minimum-jerk trajectories: the six boundary conditions of eq. 6 and the optimality of eq. 4."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pinleg
from pinleg.motion.trajectory import PAPER_END, PAPER_START, jerk_cost, min_jerk, paper_trajectory


def test_paper_trajectory_boundary_conditions():
    tr = paper_trajectory()
    assert len(tr) == 501 and tr.duration == pytest.approx(0.5)
    np.testing.assert_allclose(tr.position[0], PAPER_START, atol=1e-12)
    np.testing.assert_allclose(tr.position[-1], PAPER_END, atol=1e-12)
    np.testing.assert_allclose(tr.velocity[[0, -1]], 1.33, atol=1e-12)
    np.testing.assert_allclose(tr.acceleration[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.diff(tr.t), 1e-3, atol=1e-15)


finite = st.floats(-2, 2, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6), st.floats(0.1, 3.0))
def test_six_boundary_conditions(values, duration):
    x0, xf, v0, vf, a0, af = values
    tr = min_jerk([x0], [xf], duration, 11, v0, vf, a0, af)
    for got, want in ((tr.position, (x0, xf)), (tr.velocity, (v0, vf)), (tr.acceleration, (a0, af))):
        np.testing.assert_allclose(got[[0, -1], 0], want, atol=1e-12 * max(1, 1 / duration**2))


def test_derivatives_are_consistent():
    tr = paper_trajectory(2001)
    dt = tr.t[1] - tr.t[0]
    np.testing.assert_allclose(np.gradient(tr.position, dt, axis=0)[1:-1], tr.velocity[1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(tr.acceleration, dt, axis=0)[1:-1], tr.jerk[1:-1], atol=1e-3)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=2, max_size=2).filter(lambda m: max(map(abs, m)) > 1e-3),
       st.floats(1e-2, 1.0))
def test_no_perturbation_keeping_the_boundary_lowers_the_jerk_cost(mix, scale):
    """Adding a polynomial that vanishes with its first two derivatives at both ends adds exactly its own jerk
    cost: the cross term is zero at the optimum (eq. 4), so the quintic is the minimum."""
    tr = paper_trajectory()
    T = tr.duration
    P = np.polynomial.polynomial
    bump = scale * P.polymul(P.polymul(P.polypow([0, 1], 3), P.polypow([-T, 1], 3)), mix)  # t^3 (t-T)^3 (a + b t)
    base = jerk_cost(tr.coefficients, T)
    for axis in range(2):
        rows = [P.polyadd(tr.coefficients[i], bump) if i == axis else tr.coefficients[i] for i in range(2)]
        width = max(len(r) for r in rows)
        perturbed = np.array([np.pad(r, (0, width - len(r))) for r in rows])
        extra = jerk_cost(bump[None], T)
        assert extra > 0
        np.testing.assert_allclose(jerk_cost(perturbed, T) - base, extra, rtol=1e-6, atol=1e-9 * base)


@pytest.mark.parametrize("kwargs", [dict(duration=0), dict(duration=-1), dict(samples=1),
                                    dict(duration=float("nan")), dict(start=[np.inf, 0])])
def test_bad_trajectories_raise(kwargs):
    args = dict(start=[0, 0], end=[1, 1], duration=1.0, samples=10) | kwargs
    with pytest.raises(pinleg.TrajectoryError):
        min_jerk(**args)
