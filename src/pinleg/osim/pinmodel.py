"""The Pinocchio model of an OpenSim model's tree: one single-axis joint per moving axis
(``JointModelPrismaticUnaligned`` for a translation, ``JointModelRevoluteUnaligned`` for a rotation) whose
coordinate is that axis's f(q_c), fixed transforms folded into the joint placements, each body's inertia on the
joint that moves it, and a frame per body (BODY) and per marker (OP_FRAME). A Pinocchio configuration is
:meth:`OsimModel.pin_configuration`; d q_pin / d q is f'(q_c) times the coupling derivative."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..kernels.osim import FIXED, TRANSLATE
from .functions import evaluate

if TYPE_CHECKING:
    from .model import OsimModel


def _se3(transform: Any) -> pin.SE3:
    return pin.SE3(np.asarray(transform.R, dtype=float), np.asarray(transform.p, dtype=float))


def build_pin_model(model: OsimModel) -> pin.Model:
    """The Pinocchio model (joints named ``<joint>_<axis number>``)."""
    pm = pin.Model()
    pm.name = model.name or "osim"
    where: list[tuple[int, pin.SE3]] = []
    coords = model.coordinates
    for body in model.tree:
        joint_id, placement = (0, pin.SE3.Identity()) if body.parent < 0 else where[body.parent]
        axis_no = 0
        for op in body.ops:
            if op.kind == FIXED:
                placement = placement * _se3(op.transform)
                continue
            axis_no += 1
            axis = np.asarray(op.axis, dtype=float)
            joint = (pin.JointModelPrismaticUnaligned(axis) if op.kind == TRANSLATE
                     else pin.JointModelRevoluteUnaligned(axis))
            joint_id = pm.addJoint(joint_id, joint, placement, f"{body.joint}_{axis_no}")
            pm.addJointFrame(joint_id, -1)
            _limits(pm, joint_id, op, coords[op.coordinate])
            placement = pin.SE3.Identity()
        where.append((joint_id, placement))
    _bodies_and_markers(pm, model, where)
    return pm


def _limits(pm: pin.Model, joint_id: int, op: Any, coordinate: Any) -> None:
    """The coordinate's range where the axis is the coordinate itself (f(x) = x), unbounded otherwise."""
    idx = pm.joints[joint_id].idx_q
    identity = op.function.breaks.size == 0 and np.array_equal(op.function.coeffs[0, :2], [0.0, 1.0]) \
        and not np.any(op.function.coeffs[0, 2:])
    lo, hi = coordinate.range if identity else (-np.inf, np.inf)
    pm.lowerPositionLimit[idx], pm.upperPositionLimit[idx] = lo, hi


def _bodies_and_markers(pm: pin.Model, model: OsimModel, where: list[tuple[int, pin.SE3]]) -> None:
    """Inertias, body frames and marker frames."""
    tree_index = {b.path: i for i, b in enumerate(model.tree)}
    body_frames = {}
    for body in model.bodies:
        joint_id, placement = where[tree_index[body.path]]
        inertia = pin.Inertia(body.mass, np.asarray(body.com, dtype=float), np.asarray(body.inertia, dtype=float))
        if body.mass > 0.0:
            pm.appendBodyToJoint(joint_id, inertia, placement)
        parent_frame = pm.getFrameId(pm.names[joint_id]) if joint_id > 0 else 0
        body_frames[body.path] = pm.addFrame(pin.Frame(body.name, joint_id, parent_frame, placement,
                                                       pin.FrameType.BODY))
    for marker in model.markers:
        if marker.body == "/ground":
            joint_id, placement, parent = 0, pin.SE3.Identity(), 0
        else:
            joint_id, placement = where[tree_index[marker.body]]
            parent = body_frames[marker.body]
        local = placement * pin.SE3(np.eye(3), np.asarray(marker.location, dtype=float))
        pm.addFrame(pin.Frame(marker.name, joint_id, parent, local, pin.FrameType.OP_FRAME))


def pin_configuration(model: OsimModel, q_full: np.ndarray) -> np.ndarray:
    """Each moving axis's f(q_c), in the Pinocchio model's joint order (q_full with coupled entries set)."""
    values = [evaluate(op.function, float(q_full[op.coordinate]))[0]
              for body in model.tree for op in body.ops if op.function is not None]
    return np.array(values, dtype=float)
