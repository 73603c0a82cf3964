"""Bad input gets a pinleg error that names the problem; hard targets get an honest answer, never an exception.

Every public entry point: Leg.from_urdf, build_leg_urdf, the solvers (solve, solve_many, solve_trajectory,
make_solver, every method of pinleg.METHODS), min_jerk/paper_trajectory, sample_workspace, comfort_index, the
network cache. See docs/errors.md.
"""

from __future__ import annotations

import itertools
import shutil
import warnings

import numpy as np
import pytest

import pinleg
from pinleg import METHODS
from pinleg.errors import (
    CacheError,
    ConfigurationError,
    ModelError,
    OptionError,
    PinlegError,
    TargetError,
    TrajectoryError,
    ViewerError,
)
from pinleg.solvers import solver_class

#: Small, quick options per method (the defaults of the GA and the network are sized for the paper's runs).
QUICK = {"moga": {"pop_size": 12, "max_iterations": 15}, "optimization": {"restarts": 2},
         "nn": {"samples": 600, "max_iter": 60}, "nn+lmdls": {"samples": 600, "max_iter": 60}}
REACHABLE = [0.8, 0.1]


@pytest.fixture(scope="module")
def nn_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("nn-cache")


def quick(method, nn_cache, **more):
    opts = dict(QUICK.get(method, {}))
    if method.startswith("nn"):
        opts["cache_dir"] = nn_cache
    return {**opts, **more}


@pytest.fixture(scope="module")
def solvers(leg, nn_cache):
    return {m: pinleg.make_solver(leg, m, **quick(m, nn_cache)) for m in METHODS}


# ------------------------------------------------------------------------------------------- the hierarchy
def test_every_error_is_a_pinleg_error():
    for cls in (ModelError, TargetError, ConfigurationError, TrajectoryError, OptionError, CacheError, ViewerError):
        assert issubclass(cls, PinlegError)
    for cls in (ModelError, TargetError, ConfigurationError, TrajectoryError, OptionError):
        assert issubclass(cls, ValueError)  # bad values, as Python's own
    assert issubclass(ViewerError, RuntimeError)


def test_viewer_error_lives_in_errors_and_stays_importable_from_viz():
    import pinleg.viz
    import pinleg.viz.server

    assert pinleg.viz.ViewerError is ViewerError
    assert pinleg.viz.server.ViewerError is ViewerError


# ------------------------------------------------------------------------------------------- URDF and chain
FIXED_ONLY = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"""
NO_LIMITS = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>"""
CONTINUOUS = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>"""


@pytest.mark.parametrize("text, tip, match", [
    ("not xml <<<", "toe", "invalid XML"),
    ("", "toe", "invalid XML"),
    ("\x00\x01binary", "toe", "invalid XML"),
    (NO_LIMITS, "b", "does not specify limits"),
    (CONTINUOUS, "b", "revolute and prismatic"),
    (FIXED_ONLY, "b", "no movable joint"),
    (FIXED_ONLY, "toe", "tip frame 'toe' is not in"),
])
def test_malformed_urdf(tmp_path, capfd, text, tip, match):
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=match):
        pinleg.Leg.from_urdf(path, tip=tip)
    # urdfdom's C++ complaints land in the message, not on the terminal
    assert capfd.readouterr().err == ""


def test_missing_urdf(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        pinleg.Leg.from_urdf(tmp_path / "nope.urdf")
    with pytest.raises(ModelError, match="not found"):
        pinleg.Leg.from_urdf(tmp_path)  # a folder


@pytest.mark.parametrize("kwargs, match", [
    (dict(tip="nose"), "tip frame 'nose' is not in leg.urdf; frames are: .*toe"),
    (dict(tip=None), "tip must be the name of a frame"),
    (dict(joints=["hip", "elbow"]), r"\['elbow'\] not movable.*movable joints: \['hip', 'knee', 'ankle'\]"),
    (dict(joints="hip"), "joints must be a list of joint names"),
    (dict(joints=5), "joints must be a list of joint names"),
    (dict(joints=[]), "needs at least one movable joint"),
    (dict(path=5), "path must be a URDF file path"),
    (dict(comfort={"hip": (1.0, 0.0)}), "comfort zone of 'hip'.*not inside its limits"),
    (dict(comfort={"hip": "ab"}), "comfort zone of 'hip' must be"),
    (dict(comfort={"elbow": (0.0, 1.0)}), "not in the chain"),
    (dict(comfort="abc"), "comfort must map joint names"),
    (dict(comfort_share=2), r"comfort_share must be in \(0, 1\]"),
    (dict(comfort_share="x"), "comfort_share must be a number"),
])
def test_bad_chain_arguments(kwargs, match):
    with pytest.raises(ModelError, match=match):
        pinleg.Leg.from_urdf(**kwargs)


def test_joints_from_a_generator_are_read_once():
    leg = pinleg.Leg.from_urdf(joints=(j for j in ["hip", "knee"]))
    assert leg.joint_names == ["hip", "knee"]


@pytest.mark.parametrize("kwargs, match", [
    (dict(height_m=-1), "height_m"), (dict(height_m=0.1), "height_m"), (dict(height_m=float("nan")), "height_m"),
    (dict(height_m="1.75"), "height_m"), (dict(height_m=True), "height_m"), (dict(mass_kg=0), "mass_kg"),
    (dict(mass_kg=float("inf")), "mass_kg"), (dict(side="up"), "side"), (dict(side=None), "side"),
])
def test_build_leg_urdf_bad_subject(kwargs, match):
    with pytest.raises(ModelError, match=match):
        pinleg.build_leg_urdf(**kwargs)


def test_build_leg_urdf_takes_numpy_numbers(tmp_path):
    path = tmp_path / "leg.urdf"
    path.write_text(pinleg.build_leg_urdf(np.float64(1.6), np.int64(60), side="left"))
    assert pinleg.Leg.from_urdf(path).nq == 3


# ------------------------------------------------------------------------------------------- q0
BAD_Q0 = [([0.0, 0.0], r"shape \(3,\)"), ([0.0, 0.0, 0.0, 0.0], r"shape \(3,\)"), ([np.nan, 1.0, 1.5], "NaN"),
          ([np.inf, 1.0, 1.5], "NaN or infinite"), ("abc", "joint angles"), ([[0.5, 1.0, 1.5]] * 2, r"shape \(3,\)"),
          ({"hip": 1.0}, "joint angles"), (5.0, r"shape \(3,\)")]


@pytest.mark.parametrize("method", METHODS)
def test_bad_q0_in_every_entry_point(leg, solvers, method):
    s = solvers[method]
    for q0, match in BAD_Q0:
        with pytest.raises(ConfigurationError, match=match):
            s.solve(REACHABLE, q0)
        if np.shape(q0) != (2, 3):  # one start per target is a valid q0 for solve_many
            with pytest.raises(ConfigurationError):
                pinleg.solve_many(leg, [REACHABLE, [0.7, 0.2]], q0=q0, solver=s)
        with pytest.raises(ConfigurationError):  # including the solve_sequence overrides (analytical, nn)
            pinleg.solve_trajectory(leg, [REACHABLE, [0.7, 0.2]], q0=q0, solver=s)


@pytest.mark.parametrize("method", METHODS)
def test_q0_outside_the_limits_is_clipped_with_one_warning(leg, solvers, method):
    s = solvers[method]
    outside = leg.upper + 0.5
    for call in (lambda: s.solve(REACHABLE, outside),
                 lambda: pinleg.solve_many(leg, [REACHABLE, [0.7, 0.2]], q0=outside, solver=s),
                 lambda: pinleg.solve_trajectory(leg, [REACHABLE, [0.7, 0.2]] * (4 if method == "human" else 1),
                                                 q0=outside, solver=s)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            call()
        clipped = [w for w in caught if "clips it into them" in str(w.message)]
        assert len(clipped) == (1 if s.respects_limits else 0)


@pytest.mark.parametrize("method", ["ccd", "lmdls", "optimization"])
def test_clipping_q0_is_starting_from_the_clipped_q0(leg, solvers, method):
    s = solvers[method]
    outside = np.array([leg.upper[0] + 1.0, leg.lower[1] - 1.0, 1.5])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = s.solve(REACHABLE, outside)
    b = s.solve(REACHABLE, np.clip(outside, leg.lower, leg.upper))
    np.testing.assert_array_equal(a.q, b.q)


# ------------------------------------------------------------------------------------------- targets
BAD_TARGETS = [([np.nan, 0.1], "NaN"), ([np.inf, 0.1], "NaN or infinite"), ([0.8], "shape"),
               ([0.8, 0.1, 0.0, 1.0], "shape"), ([[0.8, 0.1]], "shape"), ("ab", "vector of numbers"),
               (None, "shape|vector"), ([1e300, 0.0], "beyond")]


@pytest.mark.parametrize("method", METHODS)
def test_bad_target_in_every_entry_point(leg, solvers, method):
    s = solvers[method]
    for target, match in BAD_TARGETS:
        with pytest.raises(TargetError, match=match):
            s.solve(target)
    for targets in ([], [[np.nan, 0.1]], [[0.8, 0.1, 0.0, 1.0]], "x", [[0.8, 0.1], [0.8]], [[1e300, 0.0]]):
        with pytest.raises(TargetError):
            pinleg.solve_many(leg, targets, solver=s)
        with pytest.raises(TargetError):
            pinleg.solve_trajectory(leg, targets, solver=s)


def test_wrong_target_dimension_for_the_method(leg, solvers):
    with pytest.raises(OptionError, match="2-D sagittal targets only"):
        solvers["analytical"].solve([0.8, 0.1, 0.0])
    with pytest.raises(TargetError, match="maps 2-D targets"):
        solvers["nn"].solve([0.8, 0.1, 0.0])


def test_a_3d_target_for_a_planar_leg_is_an_answer(leg, solvers):
    """The reference leg's tip stays at z = b: a 3-D target off that plane is unreachable, not a crash."""
    for m in ("ccd", "mppi", "lmdls"):
        r = solvers[m].solve([0.8, 0.1, 0.0])
        assert not r.success and np.isfinite(r.error)
        assert r.error == pytest.approx(np.linalg.norm(leg.position(r.q) - [0.8, 0.1, 0.0]), abs=1e-12)


# ------------------------------------------------------------------------------------------- methods, options
def test_unknown_method_and_option(leg):
    with pytest.raises(OptionError, match="unknown method 'nope'; methods are: analytical, ccd"):
        pinleg.solve(leg, REACHABLE, "nope")
    for method in (None, 5, ["lmdls"]):
        with pytest.raises(OptionError, match="unknown method"):
            pinleg.solve(leg, REACHABLE, method)
    for method in METHODS:
        with pytest.raises(OptionError, match=r"unknown option\(s\) \['bogus'\]"):
            pinleg.make_solver(leg, method, bogus=1)


GENERIC_BAD = [("tol", -1.0), ("tol", 0.0), ("tol", float("nan")), ("tol", float("inf")), ("tol", "abc"),
               ("tol", None), ("tol", True), ("tol", [1e-3]), ("max_iterations", 0), ("max_iterations", -3),
               ("max_iterations", 2.5), ("max_iterations", "10"), ("max_iterations", True),
               ("max_iterations", float("inf"))]


@pytest.mark.parametrize("method", METHODS)
def test_option_values_out_of_range(leg, method, nn_cache):
    defaults = solver_class(method).defaults
    cases = list(GENERIC_BAD)
    if "seed" in defaults:
        cases += [("seed", -1), ("seed", 2.5), ("seed", "x"), ("seed", None)]
    cases += [(k, "yes") for k, v in defaults.items() if isinstance(v, bool)]  # flags take True/False only
    for key, value in cases:
        with pytest.raises(OptionError, match=repr(key)):
            pinleg.make_solver(leg, method, **quick(method, nn_cache, **{key: value}))


@pytest.mark.parametrize("method, options, match", [
    ("analytical", dict(branch=0), "branch"), ("analytical", dict(theta0="x"), "theta0"),
    ("analytical", dict(grid=2), "grid"), ("ccd", dict(restarts=-1), "restarts"), ("ccd", dict(stall=-1.0), "stall"),
    ("mppi", dict(max_step=0.0), "max_step"), ("lmdls", dict(up=0.5), "'up' of method 'lmdls' must be > 1"),
    ("lmdls", dict(floor=0.0), "floor"), ("optimization", dict(objective="x"), "objective"),
    ("optimization", dict(restarts=-1), "restarts"), ("moga", dict(pop_size=2), "pop_size"),
    ("moga", dict(sigma=-0.1), "sigma"), ("nn", dict(training="x"), "training"), ("nn", dict(samples=1), "samples"),
    ("nn", dict(hidden=0), "hidden"),
])
def test_method_specific_option_values(leg, method, options, match, nn_cache):
    with pytest.raises(OptionError, match=match):
        pinleg.make_solver(leg, method, **quick(method, nn_cache, **options))


def test_not_a_leg(leg):
    for not_leg in (None, "leg", 5, leg.model):
        with pytest.raises(OptionError, match="must be a pinleg.Leg"):
            pinleg.solve(not_leg, REACHABLE)
        with pytest.raises(OptionError, match="must be a pinleg.Leg"):
            pinleg.solve_trajectory(not_leg, [REACHABLE])
        with pytest.raises(OptionError, match="must be a pinleg.Leg"):
            pinleg.solve_many(not_leg, [REACHABLE])
        with pytest.raises(OptionError, match="must be a pinleg.Leg"):
            pinleg.sample_workspace(not_leg, 10)
        with pytest.raises(OptionError, match="must be a pinleg.Leg"):
            pinleg.comfort_index(not_leg, np.ones((20, 3)), np.linspace(0, 1, 20))


def test_a_solver_class_refuses_what_is_not_a_leg():
    """The check sits in Solver itself, so a class made directly names the problem too (not an AttributeError)."""
    from pinleg.solvers import solver_class

    for method in pinleg.METHODS:
        with pytest.raises(OptionError, match="must be a pinleg.Leg"):
            solver_class(method)("leg")


def test_solver_argument(leg, human_leg, solvers):
    with pytest.raises(OptionError, match="solver must be a pinleg Solver"):
        pinleg.solve_trajectory(leg, [REACHABLE], solver="lmdls")
    with pytest.raises(OptionError, match="was made for"):
        pinleg.solve_many(human_leg, [REACHABLE], solver=solvers["lmdls"])
    with pytest.raises(OptionError, match="cannot be given with a ready solver"):
        pinleg.solve_trajectory(leg, [REACHABLE], solver=solvers["lmdls"], tol=1e-3)


# ------------------------------------------------------------------------------------------- trajectories, workspace
@pytest.mark.parametrize("args, kwargs, match", [
    (((0, 0), (1, 1), 0.0), {}, "duration must be positive"), (((0, 0), (1, 1), -1.0), {}, "duration must be positive"),
    (((0, 0), (1, 1), float("nan")), {}, "duration"), (((0, 0), (1, 1), float("inf")), {}, "duration"),
    (((0, 0), (1, 1), "abc"), {}, "duration must be a number"), (((0, 0), (1, 1), 1e-300), {}, "duration must be"),
    (((0, 0), (1, 1), 1e300), {}, "duration must be"), (((0, 0), (1, 1), 1.0, 1), {}, "samples must be an integer"),
    (((0, 0), (1, 1), 1.0, 0), {}, "samples"), (((0, 0), (1, 1), 1.0, 2.5), {}, "samples"),
    (((0, 0), (1, 1), 1.0, True), {}, "samples"), (((np.nan, 0), (1, 1), 1.0), {}, "start has NaN"),
    (((0, 0), (1,), 1.0), {}, "end must have 2 components"), (("ab", (1, 1), 1.0), {}, "start must be a number"),
    (((), (), 1.0), {}, "non-empty"), (((0, 0), (1, 1), 1.0), dict(start_velocity=(1, 2, 3)), "start_velocity"),
    (((0, 0), (1, 1), 1.0), dict(end_acceleration="x"), "end_acceleration"),
    (((0, 0), (1, 1), 1.0), dict(t0=float("nan")), "t0"),
])
def test_bad_trajectory(args, kwargs, match):
    with pytest.raises(TrajectoryError, match=match):
        pinleg.min_jerk(*args, **kwargs)


def test_paper_trajectory_needs_two_samples():
    for n in (1, 0, -5, 2.5, "x"):
        with pytest.raises(TrajectoryError, match="samples"):
            pinleg.paper_trajectory(n)
    assert len(pinleg.paper_trajectory(2)) == 2


def test_bad_workspace_and_random_draw(leg):
    for n in (0, -1, 2.5, "x"):
        with pytest.raises(PinlegError, match="n must be a positive integer"):
            pinleg.sample_workspace(leg, n)
    for seed in (-1, 2.5, "x", None):
        with pytest.raises(ConfigurationError, match="seed must be a non-negative integer"):
            pinleg.sample_workspace(leg, 10, seed)
    with pytest.raises(ConfigurationError, match="n must be"):
        leg.random_configurations(-1)


def test_bad_comfort_index_input(leg):
    t = np.linspace(0, 1, 20)
    q = np.tile(leg.comfort_centre, (20, 1))
    with pytest.raises(OptionError, match="q must be"):
        pinleg.comfort_index(leg, q, t[:10])
    with pytest.raises(OptionError, match="strictly increasing"):
        pinleg.comfort_index(leg, q, np.zeros(20))
    with pytest.raises(ConfigurationError, match="NaN"):
        pinleg.comfort_index(leg, np.full((20, 3), np.nan), t)
    with pytest.raises(OptionError, match="xi"):
        pinleg.comfort_index(leg, q, t, xi="a")


def test_empty_batches_keep_their_shape(leg):
    empty = np.empty((0, 3))
    assert leg.position(empty).shape == (0, 3)
    assert leg.jacobian3(empty).shape == (0, 3, 3)
    assert leg.com(empty).shape == (0, 3)
    assert leg.fk(empty).shape == (0, 2)


# ------------------------------------------------------------------------------------------- files
def test_files_are_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """A joint file interrupted between writing its temporary file and the rename keeps the earlier file whole and
    leaves no temporary file behind (every writer of pinleg goes through one atomic write)."""
    import os

    from pinleg.io.jointfiles import read_csv, write_csv

    path = tmp_path / "results.csv"
    q = np.zeros((3, 3))
    write_csv(path, np.arange(3.0), q, ["hip", "knee", "ankle"])
    before = path.read_bytes()

    def interrupted(src, dst):
        raise KeyboardInterrupt  # Ctrl-C between writing the temporary file and the rename

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_csv(path, np.arange(1000.0), np.ones((1000, 3)), ["hip", "knee", "ankle"])
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["results.csv"]  # no temporary file left
    monkeypatch.undo()
    write_csv(path, np.arange(2.0), np.ones((2, 3)), ["hip", "knee", "ankle"])
    assert read_csv(path)[1].shape == (2, 3) and [p.name for p in tmp_path.iterdir()] == ["results.csv"]


# ------------------------------------------------------------------------------------------- network cache
def test_corrupt_network_cache(leg, tmp_path):
    first = pinleg.make_solver(leg, "nn", cache_dir=tmp_path, samples=300, max_iter=20)
    assert first.cache_path.is_file()
    first.cache_path.write_bytes(b"not a zip file")
    with pytest.raises(CacheError, match=f"{first.cache_path}.*corrupt.*delete"):
        pinleg.make_solver(leg, "nn", cache_dir=tmp_path, samples=300, max_iter=20)


def test_bad_network_cache_folder(leg, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    with pytest.raises(OptionError, match="is not a folder"):
        pinleg.make_solver(leg, "nn", cache_dir=a_file, samples=300, max_iter=20)
    with pytest.raises(OptionError, match="'cache_dir' of method 'nn' must be a folder path"):
        pinleg.make_solver(leg, "nn", cache_dir=5, samples=300, max_iter=20)
    with pytest.raises(CacheError, match="cannot write the network cache"):
        pinleg.make_solver(leg, "nn", cache_dir=a_file / "sub", samples=300, max_iter=20)


def test_network_cache_from_another_model(leg, tmp_path):
    left = tmp_path / "left.urdf"
    left.write_text(pinleg.build_leg_urdf(1.60, 60.0, side="left"))
    other = pinleg.Leg.from_urdf(left)
    mine = pinleg.make_solver(leg, "nn", cache_dir=tmp_path, samples=300, max_iter=20)
    theirs = pinleg.make_solver(other, "nn", cache_dir=tmp_path / "x", samples=300, max_iter=20)
    assert mine.cache_path.name != theirs.cache_path.name  # another model, another file
    shutil.copy(theirs.cache_path, mine.cache_path)         # ... put where this leg's network should be
    with pytest.raises(CacheError, match="another model"):
        pinleg.make_solver(leg, "nn", cache_dir=tmp_path, samples=300, max_iter=20)


# ------------------------------------------------------------------------------------------- hard targets
def hard_targets(leg):
    """FK of every corner of the joint box, the straight leg (knee at its 0 limit: the singularity) at full reach,
    just beyond and far beyond it, the hip itself, and targets above the hip."""
    corners = [leg.fk(np.array(c)) for c in itertools.product(*zip(leg.lower, leg.upper))]
    straight = leg.fk(np.clip([0.0, 0.0, np.pi / 2], leg.lower, leg.upper))
    return corners + [straight, straight * 1.001, straight * 3, np.zeros(2), np.array([-0.9, 0.0]),
                      np.array([2.0, 0.0])]


@pytest.mark.parametrize("method", METHODS)
def test_boundary_singular_and_unreachable_targets_get_honest_answers(leg, solvers, method):
    s = solvers[method]
    straight_q = np.clip([0.0, 0.0, np.pi / 2], leg.lower, leg.upper)
    targets = hard_targets(leg)
    starts = (None,) if method in ("optimization", "moga") else (None, straight_q, leg.lower)  # slow ones: one start
    for q0 in starts:
        res = pinleg.solve_many(leg, targets, q0=q0, solver=s)
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.error))
        np.testing.assert_allclose(res.error, np.linalg.norm(leg.fk(res.q) - targets, axis=1), atol=1e-12)
        assert np.array_equal(res.success, res.error <= s.tol)
        if s.respects_limits:
            assert np.all(leg.within_limits(res.q))
        assert not res.success[[-4, -1]].any()  # 3 times the straight leg's reach, 2 m away: out of reach
        if s.respects_limits:  # the hip and above the hip: the leg cannot fold up there within its limits
            assert not res.success[[-3, -2]].any()
    if method not in ("moga", "nn"):  # the approximate methods may miss; the others reach the straight leg
        assert s.solve(targets[len(targets) - 6], straight_q).success
