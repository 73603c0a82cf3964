"""OpenSim's StationDefinedFrame: a frame fixed on a body by four Stations (points) of that body.

As ``StationDefinedFrame::calcTransformInBaseFrame`` computes it: with a, b, c, o the stations' locations in the
body, ab = unit(b - a), n = unit(ab x (c - a)) and m = unit(ab x n), the frame's origin is o and its axes are
``ab_axis`` along ab, ``ab_x_ac_axis`` along n and the third along +-m (the sign that keeps the frame right
handed). An axis property that is not one of +x, -x, +y, -y, +z, -z falls back as OpenSim's does (ab: +x;
ab x ac: the axis after ab's, when missing or parallel to ab).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from ..errors import ModelError
from .frames import OffsetFrame, Transform, join_path
from .tree import Frames
from .xmlvalues import Source, child_numbers, child_text

_AXES = {"x": 0, "y": 1, "z": 2}


class Station(NamedTuple):
    """A Station: its ``path``, its ``frame`` (path) and ``location`` (3,) in that frame."""

    path: str
    frame: str
    location: np.ndarray


class StationFrame(NamedTuple):
    """A StationDefinedFrame as written: its ``path``, the paths of its stations a, b, c and origin, and its
    two axis properties."""

    path: str
    points: tuple[str, str, str, str]
    ab_axis: str
    ab_x_ac_axis: str


def components(element: ET.Element, owner: str) -> list[tuple[ET.Element, str]]:
    """Every component inside ``element``'s <components> (and theirs), with its path."""
    holder = element.find("components")
    found = []
    for child in holder if holder is not None else ():
        path = join_path(owner, child.get("name", ""))
        found.append((child, path))
        found.extend(components(child, path))
    return found


def read_stations(owned: list[tuple[ET.Element, str]], source: Source) -> tuple[list[Station], list[StationFrame]]:
    """The Stations and StationDefinedFrames among components."""
    stations, frames = [], []
    for element, path in owned:
        src = source.inside(element)
        if element.tag == "Station":
            location = child_numbers(element, "location", src, 3, np.zeros(3))
            stations.append(Station(path, join_path(path, child_text(element, "socket_parent_frame")), location))
        elif element.tag == "StationDefinedFrame":
            points = tuple(join_path(path, child_text(element, f"socket_{p}"))
                           for p in ("point_a", "point_b", "point_c", "origin_point"))
            a, b, c, o = points
            frames.append(StationFrame(path, (a, b, c, o), child_text(element, "ab_axis") or "+x",
                                       child_text(element, "ab_x_ac_axis") or "+y"))
    return stations, frames


def _direction(text: str) -> tuple[int, float] | None:
    """(axis, sign) of '+x', '-y', 'z'...; None when it is none of them."""
    text = text.strip().lower()
    sign = -1.0 if text.startswith("-") else 1.0
    axis = _AXES.get(text.lstrip("+-"))
    return None if axis is None else (axis, sign)


def orientation(ab: np.ndarray, ac: np.ndarray, ab_axis: str, ab_x_ac_axis: str) -> np.ndarray:
    """The frame's rotation in the body from the unit vectors of b - a and c - a and the axis properties."""
    first = _direction(ab_axis) or (0, 1.0)
    second = _direction(ab_x_ac_axis) or ((first[0] + 1) % 3, 1.0)
    if second[0] == first[0]:
        second = ((first[0] + 1) % 3, 1.0)
    third = 3 - first[0] - second[0]
    cyclic = 1.0 if (second[0] - first[0]) % 3 == 1 else -1.0
    n = np.cross(ab, ac)
    n /= np.linalg.norm(n)
    m = np.cross(ab, n)
    m /= np.linalg.norm(m)
    R = np.zeros((3, 3))
    R[:, first[0]] = first[1] * ab
    R[:, second[0]] = second[1] * n
    R[:, third] = first[1] * second[1] * cyclic * m
    return R


def station_frame(frame: StationFrame, stations: dict[str, Station], frames: Frames) -> OffsetFrame:
    """The offset frame (on the stations' body) of a StationDefinedFrame."""
    label = frames.label
    where = []
    for point in frame.points:
        if point not in stations:
            raise ModelError(f"{label}: StationDefinedFrame '{frame.path}' names the station '{point}', which the "
                             "model does not have")
        station = stations[point]
        body, offset = frames.base(station.frame, f"station '{station.path}'")
        where.append((body, offset.R @ station.location + offset.p))
    if len({body for body, _ in where}) != 1:
        raise ModelError(f"{label}: the stations of StationDefinedFrame '{frame.path}' are on different bodies; "
                         "OpenSim requires them on one")
    a, b, c, origin = (p for _, p in where)
    if np.allclose(a, b) or np.allclose(a, c) or np.allclose(b, c):
        raise ModelError(f"{label}: the stations a, b, c of StationDefinedFrame '{frame.path}' must form a "
                         "triangle")
    ab = (b - a) / np.linalg.norm(b - a)
    ac = (c - a) / np.linalg.norm(c - a)
    R = orientation(ab, ac, frame.ab_axis, frame.ab_x_ac_axis)
    return OffsetFrame(frame.path, where[0][0], Transform(R, origin))
