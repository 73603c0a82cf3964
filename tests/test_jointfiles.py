"""CSV and OpenSim .mot joint files: exact format, round trips, errors, file names, the gait2392 mapping."""

import numpy as np
import pytest

from pinleg import ConfigurationError
from pinleg.jointfiles import read_csv, read_mot, safe_name, to_gait2392, write_csv, write_mot

NAMES = ["hip", "knee", "ankle"]


@pytest.fixture
def motion():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 0.5, 23)
    q = rng.uniform(-0.3, 2.0, size=(23, 3))
    return t, q


def test_csv_round_trip_is_exact(tmp_path, motion):
    t, q = motion
    path = write_csv(tmp_path / "a.csv", t, q, NAMES)
    assert path.read_text().splitlines()[0] == "t,hip,knee,ankle"
    t2, q2, names = read_csv(path)
    assert names == NAMES
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(q2, q)


def test_mot_header_is_opensim_storage_v1(tmp_path, motion):
    t, q = motion
    path = write_mot(tmp_path / "ccd.mot", t, q, NAMES, name="pinleg_ccd")
    lines = path.read_text().splitlines()
    assert lines[:6] == ["pinleg_ccd", "version=1", f"nRows={len(t)}", "nColumns=4", "inDegrees=yes", "endheader"]
    assert lines[6].split("\t") == ["time", *NAMES]
    first = [float(v) for v in lines[7].split("\t")]
    assert first[0] == t[0]
    np.testing.assert_allclose(first[1:], np.degrees(q[0]), rtol=0, atol=1e-12)  # degrees in the file
    assert len(lines) == 7 + len(t)


def test_mot_round_trip_in_radians(tmp_path, motion):
    t, q = motion
    t2, q2, names = read_mot(write_mot(tmp_path / "x.mot", t, q, NAMES))
    assert names == NAMES
    np.testing.assert_allclose(t2, t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(q2, q, rtol=1e-14, atol=1e-14)
    t3, q3, _ = read_mot(write_mot(tmp_path / "r.mot", t, q, NAMES, in_degrees=False))
    np.testing.assert_array_equal(q3, q)


def test_read_mot_of_an_opensim_style_file(tmp_path):
    text = ("Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\n\nUnits are S.I. units (second, meters, "
            "Newtons, ...)\nAngles are in degrees.\n\nendheader\ntime\thip_flexion_r\tknee_angle_r\n"
            "0.00\t 30.0\t-60\n0.01\t 31.5\t-59.5\n")
    (tmp_path / "ik.mot").write_text(text)
    t, q, names = read_mot(tmp_path / "ik.mot")
    assert names == ["hip_flexion_r", "knee_angle_r"]
    np.testing.assert_allclose(t, [0.0, 0.01])
    np.testing.assert_allclose(np.degrees(q), [[30, -60], [31.5, -59.5]])


@pytest.mark.parametrize("text, match", [
    ("no header here\n1 2\n", "endheader"),
    ("x\nnRows=3\nnColumns=2\nendheader\ntime\ta\n0\t1\n", "nRows=3"),
    ("x\nendheader\nframe\ta\n0\t1\n", "time"),
    ("x\nendheader\ntime\ta\n0\tabc\n", "not a number"),
])
def test_read_mot_rejects_bad_files(tmp_path, text, match):
    (tmp_path / "bad.mot").write_text(text)
    with pytest.raises(ConfigurationError, match=match):
        read_mot(tmp_path / "bad.mot")


def test_read_csv_rejects_other_files(tmp_path):
    (tmp_path / "b.csv").write_text("time,hip\n0,1\n")
    with pytest.raises(ConfigurationError, match="header must start with 't'"):
        read_csv(tmp_path / "b.csv")
    (tmp_path / "c.csv").write_text("t,hip\n0,1,2\n")
    with pytest.raises(ConfigurationError, match="rows of 2 values"):
        read_csv(tmp_path / "c.csv")


@pytest.mark.parametrize("t, q, names", [
    (np.zeros(3), np.zeros((3, 2)), NAMES),            # columns do not match names
    (np.zeros(3), np.zeros((4, 3)), NAMES),            # rows do not match
    (np.zeros(2), np.array([[0, np.nan, 0]] * 2), NAMES),
    (np.zeros(2), np.zeros((2, 3)), ["hip", "hip", "ankle"]),
    (np.zeros(2), np.zeros((2, 3)), ["hip", "knee joint", "ankle"]),
])
def test_writers_reject_bad_input_and_write_nothing(tmp_path, t, q, names):
    with pytest.raises(ConfigurationError):
        write_csv(tmp_path / "x.csv", t, q, names)
    with pytest.raises(ConfigurationError):
        write_mot(tmp_path / "x.mot", t, q, names)
    assert list(tmp_path.iterdir()) == []


def test_safe_name_keeps_plus_and_replaces_the_rest():
    assert safe_name("nn+lmdls") == "nn+lmdls"
    assert safe_name("optimization") == "optimization"
    assert safe_name("a/b c:d") == "a_b_c_d"
    assert safe_name("..hidden") == "hidden"
    with pytest.raises(ConfigurationError):
        safe_name("..")


def test_gait2392_mapping_signs_and_offsets():
    q = np.array([[0.5, 1.0, np.pi / 2 + 0.2]])
    out, names = to_gait2392(q, NAMES)
    assert names == ["hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    np.testing.assert_allclose(out, [[0.5, -1.0, 0.2]])
    with pytest.raises(ConfigurationError):
        to_gait2392(q, ["a", "b", "c"])
