"""OpenSim joints read as sequences of axes: the mobilizer between a joint's parent frame F and child frame M.

Every supported joint is a list of :class:`Axis`: translations along unit axes of F, then rotations about
successive body-fixed axes, each axis moved by a function of one coordinate (Simbody's FunctionBased mobilizer,
which OpenSim's CustomJoint builds: X_FM = (R1(f1) R2(f2) R3(f3), f4 a4 + f5 a5 + f6 a6)). The named joints are
the same with fixed axes and identity functions:

| joint | coordinates (OpenSim order) | axes of the mobilizer |
|---|---|---|
| PinJoint | rz | rotation about z |
| SliderJoint | tx | translation along x |
| UniversalJoint | rx, ry | rotation about x, then about the new y |
| GimbalJoint, BallJoint | rx, ry, rz | body-fixed x-y-z rotations |
| FreeJoint | rx, ry, rz, tx, ty, tz | translation in F, body-fixed x-y-z rotations |
| PlanarJoint | rz, tx, ty | translation in F's x-y plane, rotation about z |
| WeldJoint | none | none |
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from .frames import OffsetFrame, Transform, body_fixed_xyz, join_path, read_offset_frame
from .functions import Piecewise, constant, function_child
from .xmlvalues import Source, child_flag, child_float, child_names, child_numbers, child_text, objects

ROTATIONAL, TRANSLATIONAL, COUPLED = "rotational", "translational", "coupled"
#: (axis kind, axis, coordinate slot) of the mobilizer of each named joint; kind "T" translation, "R" rotation
_EYE = np.eye(3)
NAMED_JOINTS: dict[str, tuple[tuple[str, np.ndarray, int], ...]] = {
    "PinJoint": (("R", _EYE[2], 0),),
    "SliderJoint": (("T", _EYE[0], 0),),
    "UniversalJoint": (("R", _EYE[0], 0), ("R", _EYE[1], 1)),
    "GimbalJoint": (("R", _EYE[0], 0), ("R", _EYE[1], 1), ("R", _EYE[2], 2)),
    "BallJoint": (("R", _EYE[0], 0), ("R", _EYE[1], 1), ("R", _EYE[2], 2)),
    "FreeJoint": (("T", _EYE[0], 3), ("T", _EYE[1], 4), ("T", _EYE[2], 5),
                  ("R", _EYE[0], 0), ("R", _EYE[1], 1), ("R", _EYE[2], 2)),
    "PlanarJoint": (("T", _EYE[0], 1), ("T", _EYE[1], 2), ("R", _EYE[2], 0)),
    "WeldJoint": (),
}
JOINT_TAGS = ("CustomJoint", *NAMED_JOINTS)
#: the joints OpenSim has that pinleg does not read, with the reason
UNSUPPORTED_JOINTS = {
    "EllipsoidJoint": "its child frame moves on an ellipsoid (a mobilizer pinleg does not model)",
    "ScapulothoracicJoint": "its child frame moves on an ellipsoid (a mobilizer pinleg does not model)",
}


class Coordinate(NamedTuple):
    """A generalised coordinate: ``name``, its ``joint``, ``motion`` (rotational, translational or coupled, as
    OpenSim types it), ``default`` value, ``range`` (lo, hi), ``clamped``, ``locked``, ``dependent`` (set by a
    CoordinateCouplerConstraint). Radians for rotations, metres for translations."""

    name: str
    joint: str
    motion: str
    default: float
    range: tuple[float, float]
    clamped: bool
    locked: bool
    dependent: bool = False


class Axis(NamedTuple):
    """One axis of a mobilizer: ``kind`` "T" (translation along ``axis`` of F) or "R" (rotation about the
    current frame's ``axis``), ``axis`` a unit vector, ``coordinate`` the name moving it (None: constant) and
    ``function`` of that coordinate (m or rad)."""

    kind: str
    axis: np.ndarray
    coordinate: str | None
    function: Piecewise


class Joint(NamedTuple):
    """A joint: ``name``, ``kind`` (its element), the paths of its ``parent`` and ``child`` frames, its
    ``coordinates`` (OpenSim's order), its ``axes`` (translations first) and the ``frames`` it owns."""

    name: str
    kind: str
    parent: str
    child: str
    coordinates: tuple[Coordinate, ...]
    axes: tuple[Axis, ...]
    frames: tuple[OffsetFrame, ...]


def read_coordinate(element: ET.Element, joint: str, motion: str, source: Source) -> Coordinate:
    """A <Coordinate> (OpenSim's defaults: value 0, range -10..10, not clamped, not locked)."""
    src = source.inside(element)
    lo, hi = child_numbers(element, "range", src, 2, np.array([-10.0, 10.0]))
    return Coordinate(element.get("name", ""), joint, motion, child_float(element, "default_value", src, 0.0),
                      (float(lo), float(hi)), child_flag(element, "clamped", src, False),
                      child_flag(element, "locked", src, False))


def read_joint(element: ET.Element, source: Source, owner: str = "") -> Joint:
    """A joint of the JointSet (path /jointset/NAME) or of the model's components (``owner`` /NAME):
    OpenSim 4's parent and child frames by socket; the 4.0 beta files' connectors with offsets are read as
    :func:`read_offset_joint`."""
    name = element.get("name", "")
    src = _checked(element, source)
    parent, child = child_text(element, "socket_parent_frame"), child_text(element, "socket_child_frame")
    connectees = {c.get("name"): child_text(c, "connectee_name") for c in element.iter("Connector_PhysicalFrame_")}
    if not parent and not child and connectees:
        parent_name = connectees.get("parent_body") or connectees.get("parent_frame") or ""
        child_name = connectees.get("child_body") or connectees.get("child_frame") or ""
        return read_offset_joint(element, parent_name.rsplit("/", 1)[-1], child_name.rsplit("/", 1)[-1], source)
    if not parent or not child:
        raise src.error("<socket_parent_frame> and <socket_child_frame> must both name a frame")
    owner = owner or f"/jointset/{name}"
    holder = element.find("frames")
    frames = tuple(read_offset_frame(f, owner, src) for f in (holder if holder is not None else ()))
    coordinates, axes = _mobilizer(element, src)
    return Joint(name, element.tag, join_path(owner, parent), join_path(owner, child), coordinates, axes, frames)


def read_offset_joint(element: ET.Element, parent_name: str, child_name: str, source: Source) -> Joint:
    """A joint of an older file (OpenSim 3: inside its child <Body>, the parent in <parent_body>): its location
    and orientation in the parent (``_in_parent``) and in the child body, made the two offset frames OpenSim 4
    makes of them."""
    name = element.get("name", "")
    src = _checked(element, source)
    if child_flag(element, "reverse", src, False):
        raise src.error("a reversed joint (<reverse>true</reverse>) is not supported")
    if not parent_name or not child_name:
        raise src.error("the joint names no parent or no child body")
    parent = "/ground" if parent_name == "ground" else f"/bodyset/{parent_name}"
    owner = f"/jointset/{name or 'joint of ' + child_name}"  # older files leave joints unnamed
    in_child = ("location_in_child", "orientation_in_child") if element.find("location_in_child") is not None \
        else ("location", "orientation")
    frames = (OffsetFrame(f"{owner}/{parent_name}_offset", parent,
                          _converted(element, "location_in_parent", "orientation_in_parent", src)),
              OffsetFrame(f"{owner}/{child_name}_offset", f"/bodyset/{child_name}",
                          _converted(element, *in_child, src)))
    coordinates, axes = _mobilizer(element, src)
    return Joint(name, element.tag, frames[0].path, frames[1].path, coordinates, axes, frames)


def _converted(element: ET.Element, translation: str, orientation: str, source: Source) -> Transform:
    """An OpenSim 3 joint's offset as OpenSim 4 converts it: written to text with 6 significant digits
    (C++'s default stream precision) and read back, so these values are rounded as OpenSim rounds them."""
    zero = np.zeros(3)
    p = np.array([float(f"{v:g}") for v in child_numbers(element, translation, source, 3, zero)])
    angles = np.array([float(f"{v:g}") for v in child_numbers(element, orientation, source, 3, zero)])
    return Transform(body_fixed_xyz(angles), p)


def _checked(element: ET.Element, source: Source) -> Source:
    """The joint's source; an unsupported joint type is a ModelError."""
    kind, src = element.tag, source.inside(element)
    if kind in UNSUPPORTED_JOINTS:
        raise src.error(f"{kind} is not supported: {UNSUPPORTED_JOINTS[kind]}")
    if kind not in JOINT_TAGS:
        raise src.error(f"joint type '{kind}' is not supported (pinleg reads {', '.join(JOINT_TAGS)})")
    return src


def _mobilizer(element: ET.Element, source: Source) -> tuple[tuple[Coordinate, ...], tuple[Axis, ...]]:
    """The joint's coordinates (in <coordinates>, or an OpenSim 3 <CoordinateSet>) and axes."""
    name = element.get("name", "")
    holder = element.find("coordinates")
    coords = [c for c in holder if c.tag == "Coordinate"] if holder is not None else []
    if not coords:
        coords = [c for c in objects(element.find("CoordinateSet")) if c.tag == "Coordinate"]
    if element.tag == "CustomJoint":
        return _custom_axes(element, name, coords, source)
    return _named_axes(element.tag, name, coords, source)


def _named_axes(kind: str, name: str, coords: list[ET.Element], source: Source
                ) -> tuple[tuple[Coordinate, ...], tuple[Axis, ...]]:
    """Coordinates and axes of a named joint (Pin, Slider, ...): the coordinates in mobilizer order."""
    layout = NAMED_JOINTS[kind]
    if len(coords) != len(layout):
        raise source.error(f"a {kind} has {len(layout)} coordinates, the file gives {len(coords)}")
    axes = []
    coordinates: list[Coordinate | None] = [None] * len(layout)
    for axis_kind, axis, slot in layout:
        motion = ROTATIONAL if axis_kind == "R" else TRANSLATIONAL
        coordinate = read_coordinate(coords[slot], name, motion, source)
        coordinates[slot] = coordinate
        axes.append(Axis(axis_kind, axis.copy(), coordinate.name, _identity()))
    return tuple(c for c in coordinates if c is not None), tuple(axes)


def _identity() -> Piecewise:
    """f(x) = x."""
    return Piecewise(np.zeros(0), np.zeros(1), np.array([[0.0, 1.0]]), "LinearFunction")


def _custom_axes(element: ET.Element, name: str, coords: list[ET.Element], source: Source
                 ) -> tuple[tuple[Coordinate, ...], tuple[Axis, ...]]:
    """Coordinates and axes of a CustomJoint's SpatialTransform: rotation1-3 then translation1-3 in the file,
    the translations put first (they act in F); the coordinates in their order of first use by the axes."""
    spatial = element.find("SpatialTransform")
    if spatial is None:
        raise source.error("a CustomJoint needs a <SpatialTransform>")
    src = source.inside(spatial)
    found = {a.get("name", ""): a for a in spatial.findall("TransformAxis")}
    names = ("rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3")
    missing = [n for n in names if n not in found]
    if missing:
        raise src.error(f"the SpatialTransform lacks the TransformAxis {', '.join(missing)}")
    rotations = [_transform_axis(found[n], "R", src) for n in names[:3]]
    translations = [_transform_axis(found[n], "T", src) for n in names[3:]]
    _check_independent(rotations, "rotation", src)
    _check_independent(translations, "translation", src)
    order: list[str] = []
    for axis in rotations + translations:
        if axis.coordinate is not None and axis.coordinate not in order:
            order.append(axis.coordinate)
    by_name = {c.get("name", ""): c for c in coords}
    unused = [n for n in by_name if n not in order]
    if unused:
        raise source.error(f"coordinate '{unused[0]}' moves no axis of the SpatialTransform")
    coordinates = tuple(_custom_coordinate(n, by_name.get(n), name, rotations, translations, source) for n in order)
    return coordinates, tuple(translations + rotations)


def _transform_axis(element: ET.Element, kind: str, source: Source) -> Axis:
    """One TransformAxis: its unit axis, its coordinate (at most one) and its function."""
    src = source.inside(element)
    axis = child_numbers(element, "axis", src, 3)
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        raise src.error("<axis> is the zero vector")
    names = child_names(element, "coordinates")
    if len(names) > 1:
        raise src.error("an axis driven by several coordinates is not supported (one coordinate an axis)")
    function = function_child(element, src)
    coordinate = names[0] if names else None
    if function is None:
        function = _identity() if coordinate else constant(0.0)
    if coordinate is None and not function.is_constant:
        raise src.error(f"a {function.kind} with no coordinate: give the axis a coordinate or a Constant")
    return Axis(kind, axis / norm, coordinate, function)


def _check_independent(axes: list[Axis], what: str, source: Source) -> None:
    """OpenSim refuses collinear rotation (or translation) axes of a CustomJoint."""
    for i in range(3):
        for j in range(i + 1, 3):
            if np.linalg.norm(np.cross(axes[i].axis, axes[j].axis)) < 1e-5:
                raise source.error(f"the {what} axes {i + 1} and {j + 1} are collinear; OpenSim refuses such a "
                                   "joint")


def _custom_coordinate(name: str, element: ET.Element | None, joint: str, rotations: list[Axis],
                       translations: list[Axis], source: Source) -> Coordinate:
    """A CustomJoint's coordinate, typed as OpenSim types it: an axis it drives through a LinearFunction of
    slope +-1 makes it rotational (a rotation axis) or translational; any other function, coupled."""
    motion = ""
    for j, axis in enumerate(rotations + translations):
        if axis.coordinate != name:
            continue
        fn = axis.function
        slope = fn.coeffs[0, 1] if fn.coeffs.shape[1] > 1 else 0.0
        if fn.kind == "LinearFunction" and abs(slope) == 1.0:
            motion = ROTATIONAL if j < 3 else TRANSLATIONAL
        elif not motion:
            motion = COUPLED
    if element is None:
        return Coordinate(name, joint, motion, 0.0, (-10.0, 10.0), False, False)
    return read_coordinate(element, joint, motion, source)
