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
           "OsimIKResult", "OsimModel", "Piecewise", "ToolRun", "read_model", "read_setup", "read_tasks", "run_setup",
           "solve_ik"]
