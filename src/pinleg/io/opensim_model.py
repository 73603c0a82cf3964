"""A pinleg :class:`~pinleg.Leg` as an OpenSim model (``.osim``), and OpenSim's inverse kinematics run on it.

:func:`write_osim` writes the chain as OpenSim 4 XML (no OpenSim needed to write it): one ``Body`` per moving
joint (mass, centre of mass and inertia about it from the Pinocchio model, so fixed links such as the toe are
merged into their body), one ``PinJoint`` per joint with the coordinate named as the joint, its range (rad) and
``clamped`` true, and one ``Marker`` on each requested frame. A pin joint turns about the Z axes of its two offset
frames; a joint whose axis is not +Z in its body frame gets both frames turned so that Z lies along the axis, so a
coordinate of the .osim equals pinleg's angle, sign included (for the reference leg: hip theta1, knee theta2
positive in flexion, ankle theta3, 90 deg at neutral).

Axes: OpenSim's ground has Y up, X forward and Z to the right. pinleg's R0 (x down, y forward, z lateral, to the
right for the right leg) is placed in ground by a rotation of -90 deg about Z:

    X_ground = y_R0,   Y_ground = -x_R0,   Z_ground = z_R0        (:func:`r0_to_ground`)

so the hip sits at the ground's origin and a marker at (x, y) in R0 is at (y, -x, z) in ground.

:func:`run_opensim_ik` (needs the ``opensim`` package, the extra ``pinleg[opensim]``) runs OpenSim's
``InverseKinematicsTool`` on that model with markers in R0 and returns the coordinates in rad.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import ConfigurationError, ModelError, TargetError
from ..model.leg import Leg, check_leg
from .atomic import write_atomic

#: R0 -> OpenSim ground: a rotation of -90 deg about Z (columns: the images of R0's x, y, z).
R0_TO_GROUND = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
#: The frames that carry markers by default, where the leg has them.
DEFAULT_MARKERS = ("hip", "knee", "ankle", "heel", "toe")
_REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


def r0_to_ground(points) -> np.ndarray:
    """Positions (..., 3) in R0 [m] as (..., 3) positions in OpenSim's ground [m]."""
    p = np.asarray(points, dtype=float)
    if p.shape[-1] != 3:
        raise TargetError(f"points must have 3 coordinates on their last axis, got shape {p.shape}")
    return p @ R0_TO_GROUND.T


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def xyz_body_fixed(rot: np.ndarray) -> np.ndarray:
    """OpenSim's ``orientation`` of a rotation matrix: body-fixed X-Y-Z angles (a, b, c) with
    R = Rx(a) Ry(b) Rz(c) (rad)."""
    b = math.asin(max(-1.0, min(1.0, rot[0, 2])))
    if abs(rot[0, 2]) < 1 - 1e-12:
        a = math.atan2(-rot[1, 2], rot[2, 2])
        c = math.atan2(-rot[0, 1], rot[0, 0])
    else:  # gimbal lock: put the whole turn about X
        a, c = math.atan2(rot[2, 1], rot[1, 1]), 0.0
    return np.array([a, b, c])


def _axis_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation whose Z column is the unit ``axis``."""
    z = axis / np.linalg.norm(axis)
    if np.allclose(z, [0.0, 0.0, 1.0]):
        return np.eye(3)
    if np.allclose(z, [0.0, 0.0, -1.0]):
        return np.diag([1.0, -1.0, -1.0])  # a half turn about X
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _joint_axis(model: pin.Model, j: int) -> np.ndarray:
    jm = model.joints[j]
    kind = jm.shortname()
    if kind in _REVOLUTE:
        return np.array(_REVOLUTE[kind])
    if kind == "JointModelRevoluteUnaligned":
        return np.array(jm.extract().axis, dtype=float)
    raise ModelError(f"joint {model.names[j]!r} is {kind}: only revolute joints become OpenSim pin joints")


def _body_name(model: pin.Model, j: int) -> str:
    """The URDF link a joint moves (the first body frame on the joint)."""
    for f in model.frames:
        if f.parentJoint == j and f.type == pin.FrameType.BODY:
            return f.name
    return f"{model.names[j]}_body"


def _offset_frame(parent_el, name: str, parent_path: str, rot: np.ndarray, trans) -> None:
    el = ET.SubElement(parent_el, "PhysicalOffsetFrame", name=name)
    ET.SubElement(el, "socket_parent").text = parent_path
    ET.SubElement(el, "translation").text = _fmt(trans)
    ET.SubElement(el, "orientation").text = _fmt(xyz_body_fixed(rot))


def _body(body_set, model: pin.Model, j: int, name: str) -> None:
    """The Body of joint j: the Pinocchio inertia (mass, centre of mass, inertia about it in the body frame)."""
    inertia = model.inertias[j]
    body = ET.SubElement(body_set, "Body", name=name)
    ET.SubElement(body, "mass").text = repr(float(inertia.mass))
    ET.SubElement(body, "mass_center").text = _fmt(inertia.lever)
    i3 = np.asarray(inertia.inertia)
    ET.SubElement(body, "inertia").text = _fmt([i3[0, 0], i3[1, 1], i3[2, 2], i3[0, 1], i3[0, 2], i3[1, 2]])


def _pin_joint(joint_set, leg: Leg, j: int, bodies: dict) -> None:
    """The PinJoint of joint j: its frames turned so that Z is the joint axis; its coordinate is pinleg's angle."""
    model = leg.model
    axis_rot = _axis_frame(_joint_axis(model, j))
    placement, parent = model.jointPlacements[j], model.parents[j]
    if parent == 0:
        parent_name, parent_path = "ground", "/ground"
        rot, trans = R0_TO_GROUND @ placement.rotation, R0_TO_GROUND @ placement.translation
    else:
        parent_name, parent_path = bodies[parent], f"/bodyset/{bodies[parent]}"
        rot, trans = placement.rotation, placement.translation
    joint = ET.SubElement(joint_set, "PinJoint", name=model.names[j])
    ET.SubElement(joint, "socket_parent_frame").text = f"{parent_name}_offset"
    ET.SubElement(joint, "socket_child_frame").text = f"{bodies[j]}_offset"
    coord = ET.SubElement(ET.SubElement(joint, "coordinates"), "Coordinate", name=model.names[j])
    k = model.joints[j].idx_q
    ET.SubElement(coord, "default_value").text = repr(float(leg.comfort_centre[k]))
    ET.SubElement(coord, "range").text = _fmt([leg.lower[k], leg.upper[k]])
    ET.SubElement(coord, "clamped").text = "true"
    frames = ET.SubElement(joint, "frames")
    _offset_frame(frames, f"{parent_name}_offset", parent_path, rot @ axis_rot, trans)
    _offset_frame(frames, f"{bodies[j]}_offset", f"/bodyset/{bodies[j]}", axis_rot, np.zeros(3))


def _marker(marker_set, model: pin.Model, name: str, bodies: dict) -> None:
    """A Marker at frame ``name``: on the body of its joint, or on the ground for a frame fixed to the world."""
    f = model.frames[model.getFrameId(name)]
    if f.parentJoint == 0:
        parent_path, loc = "/ground", R0_TO_GROUND @ f.placement.translation
    else:
        parent_path, loc = f"/bodyset/{bodies[f.parentJoint]}", f.placement.translation
    mk = ET.SubElement(marker_set, "Marker", name=name)
    ET.SubElement(mk, "socket_parent_frame").text = parent_path
    ET.SubElement(mk, "location").text = _fmt(loc)


def osim_xml(leg: Leg, markers=None, name: str | None = None) -> str:
    """The OpenSim 4 model of ``leg`` as XML text (module docstring); ``markers``: frames that carry a marker
    (default: those of :data:`DEFAULT_MARKERS` the leg has)."""
    check_leg(leg)
    model = leg.model
    markers = [m for m in DEFAULT_MARKERS if model.existFrame(m)] if markers is None else list(markers)
    unknown = [m for m in markers if not isinstance(m, str) or not model.existFrame(m)]
    if unknown:
        raise ModelError(f"marker frame(s) {unknown} are not in the leg; its frames are: {', '.join(leg.frames)}")
    bodies = {j: _body_name(model, j) for j in range(1, model.njoints)}
    doc = ET.Element("OpenSimDocument", Version="40600")
    root = ET.SubElement(doc, "Model", name=name or model.name or "pinleg_leg")
    ET.SubElement(root, "gravity").text = "0 -9.8066499999999994 0"
    body_set = ET.SubElement(ET.SubElement(root, "BodySet", name="bodyset"), "objects")
    joint_set = ET.SubElement(ET.SubElement(root, "JointSet", name="jointset"), "objects")
    for j in range(1, model.njoints):
        _body(body_set, model, j, bodies[j])
        _pin_joint(joint_set, leg, j, bodies)
    marker_set = ET.SubElement(ET.SubElement(root, "MarkerSet", name="markerset"), "objects")
    for m in markers:
        _marker(marker_set, model, m, bodies)
    ET.indent(doc, space="\t")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(doc, encoding="unicode") + "\n"


def write_osim(leg: Leg, path, markers=None, name: str | None = None) -> Path:
    """Write :func:`osim_xml` of ``leg`` to ``path`` (whole or not at all); returns the path."""
    return write_atomic(path, osim_xml(leg, markers=markers, name=name))


class OpenSimIK(NamedTuple):
    """OpenSim's IK answer: ``q`` (N, nq) rad in pinleg's joint order; ``coordinates``: their OpenSim names;
    ``time_s``: wall time of ``InverseKinematicsTool.run()`` (reading the model and the marker file included);
    ``solve_time_s``: the per-frame solves alone (an ``InverseKinematicsSolver`` tracking the same markers)."""

    q: np.ndarray
    coordinates: list
    time_s: float
    solve_time_s: float


def _opensim():
    try:
        import opensim
    except ImportError:
        raise ConfigurationError("OpenSim is not installed: pip install 'pinleg[opensim]'") from None
    opensim.Logger.removeFileSink()  # no opensim.log in the caller's working directory
    return opensim


def markers_in_ground(leg: Leg, markers: Mapping[str, np.ndarray]) -> dict:
    """Markers in R0 [m] as OpenSim ground positions (N, 3): a 2-D marker, (N, 2) in the leg's sagittal plane,
    lies at the lateral coordinate its frame has in the model (a planar chain keeps it constant)."""
    out = {}
    for name, arr in markers.items():
        arr = np.asarray(arr, dtype=float)
        if arr.ndim != 2 or arr.shape[1] not in (2, 3):
            raise TargetError(f"marker {name!r} must have shape (N, 2) or (N, 3), got {arr.shape}")
        if arr.shape[1] == 2:
            if leg.plane is None:
                raise TargetError("this chain is not planar: give 3-D markers, (N, 3) in the world frame (m)")
            pin.framesForwardKinematics(leg.model, leg.data, leg.neutral)
            full = np.tile(leg.data.oMf[leg.model.getFrameId(name)].translation, (len(arr), 1))
            full[:, list(leg.plane)] = arr
            arr = full
        out[name] = arr @ R0_TO_GROUND.T
    return out


def _marker_table(osim, ground: Mapping[str, np.ndarray], rate: float):
    names = list(ground)
    n = len(next(iter(ground.values())))
    table = osim.TimeSeriesTableVec3()
    table.setColumnLabels(names)
    for k in range(n):
        row = osim.RowVectorVec3(len(names))
        for i, nm in enumerate(names):
            row[i] = osim.Vec3(*ground[nm][k])
        table.appendRow(k / rate, row)
    table.addTableMetaDataString("DataRate", repr(float(rate)))
    table.addTableMetaDataString("Units", "m")
    return table


def run_opensim_ik(leg: Leg, markers: Mapping[str, np.ndarray], weights: Mapping[str, float] | None = None,
                   rate: float = 100.0, accuracy: float = 1e-5, workdir=None) -> OpenSimIK:
    """OpenSim's ``InverseKinematicsTool`` on :func:`write_osim` of ``leg`` with the same markers.

    markers: frame name -> (N, 2) positions in R0 [m] (as :func:`pinleg.solve_markers` takes them), written to a
    TRC file in ground axes (:func:`r0_to_ground`) at ``rate`` Hz; weights: name -> IK task weight (default 1);
    accuracy: OpenSim's IK convergence tolerance (its default). The files (model, TRC, setup, output .mot) go to
    ``workdir`` (default: a temporary folder, removed after). Returns an :class:`OpenSimIK`.
    """
    osim = _opensim()
    check_leg(leg)
    names = list(markers)
    quiet = _quiet(osim)
    with tempfile.TemporaryDirectory() as tmp, quiet:
        folder = Path(workdir) if workdir is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        model_path = write_osim(leg, folder / "leg.osim", markers=names)
        table = _marker_table(osim, markers_in_ground(leg, markers), rate)
        trc = str(folder / "markers.trc")
        osim.TRCFileAdapter.write(table, trc)
        tool = osim.InverseKinematicsTool()
        tool.set_model_file(str(model_path))
        tool.setMarkerDataFileName(trc)
        tasks = tool.upd_IKTaskSet()
        for nm in names:
            task = osim.IKMarkerTask()
            task.setName(nm)
            task.setApply(True)
            task.setWeight(float((weights or {}).get(nm, 1.0)))
            tasks.cloneAndAppend(task)
        n = table.getNumRows()
        tool.setStartTime(0.0)
        tool.setEndTime((n - 1) / rate)
        tool.set_accuracy(accuracy)
        tool.set_report_errors(False)
        tool.setResultsDir(str(folder))
        out = folder / "ik.mot"
        tool.setOutputMotionFileName(str(out))
        tool.printToXML(str(folder / "ik_setup.xml"))
        start = time.perf_counter()
        try:
            ok, error = bool(tool.run()), ""
        except RuntimeError as exc:  # OpenSim raises on a bad model or marker file
            ok, error = False, str(exc).strip()
        elapsed = time.perf_counter() - start
        if ok:
            result = osim.TimeSeriesTable(str(out))
            labels = list(result.getColumnLabels())
            values = result.getMatrix().to_numpy()
            in_degrees = result.getTableMetaDataAsString("inDegrees").strip().lower() == "yes"
            solve_time = _solver_time(osim, str(model_path), table, names, weights, accuracy)
    if not ok:
        said = (error or quiet.text).strip().splitlines()[-3:]
        raise ConfigurationError("OpenSim's InverseKinematicsTool failed" + (f": {' / '.join(said)}" if said else ""))
    joints = leg.joint_names
    missing = [j for j in joints if j not in labels]
    if missing:
        raise ConfigurationError(f"OpenSim's IK output lacks coordinate(s) {missing}; it has {labels}")
    q = values[:, [labels.index(j) for j in joints]]
    return OpenSimIK(q=np.radians(q) if in_degrees else q, coordinates=joints, time_s=elapsed,
                     solve_time_s=solve_time)


def _solver_time(osim, model_path: str, table, names, weights, accuracy: float) -> float:
    """Wall time of OpenSim's per-frame IK solves alone: ``InverseKinematicsSolver.assemble`` then ``track``."""
    model = osim.Model(model_path)
    state = model.initSystem()
    weight_set = osim.SetMarkerWeights()
    for nm in names:
        weight_set.cloneAndAppend(osim.MarkerWeight(nm, float((weights or {}).get(nm, 1.0))))
    ref = osim.MarkersReference(table, weight_set)
    solver = osim.InverseKinematicsSolver(model, ref, osim.SimTKArrayCoordinateReference())
    solver.setAccuracy(accuracy)
    times = table.getIndependentColumn()
    start = time.perf_counter()
    state.setTime(times[0])
    solver.assemble(state)
    for t in times[1:]:
        state.setTime(t)
        solver.track(state)
    return time.perf_counter() - start


class _quiet:
    """OpenSim quiet while its tools run: its log level at warnings, and what it prints on the C++ standard output
    (the model summary a tool prints whatever the level) kept in ``.text`` instead; both set back after."""

    def __init__(self, osim):
        self.osim, self.text, self._saved = osim, "", None

    def __enter__(self):
        self.level = self.osim.Logger.getLevelString()
        self.osim.Logger.setLevelString("Warn")
        try:
            sys.stdout.flush()
            self._file = tempfile.TemporaryFile()
            self._saved = os.dup(1)
            os.dup2(self._file.fileno(), 1)
        except (OSError, ValueError, AttributeError):  # no file descriptor 1 to redirect: print as OpenSim does
            self._saved = None
        return self

    def __exit__(self, *exc):
        self.osim.Logger.setLevelString(self.level)
        if self._saved is not None:
            os.dup2(self._saved, 1)
            os.close(self._saved)
            self._file.seek(0)
            self.text = self._file.read().decode("utf-8", "replace")
            self._file.close()
        return False
