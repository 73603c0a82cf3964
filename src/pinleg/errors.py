"""Exceptions raised by pinleg.

Every public entry point checks what it is given and raises one of these, with a message that names the
problem. An unreachable target is *not* an error: solvers return a result with ``success=False``.
"""


class PinlegError(Exception):
    """Base class of every error pinleg raises on purpose."""


class ModelError(PinlegError, ValueError):
    """The URDF, its tip frame or its joints cannot make a kinematic chain (missing file, bad XML,
    unknown frame or joint, no movable joint, bad comfort zones), or ``build_leg_urdf`` is given a subject it
    cannot build."""


class TargetError(PinlegError, ValueError):
    """A target is NaN, infinite, absurdly far (a coordinate beyond 1e9 m) or of the wrong shape, or markers
    cannot scale a leg (``scale_leg``)."""


class ConfigurationError(PinlegError, ValueError):
    """A joint configuration (for example ``q0``) has the wrong shape or non-finite values, or a draw count or
    seed is not a non-negative integer."""


class TrajectoryError(PinlegError, ValueError):
    """A trajectory has a non-positive duration, fewer than two samples or non-finite boundary values."""


class OptionError(PinlegError, ValueError):
    """An unknown method, an unknown option, an option value of the wrong type or out of range, or something
    that is not a ``Leg`` or a ``Solver`` where one is needed."""


class DataError(PinlegError, ValueError):
    """A marker or path file is empty, truncated or not numbers, states an unknown unit, lacks a marker, has
    a gap too long to fill, or holds values that cannot be what its unit says (millimetres read as metres)."""


class JobsError(PinlegError, ValueError):
    """A jobs file of ``pinleg batch`` is missing or empty, a line is not a pinleg command that writes files,
    two jobs write one file, or a job reads a file another job writes."""


class CacheError(PinlegError):
    """A cached file (for example a trained network) is corrupt, cannot be written, or belongs to another model
    or other training options."""


class ViewerError(PinlegError, RuntimeError):
    """The meshcat server cannot be started or reached, or it answered with an error."""
