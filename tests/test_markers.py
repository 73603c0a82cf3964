"""Marker IK (pinleg.solve_markers): recovers known postures, finds the weighted least-squares optimum inside
the limits (checked against scipy), reports residuals, and refuses bad input with a clear error."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import least_squares

import pinleg
from pinleg import OptionError, TargetError, TrajectoryResult, solve_markers

NAMES = ("hip", "knee", "ankle", "toe")


@pytest.fixture(scope="module")
def leg():
    return pinleg.Leg.from_urdf()


def walk(leg, n=120, seed=0):
    """A smooth posture sequence inside the limits (N, 3) rad."""
    t = np.linspace(0.0, 1.0, n)
    lo, hi = leg.lower + 0.05, leg.upper - 0.05
    phase = np.sin(2 * np.pi * np.outer(t, [1.0, 1.3, 0.7]) + np.random.default_rng(seed).uniform(0, 6, 3))
    return (lo + hi) / 2 + 0.45 * (hi - lo) * phase


def frames_of(leg, q, names=NAMES, dim=2):
    """Positions of the named frames by Pinocchio FK: name -> (N, dim) m."""
    axes = list(leg.plane) if dim == 2 else [0, 1, 2]
    out = {n: [] for n in names}
    for qi in q:
        pin.framesForwardKinematics(leg.model, leg.data, qi)
        for n in names:
            out[n].append(leg.data.oMf[leg.model.getFrameId(n)].translation[axes].copy())
    return {n: np.array(v) for n, v in out.items()}


def cost(leg, q, markers, weights):
    fk = frames_of(leg, q[None], tuple(markers))
    return sum(weights.get(n, 1.0) * np.sum((fk[n][0] - m) ** 2) for n, m in markers.items())


def test_exact_markers_give_back_the_posture(leg):
    q = walk(leg)
    res = solve_markers(leg, frames_of(leg, q))
    assert isinstance(res, TrajectoryResult) and res.method == "markers"
    assert res.q.shape == q.shape and res.success.all()
    np.testing.assert_allclose(res.q, q, atol=1e-7)
    assert set(res.marker_errors) == set(NAMES)
    assert all(e.shape == (len(q),) and e.max() < 1e-8 for e in res.marker_errors.values())
    assert res.error.max() < 1e-8


def test_noisy_markers_reach_the_bounded_least_squares_optimum(leg):
    q = walk(leg, n=40, seed=1)
    rng = np.random.default_rng(7)
    markers = {n: v + rng.normal(0.0, 0.01, v.shape) for n, v in frames_of(leg, q).items()}
    weights = {"toe": 3.0, "knee": 0.5}
    res = solve_markers(leg, markers, weights)
    assert res.success.all() and res.weights == {"hip": 1.0, "knee": 0.5, "ankle": 1.0, "toe": 3.0}
    assert leg.within_limits(res.q).all()
    for k in range(0, 40, 7):  # scipy's bounded trust-region fit of the same cost from the true posture
        def resid(qi, k=k):
            fk = frames_of(leg, qi[None])
            return np.concatenate([np.sqrt(weights.get(n, 1.0)) * (fk[n][0] - markers[n][k]) for n in NAMES])
        ref = least_squares(resid, np.clip(q[k], leg.lower, leg.upper), bounds=(leg.lower, leg.upper),
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        c_ref = 2 * ref.cost
        c = cost(leg, res.q[k], {n: m[k] for n, m in markers.items()}, weights)
        assert c <= c_ref * (1 + 1e-9) + 1e-15
        np.testing.assert_allclose(res.q[k], ref.x, atol=1e-5)


def test_marker_errors_are_the_reported_distances(leg):
    q = walk(leg, n=30, seed=2)
    markers = {n: v + 0.02 for n, v in frames_of(leg, q).items()}
    res = solve_markers(leg, markers)
    fk = frames_of(leg, res.q)
    for n in NAMES:
        np.testing.assert_allclose(res.marker_errors[n], np.linalg.norm(fk[n] - markers[n], axis=1), atol=1e-12)
    rms = np.sqrt(np.mean([res.marker_errors[n] ** 2 for n in NAMES], axis=0))
    np.testing.assert_allclose(res.error, rms, atol=1e-12)
    assert res.error.min() > 0.005  # the residual is reported, and success does not judge it
    assert res.success.all()


def test_limits_hold_where_the_markers_ask_for_more(leg):
    q = walk(leg, n=20, seed=3)
    q[:, 1] = 0.0  # straight knee, then markers that need hyperextension: the ankle pushed forward
    markers = frames_of(leg, q)
    markers["ankle"] = markers["ankle"] + [0.0, 0.08]
    res = solve_markers(leg, markers)
    assert leg.within_limits(res.q).all() and res.success.all()
    assert np.all(res.q[:, 1] >= leg.lower[1]) and np.any(res.q[:, 1] == leg.lower[1])


def test_weights_pull_the_fit_toward_a_marker(leg):
    q = walk(leg, n=25, seed=4)
    rng = np.random.default_rng(5)
    markers = {n: v + rng.normal(0.0, 0.01, v.shape) for n, v in frames_of(leg, q).items()}
    light = solve_markers(leg, markers, {"toe": 0.1})
    heavy = solve_markers(leg, markers, {"toe": 10.0})
    assert heavy.marker_errors["toe"].mean() < light.marker_errors["toe"].mean()


def test_planar_and_3d_markers_agree(leg):
    q = walk(leg, n=30, seed=6)
    rng = np.random.default_rng(8)
    two = {n: v + rng.normal(0.0, 0.005, v.shape) for n, v in frames_of(leg, q).items()}
    lateral = frames_of(leg, q[:1], dim=3)
    three = {n: np.column_stack([v, np.full(len(v), lateral[n][0, 2])]) for n, v in two.items()}
    a, b = solve_markers(leg, two), solve_markers(leg, three)
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)
    for n in NAMES:
        np.testing.assert_allclose(a.marker_errors[n], b.marker_errors[n], atol=1e-8)


def test_progress_and_start(leg):
    q = walk(leg, n=120, seed=9)
    markers = frames_of(leg, q)
    calls = []
    res = solve_markers(leg, markers, q0=q[0], progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (120, 120) and len(calls) >= 2 and res.iterations[0] <= 1
    np.testing.assert_allclose(res.q, solve_markers(leg, markers).q, atol=1e-7)


@pytest.mark.parametrize("pair", [("heel", "toe"), ("ankle", "toe")])
def test_two_markers_on_the_foot_fix_the_posture(leg, pair):
    q = walk(leg, n=30, seed=10)
    res = solve_markers(leg, frames_of(leg, q, pair))
    np.testing.assert_allclose(res.q, q, atol=1e-7)


def test_all_five_frames_carry_markers(leg):
    assert leg.frames == ["hip", "knee", "ankle", "heel", "toe"]
    q = walk(leg, n=30, seed=11)
    res = solve_markers(leg, frames_of(leg, q, tuple(leg.frames)))
    np.testing.assert_allclose(res.q, q, atol=1e-7)
    assert list(res.marker_errors) == leg.frames


def test_is_exported():
    assert pinleg.solve_markers is solve_markers and "solve_markers" in pinleg.__all__


@pytest.mark.parametrize("markers, match", [
    ({}, "non-empty dict"),
    ([np.zeros((3, 2))], "non-empty dict"),
    ({"elbow": np.zeros((3, 2))}, "not in the leg; its frames are: hip, knee, ankle, heel, toe"),
    ({"toe": np.zeros((3, 4))}, r"shape \(N, 2\)"),
    ({"toe": np.zeros((2, 30))}, "transposed"),
    ({"toe": np.zeros((3, 2)), "ankle": np.zeros((4, 2))}, "same shape"),
    ({"toe": np.array([[0.8, 0.1], [np.nan, 0.2], [0.8, 0.3]])}, r"NaN .*toe at frames \[1\]"),
    ({"toe": "abc"}, "array of numbers"),
    ({"toe": np.full((3, 2), [824.6, 66.9])}, "toe' at frame 0 is 827.3 m from the hip.*are these millimetres"),
])
def test_bad_markers_are_refused(leg, markers, match):
    with pytest.raises(TargetError, match=match):
        solve_markers(leg, markers)


@pytest.mark.parametrize("kwargs, match", [
    ({"weights": {"heel2": 1.0}}, "carry no marker"),
    ({"weights": {"toe": -1.0}}, ">= 0"),
    ({"weights": {"toe": 0.0, "ankle": 0.0}}, "weight > 0"),
    ({"weights": [1, 2]}, "dict"),
    ({"max_iterations": 0}, "max_iterations"),
    ({"gtol": -1.0}, "gtol"),
    ({"progress": 3}, "callable"),
])
def test_bad_options_are_refused(leg, kwargs, match):
    markers = {"toe": np.full((3, 2), [0.8, 0.1]), "ankle": np.full((3, 2), [0.7, 0.0])}
    with pytest.raises(OptionError, match=match):
        solve_markers(leg, markers, **kwargs)


def test_bad_start_and_leg(leg):
    markers = {"toe": np.full((3, 2), [0.8, 0.1])}
    with pytest.raises(pinleg.ConfigurationError, match="q0"):
        solve_markers(leg, markers, q0=[0.1, 0.2])
    with pytest.raises(OptionError, match="pinleg.Leg"):
        solve_markers("leg.urdf", markers)


def smooth(leg, n, seed=0):
    t = np.linspace(0.0, 1.0, n)
    lo, hi = leg.lower + 0.1, leg.upper - 0.1
    freq = np.random.default_rng(seed).uniform(0.5, 1.5, leg.nq)
    return (lo + hi) / 2 + 0.4 * (hi - lo) * np.sin(2 * np.pi * np.outer(t, freq) + np.arange(leg.nq))


def test_the_human_models_leg_in_2d_and_3d():
    human = pinleg.Leg.human()
    q = smooth(human, 60)
    pos = human.frame_positions(human.frames, q)
    two = {n: pos[:, i, list(human.plane)] for i, n in enumerate(human.frames)}
    three = {n: pos[:, i] for i, n in enumerate(human.frames)}
    for markers in (two, three):
        res = solve_markers(human, markers)
        assert res.success.all()
        np.testing.assert_allclose(res.q, q, atol=1e-7)


def test_a_chain_that_is_not_planar_takes_3d_markers():
    from pinleg.model.leg import HUMAN_TOE_OFFSET, human_urdf_path

    joints = ["left_hip_X", "left_hip_Y", "left_hip_Z", "left_knee_Z", "left_ankle_Z"]
    leg3 = pinleg.Leg.from_urdf(human_urdf_path(), tip="left_foot", tip_offset=HUMAN_TOE_OFFSET, tip_name="left_toe",
                                joints=joints)
    assert not leg3.planar
    q = smooth(leg3, 30, seed=1) * 0.5 + leg3.comfort_centre * 0.5
    pos = leg3.frame_positions(leg3.frames, q)
    res = solve_markers(leg3, {n: pos[:, i] for i, n in enumerate(leg3.frames)}, q0=q[0])
    assert res.success.all() and res.error.max() < 1e-8
    with pytest.raises(TargetError, match="not planar: give 3-D markers"):
        solve_markers(leg3, {n: pos[:, i, :2] for i, n in enumerate(leg3.frames)})


def test_reasons_are_stop_reasons_and_the_iteration_limit_fails(leg):
    from pinleg.solvers.base import StopReason

    q = walk(leg, n=10, seed=12)
    rng = np.random.default_rng(13)
    markers = {n: v + rng.normal(0.0, 0.02, v.shape) for n, v in frames_of(leg, q).items()}
    res = solve_markers(leg, markers)
    assert all(r in (StopReason.FIT_CONVERGED_GRADIENT, StopReason.FIT_CONVERGED_STEP) for r in res.reasons)
    assert res.messages == [""] * 10
    short = solve_markers(leg, markers, max_iterations=1, q0=leg.lower)
    assert not short.success[0] and short.reasons[0] == StopReason.FIT_ITERATION_LIMIT
    assert "max_iterations=1" in short.messages[0] and leg.within_limits(short.q).all()
