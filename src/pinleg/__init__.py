"""pinleg: human lower-limb inverse kinematics on Pinocchio and URDF.

A URDF becomes a :class:`Leg`; a trajectory gives targets; a solver turns targets into joint angles; metrics,
plots and the viewer read the result. SI units and radians throughout.
"""

from .anthropometry import build_leg_urdf
from .comfort import barrier, comfort_index
from .errors import CacheError, ConfigurationError, ModelError, OptionError, PinlegError, TargetError, TrajectoryError
from .leg import Leg
from .markers import MarkerResult, solve_markers
from .scaling import Scaling, scale_leg
from .solvers import (
    IKResult,
    StopReason,
    TrajectoryResult,
    make_solver,
    methods,
    solve,
    solve_many,
    solve_trajectory,
)
from .trajectory import Trajectory, min_jerk, paper_trajectory
from .workspace import Workspace, is_reachable, sample_workspace

__version__ = "0.1.0"

#: The IK methods, in the paper's order, then pinleg's own (``pinleg.solvers.METHOD_MODULES``).
METHODS = tuple(methods())

__all__ = ["Leg", "build_leg_urdf", "min_jerk", "paper_trajectory", "Trajectory", "sample_workspace", "Workspace",
           "is_reachable", "barrier", "comfort_index", "solve", "solve_trajectory", "solve_many", "make_solver",
           "methods", "IKResult", "TrajectoryResult", "StopReason", "solve_markers", "MarkerResult", "scale_leg",
           "Scaling", "METHODS",
           "PinlegError", "ModelError", "TargetError", "ConfigurationError", "TrajectoryError", "OptionError",
           "CacheError"]
