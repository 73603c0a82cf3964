"""Lab coordinates to R0: the vertical and walking direction from the data, treadmill trials, units."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pinleg.errors import DataError
from pinleg.io.lab import MAX_LEG, markers_to_r0, parse_axis, to_r0
from pinleg.io.readers import read_c3d, read_markers, read_trc

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
LEG = ["RKnee", "RAnkle", "RHeel", "RToe"]


def _treadmill(data):
    """The same trial with the hip's mean forward motion subtracted from every marker (a treadmill)."""
    hip = data.marker("RHip")
    velocity = (hip[-1] - hip[0]) / (data.t[-1] - data.t[0])
    velocity[1] = 0.0  # horizontal only (Y up)
    shift = np.outer(data.t - data.t[0], velocity)
    positions = {k: v - shift for k, v in data.positions.items()}
    return dataclasses.replace(data, positions=positions)


@pytest.mark.parametrize("stem,up,forward_axis", [("fukuchi2018_healthy.c3d", [0, 1, 0], 0),
                                                  ("physionet_parkinson.c3d", [0, 1, 0], 0),
                                                  ("vancriekinge2023_stroke.c3d", [0, 0, 1], 0)])
def test_vertical_and_direction_from_the_data(stem, up, forward_axis):
    data = read_c3d(DATA / stem)
    r0 = markers_to_r0(data, hip="RHip", names=LEG)
    np.testing.assert_array_equal(r0.frame.up, up)
    assert r0.frame.up_from == "data" and r0.frame.forward_from == "hip velocity"
    hip = data.marker("RHip")
    assert np.sign(r0.frame.forward[forward_axis]) == np.sign(hip[-1, forward_axis] - hip[0, forward_axis])
    assert abs(r0.frame.forward[forward_axis]) > 0.99 and abs(r0.frame.forward @ r0.frame.up) < 1e-12
    x_knee, x_ankle, x_toe = (r0.positions[n][:, 0] for n in ("RKnee", "RAnkle", "RToe"))
    assert np.all(x_knee > 0.25) and np.all(x_ankle > x_knee)  # below the hip, the ankle below the knee
    # the leg segments keep (nearly) their length in the sagittal plane: the thigh is 0.35-0.5 m
    thigh = np.linalg.norm(r0.positions["RKnee"], axis=1)
    assert 0.3 < thigh.min() and thigh.max() < 0.55
    heel_to_toe = r0.positions["RToe"] - r0.positions["RHeel"]
    assert np.median(heel_to_toe[:, 1]) > 0.1  # the foot points forward in R0: y forward


def test_trc_and_c3d_give_the_same_r0():
    for stem in ("fukuchi2018_healthy", "vancriekinge2023_stroke"):
        a = markers_to_r0(read_trc(DATA / f"{stem}.trc"), hip="LHip", names=["LToe"])
        b = markers_to_r0(read_c3d(DATA / f"{stem}.c3d"), hip="LHip", names=["LToe"])
        np.testing.assert_allclose(a.positions["LToe"], b.positions["LToe"], atol=1e-6)


def test_treadmill_trial_walks_by_its_foot():
    data = read_trc(DATA / "fukuchi2018_healthy.trc")
    overground = markers_to_r0(data, hip="RHip", names=LEG)
    tread = _treadmill(data)
    hip = tread.marker("RHip")
    assert np.linalg.norm((hip[-1] - hip[0])[[0, 2]]) < 1e-9  # the hip does not travel any more
    with pytest.raises(DataError, match="treadmill trial.*heel and toe markers, or the forward direction"):
        markers_to_r0(tread, hip="RHip", names=LEG)
    r0 = markers_to_r0(tread, hip="RHip", names=LEG, heel="RHeel", toe="RToe")
    assert r0.frame.forward_from == "heel to toe"
    angle = np.degrees(np.arccos(np.clip(r0.frame.forward @ overground.frame.forward, -1, 1)))
    assert angle < 7  # 4.8 deg on this trial
    # relative to the hip nothing moved: the toe path differs only by the small turn of the forward axis
    err = np.abs(r0.positions["RToe"] - overground.positions["RToe"]).max()
    assert err < 0.03  # 13 mm on this trial


def test_given_axes():
    data = read_trc(DATA / "physionet_parkinson.trc")
    given = markers_to_r0(data, hip="RHip", names=["RToe"], vertical="y", forward="1,0,0")
    found = markers_to_r0(data, hip="RHip", names=["RToe"])
    assert given.frame.up_from == given.frame.forward_from == "given"
    np.testing.assert_allclose(given.frame.forward, [1, 0, 0])
    assert np.abs(given.positions["RToe"] - found.positions["RToe"]).max() < 0.01  # found forward ~ +x
    backwards = markers_to_r0(data, hip="RHip", names=["RToe"], vertical="y", forward="-x")
    np.testing.assert_allclose(backwards.positions["RToe"][:, 1], -given.positions["RToe"][:, 1])
    with pytest.raises(DataError, match="along the vertical"):
        markers_to_r0(data, hip="RHip", names=["RToe"], vertical="y", forward="-y")
    with pytest.raises(DataError, match="an axis is x, y, z"):
        parse_axis("up")


def test_to_r0_formula():
    from pinleg.io.lab import SagittalFrame

    frame = SagittalFrame(np.array([0.0, 0, 1]), np.array([0.0, -1, 0]), "given", "given")
    hip = np.array([[1.0, 2.0, 1.0]])
    np.testing.assert_allclose(to_r0([[1.0, 1.5, 0.2]], hip, frame), [[0.8, 0.5]])


def test_z_up_trc_warns_and_follows_the_data(tmp_path):
    data = read_c3d(DATA / "vancriekinge2023_stroke.c3d")
    trc_like = dataclasses.replace(data, up="y", source=tmp_path / "zup.trc")
    with pytest.warns(UserWarning, match=r"zup.trc: the file format's vertical is \+y but the data .* \+z"):
        r0 = markers_to_r0(trc_like, hip="RHip", names=["RToe"])
    np.testing.assert_array_equal(r0.frame.up, [0, 0, 1])


def test_millimetres_read_as_metres():
    data = read_markers(DATA / "fukuchi2018_healthy.trc")
    as_m = dataclasses.replace(data, positions={k: v * 1000 for k, v in data.positions.items()}, unit="m")
    with pytest.raises(DataError, match=rf"'RToe' is up to .* m from the hip marker 'RHip', farther than any "
                                        rf"human leg \({MAX_LEG} m\); the file's unit is 'm': are the values in "
                                        r"millimetres\?"):
        markers_to_r0(as_m, hip="RHip", names=["RToe"])
