"""OpenSim models on Pinocchio: an .osim file read without OpenSim into exact, compiled kinematics
(:func:`read_model`), and OpenSim's marker IK on it (:func:`solve_ik`; a setup file run as OpenSim's
InverseKinematicsTool runs it: :func:`run_setup`)."""

from .bodies import Body, Marker
from .functions import Piecewise
from .ik import IKOptions, OsimIKResult, solve_ik
from .joints import Coordinate
from .model import OsimModel, read_model
from .setup import CoordinateTask, IKSetup, IKTasks, MarkerTask, read_setup, read_tasks
from .tool import ToolRun, run_setup

__all__ = ["Body", "Coordinate", "CoordinateTask", "IKOptions", "IKSetup", "IKTasks", "Marker", "MarkerTask",
           "OsimIKResult", "OsimModel", "Piecewise", "ReplayFile", "ToolRun", "read_model", "read_setup", "read_tasks",
           "run_setup", "save_replay_html", "solve_ik"]


def __getattr__(name: str):
    """The replay (it imports the viewer: meshcat, Pinocchio's visualizer) is imported when first asked for."""
    if name in ("save_replay_html", "ReplayFile"):
        from . import replay

        return getattr(replay, name)
    raise AttributeError(f"module 'pinleg.osim' has no attribute {name!r}")
