"""An OpenSim model read from its .osim file (no OpenSim needed): coordinates, bodies, markers, the compiled
kinematics and a Pinocchio model of the same tree."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigurationError, ModelError
from ..kernels import osim as kernel
from .bodies import Body, Marker, Mesh, frame_meshes, marker_elements, owned_frames, read_body, read_marker, read_meshes
from .constraints import Coupler, read_constraints
from .frames import OffsetFrame, Transform
from .joints import JOINT_TAGS, UNSUPPORTED_JOINTS, Coordinate, Joint, read_joint, read_offset_joint
from .stations import StationFrame, components, read_stations, station_frame
from .tree import GROUND, Frames, TreeBody, build_tree, pack
from .xmlvalues import Source, child_text, objects, parse_document

#: model elements that do not move markers: read past, listed in :attr:`OsimModel.ignored`
IGNORED_SETS = ("ForceSet", "ControllerSet", "ContactGeometrySet", "ProbeSet", "ComponentSet")
#: model elements that carry no kinematics at all
_QUIET = {"Ground", "gravity", "credits", "publications", "length_units", "force_units", "BodySet", "JointSet",
          "ConstraintSet", "MarkerSet", "components", "defaults", "assembly_accuracy", "validationLog",
          "frames", "ComponentSet"}


class OsimModel:
    """An OpenSim model's kinematics. Build it with :func:`read_model`.

    Attributes: ``name``, ``path`` (None when read from text), ``coordinates`` (OpenSim's CoordinateSet
    order), ``bodies`` (BodySet order), ``markers`` (MarkerSet order), ``joints``, ``couplers``, ``meshes``,
    ``ignored`` (the elements that move no marker, one line each), ``kinematics`` (the compiled record).
    """

    def __init__(self, parts: dict[str, Any]) -> None:
        self.name: str = parts["name"]
        self.path: Path | None = parts["path"]
        self.coordinates: tuple[Coordinate, ...] = parts["coordinates"]
        self.bodies: tuple[Body, ...] = parts["bodies"]
        self.markers: tuple[Marker, ...] = parts["markers"]
        self.joints: tuple[Joint, ...] = parts["joints"]
        self.couplers: tuple[Coupler, ...] = parts["couplers"]
        self.meshes: tuple[Mesh, ...] = parts["meshes"]
        self.ignored: tuple[str, ...] = parts["ignored"]
        self.tree: tuple[TreeBody, ...] = parts["tree"]
        self.kinematics: kernel.OsimKinematics = parts["kinematics"]
        self._frames: Frames = parts["frames"]
        tree_index = {b.path: i for i, b in enumerate(self.tree)}
        self._body_order = np.array([tree_index[b.path] for b in self.bodies], dtype=np.int64)

    def __repr__(self) -> str:
        return (f"OsimModel({self.name!r}: {len(self.coordinates)} coordinates, {len(self.bodies)} bodies, "
                f"{len(self.markers)} markers)")

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """The coordinates' names in model order (the columns of OpenSim's .mot)."""
        return tuple(c.name for c in self.coordinates)

    @property
    def marker_names(self) -> tuple[str, ...]:
        """The markers' names in model order."""
        return tuple(m.name for m in self.markers)

    @property
    def body_names(self) -> tuple[str, ...]:
        """The bodies' names in BodySet order."""
        return tuple(b.name for b in self.bodies)

    @property
    def default_q(self) -> np.ndarray:
        """The default values of the coordinates (coupled ones completed)."""
        return self.complete(np.array([c.default for c in self.coordinates]))

    def _q(self, q: Any) -> np.ndarray:
        """q as a float vector of the coordinates, checked."""
        arr = np.asarray(q, dtype=float)
        n = len(self.coordinates)
        if arr.shape != (n,):
            raise ConfigurationError(f"q must hold the model's {n} coordinates (model order), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError("q holds a value that is not finite")
        return np.ascontiguousarray(arr)

    def fresh_kinematics(self) -> kernel.OsimKinematics:
        """A copy of :attr:`kinematics` with scratch arrays of its own (the model's arrays shared, read only):
        one for each thread that runs the kernels at the same time."""
        rec = self.kinematics
        return rec._replace(q_full=np.zeros_like(rec.q_full), dq=np.ones_like(rec.dq),
                            body_R=np.zeros_like(rec.body_R), body_p=np.zeros_like(rec.body_p),
                            op_slope=np.zeros_like(rec.op_slope), op_wa=np.zeros_like(rec.op_wa),
                            op_wo=np.zeros_like(rec.op_wo), tmp=np.zeros_like(rec.tmp))

    def complete(self, q: Any) -> np.ndarray:
        """q with every dependent (coupled) coordinate set from its independent one."""
        out = self._q(q).copy()
        kernel.complete_into(self.kinematics, out, out)
        return out

    def marker_positions(self, q: Any) -> np.ndarray:
        """(M, 3) the markers' positions in ground (m) at q."""
        out = np.empty((len(self.markers), 3))
        kernel.marker_positions_into(self.kinematics, self._q(q), out)
        return out

    def body_origins(self, q: Any) -> np.ndarray:
        """(B, 3) the bodies' origins in ground (m) at q, BodySet order."""
        out = np.empty((len(self.bodies), 3))
        kernel.body_origins_into(self.kinematics, self._q(q), self._body_order, out)
        return out

    def body_transforms(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3, 3) orientations and (B, 3) origins of the bodies in ground at q, BodySet order."""
        kernel.forward(self.kinematics, self._q(q))
        return self.kinematics.body_R[self._body_order].copy(), self.kinematics.body_p[self._body_order].copy()

    def frame_placement(self, frame: str) -> tuple[str, Transform]:
        """The body (path; ``/ground`` for ground) a frame is fixed to and the frame's transform in that body's
        frame: where a mesh of ``meshes`` sits (its ``frame``), with :meth:`body_transforms` for the body."""
        return self._frames.base(frame, "the frame asked for")

    def marker_jacobian(self, q: Any) -> np.ndarray:
        """(M, 3, n) d marker position / d q over the model-order coordinates; a dependent coordinate's motion
        is in its independent coordinate's column (chain rule), its own column zero."""
        m, n = len(self.markers), len(self.coordinates)
        pos, jac = np.empty((m, 3)), np.empty((3 * m, n))
        kernel.marker_fk_jac(self.kinematics, self._q(q), pos, jac)
        return jac.reshape(m, 3, n)

    @cached_property
    def pin_model(self) -> Any:
        """The Pinocchio model of the same tree (one single-axis joint per moving axis); see
        :mod:`pinleg.osim.pinmodel`."""
        from .pinmodel import build_pin_model

        return build_pin_model(self)

    def pin_configuration(self, q: Any) -> np.ndarray:
        """The Pinocchio configuration of :attr:`pin_model` at q: each joint's f(q_c)."""
        from .pinmodel import pin_configuration

        return pin_configuration(self, self.complete(q))


def read_model(path: str | Path) -> OsimModel:
    """An OpenSim model from its .osim file (or its XML text). Raises :class:`ModelError` naming the file and
    the element for what pinleg cannot represent (an unknown joint or function type, a kinematic loop...)."""
    root, label, folder = parse_document(path)
    model = root.find("Model") if root.tag == "OpenSimDocument" else root
    if model is None or model.tag != "Model":
        raise ModelError(f"{label}: not an OpenSim model (no <Model> element)")
    version = int(root.get("Version", "40000")) if root.get("Version", "").isdigit() else 40000
    if version < 20000:
        raise ModelError(f"{label}: an OpenSim 1 model (Version {version}), which pinleg does not read; open it in "
                         "OpenSim 4 and save it to convert it")
    source = Source(label, f"Model '{model.get('name', '')}'")
    parts = _read_parts(model, source, version)
    parts["path"] = Path(path) if folder is not None else None
    return OsimModel(parts)


def _read_parts(model: ET.Element, source: Source, version: int) -> dict[str, Any]:
    """Everything :class:`OsimModel` holds, read from the <Model> element."""
    bodies, joints = _bodies_and_joints(model, source, version)
    offsets, meshes = _frames_and_meshes(model, bodies, joints, source)
    frames = Frames(bodies, offsets, source.file)
    _add_station_frames(model, frames, source)
    couplers, ignored_constraints = read_constraints(model, source)
    coordinates = _coordinates(joints, couplers)
    names = [c.name for c in coordinates]
    for i, c in enumerate(coordinates):
        if c.name in names[:i]:
            other = coordinates[names.index(c.name)].joint
            raise source.error(f"the joints '{other}' and '{c.joint}' both have a coordinate '{c.name}'; pinleg "
                               "names coordinates (as OpenSim's .mot columns do), so rename one")
    tree = build_tree(joints, frames, {n: i for i, n in enumerate(names)})
    markers = _markers(model, frames, source)
    tree_index = {b.path: i for i, b in enumerate(tree)} | {GROUND: -1}
    record = pack(tree, names, couplers, [(tree_index[m.body], m.location) for m in markers], source.file)
    return {"name": model.get("name", ""), "coordinates": tuple(coordinates), "bodies": tuple(bodies),
            "markers": tuple(markers), "joints": tuple(joints), "couplers": tuple(couplers),
            "meshes": tuple(meshes), "ignored": tuple(_ignored(model) + ignored_constraints), "tree": tuple(tree),
            "kinematics": record, "frames": frames}


def _body_elements(model: ET.Element) -> list[tuple[ET.Element, str]]:
    """The <Body> members of the BodySet (without an OpenSim 3 file's ground body), then the bodies among the
    model's components, each with its path."""
    members = [(b, f"/bodyset/{b.get('name', '')}") for b in objects(model.find("BodySet"))
               if b.tag == "Body" and b.get("name") != "ground"]
    holder = model.find("components")
    extra = [(b, f"/{b.get('name', '')}") for b in (holder if holder is not None else ()) if b.tag == "Body"]
    return members + extra


def _bodies_and_joints(model: ET.Element, source: Source, version: int) -> tuple[list[Body], list[Joint]]:
    """Bodies and joints: the model's components' and the JointSet's (OpenSim 4 and its beta files), and in
    files older than OpenSim 4 the joint inside each body."""
    elements = _body_elements(model)
    bodies = [read_body(b, source, path) for b, path in elements]
    holder = model.find("components")
    joints = [read_joint(j, source, f"/{j.get('name', '')}") for j in (holder if holder is not None else ())
              if j.tag in JOINT_TAGS or j.tag in UNSUPPORTED_JOINTS]
    joints += [read_joint(j, source) for j in objects(model.find("JointSet"))]
    if version >= 40000:
        return bodies, joints
    for element, _ in elements:
        inner = element.find("Joint")
        for joint in inner if inner is not None else ():
            parent = child_text(joint, "parent_body")
            joints.append(read_offset_joint(joint, parent, element.get("name", ""), source.inside(element)))
    return bodies, joints


def _frames_and_meshes(model: ET.Element, bodies: list[Body], joints: list[Joint], source: Source
                       ) -> tuple[list[OffsetFrame], list[Mesh]]:
    """The offset frames of joints, bodies and the model, and every attached mesh."""
    offsets = [f for j in joints for f in j.frames]
    meshes: list[Mesh] = []
    for body, (element, _) in zip(bodies, _body_elements(model)):
        offsets.extend(owned_frames(element, body.path, source))
        meshes.extend(read_meshes(element, body.path) + frame_meshes(element, body.path))
    offsets.extend(owned_frames(model, "/", source))
    meshes.extend(frame_meshes(model, "/"))
    for joint in objects(model.find("JointSet")):
        meshes.extend(frame_meshes(joint, f"/jointset/{joint.get('name', '')}"))
    ground = model.find("Ground")
    if ground is not None:
        offsets.extend(owned_frames(ground, GROUND, source))
        meshes.extend(read_meshes(ground, GROUND) + frame_meshes(ground, GROUND))
    return offsets, meshes


def _add_station_frames(model: ET.Element, frames: Frames, source: Source) -> None:
    """The StationDefinedFrames among the model's, ground's and bodies' components, added to ``frames`` (one
    may stand on stations of another)."""
    owned = components(model, "/")
    for element, path in _body_elements(model):
        owned.extend(components(element, path))
    ground = model.find("Ground")
    if ground is not None:
        owned.extend(components(ground, GROUND))
    stations, pending = read_stations(owned, source)
    by_path = {s.path: s for s in stations}
    while pending:
        placed: list[StationFrame] = []
        failure: ModelError | None = None
        for frame in pending:
            try:
                frames.offsets[frame.path] = station_frame(frame, by_path, frames)
                placed.append(frame)
            except ModelError as exc:
                failure = exc
        if not placed and failure is not None:
            raise failure
        pending = [f for f in pending if f not in placed]


def _coordinates(joints: list[Joint], couplers: list[Coupler]) -> list[Coordinate]:
    """The coordinates in model order (joint by joint), the couplers' dependents flagged."""
    dependents = {c.dependent for c in couplers}
    return [c._replace(dependent=c.name in dependents) for j in joints for c in j.coordinates]


def _markers(model: ET.Element, frames: Frames, source: Source) -> list[Marker]:
    """The markers, each located in the frame of the body it moves with."""
    markers = []
    for element in marker_elements(model):
        name, frame, location, fixed = read_marker(element, source)
        body, offset = frames.base(frame, f"marker '{name}'")
        markers.append(Marker(name, frames.resolve(frame, name), body, offset.R @ location + offset.p, fixed))
    return markers


def _ignored(model: ET.Element) -> list[str]:
    """One line for each non-empty set that moves no marker, and for unknown model elements."""
    lines = []
    for child in model:
        if child.tag in IGNORED_SETS:
            members = objects(child)
            if members:
                kinds = sorted({m.tag for m in members})
                lines.append(f"{child.tag}: {len(members)} ({', '.join(kinds)})")
        elif child.tag not in _QUIET and isinstance(child.tag, str):
            lines.append(f"{child.tag}")
    return lines
