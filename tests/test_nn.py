"""The paper's MLP (2-10-3, logistic hidden units) and the nn+lmdls hybrid; small training sets keep this quick
(the full 127,282-sample training never runs here)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import pinleg
from pinleg.errors import CacheError, OptionError, TargetError
from pinleg.solvers.nn import NNLMDLSSolver, NNSolver, split_indices

SMALL = {"samples": 2000, "max_iter": 100}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("nn-cache")


@pytest.fixture(scope="module")
def net(leg, cache):
    return NNSolver(leg, training="uniform", cache_dir=cache, **SMALL)


@pytest.fixture(scope="module")
def net_analytical(leg, cache):
    return NNSolver(leg, training="analytical", cache_dir=cache, **SMALL)


def test_split_is_70_15_15_and_seeded():
    a = split_indices(1000, 3)
    assert [len(p) for p in a] == [700, 150, 150]
    assert np.array_equal(np.sort(np.concatenate(a)), np.arange(1000))
    assert all(np.array_equal(x, y) for x, y in zip(a, split_indices(1000, 3)))
    assert not np.array_equal(a[0], split_indices(1000, 4)[0])


def test_network_shape_report_and_times(net, leg):
    assert net.trained and net.training_time_s > 0 and net.setup_time_s >= net.training_time_s
    assert net.network.w1.shape == (2, 10) and net.network.w2.shape == (10, 3)
    r = net.report
    assert (r["train"], r["validation"], r["test"]) == (1400, 300, 300)
    for key in ("test_angle_rmse_rad", "test_tip_rmse_m", "validation_tip_rmse_m"):
        assert np.isfinite(r[key]) and r[key] > 0


def test_forward_pass_is_the_sigmoid_network(net):
    """q = W2 s(W1 u + b1) + b2 (de-standardised), by hand."""
    n = net.network
    x = np.array([[0.8, 0.1], [0.7, -0.05]])
    u = (x - n.x_mean) / n.x_scale
    h = 1 / (1 + np.exp(-(u @ n.w1 + n.b1)))
    np.testing.assert_allclose(n.predict(x), (h @ n.w2 + n.b2) * n.y_scale + n.y_mean, rtol=1e-12)


def test_answers_inside_the_limits_and_success_is_honest(net, leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, solver=net)
    assert leg.within_limits(res.q).all()
    assert np.array_equal(res.success, res.error <= net.tol)
    single = net.solve(pinleg.paper_trajectory().position[100])
    np.testing.assert_allclose(single.q, res.q[100], atol=1e-12)
    assert res.setup_time_s == pytest.approx(net.setup_time_s, rel=0.5)


def test_analytical_training_gives_the_better_guess_on_the_paper_path(net, net_analytical, leg):
    """The uniform set averages the postures of a redundant leg; one answer per target fits better."""
    path = pinleg.paper_trajectory().position
    rmse = {s.options.training: pinleg.solve_many(leg, path, solver=s).rmse for s in (net, net_analytical)}
    assert rmse["analytical"] < rmse["uniform"]


def test_cache_loads_without_training_and_rejects_bad_files(net, leg, cache, human_leg):
    again = NNSolver(leg, training="uniform", cache_dir=cache, **SMALL)
    assert not again.trained and again.training_time_s == 0.0
    assert again.cache_path == net.cache_path and net.cache_path.is_file()
    x = pinleg.paper_trajectory().position
    np.testing.assert_array_equal(again.predict(x), net.predict(x))
    assert again.report == net.report  # JSON round-trips floats exactly
    # other options or another model: another file, trained afresh
    other = NNSolver(human_leg, training="uniform", cache_dir=cache, samples=500, max_iter=20)
    assert other.trained and other.cache_path != net.cache_path
    # a file that claims to be another model's network: CacheError naming it
    shutil.copy(net.cache_path, other.cache_path)
    with pytest.raises(CacheError, match="another model") as err:
        NNSolver(human_leg, training="uniform", cache_dir=cache, samples=500, max_iter=20)
    assert str(other.cache_path) in str(err.value)
    # a corrupt (truncated) file: CacheError naming it and the fix
    other.cache_path.write_bytes(net.cache_path.read_bytes()[:200])
    with pytest.raises(CacheError, match="corrupt.*delete") as err:
        NNSolver(human_leg, training="uniform", cache_dir=cache, samples=500, max_iter=20)
    assert str(other.cache_path) in str(err.value)


def test_cache_dir_from_the_environment(leg, tmp_path, monkeypatch):
    monkeypatch.setenv("PINLEG_CACHE_DIR", str(tmp_path))
    s = NNSolver(leg, samples=200, max_iter=5)
    assert s.cache_path.parent == tmp_path and s.cache_path.is_file()


def test_same_seed_same_network(leg):
    a = NNSolver(leg, samples=500, max_iter=30, cache=False, seed=2)
    b = NNSolver(leg, samples=500, max_iter=30, cache=False, seed=2)
    c = NNSolver(leg, samples=500, max_iter=30, cache=False, seed=3)
    assert a.cache_path is None
    np.testing.assert_array_equal(a.network.w1, b.network.w1)
    assert not np.array_equal(a.network.w1, c.network.w1)


def test_hybrid_reaches_the_paper_path_to_a_nanometre(leg, cache, net_analytical):
    h = NNLMDLSSolver(leg, cache_dir=cache, **SMALL)  # training "analytical": loads net_analytical's file
    assert not h.trained
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, solver=h)
    assert res.rmse <= 1e-9
    assert res.success.all() and leg.within_limits(res.q).all()


def test_unreachable_target(net, leg, cache):
    for s in (net, NNLMDLSSolver(leg, cache_dir=cache, **SMALL)):
        r = s.solve([2.0, 0.0])
        assert not r.success and np.all(np.isfinite(r.q)) and leg.within_limits(r.q)
        assert r.error > 0.9


def test_human_model_chain(human_leg, cache):
    s = NNSolver(human_leg, cache_dir=cache, samples=2000, max_iter=100)
    q = human_leg.random_configurations(50, seed=9)
    res = pinleg.solve_many(human_leg, human_leg.fk(q), solver=s)
    assert human_leg.within_limits(res.q).all()
    assert np.array_equal(res.success, res.error <= s.tol)
    h = NNLMDLSSolver(human_leg, cache_dir=cache, samples=2000, max_iter=100, training="uniform")
    assert not h.trained
    assert pinleg.solve_many(human_leg, human_leg.fk(q), solver=h).success.mean() >= 0.95


def test_bad_input(net, leg):
    with pytest.raises(TargetError):
        net.solve([0.8, 0.1, 0.0])
    with pytest.raises(OptionError):
        NNSolver(leg, training="gait", cache=False)
    with pytest.raises(OptionError):
        NNSolver(leg, samples=5, cache=False)


def test_a_chain_that_is_not_planar_learns_3d_targets(human_leg_3d):
    s = NNSolver(human_leg_3d, samples=300, max_iter=20, cache=False)
    assert s.network.w1.shape == (3, 10) and s.network.w2.shape == (10, human_leg_3d.nq)
    target = human_leg_3d.position(human_leg_3d.random_configurations(1, seed=1)[0])
    r = s.solve(target)
    assert np.all(np.isfinite(r.q)) and human_leg_3d.within_limits(r.q)
    assert r.success == (r.error <= s.tol)
    with pytest.raises(TargetError):
        s.solve([0.1, 0.2])


def test_compiled_forward_pass_equals_numpy(net, net_analytical, leg):
    """The compiled forward pass (kernels.mlp.forward_into, what predict runs) equals the numpy network and its
    clip into the limits, targets inside and outside the workspace alike."""
    targets = np.vstack([pinleg.paper_trajectory().position, np.random.default_rng(5).uniform(-1.5, 1.5, (300, 2))])
    for s in (net, net_analytical):
        want = np.clip(s.network.predict(targets), leg.lower, leg.upper)
        np.testing.assert_allclose(s.predict(targets), want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.predict(targets[3]), want[3:4], rtol=0, atol=1e-12)


def test_hybrid_refines_the_network_guess(leg, cache, net_analytical):
    """nn+lmdls is the network's guess refined by LMDLS for every target: the refiner from the guesses gives the
    same answers, iterations and reasons."""
    hybrid = NNLMDLSSolver(leg, cache_dir=cache, **SMALL)  # loads net_analytical's file
    path = pinleg.paper_trajectory().position[::7]
    res = pinleg.solve_trajectory(leg, path, solver=hybrid)
    refined = hybrid.refiner.solve_many(path, hybrid.predict(path))   # each target from its guess
    np.testing.assert_array_equal(res.q, refined.q)
    assert res.iterations.tolist() == refined.iterations.tolist() and res.reasons == refined.reasons
    assert res.success.all() and (res.iterations >= 1).all()


def test_predict_refuses_targets_of_another_dimension(net):
    """The compiled forward pass reads as many inputs as a target has: targets of another dimension than the
    network's are refused by name (not read past the first layer's weights)."""
    for bad in (np.zeros((4, 3)), np.zeros(3), np.zeros((2, 1)), np.zeros((1, 2, 2))):
        with pytest.raises(TargetError, match="2-D targets"):
            net.predict(bad)
    assert net.predict(np.zeros((0, 2))).shape == (0, 3)
