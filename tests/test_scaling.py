"""scale_leg: segment lengths and the heel from markers (OpenSim's scaling step), the errors of bad markers, the
``--scale`` option of ``pinleg solve``, and the marker residual it removes on the recorded trials."""

from pathlib import Path

import numpy as np
import pytest

import pinleg
from pinleg import TargetError
from pinleg.app.cli import main
from pinleg.io.jointfiles import read_mot
from pinleg.io.lab import markers_to_r0
from pinleg.io.readers import read_trc
from pinleg.model import anthropometry as anth

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
TRIALS = ("fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke")
MAP = {"RKnee": "knee", "RAnkle": "ankle", "RHeel": "heel", "RToe": "toe"}
FRAMES = ("hip", "knee", "ankle", "heel", "toe")
#: the subject of the synthetic trials: other lengths than the reference leg's, a heel below the foot axis
LENGTHS = {"thigh": 0.405, "shank": 0.392, "foot": 0.142}
HEEL = (-0.041, -0.035)


@pytest.fixture(scope="module")
def subject():
    return pinleg.Leg.from_urdf(anth.build_leg_urdf(1.62, 60.0, lengths=LENGTHS, heel=HEEL))


def synthetic(leg, n=120, noise=0.002, seed=0):
    """Markers on the leg's frames at n random postures (seeded), with Gaussian noise of ``noise`` m."""
    q = leg.random_configurations(n, seed=seed)
    rng = np.random.default_rng(seed + 1)
    pos = leg.frame_positions(list(FRAMES), q)  # (N, M, 3)
    plane = list(leg.plane)
    return {name: pos[:, i][:, plane] + rng.normal(0.0, noise, (n, 2)) for i, name in enumerate(FRAMES)}


def recorded(trial):
    data = read_trc(DATA / f"{trial}.trc")
    r0 = markers_to_r0(data, "RHip", list(MAP), heel="RHeel", toe="RToe")
    return {"hip": np.zeros((len(data.t), 2)), **{MAP[k]: v for k, v in r0.positions.items()}}


def test_known_lengths_and_heel_come_back_from_noisy_markers(subject):
    scaled = pinleg.scale_leg(synthetic(subject), mass_kg=60.0)
    for name, length in LENGTHS.items():
        assert scaled.lengths[name] == pytest.approx(length, abs=1e-3), name
        assert scaled.source[name].startswith("markers")
    np.testing.assert_allclose(scaled.heel, HEEL, atol=1.5e-3)
    assert scaled.height_m == pytest.approx((LENGTHS["thigh"] + LENGTHS["shank"]) / (0.245 + 0.246), abs=5e-3)
    # the scaled leg puts its frames where the subject's are, posture for posture (the heel below the foot axis)
    q = subject.random_configurations(20, seed=5)
    np.testing.assert_allclose(scaled.leg.frame_positions(list(FRAMES), q)[..., :2],
                               subject.frame_positions(list(FRAMES), q)[..., :2], atol=4e-3)
    ref = pinleg.Leg.from_urdf()
    assert np.abs(ref.frame_positions(["toe"], q) - subject.frame_positions(["toe"], q)).max() > 0.05
    # masses: Winter's fractions of the subject's mass; factors: against the reference leg
    assert scaled.leg.total_mass == pytest.approx(0.161 * 60.0)
    assert scaled.factors["foot"] == pytest.approx(scaled.lengths["foot"] / 0.266)
    assert "thigh 405" in scaled.summary() and "60 kg" in scaled.summary()


def test_marker_ik_on_the_scaled_leg_recovers_the_postures(subject):
    markers = synthetic(subject, n=60, noise=0.001, seed=2)
    scaled = pinleg.scale_leg(markers)
    on_scaled = pinleg.solve_markers(scaled.leg, markers)
    on_reference = pinleg.solve_markers(pinleg.Leg.from_urdf(), markers)
    assert on_scaled.success.all()
    assert on_scaled.rmse < 0.003 < 0.03 < on_reference.rmse


def test_a_segment_without_markers_takes_winters_length_for_the_height(subject):
    markers = {k: v for k, v in synthetic(subject).items() if k not in ("heel", "toe")}
    with pytest.raises(TargetError, match=r"the foot needs markers on ankle and toe \(missing: toe\).*height_m"):
        pinleg.scale_leg(markers)
    scaled = pinleg.scale_leg(markers, height_m=1.62)
    assert scaled.lengths["foot"] == pytest.approx(0.152 * 1.62)
    assert scaled.source["foot"] == "Winter's table, height 1.620 m"
    assert scaled.lengths["shank"] == pytest.approx(LENGTHS["shank"], abs=1e-3) and scaled.heel is None
    # no hip marker: R0's origin is the hip
    no_hip = {k: v for k, v in synthetic(subject).items() if k != "hip"}
    assert pinleg.scale_leg(no_hip).lengths["thigh"] == pytest.approx(LENGTHS["thigh"], abs=1e-3)


def test_swapped_markers_in_some_frames_are_refused(subject):
    markers = synthetic(subject)
    knee, ankle = markers["knee"].copy(), markers["ankle"].copy()
    markers["knee"][::3], markers["ankle"][::3] = ankle[::3], knee[::3]  # swapped in a third of the frames
    with pytest.raises(TargetError, match=r"the thigh \(hip-knee markers\) varies .* mislabelled or swapped"):
        pinleg.scale_leg(markers)
    heel = synthetic(subject)
    heel["heel"][::3] = heel["toe"][::3]
    with pytest.raises(TargetError, match="heel marker's distance from the ankle varies"):
        pinleg.scale_leg(heel)


def test_millimetres_and_wrong_frames_are_refused(subject):
    markers = synthetic(subject)
    with pytest.raises(TargetError, match=r"the thigh .* is 405.* m .*are they in millimetres"):
        pinleg.scale_leg({k: 1000 * v for k, v in markers.items()})
    wrong = {"hip": markers["hip"], "knee": markers["ankle"], "ankle": markers["toe"]}  # shifted by one frame
    with pytest.raises(TargetError, match=r"the thigh .* outside a human thigh's 0.15-0.6 m: are the markers on"):
        pinleg.scale_leg(wrong)
    far = dict(markers, heel=markers["ankle"] - [0.0, 0.3])
    with pytest.raises(TargetError, match="heel marker is 0.3 m from the ankle"):
        pinleg.scale_leg(far)


@pytest.mark.parametrize("markers, match", [
    ({}, "non-empty dict"),
    ({"elbow": np.zeros((3, 2))}, r"\['elbow'\] do not scale a segment"),
    ({"knee": np.zeros((2, 30))}, "looks transposed"),
    ({"knee": np.full((3, 2), np.nan)}, "NaN or infinite values at frames"),
    ({"knee": np.ones((3, 2)), "ankle": np.ones((4, 2))}, "same shape"),
    ({"knee": [["a", "b"]]}, "array of numbers"),
])
def test_bad_marker_dicts(markers, match):
    with pytest.raises(TargetError, match=match):
        pinleg.scale_leg(markers)


def test_bad_options(subject):
    markers = synthetic(subject, n=10)
    with pytest.raises(TargetError, match="max_spread must be a number in"):
        pinleg.scale_leg(markers, max_spread=0)
    with pytest.raises(pinleg.ModelError, match="mass_kg must be"):
        pinleg.scale_leg(markers, mass_kg=-1)
    with pytest.raises(TargetError, match="needs the ankle and toe markers"):
        pinleg.scale_leg({"hip": markers["hip"], "heel": markers["heel"]}, height_m=1.7)


def test_build_leg_urdf_refuses_bad_lengths_and_heels():
    for kwargs, match in (({"lengths": {"tibia": 0.4}}, "not in the leg"), ({"lengths": {"foot": 2.0}}, "between"),
                          ({"lengths": [0.4]}, "must map segment names"), ({"heel": (0.1,)}, r"heel must be \(x, y\)"),
                          ({"heel": (0.5, 0.0)}, "within 0.3 m")):
        with pytest.raises(pinleg.ModelError, match=match):
            pinleg.build_leg_urdf(**kwargs)


@pytest.mark.parametrize("trial", TRIALS)
def test_scaling_removes_most_of_the_residual_on_the_recorded_trials(trial):
    markers = recorded(trial)
    scaled = pinleg.scale_leg(markers)
    before = pinleg.solve_markers(pinleg.Leg.from_urdf(), markers)
    after = pinleg.solve_markers(scaled.leg, markers)
    assert before.success.all() and after.success.all()
    assert before.rmse > 0.04 and after.rmse < 0.01 and after.rmse < before.rmse / 5
    assert max(scaled.spread.values()) < 0.1


def test_cli_scale_solves_on_the_scaled_leg_and_writes_it(tmp_path, capsys):
    out, osim = tmp_path / "ik.mot", tmp_path / "leg.osim"
    argv = ["solve", "--markers", str(DATA / "fukuchi2018_healthy.trc"), "--map",
            "RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe", "--out", str(out), "--quiet"]
    assert main(argv + ["--scale", "--mass", "70", "--osim", str(osim)]) == 0
    said = capsys.readouterr().out
    assert "scaled leg from 164 frames: thigh 394" in said and "mass 70 kg" in said
    scaled = pinleg.scale_leg(recorded("fukuchi2018_healthy"), mass_kg=70)
    expected = pinleg.solve_markers(scaled.leg, recorded("fukuchi2018_healthy"))
    _, q, _ = read_mot(out)
    np.testing.assert_allclose(q, expected.q, atol=1e-6)
    assert f"RMSE {expected.rmse:.3e} m" in said
    text = osim.read_text()
    assert repr(float(scaled.leg.model.inertias[3].mass)) in text  # the foot's mass of a 70 kg subject
    assert main(argv) == 0  # without --scale: the reference leg, a larger residual
    assert "scaled leg" not in capsys.readouterr().out


@pytest.mark.parametrize("extra, match", [
    (["--urdf", "x.urdf"], "--urdf does not apply"),
    (["--joints", "hip,knee"], "--joints does not apply"),
])
def test_cli_scale_refuses_a_urdf(tmp_path, capsys, extra, match):
    argv = ["solve", "--markers", str(DATA / "fukuchi2018_healthy.trc"), "--map", "RHip=hip,RToe=toe", "--out",
            str(tmp_path / "a.mot"), "--scale", "--quiet"]
    assert main(argv + extra) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "a.mot").exists()


def test_cli_scale_from_another_trial(tmp_path, capsys):
    """``--scale-from FILE`` (a static trial in practice) scales the leg to that file's markers, mapped alike."""
    base = ["solve", "--markers", str(DATA / "fukuchi2018_healthy.trc"), "--map",
            "RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe", "--quiet"]
    assert main(base + ["--out", str(tmp_path / "self.mot"), "--scale"]) == 0
    own = capsys.readouterr().out
    assert main(base + ["--out", str(tmp_path / "c3d.mot"), "--scale-from", str(DATA / "fukuchi2018_healthy.c3d")]) == 0
    same = capsys.readouterr().out
    assert main(base + ["--out", str(tmp_path / "other.mot"), "--scale-from",
                        str(DATA / "physionet_parkinson.trc")]) == 0
    other = capsys.readouterr().out
    assert "fukuchi2018_healthy.trc: scaled leg from 164 frames: thigh 394.5 mm" in own
    assert "fukuchi2018_healthy.c3d: scaled leg from 164 frames: thigh 394.5 mm" in same  # the same trial as C3D
    assert "physionet_parkinson.trc: scaled leg from 200 frames: thigh 466.7 mm" in other
    _, q_own, _ = read_mot(tmp_path / "self.mot")
    _, q_other, _ = read_mot(tmp_path / "other.mot")
    assert np.degrees(np.abs(q_own - q_other)).max() > 1.0  # another subject's leg gives other angles


def test_cli_scale_needs_markers_and_their_segments(tmp_path, capsys):
    for flag in (["--scale"], ["--scale-from", str(DATA / "physionet_parkinson.trc")]):
        assert main(["solve", "--path", str(DATA / "fukuchi2018_healthy_rtoe.csv"), "--out", str(tmp_path / "a.mot"),
                     *flag]) == 2
        assert "scale the leg to the markers of a --markers trial" in capsys.readouterr().err
    argv = ["solve", "--markers", str(DATA / "fukuchi2018_healthy.trc"), "--map", "RHip=hip,RKnee=knee,RToe=toe",
            "--out", str(tmp_path / "a.mot"), "--scale", "--quiet"]
    assert main(argv) == 2
    assert "the shank needs markers on knee and ankle (missing: ankle)" in capsys.readouterr().err
    assert main(argv + ["--height", "1.66"]) == 0  # Winter's shank and foot for 1.66 m
    assert "height 1.660 m" in capsys.readouterr().out
