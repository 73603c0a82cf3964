"""pinleg: human lower-limb inverse kinematics on Pinocchio and URDF.

A URDF becomes a :class:`Leg`; a trajectory gives targets; a solver turns targets into joint angles; metrics,
plots and the viewer read the result. SI units and radians throughout.

The package is grouped by what a part does: ``model/`` (the leg), ``motion/`` (paths and recorded gait), ``io/``
(files in and out), ``solvers/`` and ``kernels/`` (the IK methods and their compiled loops), ``analysis/``
(workspace, comfort, realism), ``viz/`` (viewer and figures) and ``app/`` (the command line and the paper's
comparison). The modules that stood at the top level before the grouping (``pinleg.leg``, ``pinleg.cli``, ...)
still import, with a DeprecationWarning, through :class:`_MovedModuleFinder`.
"""

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from typing import TYPE_CHECKING

from .errors import CacheError, ConfigurationError, ModelError, OptionError, PinlegError, TargetError, TrajectoryError

if TYPE_CHECKING:  # the names below import on first use (``__getattr__``): ``import pinleg`` stays light
    from .analysis.comfort import barrier, comfort_index
    from .analysis.workspace import Workspace, is_reachable, sample_workspace
    from .model.anthropometry import build_leg_urdf
    from .model.leg import Leg
    from .model.scaling import Scaling, scale_leg
    from .motion.trajectory import Trajectory, min_jerk, paper_trajectory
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
    from .solvers.markers import MarkerResult, solve_markers

    METHODS: tuple[str, ...]

__version__ = "0.1.0"

#: Where each public name lives; it is imported on first use, so that ``import pinleg`` (and the command line's
#: start) loads neither Pinocchio nor numba until a name that needs them is used.
PUBLIC = {
    "barrier": "analysis.comfort", "comfort_index": "analysis.comfort", "Workspace": "analysis.workspace",
    "is_reachable": "analysis.workspace", "sample_workspace": "analysis.workspace",
    "build_leg_urdf": "model.anthropometry", "Leg": "model.leg", "Scaling": "model.scaling",
    "scale_leg": "model.scaling", "Trajectory": "motion.trajectory", "min_jerk": "motion.trajectory",
    "paper_trajectory": "motion.trajectory", "IKResult": "solvers", "StopReason": "solvers",
    "TrajectoryResult": "solvers", "make_solver": "solvers", "methods": "solvers", "solve": "solvers",
    "solve_many": "solvers", "solve_trajectory": "solvers", "MarkerResult": "solvers.markers",
    "solve_markers": "solvers.markers",
}
#: The sub-packages, imported on first use as attributes (``pinleg.solvers`` after ``import pinleg``).
SUBPACKAGES = ("model", "motion", "io", "solvers", "kernels", "analysis", "viz", "app", "osim", "batch")

__all__ = ["Leg", "build_leg_urdf", "min_jerk", "paper_trajectory", "Trajectory", "sample_workspace", "Workspace",
           "is_reachable", "barrier", "comfort_index", "solve", "solve_trajectory", "solve_many", "make_solver",
           "methods", "IKResult", "TrajectoryResult", "StopReason", "solve_markers", "MarkerResult", "scale_leg",
           "Scaling", "METHODS",
           "PinlegError", "ModelError", "TargetError", "ConfigurationError", "TrajectoryError", "OptionError",
           "CacheError"]

#: Old top-level module -> its place in the sub-packages. These paths still import, with a DeprecationWarning.
MOVED_MODULES = {
    "leg": "model.leg", "urdf": "model.urdf", "anthropometry": "model.anthropometry", "scaling": "model.scaling",
    "reach": "model.reach", "trajectory": "motion.trajectory", "gait": "motion.gait", "readers": "io.readers",
    "jointfiles": "io.jointfiles", "lab": "io.lab", "opensim_model": "io.opensim_model", "_io": "io.atomic",
    "markers": "solvers.markers", "workspace": "analysis.workspace", "comfort": "analysis.comfort",
    "realism": "analysis.realism", "plots": "viz.plots", "cli": "app.cli", "solve_command": "app.solve_command",
    "reproduce": "app.reproduce", "reproduce_docs": "app.reproduce_docs",
}


class _AliasLoader(importlib.abc.Loader):
    """Loads an old module path as the module at its new place (the same module object, not a copy)."""

    def __init__(self, new_name: str) -> None:
        self.new_name = new_name

    def create_module(self, spec: importlib.machinery.ModuleSpec):
        warnings.warn(f"{spec.name} is deprecated: import {self.new_name} instead (the old path goes in the next "
                      f"release)", DeprecationWarning, stacklevel=2)
        return importlib.import_module(self.new_name)

    def exec_module(self, module) -> None:
        """Nothing to run: the new module is already executed."""


class _MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds ``pinleg.<old>`` for every key of :data:`MOVED_MODULES`."""

    def find_spec(self, fullname, path=None, target=None):
        package, _, leaf = fullname.rpartition(".")
        if package != __name__ or leaf not in MOVED_MODULES:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(f"{__name__}.{MOVED_MODULES[leaf]}"))


if not any(isinstance(f, _MovedModuleFinder) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModuleFinder())


def __getattr__(name: str):
    """The public names (:data:`PUBLIC`), ``METHODS`` (the IK methods, in the paper's order, then pinleg's own:
    ``pinleg.solvers.METHOD_MODULES``), the sub-packages, and ``pinleg.leg`` and the other old module attributes
    (with the warning), each imported on first use."""
    if name in PUBLIC:
        value = getattr(importlib.import_module(f"{__name__}.{PUBLIC[name]}"), name)
    elif name == "METHODS":
        value = tuple(importlib.import_module(f"{__name__}.solvers").methods())
    elif name in SUBPACKAGES and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f"{__name__}.{name}")
    elif name in MOVED_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(PUBLIC) | {"METHODS", *SUBPACKAGES})
