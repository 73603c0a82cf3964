"""OpenSim models on Pinocchio: an .osim file read without OpenSim into exact, compiled kinematics
(:func:`read_model`)."""

from .bodies import Body, Marker
from .functions import Piecewise
from .joints import Coordinate
from .model import OsimModel, read_model

__all__ = ["Body", "Coordinate", "Marker", "OsimModel", "Piecewise", "read_model", "ReplayFile",
           "save_replay_html"]


def __getattr__(name: str):
    """The replay (it imports the viewer: meshcat, Pinocchio's visualizer) is imported when first asked for."""
    if name in ("save_replay_html", "ReplayFile"):
        from . import replay

        return getattr(replay, name)
    raise AttributeError(f"module 'pinleg.osim' has no attribute {name!r}")
