"""The ``human`` method: exact postures chosen by a prior learned from recorded gait (the shipped prior)."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.analysis.realism import deviation, recorded_path
from pinleg.errors import OptionError, TargetError
from pinleg.motion.gait import load_recordings, resample_cycle
from pinleg.solvers.human import MIN_SAMPLES, fit_prior, load_prior, path_features, save_prior, training_set


@pytest.fixture(scope="module")
def leg():
    return pinleg.Leg.from_urdf()


@pytest.fixture(scope="module")
def solver(leg):
    return pinleg.make_solver(leg, "human")


@pytest.fixture(scope="module")
def recordings():
    return load_recordings()


def first_cycle(rec):
    end = np.flatnonzero(np.r_[np.diff(rec.cycle) < 0, True])[0] + 1
    return rec.q[:end]


def assert_exact(leg, res, targets):
    assert np.all(res.success), set(res.reasons)
    assert np.max(res.error) <= 1e-9
    assert np.max(np.linalg.norm(leg.fk(res.q) - targets, axis=1)) <= 1e-9
    assert np.all(leg.within_limits(res.q))


def test_registered_everywhere():
    assert "human" in pinleg.METHODS
    assert pinleg.methods() == list(pinleg.METHODS)


def test_recorded_walking_is_exact_and_human(leg, solver, recordings):
    """Every shipped recording: exact, inside the limits, and within a few degrees of the recorded angles
    (in-sample: the held-out numbers are scripts/validate_human.py's), far closer than lmdls."""
    ours, theirs = [], []
    for rec in recordings:
        q_rec, path = recorded_path(rec, leg)
        res = pinleg.solve_trajectory(leg, path, solver=solver)
        assert_exact(leg, res, path)
        ours.append(deviation(res.q, q_rec)[1])
        if rec is recordings[0]:
            theirs.append(deviation(pinleg.solve_trajectory(leg, path, "lmdls").q, q_rec)[1])
    assert np.mean(ours) < 3.0 and np.max(ours) < 5.0, ours
    assert ours[0] < theirs[0] / 3


def test_sample_rate_does_not_matter(leg, solver, recordings):
    """One cycle given as 100 and as 500 samples: the same postures at the same points of the cycle."""
    cyc = first_cycle(recordings[3])
    q100, q500 = resample_cycle(cyc, 100), resample_cycle(cyc, 500)
    r100 = pinleg.solve_trajectory(leg, leg.fk(q100), solver=solver)
    r500 = pinleg.solve_trajectory(leg, leg.fk(q500), solver=solver)
    assert np.degrees(np.max(np.abs(r500.q[::5] - r100.q))) < 1.5


def test_both_frames_of_the_hip_angle(leg, solver, recordings):
    """A marker walk turned into the pelvis frame (hip + 10 deg) and a group curve into the laboratory frame
    (hip - 10 deg) are still recovered within a few degrees."""
    for rec, shift in ((recordings[2], 10.0), (recordings[0], -10.0)):
        q_rec, path = recorded_path(rec._replace(q=rec.q + np.radians([shift, 0, 0])), leg)
        res = pinleg.solve_trajectory(leg, path, solver=solver)
        assert_exact(leg, res, path)
        assert deviation(res.q, q_rec)[1] < 4.0


def test_a_frame_beyond_the_training_shifts(leg, solver, recordings):
    """A group curve tilted 25 deg further forward (beyond the training's hip shifts): the path's frame is found
    by rotating it about the hip, so it keeps a learned posture (not the comfort posture, 15 deg away)."""
    rec = recordings[1]
    q_rec, path = recorded_path(rec._replace(q=rec.q + np.radians([25.0, 0, 0])), leg)
    res = pinleg.solve_trajectory(leg, path, solver=solver)
    assert_exact(leg, res, path)
    _, novelty, rotation = solver.reference(path, as_path=True)
    assert rotation < 0 and np.max(novelty) == 0.0
    assert deviation(res.q, q_rec)[1] < 4.0


def test_leg_size_does_not_matter(leg, solver, recordings, tmp_path):
    """A 1.60 m / 55 kg subject: the same angles as the reference leg for the same recorded postures."""
    p = tmp_path / "small.urdf"
    p.write_text(pinleg.build_leg_urdf(1.60, 55.0))
    small = pinleg.Leg.from_urdf(p)
    q_rec, path = recorded_path(recordings[4]._replace(q=resample_cycle(first_cycle(recordings[4]), 150)), small)
    res = pinleg.solve_trajectory(small, path, "human")
    assert_exact(small, res, path)
    ref = pinleg.solve_trajectory(leg, leg.fk(q_rec), solver=solver)
    assert np.degrees(np.max(np.abs(res.q - ref.q))) < 0.5


def test_features_ignore_sample_count_and_size():
    """Path features of a closed loop: the same at the same point whatever the number of samples or the scale
    (positions are over the leg length, neighbours by arc length)."""
    t100, t400 = np.arange(100) / 100, np.arange(400) / 400
    loop = lambda t: np.stack([0.9 + 0.05 * np.sin(2 * np.pi * t), 0.3 * np.cos(2 * np.pi * t)], axis=1)  # noqa: E731
    f100, f400 = path_features(loop(t100)), path_features(loop(t400))
    assert np.max(np.abs(f400[::4] - f100)) < 2e-3


@pytest.mark.parametrize("kind", ["paper", "circle", "random"])
def test_away_from_gait_solves_exactly_and_comfortably(leg, solver, kind):
    """Non-gait paths and random reachable targets: exact, in the limits, never a failure; far from the training
    data the posture blends to the analytical comfort solution."""
    if kind == "paper":
        targets = pinleg.paper_trajectory().position
        res = pinleg.solve_trajectory(leg, targets, solver=solver)
    elif kind == "circle":
        a = np.linspace(0, 2 * np.pi, 120, endpoint=False)
        targets = np.stack([0.75 + 0.1 * np.cos(a), 0.1 + 0.1 * np.sin(a)], axis=1)
        res = pinleg.solve_trajectory(leg, targets, solver=solver)
    else:
        targets = leg.fk(leg.random_configurations(300, seed=3, margin=0.05))
        res = pinleg.solve_many(leg, targets, solver=solver)
    assert_exact(leg, res, targets)
    if kind == "circle":  # a circle in front of the hip is far from any gait: (nearly) the comfortable posture
        comfort = pinleg.solve_many(leg, targets, "analytical")
        assert np.degrees(np.mean(np.abs(res.q - comfort.q))) < 3.0


def test_the_paper_path_takes_at_most_100_times_the_analytical_method(leg, solver):
    """Far from gait (the paper's Table 3 path) human's frame search and projection stay cheap: at most 100 times
    the analytical method's time on the same path (the fastest of 7 alternated runs each, warm: the run least
    disturbed by other processes)."""
    import time

    path = pinleg.paper_trajectory().position
    analytical = pinleg.make_solver(leg, "analytical")
    times: dict[str, list[float]] = {"human": [], "analytical": []}
    results = {}
    for _ in range(8):
        for name, s in (("human", solver), ("analytical", analytical)):
            t0 = time.perf_counter()
            results[name] = pinleg.solve_trajectory(leg, path, solver=s)
            times[name].append(time.perf_counter() - t0)
    ratio = min(times["human"][1:]) / min(times["analytical"][1:])
    assert ratio <= 100.0, ratio
    assert_exact(leg, results["human"], path)


def test_independent_targets_from_positions_alone(leg, solver, recordings):
    q_rec, path = recorded_path(recordings[2], leg)
    three = path[[0, 40, 80]]
    many = pinleg.solve_many(leg, three, solver=solver)
    assert_exact(leg, many, three)
    one = solver.solve(three[1])
    assert one.success and one.error <= 1e-9
    np.testing.assert_allclose(one.q, many.q[1], atol=1e-9)
    # a position alone is ambiguous (stance or swing, which frame): coarser than a path, closer than comfort
    comfort = pinleg.solve_many(leg, three, "analytical")
    assert deviation(many.q, q_rec[[0, 40, 80]])[1] < deviation(comfort.q, q_rec[[0, 40, 80]])[1] / 2


def test_unreachable_target_is_honest(leg, solver):
    r = solver.solve([2.0, 0.0])
    assert not r.success and r.error > 0.5 and r.reason == "out of reach" and "no closed-form solution" in r.message


def test_bad_input(leg, solver):
    path = leg.fk(resample_cycle(load_recordings()[0].q, 50))
    bad = path.copy()
    bad[7] = np.nan
    with pytest.raises(TargetError, match=r"rows \[7\]"):
        pinleg.solve_trajectory(leg, bad, solver=solver)
    with pytest.raises(TargetError, match=f"at least {MIN_SAMPLES} samples"):
        pinleg.solve_trajectory(leg, path[:MIN_SAMPLES - 1], solver=solver)
    with pytest.raises(TargetError, match="NaN"):
        pinleg.solve_many(leg, bad[5:9], solver=solver)
    with pytest.raises(OptionError, match="unknown option"):
        pinleg.make_solver(leg, "human", gird=10)
    with pytest.raises(OptionError, match="grid"):
        pinleg.make_solver(leg, "human", grid=2)
    with pytest.raises(OptionError, match="no file"):
        pinleg.make_solver(leg, "human", prior="/nonexistent/prior.npz")
    with pytest.raises(OptionError, match="must be None or a .npz path"):
        pinleg.make_solver(leg, "human", prior=3)


def test_tiny_fit_is_seeded_and_round_trips(leg, recordings, tmp_path):
    """fit_prior on two recordings with a tiny budget: same seed, same weights; the .npz (no pickle) loads back
    and the solver uses it."""
    kw = dict(seed=5, members=1, hidden=(8,), max_iter=2, n_reference=200)
    a = fit_prior(recordings[:2], leg, **kw)
    b = fit_prior(recordings[:2], leg, **kw)
    np.testing.assert_array_equal(a.path.weights[0][0], b.path.weights[0][0])
    path = tmp_path / "prior.npz"
    save_prior(a, path)
    loaded = load_prior(path)
    x = np.random.default_rng(0).normal(size=(5, a.path.x_mean.size))
    np.testing.assert_allclose(loaded.path.predict(x), a.path.predict(x), atol=1e-12)
    q_rec, targets = recorded_path(recordings[0], leg)
    res = pinleg.solve_trajectory(leg, targets, "human", prior=str(path))
    assert_exact(leg, res, targets)


def test_every_walker_weighs_the_same_in_the_fit(leg, recordings):
    """The group curves (two recordings of one cycle) and the PhysioNet walker (two of two cycles): twice the rows
    for the walker, half the weight a row, the same weight in all; mean weight 1."""
    group = [r for r in recordings if r.who == "group"]
    walker = [r for r in recordings if r.who == "physionet_parkinson"]
    data = training_set(group + walker, leg, seed=0)
    values, counts = np.unique(data.weight, return_counts=True)
    assert len(values) == 2 and len(data.weight) == len(data.q) == len(data.path)
    assert np.isclose(values[0] * counts[0], values[1] * counts[1]) and np.isclose(data.weight.mean(), 1.0)
    assert 1.8 < counts[0] / counts[1] < 2.2                       # the lighter rows: the walker with more cycles


def test_shipped_prior_is_plain_arrays():
    prior = load_prior()
    assert len(prior.path.weights) >= 1 and prior.path.d_in < prior.path.d_out
