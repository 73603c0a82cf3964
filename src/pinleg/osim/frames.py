"""Frames of an OpenSim model: rigid transforms, ``PhysicalOffsetFrame`` elements and component paths.

An OpenSim ``orientation`` is a body-fixed x-y-z rotation sequence (R = Rx(a) Ry(b) Rz(c)); a frame's
``translation`` is its origin in its parent frame. A socket path is read as OpenSim reads it: absolute from the
model (``/bodyset/pelvis``), else relative to the component that holds the socket (``..`` its owner).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np

from .xmlvalues import Source, child_numbers, child_text


class Transform(NamedTuple):
    """A rigid transform: rotation ``R`` (3, 3) and translation ``p`` (3,); x_parent = R x_child + p."""

    R: np.ndarray
    p: np.ndarray

    def then(self, other: Transform) -> Transform:
        """self * other: ``other`` expressed in the frame ``self`` places."""
        return Transform(self.R @ other.R, self.R @ other.p + self.p)

    def inverse(self) -> Transform:
        """The inverse transform."""
        return Transform(self.R.T.copy(), -(self.R.T @ self.p))


IDENTITY = Transform(np.eye(3), np.zeros(3))


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return np.array([[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, t * z * z + c]])


def body_fixed_xyz(angles: np.ndarray) -> np.ndarray:
    """R = Rx(a) Ry(b) Rz(c): OpenSim's orientation of a frame (body-fixed x-y-z)."""
    eye = np.eye(3)
    return axis_rotation(eye[0], angles[0]) @ axis_rotation(eye[1], angles[1]) @ axis_rotation(eye[2], angles[2])


def offset_transform(element: ET.Element, source: Source, translation: str = "translation",
                     orientation: str = "orientation") -> Transform:
    """The transform of an element's ``translation`` and ``orientation`` (zeros when absent)."""
    zero = np.zeros(3)
    p = child_numbers(element, translation, source, 3, zero)
    angles = child_numbers(element, orientation, source, 3, zero)
    return Transform(body_fixed_xyz(angles), p)


class OffsetFrame(NamedTuple):
    """A PhysicalOffsetFrame: its ``path``, its ``parent`` frame's path and its ``offset`` in that frame."""

    path: str
    parent: str
    offset: Transform


def join_path(owner: str, relative: str) -> str:
    """The absolute path of ``relative`` seen from the component at ``owner`` (OpenSim's ComponentPath)."""
    if relative.startswith("/"):
        parts: list[str] = []
        relative = relative[1:]
    else:
        parts = [p for p in owner.split("/") if p]
    for piece in relative.split("/"):
        if piece in ("", "."):
            continue
        if piece == "..":
            if parts:
                parts.pop()
        else:
            parts.append(piece)
    return "/" + "/".join(parts)


def read_offset_frame(element: ET.Element, owner: str, source: Source) -> OffsetFrame:
    """A PhysicalOffsetFrame held by the component at ``owner``; its socket path is relative to the frame."""
    name = element.get("name", "")
    src = source.inside(element)
    if not name:
        raise src.error("a PhysicalOffsetFrame needs a name")
    path = join_path(owner, name)
    parent = child_text(element, "socket_parent")
    if not parent:
        raise src.error("<socket_parent> is missing: the frame is attached to nothing")
    return OffsetFrame(path, join_path(path, parent), offset_transform(element, src))
