"""pinleg's peers on the same URDF and the same 2-D sagittal targets.

- robotics-toolbox-python's C++ Levenberg-Marquardt ``ik_LM`` with joint limits (:func:`rtb_ik_lm`);
- ikpy's ``inverse_kinematics`` (scipy ``least_squares``, :func:`ikpy_ik`);
- pink (differential IK on the same Pinocchio model: one QP per step, joint limits as QP constraints,
  :func:`pink_ik`), with the QP solved by daqp through qpsolvers.

Targets are points (x, y) in the paper's frame R0 (x down, y forward, m). The peers work in 3-D, so each target
becomes the point (x, y, b), b the lateral offset of the hip: every joint of the reference leg turns about z, so
the toe's z is b whatever q is (:func:`hip_offset` checks it). Every adapter returns a :class:`PeerRun`: q (N, nq)
in rad in pinleg's joint order and the wall time of the solve loop alone (models and target poses are built
before the clock starts, which favours the peers). :func:`rtb_one` and :func:`pink_one` solve one target per call,
as a user calling in a loop would, set-up included.

rtb's ``ik_LM`` (Chan's damping W_n = k E 1_n) minimises E = 1/2 e^T W_e e with W_e = diag(mask): with
``mask = (1, 1, 0, 0, 0, 0)`` only the x and y errors count, so the stopping test E < tol_E is ||e_xy|| < tol with
tol_E = tol^2 / 2. With ``joint_limits=True`` an answer outside the limits is rejected and the search restarts
from a random configuration (up to ``slimit`` searches).

pink: each step solves min_v ||J v - e / dt||^2 + damping ||v||^2 subject to the configuration limits (a QP),
then q <- q + v dt; with dt = 1 and the task gain 1 that is a Gauss-Newton step kept inside the limits. A target
is done when ||e_xy|| < tol, when a step no longer lowers the error (pink has no restarts: a local minimum on the
limits stays one), or after ``max_steps`` steps.
"""

from __future__ import annotations

import time
import warnings
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

import pinleg
from pinleg.model.leg import REFERENCE_URDF

#: The sagittal mask of rtb's ik_LM: weights of (x, y, z, rx, ry, rz) in E = 1/2 e^T diag(mask) e.
RTB_MASK_XY = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0])
#: Tip link of the reference leg.
TIP = "toe"
#: The QP solver pink uses (a qpsolvers backend; the ``bench`` extra installs it).
PINK_QP = "daqp"


class PeerRun(NamedTuple):
    """A peer's answers: ``q`` (N, nq) rad, ``seconds`` of the solve loop, per-target ``success`` (the peer's own
    verdict, or None) and ``iterations`` (steps per target, or None)."""

    q: np.ndarray
    seconds: float
    success: np.ndarray | None = None
    iterations: np.ndarray | None = None


@lru_cache(maxsize=4)
def _leg(path: str) -> pinleg.Leg:
    return pinleg.Leg.from_urdf(path, tip=TIP)


def hip_offset(leg: pinleg.Leg) -> float:
    """b: the constant lateral coordinate of the tip (m). Raises if the chain is not planar in x-y."""
    if leg.plane != (0, 1):
        raise ValueError(f"the peers' adapters need a chain planar in x-y, got plane {leg.plane}")
    z = leg.position(leg.random_configurations(8, seed=0))[:, 2]
    if np.ptp(z) > 1e-12:
        raise ValueError("the tip's z changes with q: the chain is not planar")
    return float(z[0])


@lru_cache(maxsize=4)
def _offset(path: str) -> float:
    return hip_offset(_leg(path))


def _start(leg: pinleg.Leg, q0) -> np.ndarray:
    return leg.comfort_centre.copy() if q0 is None else np.asarray(q0, dtype=float).reshape(leg.nq)


def _targets(targets) -> np.ndarray:
    arr = np.asarray(targets, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"targets must have shape (N, 2), got {arr.shape}")
    return arr


def _points(targets: np.ndarray, b: float) -> np.ndarray:
    """(N, 3): each 2-D target at the hip's lateral offset."""
    return np.column_stack([targets, np.full(len(targets), b)])


# ------------------------------------------------------------------------------------------ robotics toolbox
@lru_cache(maxsize=4)
def rtb_chain(path: str = str(REFERENCE_URDF), end: str = TIP):
    """(robot, ets): ``rtb.Robot`` from ``URDF_read`` of the file and its ETS from the base to ``end``.

    ``Robot.ik_LM`` rebuilds the ETS on every call; calling ``ETS.ik_LM`` on the cached ETS is the same C++
    solver without that overhead (about half the time per call on this leg), so the benchmark uses it."""
    import roboticstoolbox as rtb
    from roboticstoolbox.models.URDF.URDFRobot import URDF_read

    links, name, _ = URDF_read(Path(path).resolve())
    robot = rtb.Robot(links, name=name)
    return robot, robot.ets(end=end)


def rtb_ik_lm(targets, q0=None, warm: bool = False, tol: float = 1e-10, ilimit: int = 30, slimit: int = 100,
              joint_limits: bool = True, path=REFERENCE_URDF) -> PeerRun:
    """rtb's C++ ``ik_LM`` on each 2-D target (x, y) -> pose translation (x, y, b), position-only in x and y.

    ``q0`` (nq,) or None (pinleg's default start, the comfort centre). ``warm``: start each target from the
    previous answer (a trajectory), else every target from q0. ``tol`` is the tip error in m."""
    targets = _targets(targets)
    path = str(Path(path).resolve())
    leg = _leg(path)
    ik = rtb_chain(path)[1].ik_LM
    poses = np.tile(np.eye(4), (len(targets), 1, 1))
    poses[:, :3, 3] = _points(targets, hip_offset(leg))
    n, tol_e, start = len(targets), 0.5 * tol**2, _start(leg, q0)
    q, success, iterations = np.empty((n, leg.nq)), np.zeros(n, bool), np.zeros(n, int)
    t0 = time.perf_counter()
    for i, pose in enumerate(poses):
        sol = ik(pose, q0=start, tol=tol_e, ilimit=ilimit, slimit=slimit, mask=RTB_MASK_XY,
                 joint_limits=joint_limits)
        q[i], success[i], iterations[i] = sol.q, sol.success, sol.iterations
        if warm:
            start = q[i]
    return PeerRun(q, time.perf_counter() - t0, success, iterations)


def rtb_one(target, tol: float = 1e-10, path=REFERENCE_URDF) -> np.ndarray:
    """One 2-D target through ``ik_LM`` from the comfort centre, the pose built in the call: q (nq,) rad."""
    path = str(path)
    pose = np.eye(4)
    pose[:2, 3], pose[2, 3] = target, _offset(path)
    sol = rtb_chain(path)[1].ik_LM(pose, q0=_leg(path).comfort_centre, tol=0.5 * tol**2, mask=RTB_MASK_XY,
                                   joint_limits=True)
    return sol.q


# ------------------------------------------------------------------------------------------------------ ikpy
@lru_cache(maxsize=4)
def ikpy_chain(path: str = str(REFERENCE_URDF)):
    """ikpy's chain from the pelvis to the toe, with the fixed base and toe links inactive."""
    import ikpy.chain

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = ikpy.chain.Chain.from_urdf_file(str(path), base_elements=["pelvis"])
        mask = [link.joint_type != "fixed" and link.name != "Base link" for link in chain.links]
        return ikpy.chain.Chain.from_urdf_file(str(path), base_elements=["pelvis"], active_links_mask=mask)


def _ikpy_active(chain, leg: pinleg.Leg) -> list[int]:
    names = [link.name for link in chain.links]
    try:
        return [names.index(j) for j in leg.joint_names]
    except ValueError:
        raise ValueError(f"ikpy's chain {names} lacks one of pinleg's joints {leg.joint_names}") from None


def ikpy_ik(targets, q0=None, warm: bool = False, path=REFERENCE_URDF, **options) -> PeerRun:
    """ikpy's ``inverse_kinematics(target_position=(x, y, b))`` (position only; scipy ``least_squares`` with
    finite differences inside the joint bounds, its default tolerances unless ``options`` say otherwise).
    ``q0``/``warm`` as in :func:`rtb_ik_lm`."""
    targets = _targets(targets)
    path = str(Path(path).resolve())
    leg = _leg(path)
    chain = ikpy_chain(path)
    idx = _ikpy_active(chain, leg)
    full = np.zeros(len(chain.links))
    full[idx] = _start(leg, q0)
    q = np.empty((len(targets), leg.nq))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        for i, p in enumerate(_points(targets, hip_offset(leg))):
            ans = np.asarray(chain.inverse_kinematics(target_position=p, initial_position=full, **options))
            q[i] = ans[idx]
            if warm:
                full = ans.astype(float)
        seconds = time.perf_counter() - t0
    return PeerRun(q, seconds)


# ------------------------------------------------------------------------------------------------------ pink
def _pink_setup(leg: pinleg.Leg, start: np.ndarray):
    """(configuration, task) for pink on the leg's own Pinocchio model, from ``start``."""
    import pink
    from pink.tasks import FrameTask

    configuration = pink.Configuration(leg.model, leg.model.createData(), start)
    return configuration, FrameTask(leg.tip, position_cost=1.0, orientation_cost=0.0)


def _pink_reach(configuration, task, point: np.ndarray, tol: float, max_steps: int) -> tuple[bool, int]:
    """QP steps towards the 3-D ``point`` until ||e_xy|| < tol: (reached, steps). A step that does not lower the
    error (a local minimum on the limits: pink has no restarts) or a QP without solution ends the search."""
    import pink
    import pinocchio as pin
    from pink.exceptions import NoSolutionFound

    task.set_target(pin.SE3(np.eye(3), point))
    previous = np.inf
    for step in range(max_steps + 1):
        tip = configuration.get_transform_frame_to_world(task.frame).translation
        error = float(np.hypot(tip[0] - point[0], tip[1] - point[1]))
        if error < tol:
            return True, step
        if step == max_steps or error >= previous:
            return False, step
        previous = error
        try:
            v = pink.solve_ik(configuration, [task], 1.0, solver=PINK_QP)
        except NoSolutionFound:
            return False, step
        configuration.integrate_inplace(v, 1.0)
    return False, max_steps


def pink_ik(targets, q0=None, warm: bool = False, tol: float = 1e-10, max_steps: int = 50,
            path=REFERENCE_URDF) -> PeerRun:
    """pink's differential IK on each 2-D target: QP steps (dt = 1) until the tip is within ``tol`` m or
    ``max_steps`` steps. ``q0``/``warm`` as in :func:`rtb_ik_lm` (warm: each target from the previous answer)."""
    targets = _targets(targets)
    leg = _leg(str(Path(path).resolve()))
    start = _start(leg, q0)
    configuration, task = _pink_setup(leg, start)
    n = len(targets)
    q, success, iterations = np.empty((n, leg.nq)), np.zeros(n, bool), np.zeros(n, int)
    t0 = time.perf_counter()
    for i, point in enumerate(_points(targets, hip_offset(leg))):
        if not warm:
            configuration.update(start)
        success[i], iterations[i] = _pink_reach(configuration, task, point, tol, max_steps)
        q[i] = configuration.q
    return PeerRun(q, time.perf_counter() - t0, success, iterations)


def pink_one(target, tol: float = 1e-10, max_steps: int = 50, path=REFERENCE_URDF) -> np.ndarray:
    """One 2-D target through pink from the comfort centre, its configuration built in the call: q (nq,) rad."""
    path = str(path)
    leg = _leg(path)
    configuration, task = _pink_setup(leg, leg.comfort_centre)
    _pink_reach(configuration, task, np.array([target[0], target[1], _offset(path)]), tol, max_steps)
    return configuration.q.copy()
