"""OpenSim models on Pinocchio: an .osim file read without OpenSim into exact, compiled kinematics
(:func:`read_model`)."""

from .bodies import Body, Marker
from .functions import Piecewise
from .joints import Coordinate
from .model import OsimModel, read_model

__all__ = ["Body", "Coordinate", "Marker", "OsimModel", "Piecewise", "read_model"]
