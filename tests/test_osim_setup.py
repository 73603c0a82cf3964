"""pinleg.osim.setup: OpenSim InverseKinematicsTool setups and IKTaskSet files read as OpenSim reads them."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from pinleg.errors import DataError
from pinleg.osim import read_setup, read_tasks

DATA = Path(__file__).resolve().parents[1] / "examples" / "data" / "opensim_gait2392"
SETUP = DATA / "subject01_Setup_IK.xml"


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def tool(body: str, version: str = "40000", name: str = ' name="trial"') -> str:
    return (f'<?xml version="1.0" encoding="UTF-8" ?>\n<OpenSimDocument Version="{version}">\n'
            f"<InverseKinematicsTool{name}>{body}</InverseKinematicsTool>\n</OpenSimDocument>\n")


def test_gait2392_setup_reads_its_values_and_tasks():
    setup = read_setup(SETUP)
    assert setup.name == "subject01" and setup.version == 30000
    assert setup.model_file.path == DATA / "subject01_simbody.osim"
    assert setup.marker_file.written == "subject01_walk1.trc"
    assert setup.coordinate_file is None  # <coordinate_file></coordinate_file>
    assert setup.time_range == (0.5, 2.5) and setup.accuracy == 1e-5 and setup.constraint_weight == 20
    assert setup.report_errors and not setup.report_marker_locations
    assert setup.output_motion_file.path == DATA / "subject01_walk1_ik.mot"
    assert setup.errors_file() == DATA / "subject01_ik_marker_errors.sto"
    weights = setup.tasks.marker_weights()
    assert len(weights) == 31 and weights["R.ASIS"] == 10 and weights["Top.Head"] == 0.1
    assert [(t.name, t.weight, t.value_type) for t in setup.tasks.coordinates][0] == \
        ("subtalar_angle_r", 1000, "default_value")


def test_paths_are_the_setup_folder_s_whatever_the_working_directory(tmp_path):
    here = os.getcwd()
    try:
        os.chdir(tmp_path)
        setup = read_setup(os.path.relpath(SETUP, tmp_path))
    finally:
        os.chdir(here)
    assert setup.model_file.path == DATA / "subject01_simbody.osim"
    assert setup.results_directory.path == DATA


def test_values_are_trimmed_unassigned_is_no_file_and_defaults_are_the_tool_s(tmp_path):
    path = write(tmp_path / "s.xml", tool(
        "<model_file> ../m.osim </model_file><marker_file>\n t.trc\t</marker_file>"
        "<coordinate_file>Unassigned</coordinate_file><output_motion_file> out/x.mot </output_motion_file>"
        "<results_directory></results_directory><constraint_weight>Inf</constraint_weight>"
        "<IKTaskSet><objects><IKMarkerTask name=\"A\"><apply> true </apply><weight>   20.0 </weight></IKMarkerTask>"
        "<IKMarkerTask name=\"B\"><apply>false</apply><weight>5</weight></IKMarkerTask>"
        "<IKMarkerTask name=\"C\"/><IKCoordinateTask name=\"knee\"><value_type>manual_value</value_type>"
        "<value>0.25</value><weight>3</weight></IKCoordinateTask></objects></IKTaskSet>", version="30000"))
    setup = read_setup(path)
    assert setup.model_file.path == (tmp_path / ".." / "m.osim").resolve()
    assert setup.marker_file.written == "t.trc" and setup.coordinate_file is None
    assert setup.output_motion_file.path == tmp_path / "out" / "x.mot"
    assert setup.results_directory.path == tmp_path
    assert setup.time_range == (-math.inf, math.inf) and setup.accuracy == 1e-5
    assert setup.constraint_weight == math.inf and setup.report_errors and not setup.report_marker_locations
    assert setup.tasks.marker_weights() == {"A": 20.0, "C": 0.0}  # B not applied; no <weight>: OpenSim's 0
    knee = setup.tasks.coordinates[0]
    assert (knee.value_type, knee.value, knee.weight, knee.apply) == ("manual_value", 0.25, 3.0, True)


def test_no_marker_task_means_every_marker():
    assert read_tasks_from_text("<IKTaskSet><objects/></IKTaskSet>").marker_weights() is None


def read_tasks_from_text(text: str):
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        return read_tasks(write(Path(folder) / "t.xml", text))


def test_task_set_file_is_read_relative_to_the_setup(tmp_path):
    (tmp_path / "tasks").mkdir()
    write(tmp_path / "tasks" / "ik_tasks.xml", "  \n\t <?xml version=\"1.0\"?>\n<IKTaskSet name=\"x\"><objects>"
          "<IKMarkerTask name=\"RASI\"><weight>7</weight></IKMarkerTask></objects></IKTaskSet>")
    setup = read_setup(write(tmp_path / "s.xml", tool('<IKTaskSet file="tasks/ik_tasks.xml"/>')))
    assert setup.tasks.marker_weights() == {"RASI": 7.0}  # white space before the declaration, as OpenSim reads


@pytest.mark.parametrize("body, words", [
    ("<time_range>0.5</time_range>", "two numbers"),
    ("<time_range>2 1</time_range>", "later end"),
    ("<accuracy>fast</accuracy>", "accuracy must be a number"),
    ("<report_errors>yes please</report_errors>", "true or false"),
    ("<IKTaskSet><objects><IKCoordinateTask name=\"k\"><value_type>fromfile</value_type></IKCoordinateTask>"
     "</objects></IKTaskSet>", "value_type"),
    ("<IKTaskSet><objects><IKMarkerTask name=\"A\"><weight>-1</weight></IKMarkerTask></objects></IKTaskSet>",
     ">= 0"),
])
def test_bad_values_are_one_line_errors_naming_the_file(tmp_path, body, words):
    path = write(tmp_path / "bad.xml", tool(body))
    with pytest.raises(DataError, match=words) as info:
        read_setup(path)
    assert "bad.xml" in str(info.value) and "\n" not in str(info.value)


def test_malformed_xml_missing_files_and_other_documents(tmp_path):
    with pytest.raises(DataError, match="malformed XML"):
        read_setup(write(tmp_path / "m.xml", "<OpenSimDocument><InverseKinematicsTool>"))
    with pytest.raises(DataError, match="file not found"):
        read_setup(tmp_path / "none.xml")
    with pytest.raises(DataError, match="not an InverseKinematicsTool setup"):
        read_setup(write(tmp_path / "scale.xml", "<OpenSimDocument><ScaleTool/></OpenSimDocument>"))
    with pytest.raises(DataError, match="missing_tasks.xml"):
        read_setup(write(tmp_path / "s.xml", tool('<IKTaskSet file="missing_tasks.xml"/>')))


def test_opensim_2_setups_with_the_misspelt_tool_tag_read_as_opensim_reads_them(tmp_path):
    """OpenSim's own test setups of Version 20302 spell the tool InverseKinemtaticsTool; OpenSim runs them."""
    import opensim

    body = "<model_file> m.osim </model_file><accuracy>1e-4</accuracy><time_range> 0.4 1.6 </time_range>"
    text = tool(body, version="20302").replace("InverseKinematicsTool", "InverseKinemtaticsTool")
    setup = read_setup(write(tmp_path / "old.xml", text))
    assert setup.name == "trial" and setup.model_file.written == "m.osim" and setup.time_range == (0.4, 1.6)
    theirs = opensim.InverseKinematicsTool(str(tmp_path / "old.xml"))
    assert theirs.get_model_file() == "m.osim" and theirs.get_accuracy() == setup.accuracy == 1e-4


def test_from_file_targets_are_opensim_s_quintic_spline_of_the_coordinate_file():
    """A from_file task's target at any time, between the file's rows and outside them, is the value of
    OpenSim's GCVSplineSet(5, file) (the tool's interpolant): a natural quintic, not scipy's not-a-knot one."""
    import numpy as np
    import opensim

    from pinleg.osim import CoordinateTask, IKTasks, read_model
    from pinleg.osim.ik import coordinate_targets

    model = read_model(DATA / "subject01_simbody.osim")
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 1.0, 8))])
    values = rng.normal(size=(len(t), 2))
    names = ["knee_angle_r", "hip_flexion_l"]
    storage = opensim.Storage()
    labels = opensim.ArrayStr()
    for label in ["time", *names]:
        labels.append(label)
    storage.setColumnLabels(labels)
    for k, tk in enumerate(t):
        storage.append(float(tk), opensim.Vector(list(values[k])))
    splines = opensim.GCVSplineSet(5, storage)
    times = np.linspace(-0.1, 1.1, 37)
    expected = np.array([[splines.get(j).calcValue(opensim.Vector(1, float(x))) for j in range(2)] for x in times])
    tasks = IKTasks(coordinates=tuple(CoordinateTask(n, 1.0, True, "from_file") for n in names))
    index, weights, targets = coordinate_targets(model, tasks, times, (t, names, values))
    assert index == [model.coordinate_names.index(n) for n in names] and weights.tolist() == [1.0, 1.0]
    np.testing.assert_allclose(targets, expected, rtol=0, atol=1e-10)
    for bad_t, words in ((t[:5], "needs at least 6"), (np.r_[t[:4], t[3], t[5:]], "increase strictly")):
        with pytest.raises(DataError, match=words):
            coordinate_targets(model, tasks, times, (bad_t, names, values[: len(bad_t)]))
