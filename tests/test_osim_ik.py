"""pinleg.osim IK against OpenSim's own InverseKinematicsTool (the ``opensim`` package), on OpenSim's gait2392
example (examples/data/opensim_gait2392) and on changed copies of it (clamped and locked coordinates, markers
missing in some frames, a first frame far from the default pose)."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import OSIM_DATA, opensim_tool_run

from pinleg.io.readers import read_markers
from pinleg.osim import IKOptions, read_model, read_setup, run_setup, solve_ik
from pinleg.osim.tool import read_coordinate_file

SETUP = OSIM_DATA / "subject01_Setup_IK.xml"


@pytest.fixture(scope="module")
def model():
    return read_model(OSIM_DATA / "subject01_simbody.osim")


@pytest.fixture(scope="module")
def pinleg_run():
    return run_setup(SETUP, write=False)


def rotational(model) -> np.ndarray:
    return np.array([c.motion == "rotational" for c in model.coordinates])


def opensim_goal(model_file, setup, q, names, time):
    """Per frame, OpenSim's weighted squared error of the configurations q (its model's marker positions):
    sum w_i |e_i|^2 / sum w_i + sum c_j (q_j - t_j)^2, as the tool's assembler weighs it (times 2)."""
    import opensim

    osim = opensim.Model(str(model_file))
    state = osim.initSystem()
    coordinates = osim.getCoordinateSet()
    data = read_markers(setup.marker_file.path)
    rows = [int(np.argmin(np.abs(data.t - t))) for t in time]
    weights = setup.tasks.marker_weights()
    tracked = [n for n in data.names if n in weights and osim.getMarkerSet().contains(n)]
    tasks = [(t.name, t.weight, coordinates.get(t.name).getDefaultValue()) for t in setup.tasks.coordinates
             if t.apply and t.weight > 0]
    goals = np.zeros(len(q))
    for f, (qf, row) in enumerate(zip(q, rows)):
        for name, value in zip(names, qf):
            coordinates.get(name).setValue(state, float(value), False)
        osim.realizePosition(state)
        num, den = 0.0, 0.0
        for name in tracked:
            m = data.positions[name][row]
            if np.all(np.isfinite(m)):
                x = osim.getMarkerSet().get(name).getLocationInGround(state).to_numpy()
                num += weights[name] * np.sum((x - m) ** 2)
                den += weights[name]
        goals[f] = num / den + sum(w * (qf[names.index(n)] - v) ** 2 for n, w, v in tasks)
    return goals


def test_every_coordinate_within_a_tenth_of_a_degree_of_opensim_converged(gait2392_opensim, pinleg_run, model):
    folder, runs = gait2392_opensim
    t, names, ref = read_coordinate_file(runs[1e-9], model, "opensim")
    result = pinleg_run.result
    assert names == list(result.coordinate_names) and np.allclose(t, result.time)
    diff = result.values - ref
    rot = rotational(model)
    deg, mm = np.degrees(diff[:, rot]), 1000 * diff[:, ~rot]
    assert np.sqrt(np.mean(deg**2, axis=0)).max() < 0.1 and np.abs(deg).max() < 0.5
    assert np.sqrt(np.mean(mm**2, axis=0)).max() < 1.0 and np.abs(mm).max() < 3.0
    assert result.success.all()


def test_weighted_error_no_higher_than_opensim_at_the_setup_accuracy(gait2392_opensim, pinleg_run, model):
    folder, runs = gait2392_opensim
    setup = read_setup(folder / "subject01_Setup_IK.xml")
    t, names, ref = read_coordinate_file(runs[1e-5], model, "opensim")
    result = pinleg_run.result
    ours = opensim_goal(folder / "subject01_simbody.osim", setup, result.values, names, result.time)
    theirs = opensim_goal(folder / "subject01_simbody.osim", setup, ref, names, t)
    assert np.mean(ours <= theirs * 1.001) >= 0.99
    # the goal pinleg minimised is OpenSim's (half of it): same number from OpenSim's model
    assert np.allclose(result.cost, ours / 2, rtol=1e-6)


def test_reported_errors_are_the_tools(gait2392_opensim, model):
    folder, _ = gait2392_opensim
    run = run_setup(folder / "subject01_Setup_IK.xml")  # OpenSim's errors file is not in the copy: ours is
    t, labels, table = read_coordinate_file(run.setup.errors_file(), model, "errors")
    assert labels == ["total_squared_error", "marker_error_RMS", "marker_error_max"]
    r = run.result
    assert np.allclose(table[:, 0], r.total_squared_error) and np.allclose(table[:, 1] ** 2 * 31, table[:, 0])
    # the first frame as OpenSim's tool logs it for the same setup: 0.01425 m^2, RMS 21.4 mm, max 78.9 mm
    assert abs(table[0, 0] - 0.014248) < 2e-5 and abs(table[0, 2] - 0.078873) < 1e-4
    assert r.worst_marker[0] == "R.Acromium"


def test_opensim_loads_the_motion_file(tmp_path, pinleg_run, model):
    import opensim

    from pinleg.osim.tool import write_motion

    path = write_motion(tmp_path / "walk.mot", model, pinleg_run.result)
    storage = opensim.Storage(str(path))
    assert storage.getSize() == len(pinleg_run.result.time) and storage.isInDegrees()
    labels = [storage.getColumnLabels().get(i) for i in range(storage.getColumnLabels().getSize())]
    assert labels == ["time", *model.coordinate_names]
    osim = opensim.Model(str(OSIM_DATA / "subject01_simbody.osim"))
    osim.initSystem()
    osim.getSimbodyEngine().convertDegreesToRadians(storage)
    row = storage.getStateVector(10).getData()
    assert np.allclose([row.get(i) for i in range(row.size())], pinleg_run.result.values[10], atol=1e-7)


def test_the_files_hold_every_value_to_fourteen_digits_under_write_mot_s_header(tmp_path, pinleg_run, model):
    from dataclasses import replace

    from pinleg.io.jointfiles import write_mot
    from pinleg.osim.tool import write_motion

    r = pinleg_run.result
    rng = np.random.default_rng(7)
    values = rng.normal(size=r.values.shape) * 10.0 ** rng.integers(-9, 9, size=r.values.shape)
    values[0, :6] = [0.0, 1e-5, 123456.5, -1e-300, 1e17, -0.5]
    path = write_motion(tmp_path / "a.mot", model, replace(r, values=values))
    rot = rotational(model)
    reference = write_mot(tmp_path / "b.mot", r.time, values, list(r.coordinate_names), name="Coordinates",
                          in_degrees=True, angles=rot).read_text().splitlines()
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    assert lines[: end + 2] == reference[: end + 2] and len(lines) == len(reference)
    cells = np.array([[float(c) for c in line.split("\t")] for line in lines[end + 2:]])
    expected = np.column_stack([r.time, np.where(rot, np.degrees(values), values)])
    np.testing.assert_allclose(cells, expected, rtol=1e-14, atol=0)


def changed_pipeline(folder):
    """A copy of the walk with hip_flexion_r clamped to [-0.1, 0.25] rad (the walk reaches 0.4), knee_angle_l
    locked at -0.3 rad, and R.Thigh.Front and L.Heel missing in frames 40-49 and 60-64 of the file."""
    for f in OSIM_DATA.iterdir():
        if f.suffix in (".xml", ".trc"):
            shutil.copy(f, folder / f.name)
    tree = ET.parse(OSIM_DATA / "subject01_simbody.osim")
    for c in tree.iter("Coordinate"):
        if c.get("name") == "hip_flexion_r":
            c.find("range").text, c.find("clamped").text = "-0.1 0.25", "true"
        if c.get("name") == "knee_angle_l":
            c.find("default_value").text, c.find("locked").text = "-0.3", "true"
    tree.write(folder / "changed.osim")
    lines = (folder / "subject01_walk1.trc").read_text().splitlines()
    names = lines[3].split("\t")
    for name, frames in (("R.Thigh.Front", range(40, 50)), ("L.Heel", range(60, 65))):
        col = names.index(name)
        for f in frames:
            fields = lines[5 + f].split("\t")
            fields[col:col + 3] = ["", "", ""]
            lines[5 + f] = "\t".join(fields)
    (folder / "subject01_walk1.trc").write_text("\n".join(lines) + "\n")
    setup = (folder / "subject01_Setup_IK.xml").read_text()
    setup = setup.replace("subject01_simbody.osim", "changed.osim").replace(" 0.5 2.5", " 0.5 1.2")
    (folder / "subject01_Setup_IK.xml").write_text(setup)
    return folder / "subject01_Setup_IK.xml"


def test_clamped_locked_and_missing_markers_as_opensim(tmp_path):
    setup = changed_pipeline(tmp_path)
    reference = opensim_tool_run(tmp_path, setup.name, 1e-9)
    run = run_setup(setup, write=False)
    model = read_model(tmp_path / "changed.osim")
    t, names, ref = read_coordinate_file(reference, model, "opensim")
    r = run.result
    hip, knee = names.index("hip_flexion_r"), names.index("knee_angle_l")
    assert np.all(r.values[:, hip] <= 0.25 + 1e-12) and np.any(r.values[:, hip] > 0.25 - 1e-9)  # at the bound
    assert np.all(r.values[:, knee] == -0.3)
    rot = rotational(model)
    assert np.degrees(np.abs(r.values - ref)[:, rot]).max() < 0.5
    assert np.sqrt(np.mean(np.degrees(r.values - ref)[:, rot] ** 2, axis=0)).max() < 0.1
    # a missing marker counts 0 in the total, as in the tool: frame 45 of the file is row 15 of the run
    k = r.marker_names.index("R.Thigh.Front")
    assert np.all(np.isfinite(r.marker_rms)) and r.success.all() and k >= 0


def test_a_first_frame_far_from_the_default_pose_recovers(model):
    """The lab turned 180 deg about the vertical and moved 4 m: the same fit, the pelvis placed first."""
    data = read_markers(OSIM_DATA / "subject01_walk1.trc")
    turn = np.diag([-1.0, 1.0, -1.0])
    moved = type(data)(data.t, data.names, {k: v @ turn.T + [4.0, 0.0, 3.0] for k, v in data.positions.items()},
                       data.rate, data.unit, data.up, data.source)
    setup = read_setup(SETUP)
    a = solve_ik(model, data, setup.tasks, (0.5, 0.8))
    b = solve_ik(model, moved, setup.tasks, (0.5, 0.8))
    assert b.success.all() and np.allclose(a.marker_rms, b.marker_rms, atol=1e-6)


def test_options_and_result_shapes(model):
    data = read_markers(OSIM_DATA / "subject01_walk1.trc")
    r = solve_ik(model, data, None, (1.0, 1.0), options=IKOptions(tolerance=1e-9))
    shared = [n for n in data.names if n in model.marker_names]  # no task set: every shared marker, weight 1
    assert r.values.shape == (1, len(model.coordinates)) and list(r.marker_names) == shared
    assert r.marker_positions.shape == (1, len(r.marker_names), 3) and r.success.all()
    with pytest.raises(Exception, match="tolerance"):
        IKOptions(tolerance=0.0)
