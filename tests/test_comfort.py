"""The log barrier, comfort zones and the comfort index of eq. 55."""

import numpy as np
import pytest

import pinleg
from pinleg.analysis import comfort
from pinleg.motion.trajectory import min_jerk


def test_barrier_formula_and_infinite_at_limits(leg):
    q = leg.random_configurations(10, seed=1)
    want = -(np.log(leg.upper - q) + np.log(q - leg.lower)).sum(axis=1)
    np.testing.assert_allclose(comfort.barrier(leg, q), want)
    assert comfort.barrier(leg, leg.upper) == np.inf
    outside = leg.lower - 0.1
    assert comfort.barrier(leg, outside) == np.inf


def test_barrier_is_least_at_mid_range(leg):
    mid = (leg.lower + leg.upper) / 2
    q = leg.random_configurations(200, seed=2)
    assert np.all(comfort.barrier(leg, q) >= comfort.barrier(leg, mid))


def test_comfort_zones(leg):
    lo, hi = comfort.comfort_zones(leg)
    np.testing.assert_allclose(np.degrees(lo), [15.75, 0, 77.75])
    lo35, hi35 = comfort.comfort_zones(leg, rule_35=True)
    np.testing.assert_allclose(hi35 - lo35, 0.35 * (leg.upper - leg.lower))
    assert np.all(comfort.in_comfort(leg, comfort.comfort_centre(leg)))


def test_jerk_from_time_grid_is_exact_for_cubics(leg):
    t = np.linspace(0, 1, 101)
    q = np.stack([0.3 + 0.1 * t**3, 0.5 + 0 * t, 1.5 - 0.2 * t**3], axis=1)
    np.testing.assert_allclose(comfort.joint_jerk(q, t), np.array([[0.6, 0, -1.2]]).repeat(101, 0), atol=1e-6)
    t_uneven = np.sort(np.r_[0, 1, np.random.default_rng(0).random(60)])
    q2 = 0.3 + 0.1 * t_uneven**3
    np.testing.assert_allclose(comfort.joint_jerk(q2[:, None], t_uneven), 0.6, rtol=1e-6)


def test_comfort_index_terms(leg):
    t = np.linspace(0, 0.5, 51)
    tr = min_jerk(leg.comfort_centre, leg.comfort_centre + 0.2, 0.5, 51)
    ci = pinleg.comfort_index(leg, tr.position, t)
    assert ci.value == pytest.approx(ci.energy + ci.com + ci.barrier)
    assert ci.energy == pytest.approx(comfort.XI * np.mean(np.abs(tr.jerk).sum(1)), rel=1e-6)
    assert ci.com == pytest.approx(comfort.MU * np.mean(leg.d_com(tr.position)))
    still = pinleg.comfort_index(leg, np.repeat(leg.comfort_centre[None], 51, 0), t)
    assert still.energy == pytest.approx(0, abs=1e-9) and ci.energy > 1e-3


def test_comfort_index_is_infinite_when_a_joint_touches_its_limit(leg):
    t = np.linspace(0, 0.5, 20)
    q = np.repeat(leg.comfort_centre[None], 20, 0)
    q[5, 1] = leg.lower[1]
    assert pinleg.comfort_index(leg, q, t).value == np.inf


def test_bad_weights_and_grids(leg):
    q = np.repeat(leg.comfort_centre[None], 10, 0)
    with pytest.raises(pinleg.OptionError):
        pinleg.comfort_index(leg, q, np.linspace(0, 1, 10), xi=-1)
    with pytest.raises(pinleg.OptionError):
        pinleg.comfort_index(leg, q, np.zeros(10))
