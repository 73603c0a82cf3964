"""The .osim pinleg writes, checked by OpenSim itself: it loads, its markers sit where pinleg's frames are for the
same coordinates, and OpenSim's InverseKinematicsTool agrees with pinleg.solve_markers on the same markers
(synthetic and the three recorded trials shipped in examples/data) within 0.5 deg."""

from pathlib import Path

import numpy as np
import opensim
import pinocchio as pin
import pytest

import pinleg
from pinleg import ModelError
from pinleg.io.lab import markers_to_r0
from pinleg.io.opensim_model import markers_in_ground, osim_xml, r0_to_ground, run_opensim_ik, write_osim
from pinleg.io.readers import read_trc

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
TRIALS = ("fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke")
#: the trials' right-leg markers -> the reference leg's frames (the hip is R0's origin)
MAP = {"RKnee": "knee", "RAnkle": "ankle", "RHeel": "heel", "RToe": "toe"}
NAMES = ("hip", "knee", "ankle", "toe")


@pytest.fixture(scope="module")
def leg():
    return pinleg.Leg.from_urdf()


@pytest.fixture(autouse=True)
def _no_log_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # OpenSim would write opensim.log into the working directory
    opensim.Logger.removeFileSink()


def frame_positions(leg, q, names=NAMES):
    pin.framesForwardKinematics(leg.model, leg.data, q)
    return {n: leg.data.oMf[leg.model.getFrameId(n)].translation.copy() for n in names}


def trial_markers(trial):
    """(the trial's MarkerData, its right-leg markers in R0 on the leg's frames)."""
    data = read_trc(DATA / f"{trial}.trc")
    r0 = markers_to_r0(data, "RHip", list(MAP), heel="RHeel", toe="RToe")
    return data, {"hip": np.zeros((len(data.t), 2)), **{MAP[k]: v for k, v in r0.positions.items()}}


def scaled_to(trial):
    """The leg scaled to a recorded trial's markers (a 62 kg subject)."""
    return pinleg.scale_leg(trial_markers(trial)[1], mass_kg=62.0).leg


@pytest.mark.parametrize("which", ["reference", "scaled"])
def test_opensim_loads_the_model_with_pinlegs_coordinates_and_masses(leg, tmp_path, which):
    if which == "scaled":
        leg = scaled_to("fukuchi2018_healthy")
        assert leg.total_mass == pytest.approx(0.161 * 62.0)
    path = write_osim(leg, tmp_path / "leg.osim")
    model = opensim.Model(str(path))
    model.initSystem()
    coords = model.getCoordinateSet()
    assert [coords.get(i).getName() for i in range(coords.getSize())] == leg.joint_names
    for i, name in enumerate(leg.joint_names):
        c = coords.get(name)
        assert (c.getRangeMin(), c.getRangeMax()) == pytest.approx((leg.lower[i], leg.upper[i]), abs=1e-15)
        assert c.getDefaultClamped()
    bodies = model.getBodySet()
    assert sum(bodies.get(i).getMass() for i in range(bodies.getSize())) == pytest.approx(leg.total_mass)
    markers = model.getMarkerSet()
    assert sorted(markers.get(i).getName() for i in range(markers.getSize())) == sorted(NAMES + ("heel",))


@pytest.mark.parametrize("which", ["reference", "human", "scaled"])
def test_markers_in_opensim_sit_on_pinlegs_frames(leg, tmp_path, which):
    chain = leg
    if which == "human":
        chain = pinleg.Leg.human()
    elif which == "scaled":  # other lengths, the heel below the foot axis
        chain = scaled_to("physionet_parkinson")
    model = opensim.Model(str(write_osim(chain, tmp_path / "leg.osim", markers=chain.frames)))
    state = model.initSystem()
    for q in chain.random_configurations(5, seed=3):
        for name, value in zip(chain.joint_names, q):
            model.getCoordinateSet().get(name).setValue(state, float(value))
        model.realizePosition(state)
        for name, p in frame_positions(chain, q, chain.frames).items():
            ground = model.getMarkerSet().get(name).getLocationInGround(state).to_numpy()
            np.testing.assert_allclose(ground, r0_to_ground(p), atol=1e-12)


def test_ground_axes_are_y_up_x_forward(leg):
    # R0's x is down and y forward: a point 1 m below and 0.2 m ahead of the hip is at (0.2, -1, z) in ground
    np.testing.assert_allclose(r0_to_ground([1.0, 0.2, 0.1]), [0.2, -1.0, 0.1])
    ground = markers_in_ground(leg, {"toe": np.array([[0.8, 0.1]])})["toe"]
    np.testing.assert_allclose(ground, [[0.1, -0.8, frame_positions(leg, leg.neutral)["toe"][2]]])


def test_write_osim_is_whole_or_nothing(leg, tmp_path):
    path = tmp_path / "leg.osim"
    path.write_text("old")
    with pytest.raises(ModelError, match="not in the leg; its frames are"):
        write_osim(leg, path, markers=["toe", "elbow"])
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["leg.osim"]
    write_osim(leg, path, markers=["toe"])
    assert path.read_text() == osim_xml(leg, markers=["toe"])


def synthetic(leg, n=60, seed=0, noise=0.005):
    t = np.linspace(0.0, 1.0, n)
    lo, hi = leg.lower + 0.1, leg.upper - 0.1
    q = (lo + hi) / 2 + 0.4 * (hi - lo) * np.sin(2 * np.pi * np.outer(t, [1.0, 1.3, 0.7]) + [0.0, 1.0, 2.0])
    rng = np.random.default_rng(seed)
    pts = [frame_positions(leg, qi) for qi in q]
    return {n: np.array([p[n][list(leg.plane)] for p in pts]) + rng.normal(0, noise, (len(q), 2)) for n in NAMES}


def weighted_cost(leg, q, markers, weights):
    out = np.zeros(len(q))
    for k, qk in enumerate(q):
        p = frame_positions(leg, qk, tuple(markers))
        out[k] = sum(weights.get(n, 1.0) * np.sum((p[n][list(leg.plane)] - m[k]) ** 2) for n, m in markers.items())
    return out


@pytest.mark.parametrize("weights", [None, {"toe": 3.0, "knee": 0.5}])
def test_pinleg_and_opensim_ik_agree_on_synthetic_markers(leg, weights):
    markers = synthetic(leg)
    ours = pinleg.solve_markers(leg, markers, weights)
    theirs = run_opensim_ik(leg, markers, weights)
    assert ours.success.all()
    assert np.degrees(np.abs(ours.q - theirs.q)).max() < 0.5
    # the same cost: pinleg's optimum is at least as low as OpenSim's on every frame
    w = weights or {}
    assert np.all(weighted_cost(leg, ours.q, markers, w) <= weighted_cost(leg, theirs.q, markers, w) + 1e-12)


@pytest.mark.parametrize("trial", TRIALS)
def test_pinleg_and_opensim_ik_agree_on_the_recorded_trials(leg, trial):
    data = read_trc(DATA / f"{trial}.trc")
    r0 = markers_to_r0(data, "RHip", list(MAP), heel="RHeel", toe="RToe")
    markers = {"hip": np.zeros((len(data.t), 2)), **{MAP[k]: v for k, v in r0.positions.items()}}
    ours = pinleg.solve_markers(leg, markers)
    theirs = run_opensim_ik(leg, markers, rate=data.rate)
    assert ours.success.all() and leg.within_limits(ours.q).all() and leg.within_limits(theirs.q, tol=1e-6).all()
    assert np.degrees(np.abs(ours.q - theirs.q)).max() < 0.5
    assert np.all(weighted_cost(leg, ours.q, markers, {}) <= weighted_cost(leg, theirs.q, markers, {}) + 1e-12)
    assert 0.0 < ours.error.max() < 0.15  # real markers on a model of other segment lengths: reported, not judged


@pytest.mark.parametrize("trial", TRIALS)
def test_pinleg_and_opensim_ik_agree_on_the_leg_scaled_to_each_trial(trial):
    """The leg scaled to the trial's markers (pinleg.scale_leg: other segment lengths, the heel below the foot
    axis) is a model OpenSim runs too, with the same answer, every frame within 20 mm RMS of the markers."""
    data, markers = trial_markers(trial)
    scaled = pinleg.scale_leg(markers).leg
    ours = pinleg.solve_markers(scaled, markers)
    theirs = run_opensim_ik(scaled, markers, rate=data.rate)
    assert ours.success.all() and scaled.within_limits(theirs.q, tol=1e-6).all()
    assert np.degrees(np.abs(ours.q - theirs.q)).max() < 0.5
    assert np.all(weighted_cost(scaled, ours.q, markers, {}) <= weighted_cost(scaled, theirs.q, markers, {}) + 1e-12)
    assert ours.error.max() < 0.02


def test_run_opensim_ik_keeps_its_files_when_asked(leg, tmp_path):
    markers = {n: v[:5] for n, v in synthetic(leg, n=5).items()}
    out = run_opensim_ik(leg, markers, workdir=tmp_path / "ik")
    assert {"leg.osim", "markers.trc", "ik_setup.xml", "ik.mot"} <= {p.name for p in (tmp_path / "ik").iterdir()}
    assert out.q.shape == (5, 3) and out.coordinates == leg.joint_names and out.time_s > 0
    assert not (tmp_path / "opensim.log").exists()


@pytest.mark.parametrize("model", ["pinleg", "gait2392", "rajagopal2016"])
def test_one_command_from_a_trc_to_opensim_ready_angles(tmp_path, capsys, model):
    from pinleg.app.cli import main
    from pinleg.io.jointfiles import OPENSIM_MODELS

    out, osim = tmp_path / "walk.mot", tmp_path / "leg.osim"
    argv = ["solve", "--markers", str(DATA / "fukuchi2018_healthy.trc"), "--map",
            "RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe", "--out", str(out), "--opensim", model, "--quiet"]
    assert main(argv + ["--osim", str(osim)]) == 0
    table = opensim.TimeSeriesTable(str(out))
    labels = list(table.getColumnLabels())
    values = np.radians(table.getMatrix().to_numpy())
    if model == "pinleg":  # the angles drive the .osim written beside them, coordinate for coordinate
        assert labels == ["hip", "knee", "ankle"]
        osim_model = opensim.Model(str(osim))
        state = osim_model.initSystem()
        for name, value in zip(labels, values[40]):
            osim_model.getCoordinateSet().get(name).setValue(state, float(value))
        osim_model.realizePosition(state)
        toe = osim_model.getMarkerSet().get("toe").getLocationInGround(state).to_numpy()
        np.testing.assert_allclose(toe, r0_to_ground(pinleg.Leg.from_urdf().frame_position("toe", values[40])),
                                   atol=1e-9)
    else:
        coords = OPENSIM_MODELS[model]
        assert labels == [coords[j].name for j in ("hip", "knee", "ankle")]
        knee = values[:, 1]
        assert np.all(knee <= 0) if model == "gait2392" else np.all(knee >= 0)
    capsys.readouterr()


def test_the_scaled_leg_from_the_command_line_loads_in_opensim(tmp_path, capsys):
    """``--scale --osim``: the .osim is the scaled leg (its heel marker off the foot axis where pinleg's heel is)."""
    from pinleg.app.cli import main

    out, osim = tmp_path / "walk.mot", tmp_path / "scaled.osim"
    assert main(["solve", "--markers", str(DATA / "physionet_parkinson.trc"), "--map",
                 "RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe", "--out", str(out), "--scale",
                 "--osim", str(osim), "--quiet"]) == 0
    capsys.readouterr()
    scaled = pinleg.scale_leg(trial_markers("physionet_parkinson")[1])
    model = opensim.Model(str(osim))
    state = model.initSystem()
    table = opensim.TimeSeriesTable(str(out))  # kept: the matrix is a view into it
    q = np.radians(table.getMatrix().to_numpy()[60])
    for name, value in zip(scaled.leg.joint_names, q):
        model.getCoordinateSet().get(name).setValue(state, float(value))
    model.realizePosition(state)
    for frame in ("heel", "toe"):
        ground = model.getMarkerSet().get(frame).getLocationInGround(state).to_numpy()
        np.testing.assert_allclose(ground, r0_to_ground(scaled.leg.frame_position(frame, q)), atol=1e-9)
    assert np.linalg.norm(ground - r0_to_ground(pinleg.Leg.from_urdf().frame_position("toe", q))) > 0.05


def test_opensim_options_need_a_file_out(capsys):
    from pinleg.app.cli import main

    assert main(["solve", "0.8", "0.1", "--opensim", "gait2392"]) != 0
    assert "--opensim and --osim are for a --path or --markers file" in capsys.readouterr().err
    assert main(["solve", "--markers", str(DATA / "fukuchi2018_healthy.trc"), "--map", "RHip=hip,RToe=toe",
                 "--out", "x.mot", "--osim", "leg.xml"]) != 0
    assert "must end in .osim" in capsys.readouterr().err
