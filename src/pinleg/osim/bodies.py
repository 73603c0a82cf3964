"""Bodies, markers and the frames they own, as an OpenSim 4 model lists them."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from .frames import OffsetFrame, join_path, read_offset_frame
from .xmlvalues import Source, child_flag, child_float, child_numbers, child_text, objects


class Mesh(NamedTuple):
    """A mesh attached to a frame: the ``file`` the model names, its ``scale`` (3,), the ``frame`` path."""

    file: str
    scale: np.ndarray
    frame: str


class Body(NamedTuple):
    """A rigid body: ``name``, ``path`` (/bodyset/NAME), ``mass`` kg, ``com`` (3,) m and ``inertia`` (3, 3)
    kg m^2 about the centre of mass, in the body frame."""

    name: str
    path: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


class Marker(NamedTuple):
    """A model marker: ``name``, the ``frame`` path it is fixed to, the ``body`` that frame moves with,
    ``location`` (3,) m in the body frame, ``fixed`` (OpenSim's flag: not moved by marker placement)."""

    name: str
    frame: str
    body: str
    location: np.ndarray
    fixed: bool


def inertia_matrix(values: np.ndarray) -> np.ndarray:
    """OpenSim's inertia (Ixx Iyy Izz Ixy Ixz Iyz) as a symmetric matrix."""
    xx, yy, zz, xy, xz, yz = values
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def read_body(element: ET.Element, source: Source, path: str = "") -> Body:
    """A <Body> of the BodySet (path /bodyset/NAME) or of the model's components (path /NAME)."""
    name = element.get("name", "")
    src = source.inside(element)
    mass = child_float(element, "mass", src, 0.0)
    com = child_numbers(element, "mass_center", src, 3, np.zeros(3))
    if element.find("inertia") is None and element.find("inertia_xx") is not None:  # OpenSim 3
        values = np.array([child_float(element, f"inertia_{k}", src, 0.0) for k in ("xx", "yy", "zz", "xy", "xz",
                                                                                     "yz")])
    else:
        values = child_numbers(element, "inertia", src, 6, np.zeros(6))
    return Body(name, path or f"/bodyset/{name}", mass, com, inertia_matrix(values))


def owned_frames(element: ET.Element, owner: str, source: Source) -> list[OffsetFrame]:
    """The PhysicalOffsetFrames a component owns in its <components> (and in their own components)."""
    holder = element.find("components")
    frames: list[OffsetFrame] = []
    for child in holder if holder is not None else ():
        if child.tag == "PhysicalOffsetFrame":
            frame = read_offset_frame(child, owner, source)
            frames.append(frame)
            frames.extend(owned_frames(child, frame.path, source))
    return frames


def read_meshes(element: ET.Element, frame: str) -> list[Mesh]:
    """The meshes of an element's <attached_geometry>."""
    holder = element.find("attached_geometry")
    meshes = []
    for child in holder if holder is not None else ():
        if child.tag == "Mesh" and child_text(child, "mesh_file"):
            scale = child_numbers(child, "scale_factors", Source("", ""), 3, np.ones(3))
            meshes.append(Mesh(child_text(child, "mesh_file"), scale, frame))
    return meshes


def frame_meshes(element: ET.Element, owner: str) -> list[Mesh]:
    """The meshes attached to the PhysicalOffsetFrames a component holds (in <frames> or <components>, nested),
    each with its frame's path."""
    meshes: list[Mesh] = []
    for holder in (element.find("frames"), element.find("components")):
        for child in holder if holder is not None else ():
            if child.tag == "PhysicalOffsetFrame":
                path = f"{owner.rstrip('/')}/{child.get('name', '')}"
                meshes.extend(read_meshes(child, path))
                meshes.extend(frame_meshes(child, path))
    return meshes


def read_marker(element: ET.Element, source: Source) -> tuple[str, str, np.ndarray, bool]:
    """A <Marker>: name, the path of its frame (as written, resolved later), location, fixed."""
    name = element.get("name", "")
    src = source.inside(element)
    frame = child_text(element, "socket_parent_frame") or child_text(element, "body")
    if not frame:
        raise src.error("<socket_parent_frame> is missing: the marker is attached to nothing")
    location = child_numbers(element, "location", src, 3, np.zeros(3))
    return name, join_path(f"/markerset/{name}", frame), location, child_flag(element, "fixed", src, False)


def marker_elements(model: ET.Element) -> list[ET.Element]:
    """The <Marker> members of the model's MarkerSet."""
    return [m for m in objects(model.find("MarkerSet")) if m.tag == "Marker"]
