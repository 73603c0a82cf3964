"""scripts/check_osim_pipelines.py on OpenSim's gait2392 example pipeline: ``pinleg ik SETUP.xml`` beside
OpenSim 4.6's own InverseKinematicsTool (the ``opensim`` package), every check of the script passing; and a
setup that cannot run failing the script."""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path

import opensim  # noqa: F401  (the oracle: the script runs OpenSim's tool)
from conftest import OSIM_DATA

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "check_osim_pipelines.py"


def check_script():
    spec = importlib.util.spec_from_file_location("check_osim_pipelines", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up
    spec.loader.exec_module(module)
    return module


def test_the_gait2392_pipeline_passes_every_check(tmp_path, capsys):
    data = tmp_path / "opensim_gait2392"
    shutil.copytree(OSIM_DATA, data)
    doc = tmp_path / "page.md"
    doc.write_text("intro\n<!-- BEGIN agreement (written by the script) -->\nold\n<!-- END agreement -->\nend\n")
    assert check_script().main([str(data), "--configurations", "3", "--doc", str(doc), "--region", "agreement"]) == 0
    row = capsys.readouterr().out.strip().splitlines()[-1]
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[0] == "subject01_Setup_IK.xml" and cells[1] == "121", row
    assert cells[3] == "exit 0, .mot written" and cells[10] == "held" and cells[11] == "100.0 %", row
    assert cells[-1] == "agrees", row
    assert (data / "subject01_walk1_ik.mot").stat().st_size > 0
    text = doc.read_text()
    assert text.startswith("intro\n<!-- BEGIN agreement (written by the script) -->\n| setup |") and "old" not in text
    assert text.endswith(f"{row}\n<!-- END agreement -->\nend\n")


def test_a_setup_naming_a_missing_model_fails_the_check(tmp_path, capsys):
    setup = tmp_path / "setup.xml"
    text = (OSIM_DATA / "subject01_Setup_IK.xml").read_text()
    setup.write_text(text.replace("subject01_simbody.osim", "nowhere.osim"))
    assert check_script().main([str(setup)]) == 1
    row = capsys.readouterr().out.strip().splitlines()[-1]
    assert row.startswith("| setup.xml | 0 |") and "FAILS: exit None, no .mot, model" in row
    assert "nowhere.osim: model file not found" in row


def test_other_task_sets_agree_too(tmp_path, capsys):
    """The gait2392 pipeline with other tasks: the task set in its own IKTaskSet file, two from_file tasks on a
    30 Hz coordinate file (frames between its rows) and a manual_value task, over 0.5-1.0 s."""
    import numpy as np

    from pinleg.io.jointfiles import write_mot

    data = tmp_path / "variant"
    shutil.copytree(OSIM_DATA, data)
    t = np.arange(0.4, 1.1, 1 / 30)
    knee, hip = -0.6 + 0.4 * np.sin(2 * np.pi * t), 0.2 * np.cos(2 * np.pi * t)
    write_mot(data / "targets.mot", t, np.column_stack([knee, hip]), ["knee_angle_r", "hip_flexion_l"])
    setup = (data / "subject01_Setup_IK.xml").read_text()
    start, end = setup.index("<IKTaskSet"), setup.index("</IKTaskSet>") + len("</IKTaskSet>")
    extra = (
        '<IKCoordinateTask name="knee_angle_r"><weight>20</weight><value_type>from_file</value_type></IKCoordinateTask>'
        '<IKCoordinateTask name="hip_flexion_l"><weight>5</weight><value_type>from_file</value_type></IKCoordinateTask>'
        '<IKCoordinateTask name="lumbar_bending"><weight>10</weight><value_type>manual_value</value_type>'
        "<value>0.05</value></IKCoordinateTask></objects>"
    )
    tasks = setup[start:end].replace("</objects>", extra, 1)
    (data / "tasks.xml").write_text(
        f'<?xml version="1.0" encoding="UTF-8" ?>\n<OpenSimDocument Version="40000">{tasks}</OpenSimDocument>'
    )
    setup = setup[:start] + '<IKTaskSet file="tasks.xml"/>' + setup[end:]
    setup = setup.replace("<coordinate_file></coordinate_file>", "<coordinate_file> targets.mot </coordinate_file>")
    setup = setup.replace("<time_range> 0.5 2.5</time_range>", "<time_range> 0.5 1.0</time_range>")
    (data / "subject01_Setup_IK.xml").write_text(setup)
    assert "targets.mot" in setup and "0.5 1.0" in setup
    assert check_script().main([str(data), "--configurations", "2"]) == 0
    row = capsys.readouterr().out.strip().splitlines()[-1]
    assert "| 31 |" in row and row.endswith("| agrees |"), row
