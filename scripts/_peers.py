"""Adapters for pinleg's peers on the same URDF and the same 2-D sagittal targets: robotics-toolbox-python's C++
Levenberg-Marquardt ``ik_LM`` and ikpy's ``inverse_kinematics`` (scipy ``least_squares``).

The targets are points (x, y) in the paper's frame R0 (x down, y forward, metres). Both peers work in 3-D, so each
target becomes the point (x, y, b), with b the lateral offset of the hip: every joint of the reference leg turns
about z, so the toe's z is b whatever q is (checked at load time). Both adapters return ``(q, seconds)``: q (N, nq)
in radians in pinleg's joint order and the wall time of the solve loop alone (models and target poses are built
before the clock starts, which favours the peers).

rtb's ``ik_LM`` (Chan's damping W_n = k E 1_n) minimises E = 1/2 e^T W_e e with W_e = diag(mask): with
``mask = (1, 1, 0, 0, 0, 0)`` only the x and y errors count, so the stopping test E < tol_E is ||e_xy|| < tol with
tol_E = tol^2 / 2. With ``joint_limits=True`` an answer outside the limits is rejected and the search restarts from
a random configuration (up to ``slimit`` searches).
"""

from __future__ import annotations

import time
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

import pinleg
from pinleg.leg import REFERENCE_URDF

#: The sagittal mask of rtb's ik_LM: weights of (x, y, z, rx, ry, rz) in E = 1/2 e^T diag(mask) e.
RTB_MASK_XY = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0])
#: Tip link of the reference leg.
TIP = "toe"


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


def _start(leg: pinleg.Leg, q0) -> np.ndarray:
    return leg.comfort_centre.copy() if q0 is None else np.asarray(q0, dtype=float).reshape(leg.nq)


def _targets(targets) -> np.ndarray:
    arr = np.asarray(targets, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"targets must have shape (N, 2), got {arr.shape}")
    return arr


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


def rtb_ik_lm(targets, q0=None, warm: bool = False, tol: float = 1e-9, ilimit: int = 30, slimit: int = 100,
              joint_limits: bool = True, path=REFERENCE_URDF, details: bool = False):
    """rtb's C++ ``ik_LM`` on each 2-D target (x, y) -> pose translation (x, y, b), position-only in x and y.

    ``q0`` (nq,) or None (pinleg's default start, the comfort centre). ``warm``: start each target from the
    previous answer (a trajectory), else every target from q0. ``tol`` is the tip error in m. Returns
    ``(q, seconds)``; with ``details`` also a dict of per-target ``success``, ``iterations``, ``searches``."""
    targets = _targets(targets)
    path = str(Path(path).resolve())
    leg = _leg(path)
    _, ets = rtb_chain(path)
    b = hip_offset(leg)
    poses = np.tile(np.eye(4), (len(targets), 1, 1))
    poses[:, 0, 3], poses[:, 1, 3], poses[:, 2, 3] = targets[:, 0], targets[:, 1], b
    tol_e = 0.5 * tol**2
    q = np.empty((len(targets), leg.nq))
    start = _start(leg, q0)
    succ, iters, searches = np.zeros(len(targets), bool), np.zeros(len(targets), int), np.zeros(len(targets), int)
    ik = ets.ik_LM
    t0 = time.perf_counter()
    if details:
        for i, pose in enumerate(poses):
            sol = ik(pose, q0=start, tol=tol_e, ilimit=ilimit, slimit=slimit, mask=RTB_MASK_XY,
                     joint_limits=joint_limits)
            q[i], succ[i], iters[i], searches[i] = sol.q, sol.success, sol.iterations, sol.searches
            if warm:
                start = q[i]
    else:
        for i, pose in enumerate(poses):
            q[i] = ik(pose, q0=start, tol=tol_e, ilimit=ilimit, slimit=slimit, mask=RTB_MASK_XY,
                      joint_limits=joint_limits).q
            if warm:
                start = q[i]
    seconds = time.perf_counter() - t0
    if details:
        return q, seconds, {"success": succ, "iterations": iters, "searches": searches}
    return q, seconds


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


def _ikpy_active(chain, leg):
    names = [link.name for link in chain.links]
    try:
        return [names.index(j) for j in leg.joint_names]
    except ValueError:
        raise ValueError(f"ikpy's chain {names} lacks one of pinleg's joints {leg.joint_names}") from None


def ikpy_ik(targets, q0=None, warm: bool = False, path=REFERENCE_URDF, **options):
    """ikpy's ``inverse_kinematics(target_position=(x, y, b))`` (position only; scipy ``least_squares`` with
    finite differences inside the joint bounds, its default tolerances unless ``options`` say otherwise).

    ``q0``/``warm`` as in :func:`rtb_ik_lm`. Returns ``(q, seconds)``."""
    targets = _targets(targets)
    path = str(Path(path).resolve())
    leg = _leg(path)
    chain = ikpy_chain(path)
    idx = _ikpy_active(chain, leg)
    b = hip_offset(leg)
    full = np.zeros(len(chain.links))
    full[idx] = _start(leg, q0)
    points = np.column_stack([targets, np.full(len(targets), b)])
    q = np.empty((len(targets), leg.nq))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        for i, p in enumerate(points):
            ans = chain.inverse_kinematics(target_position=p, initial_position=full, **options)
            q[i] = np.asarray(ans)[idx]
            if warm:
                full = np.asarray(ans, dtype=float)
        seconds = time.perf_counter() - t0
    return q, seconds
