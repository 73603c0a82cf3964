"""Shared fixtures: the reference leg and the sagittal chain of example-robot-data's human model."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import pytest

import pinleg

HUMAN_JOINTS = ["left_hip_Z", "left_knee_Z", "left_ankle_Z"]
#: A non-planar chain of the same model: the hip's three axes, the knee and the ankle (3-D targets).
HUMAN_JOINTS_3D = ["left_hip_Z", "left_hip_X", "left_hip_Y", "left_knee_Z", "left_ankle_Z"]
#: The toe in the left_foot frame (m), as Leg.human puts it.
HUMAN_TOE_OFFSET = (0.207, -0.077, 0.0)


def human_urdf_path() -> Path:
    """example-robot-data's human.urdf, found through the installed distribution's file list."""
    dist = metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).endswith("human_description/robots/human.urdf"):
            return Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError("example-robot-data has no human_description/robots/human.urdf")


@pytest.fixture(scope="session")
def leg() -> pinleg.Leg:
    return pinleg.Leg.from_urdf()


@pytest.fixture(scope="session")
def human_leg() -> pinleg.Leg:
    """The sagittal chain with its tip at the toe (``Leg.human``): ``left_foot`` sits on the ankle's axis."""
    return pinleg.Leg.human(side="left")


@pytest.fixture(scope="session")
def human_leg_3d() -> pinleg.Leg:
    return pinleg.Leg.from_urdf(human_urdf_path(), tip="left_foot", joints=HUMAN_JOINTS_3D,
                                tip_offset=HUMAN_TOE_OFFSET, tip_name="left_toe")


# ---------------------------------------------------------------------------------------------------- OpenSim IK
OSIM_DATA = Path(__file__).resolve().parents[1] / "examples" / "data" / "opensim_gait2392"


def opensim_tool_run(folder: Path, setup_name: str, accuracy: float | None = None, end: float | None = None,
                     model_name: str | None = None) -> Path:
    """Run OpenSim's InverseKinematicsTool on ``folder/setup_name`` (accuracy and end time changed when given,
    the model replaced by ``model_name``); returns the .mot it wrote (``opensim_<accuracy>.mot`` in folder)."""
    import contextlib
    import io
    import os

    import opensim

    opensim.Logger.removeFileSink()
    opensim.Logger.setLevelString("error")
    tool = opensim.InverseKinematicsTool(str(folder / setup_name))
    if accuracy is not None:
        tool.set_accuracy(accuracy)
    if end is not None:
        tool.setEndTime(end)
    tool.set_model_file(str(folder / (model_name or tool.get_model_file().strip())))
    out = folder / f"opensim_{tool.get_accuracy():g}.mot"
    tool.set_output_motion_file(str(out))
    tool.set_report_errors(False)
    here = os.getcwd()
    try:
        os.chdir(folder)
        with contextlib.redirect_stdout(io.StringIO()):
            tool.run()
    finally:
        os.chdir(here)
    return out


@pytest.fixture(scope="session")
def gait2392_opensim(tmp_path_factory):
    """OpenSim's tool on the gait2392 walk, in a copy of its folder: (folder, {accuracy: .mot}) at the setup's
    own accuracy (1e-5) and converged (1e-9). Run once per test session."""
    import shutil

    folder = tmp_path_factory.mktemp("gait2392_opensim")
    for f in OSIM_DATA.iterdir():
        if f.suffix in (".xml", ".osim", ".trc"):
            shutil.copy(f, folder / f.name)
    runs = {acc: opensim_tool_run(folder, "subject01_Setup_IK.xml", acc) for acc in (1e-5, 1e-9)}
    return folder, runs
