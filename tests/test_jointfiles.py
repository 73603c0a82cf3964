"""CSV and OpenSim .mot joint files: exact format, round trips, errors, file names, the gait2392 mapping."""

import numpy as np
import pytest

from pinleg import ConfigurationError
from pinleg.io.jointfiles import (
    OPENSIM_MODELS,
    read_csv,
    read_mot,
    safe_name,
    to_gait2392,
    to_opensim,
    write_csv,
    write_mot,
)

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


# ---------------------------------------------------------------------------------------------------- OpenSim
def opensim_table(path):
    """Labels, inDegrees and values of a .mot as OpenSim itself reads it."""
    import opensim

    table = opensim.TimeSeriesTable(str(path))
    return (list(table.getColumnLabels()), table.getTableMetaDataAsString("inDegrees"),
            np.array(table.getIndependentColumn()), table.getMatrix().to_numpy())


def test_write_mot_with_the_wrong_number_of_names_says_the_names_are_wrong(tmp_path, motion):
    t, q = motion
    with pytest.raises(ConfigurationError, match="names are wrong: 2 names .* 3 columns"):
        write_mot(tmp_path / "x.mot", t, q, ["hip", "knee"])
    with pytest.raises(ConfigurationError, match="names are wrong"):
        write_csv(tmp_path / "x.csv", t, q, ["hip", "knee", "ankle", "toe"])
    with pytest.raises(ConfigurationError, match="list of column names"):
        write_mot(tmp_path / "x.mot", t, q[:, :1], "hip")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("in_degrees", [True, False])
def test_opensim_reads_pinleg_mot(tmp_path, motion, in_degrees):
    t, q = motion
    path = write_mot(tmp_path / "a.mot", t, q, NAMES, in_degrees=in_degrees)
    labels, flag, time, values = opensim_table(path)
    assert labels == NAMES and flag == ("yes" if in_degrees else "no")
    np.testing.assert_allclose(time, t, atol=1e-12)
    np.testing.assert_allclose(values, np.degrees(q) if in_degrees else q, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", ["gait2392", "rajagopal2016"])
def test_opensim_reads_mapped_mot(tmp_path, motion, model):
    t, _ = motion
    q = np.column_stack([np.linspace(-0.2, 1.5, len(t)), np.linspace(0.0, 1.9, len(t)), np.linspace(1.0, 2.0, len(t))])
    mapped = to_opensim(q, NAMES, model)
    path = write_mot(tmp_path / f"{model}.mot", t, mapped.values, mapped.names)
    labels, flag, _, values = opensim_table(path)
    assert labels == ["hip_flexion_r", "knee_angle_r", "ankle_angle_r"] and flag == "yes"
    np.testing.assert_allclose(values, np.degrees(mapped.values), atol=1e-10)
    knee = np.degrees(values[:, 1])
    assert (knee <= 1e-9).all() if model == "gait2392" else (knee >= -1e-9).all()


def test_opensim_reads_every_mot_of_reproduce(tmp_path):
    from pinleg.app import reproduce

    out = tmp_path / "run"
    reproduce.run(out, samples=12, methods=["analytical"], repeats=1, progress=False, workspace_samples=100,
                  animations=False)
    mots = sorted((out / "joints").glob("*.mot"))
    assert [p.stem for p in mots] == ["analytical"]
    for p in mots:
        labels, flag, time, values = opensim_table(p)
        t, q, names = read_mot(p)
        assert labels == names == ["hip", "knee", "ankle"] and flag == "yes" and values.shape == (12, 3)
        np.testing.assert_allclose(values, np.degrees(q), atol=1e-10)
        np.testing.assert_allclose(time, t, atol=1e-12)


def test_mappings_have_each_models_signs_and_ranges():
    q = np.array([[0.5, 1.0, np.pi / 2 + 0.2]])
    g, r = to_opensim(q, NAMES, "gait2392"), to_opensim(q, NAMES, "rajagopal2016")
    np.testing.assert_allclose(g.values, [[0.5, -1.0, 0.2]])
    np.testing.assert_allclose(r.values, [[0.5, 1.0, 0.2]])
    assert g.outside == {} and r.outside == {}
    gait, raja = OPENSIM_MODELS["gait2392"], OPENSIM_MODELS["rajagopal2016"]
    assert np.degrees([gait["knee"].lower, gait["knee"].upper]) == pytest.approx([-120, 10])
    assert np.degrees([raja["knee"].lower, raja["knee"].upper]) == pytest.approx([0, 120], abs=1e-3)
    assert np.degrees([raja["hip"].lower, raja["ankle"].lower, raja["ankle"].upper]) == pytest.approx([-30, -40, 30])


def test_mapping_reports_frames_outside_the_models_range():
    # pinleg's ankle reaches 126 deg (36 deg dorsiflexion): beyond Rajagopal's 30, inside gait2392's 90
    q = np.array([[0.3, 0.5, np.radians(100)], [0.3, 0.5, np.radians(124)], [-0.34, 2.0, np.radians(125)]])
    assert to_opensim(q, NAMES, "gait2392").outside == {}
    out = to_opensim(q, NAMES, "rajagopal2016").outside
    assert list(out) == ["ankle_angle_r"] and out["ankle_angle_r"].tolist() == [1, 2]


def test_paper_path_of_the_reference_leg_fits_both_models():
    import pinleg

    leg = pinleg.Leg.from_urdf()
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory(51).position, method="analytical")
    for model in OPENSIM_MODELS:
        assert to_opensim(res.q, leg.joint_names, model).outside == {}


def test_mapping_refuses_unknown_models_and_joints():
    with pytest.raises(ConfigurationError, match="unknown OpenSim model"):
        to_opensim(np.zeros((1, 3)), NAMES, "gait2354")
    with pytest.raises(ConfigurationError, match="no rajagopal2016 coordinate"):
        to_opensim(np.zeros((1, 3)), ["a", "b", "c"], "rajagopal2016")
    with pytest.raises(ConfigurationError, match=r"shape \(N, 3\)"):
        to_opensim(np.zeros((1, 2)), NAMES)


def test_opensim_reads_the_mot_files_of_pinleg_solve(tmp_path, capsys):
    from pathlib import Path

    from pinleg.app.cli import main

    data = Path(__file__).resolve().parents[1] / "examples" / "data"
    runs = {"markers": ["--markers", str(data / "fukuchi2018_healthy.trc"),
                        "--map", "RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe"],
            "path": ["--path", str(data / "fukuchi2018_healthy_rtoe.csv")]}
    for name, argv in runs.items():
        out = tmp_path / f"{name}.mot"
        assert main(["solve", *argv, "--out", str(out), "--quiet"]) == 0
        labels, flag, time, values = opensim_table(out)
        t, q, names = read_mot(out)
        assert labels == names == ["hip", "knee", "ankle"] and flag == "yes" and values.shape == (len(t), 3)
        np.testing.assert_allclose(values, np.degrees(q), atol=1e-10)
        np.testing.assert_allclose(time, t, atol=1e-12)
    capsys.readouterr()


def test_mot_angles_converts_only_the_angle_columns(tmp_path, motion):
    t, q = motion
    path = write_mot(tmp_path / "mixed.mot", t, q, ["tilt", "tx", "knee"], angles=[True, False, True])
    first = [float(v) for v in path.read_text().splitlines()[7].split("\t")]
    assert np.allclose(first[1:], [np.degrees(q[0, 0]), q[0, 1], np.degrees(q[0, 2])], rtol=1e-15)
    with pytest.raises(ConfigurationError, match="one flag per column"):
        write_mot(tmp_path / "bad.mot", t, q, NAMES, angles=[True])
    assert not (tmp_path / "bad.mot").exists()
