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
