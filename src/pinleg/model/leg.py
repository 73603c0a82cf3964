"""A kinematic chain from a URDF, with Pinocchio underneath: :class:`Leg`.

A URDF becomes a ``Leg``; everything else in pinleg (trajectories, solvers, metrics, plots, the viewer) reads it.
Positions are in metres in the URDF's world frame, which for the reference leg is the paper's frame R0
(x down, y forward, z lateral). Angles are in radians.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .._checks import is_count
from ..errors import ConfigurationError, ModelError
from ..kernels.planar import planar_chain, planar_fk_batch, planar_fk_jacobian_batch
from ..kernels.planar import warmup as planar_warmup
from .urdf import UrdfSource, build_models, comfort_elements, comfort_path, human_urdf_path, load_comfort, read_urdf

__all__ = ["Leg", "check_leg", "comfort_path", "load_comfort", "MODELS_DIR", "REFERENCE_URDF", "COMFORT_SHARE",
           "HUMAN_TOE_OFFSET", "HUMAN_HEEL_OFFSET"]

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
REFERENCE_URDF = MODELS_DIR / "leg.urdf"
#: Share of each joint range taken as comfort zone where a model gives none (paper, sec. 3.2.2).
COMFORT_SHARE = 0.35
#: The toe of example-robot-data's human model in its ``*_foot`` frame (m; x forward, y up along the shank): the
#: foot mesh's front (x 0.207 m) at its sole (y -0.077 m), in the sagittal plane of the ankle (z 0).
HUMAN_TOE_OFFSET = (0.207, -0.077, 0.0)
#: Its heel marker frame in the same frame (m): the back of the foot mesh (x -0.064 m) at its sole.
HUMAN_HEEL_OFFSET = (-0.064, -0.077, 0.0)
#: A joint whose tip Jacobian column is below this norm (m/rad) at every sampled configuration does not move the tip.
STILL_COLUMN = 1e-9


class Leg:
    """A serial chain of a URDF from its root to a tip frame, some of whose joints move.

    Attributes: ``model``, ``data`` (Pinocchio), ``visual_model`` (geometry for the viewer, or None),
    ``nq``, ``joint_names``, ``lower``, ``upper`` (rad), ``comfort_lower``, ``comfort_upper`` and
    ``comfort_centre`` (rad, eq. 3), ``tip`` (frame name), ``plane`` (indices of the two world axes of the
    sagittal plane, or None for a chain that is not planar), ``planar`` (bool), ``frames`` (the frames that can
    carry a marker; ``frame_position``/``frame_jacobian`` and their relatives give their kinematics).
    ``warm`` (True): compile the planar kinematics at construction (see :meth:`from_urdf`).
    """

    def __init__(self, model: pin.Model, visual_model=None, tip: str = "toe", comfort=None, urdf_path=None,
                 comfort_share: float | None = None, warm: bool = True):
        if model.nq == 0:
            raise ModelError("the chain has no movable joint")
        if model.nq != model.nv:
            raise ModelError("only revolute and prismatic joints are supported (nq != nv)")
        if not model.existFrame(tip):
            frames = sorted({f.name for f in model.frames if f.name != "universe"})
            raise ModelError(f"tip frame {tip!r} is not in the model; frames are: {', '.join(frames)}")
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.visual_data = visual_model.createData() if visual_model is not None else None
        self.urdf_path = None if urdf_path is None else Path(urdf_path)
        self.tip = tip
        self.tip_id = model.getFrameId(tip)
        self.nq = model.nq
        self.joint_names = [model.names[j] for j in range(1, model.njoints)]
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))
                and np.all(self.upper > self.lower)):
            raise ModelError("every moving joint needs finite limits with lower < upper")
        self.comfort_lower, self.comfort_upper = self._comfort(comfort, comfort_share)
        # eq. 3 with the home position q_h taken as the comfort zone's lower edge: the centre of the zone
        self.comfort_centre = (self.comfort_lower + self.comfort_upper) / 2
        self.neutral = np.clip(pin.neutral(model), self.lower, self.upper)
        self.total_mass = float(pin.computeTotalMass(model))
        self.plane, self._planar = self._find_plane()
        self.planar = self._planar is not None
        #: The compiled planar kinematics' constants (:mod:`pinleg.kernels.planar`), None for a chain not planar.
        self.planar_chain = planar_chain(self) if self.planar else None
        if self.planar_chain is not None and warm:  # compiled (or loaded from numba's cache) here, not in a timed call
            planar_warmup(self.planar_chain)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path: str | os.PathLike | None = None, tip: str = "toe", joints: Iterable[str] | None = None,
                  comfort: Mapping[str, tuple[float, float]] | None = None,
                  package_dirs: Iterable[str | os.PathLike] | None = None, comfort_share: float | None = None,
                  tip_offset: Sequence[float] | np.ndarray | None = None, tip_name: str | None = None,
                  points: Mapping[str, tuple[str, Sequence[float]]] | None = None, warm: bool = True) -> Leg:
        """Load a chain from a URDF file or from URDF text.

        ``path``: a .urdf file, the URDF text itself (a string starting with ``<``, as ``build_leg_urdf`` returns),
        or None for the reference leg (models/leg.urdf). ``tip`` is the end-effector frame. ``tip_offset``
        (x, y, z) in m, in ``tip``'s own coordinates, puts the end effector at that point of the frame instead: a
        new operational frame ``tip_name`` (default ``TIP_tip``) becomes the tip. ``points`` adds marker frames the
        same way: new frame name -> (frame, (x, y, z) m in that frame). ``joints`` names the joints that
        move (None: every actuated joint); the others are locked at their neutral (clipped into their limits).
        A kept joint that cannot move the tip (a zero Jacobian column at every sampled configuration, e.g. a tip
        on the joint's axis) is a :class:`ModelError` that suggests ``tip_offset``.

        Comfort zones (rad), first found: ``comfort`` (joint name -> (lower, upper)); ``comfort_share`` (the 35 %
        rule, forced); the URDF's ``<pinleg:comfort>`` elements; ``NAME.comfort.json`` beside a URDF file; the
        35 % rule around the middle of each range. A joint without a zone from the chosen source gets the rule.

        ``warm`` (True): compile (or load from numba's disk cache) the planar kinematics now; False leaves that to
        their first use (a process with other compiling to do first, as the compile helper of ``pinleg
        reproduce``).
        """
        source = _urdf_source(path)
        tip, joints = _check_tip_and_joints(tip, joints)
        model, visual = build_models(source, package_dirs)
        keep = _kept_joints(model, joints, source.label)
        _check_frame(model, tip, source.label)
        model, visual = _lock_others(model, visual, keep)
        _add_points(model, points)
        if tip_offset is not None:
            tip = _add_tip_frame(model, tip, tip_offset, tip_name)
        zones = _choose_comfort(source, keep, comfort, comfort_share)
        leg = cls(model, visual, tip=tip, comfort=zones, urdf_path=source.path, comfort_share=comfort_share,
                  warm=warm)
        _check_joints_move_tip(leg)
        return leg

    @classmethod
    def human(cls, side: str = "left", **kwargs) -> Leg:
        """The sagittal leg of example-robot-data's human model, its file found for you.

        Joints ``{side}_hip_Z``, ``{side}_knee_Z``, ``{side}_ankle_Z`` (the others locked); the tip ``{side}_toe``
        sits at ``HUMAN_TOE_OFFSET`` (m) in the ``{side}_foot`` frame: the front of the foot mesh at the sole, so
        the ankle moves it; a marker frame ``{side}_heel`` at ``HUMAN_HEEL_OFFSET``, the back of the mesh at the sole.
        Other keyword arguments go to :meth:`from_urdf`.
        """
        if side not in ("left", "right"):
            raise ModelError(f"side must be 'left' or 'right', got {side!r}")
        options: dict[str, Any] = dict(tip=f"{side}_foot", tip_offset=HUMAN_TOE_OFFSET, tip_name=f"{side}_toe",
                                       joints=[f"{side}_{j}" for j in ("hip_Z", "knee_Z", "ankle_Z")],
                                       points={f"{side}_heel": (f"{side}_foot", HUMAN_HEEL_OFFSET)})
        options.update(kwargs)
        return cls.from_urdf(human_urdf_path(), **options)

    def _comfort(self, comfort, share):
        """Comfort bounds (rad): the 35 % rule (``share`` of each range around its middle) where ``comfort``
        names no zone, the given zones elsewhere (each checked to lie inside its joint's limits)."""
        try:
            share = COMFORT_SHARE if share is None else float(share)
        except (TypeError, ValueError):
            raise ModelError(f"comfort_share must be a number in (0, 1], got {share!r}") from None
        if not 0 < share <= 1:
            raise ModelError(f"comfort_share must be in (0, 1], got {share}")
        mid, half = (self.lower + self.upper) / 2, share * (self.upper - self.lower) / 2
        lo, hi = mid - half, mid + half
        if comfort is None:
            return lo, hi
        if not isinstance(comfort, Mapping):
            raise ModelError(f"comfort must map joint names to (lower, upper) in rad, got {comfort!r}")
        unknown = set(comfort) - set(self.joint_names)
        if unknown:
            raise ModelError(f"comfort zones name joints not in the chain: {sorted(unknown)}")
        for i, name in enumerate(self.joint_names):
            if name in comfort:
                try:
                    a, b = (float(v) for v in comfort[name])
                except (TypeError, ValueError):
                    raise ModelError(f"comfort zone of {name!r} must be (lower, upper) in rad, "
                                     f"got {comfort[name]!r}") from None
                if not (self.lower[i] <= a < b <= self.upper[i]):
                    raise ModelError(f"comfort zone of {name!r} [{a}, {b}] is not inside its limits")
                lo[i], hi[i] = a, b
        return lo, hi

    # ------------------------------------------------------------------ planar fast path
    def _find_plane(self):
        """If every moving joint turns about one world axis and the chain's placements keep it, return the
        indices of the two world axes of the plane, in right-handed order, and the planar parameters."""
        m = self.model
        q = self.neutral
        d = m.createData()
        pin.forwardKinematics(m, d, q)
        axes = []
        for j in range(1, m.njoints):
            jm = m.joints[j]
            name = jm.shortname()
            if name == "JointModelRevoluteUnaligned":
                local = np.array(jm.extract().axis)
            elif name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
                local = np.eye(3)["XYZ".index(name[-1])]
            else:  # prismatic, unbounded or composite joints: no planar path
                return None, None
            axes.append(d.oMi[j].rotation @ local)
        axes = np.array(axes)
        k = int(np.argmax(np.abs(axes[0])))
        n = np.eye(3)[k]
        if not np.allclose(np.abs(axes @ n), 1.0, atol=1e-12):
            return None, None
        plane = ((k + 1) % 3, (k + 2) % 3)
        signs = np.sign(axes @ n)
        # joint placements must be rotations about n for the chain to stay in its plane
        for j in range(1, m.njoints):
            if not np.allclose(m.jointPlacements[j].rotation @ n, n, atol=1e-12):
                return plane, None
        f = m.frames[self.tip_id]
        if not np.allclose(f.placement.rotation @ n, n, atol=1e-12):
            return plane, None
        parents = [m.parents[j] for j in range(1, m.njoints)]
        e1, e2 = np.eye(3)[plane[0]], np.eye(3)[plane[1]]

        def planar(M):
            r = M.rotation
            return np.array([M.translation @ e1, M.translation @ e2]), math.atan2((r @ e1) @ e2, (r @ e1) @ e1)

        offsets, angles = zip(*(planar(m.jointPlacements[j]) for j in range(1, m.njoints)))
        tip_offset, tip_angle = planar(f.placement)
        params = dict(parents=np.array(parents), signs=signs, offsets=np.array(offsets), angles=np.array(angles),
                      tip_joint=f.parentJoint, tip_offset=tip_offset, tip_angle=tip_angle)
        return plane, params

    @property
    def planar_parameters(self) -> dict | None:
        """A copy of the planar chain's parameters read from the Pinocchio model, or None if not planar:
        ``parents`` (nq,), ``signs`` (nq,) of each joint axis along the plane normal, ``offsets`` (nq, 2) m and
        ``angles`` (nq,) rad of each joint placement in its parent's frame, ``tip_joint``, ``tip_offset`` (2,) m
        and ``tip_angle`` rad of the tip frame in its joint's frame. The absolute angle of joint j is
        ang[parent] + angles[j] + signs[j] q_j; positions compose as p_j = p_parent + R(ang[parent]) offsets[j]."""
        if self._planar is None:
            return None
        return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self._planar.items()}

    def _planar_batch(self, q, jacobian: bool):
        """The compiled planar kinematics (:mod:`pinleg.kernels.planar`) for q (nq,) or (N, nq): (tips (..., 2),
        Jacobians (..., 2, nq)) with ``jacobian``, else (tips, tip angles (...))."""
        rows = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
        out = (planar_fk_jacobian_batch if jacobian else planar_fk_batch)(self.planar_chain, rows)
        return out if q.ndim == 2 else (out[0][0], out[1][0])

    # ------------------------------------------------------------------ checks
    def check_q(self, q, name: str = "q") -> np.ndarray:
        """``q`` as a float array of shape (nq,) or (N, nq), or a :class:`ConfigurationError`."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name} must be an array of {self.nq} joint angles, got {q!r}") from None
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.nq:
            raise ConfigurationError(f"{name} must have shape ({self.nq},) or (N, {self.nq}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"{name} has NaN or infinite values")
        return arr

    def within_limits(self, q, tol: float = 1e-9) -> np.ndarray:
        """True where every joint of q is inside [lower, upper] (to ``tol`` rad)."""
        q = self.check_q(q)
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)

    # ------------------------------------------------------------------ kinematics
    def _batched(self, q, one):
        q = self.check_q(q)
        if q.ndim == 1:
            return one(q)
        if q.shape[0] == 0:  # an empty batch keeps the shape of one answer: (0, ...)
            return np.empty((0,) + np.shape(one(self.neutral)))
        return np.array([one(qi) for qi in q])

    def placement(self, q) -> pin.SE3:
        """Full 3-D placement of the tip frame in the world (pin.SE3) for one configuration."""
        q = self.check_q(q)
        if q.ndim != 1:
            raise ConfigurationError("placement takes one configuration of shape (nq,)")
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tip_id].copy()

    def position(self, q) -> np.ndarray:
        """Tip position in 3-D (m): shape (3,), or (N, 3) for q of shape (N, nq)."""
        def one(qi):
            pin.framesForwardKinematics(self.model, self.data, qi)
            return self.data.oMf[self.tip_id].translation.copy()
        return self._batched(q, one)

    def jacobian3(self, q) -> np.ndarray:
        """Translational rows of the tip frame Jacobian (LOCAL_WORLD_ALIGNED): (3, nq) or (N, 3, nq)."""
        def one(qi):
            return pin.computeFrameJacobian(self.model, self.data, qi, self.tip_id,
                                            pin.LOCAL_WORLD_ALIGNED)[:3].copy()
        return self._batched(q, one)

    def _need_plane(self):
        if self.plane is None:
            raise ConfigurationError("this chain is not planar: use position() and jacobian3() for 3-D targets")

    def fk(self, q, fast: bool | None = None) -> np.ndarray:
        """Tip position in the sagittal plane (m), eq. 1: shape (2,), or (N, 2) for q of shape (N, nq).

        ``fast`` None uses the compiled planar path (:func:`pinleg.kernels.planar_fk_batch`) for batches where it
        applies, Pinocchio otherwise; True or False forces one.
        """
        self._need_plane()
        q = self.check_q(q)
        if self._use_fast(q, fast):
            return self._planar_batch(q, jacobian=False)[0]
        return self.position(q)[..., list(self.plane)]

    def jacobian(self, q, fast: bool | None = None) -> np.ndarray:
        """Sagittal rows of ``pin.computeFrameJacobian`` (LOCAL_WORLD_ALIGNED) at the tip: (2, nq) or (N, 2, nq)."""
        self._need_plane()
        q = self.check_q(q)
        if self._use_fast(q, fast):
            return self._planar_batch(q, jacobian=True)[1]
        return self.jacobian3(q)[..., list(self.plane), :]

    def _use_fast(self, q, fast):
        if fast is None:
            return self.planar and q.ndim == 2
        if fast and not self.planar:
            raise ConfigurationError("the vectorised planar path needs a planar chain")
        return bool(fast)

    def foot_angle(self, q) -> np.ndarray:
        """Absolute angle of the tip frame in the plane (rad): phi = t1 - t2 + t3 for the reference leg."""
        self._need_plane()
        q = self.check_q(q)
        if self.planar:
            return self._planar_batch(q, jacobian=False)[1]
        raise ConfigurationError("foot_angle needs a planar chain")

    def com(self, q) -> np.ndarray:
        """Centre of mass of the whole model (m), from ``pin.centerOfMass``: (3,) or (N, 3)."""
        return self._batched(q, lambda qi: pin.centerOfMass(self.model, self.data, qi).copy())

    def d_com(self, q) -> np.ndarray:
        """D_CoM of eq. 06: the norm of the mass-weighted centre of the segments in the world frame R0 (m)."""
        return np.linalg.norm(self.com(q), axis=-1)

    def joint_positions(self, q) -> np.ndarray:
        """World positions of the moving joints and the tip, (nq + 1, 3), for drawing."""
        q = self.check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMi[j].translation for j in range(1, self.model.njoints)]
                        + [self.data.oMf[self.tip_id].translation])

    # ------------------------------------------------------------------ frames (markers)
    @property
    def frames(self) -> list[str]:
        """Frames that can carry a marker, in chain order: each moving joint's frame (on its axis: ``hip``,
        ``knee``, ``ankle`` on the reference leg), then the frames fixed to the moving links away from their joint
        (``heel``, ``toe``); the tip is always among them."""
        m = self.model
        names = [m.names[j] for j in range(1, m.njoints) if m.existFrame(m.names[j])]
        fixed = pin.FrameType.BODY, pin.FrameType.OP_FRAME
        points = sorted((f.parentJoint, i) for i, f in enumerate(m.frames)
                        if f.parentJoint > 0 and f.type in fixed and np.linalg.norm(f.placement.translation) > 1e-12)
        names += [m.frames[i].name for _, i in points if m.frames[i].name not in names]
        return names if self.tip in names else names + [self.tip]

    def _frame_ids(self, names) -> list[int]:
        if isinstance(names, str) or not isinstance(names, Iterable):
            raise ModelError(f"frame names must be a list of names, got {names!r}")
        names = list(names)
        bad = [n for n in names if not isinstance(n, str) or not self.model.existFrame(n)]
        if bad:
            raise ModelError(f"frame(s) {bad} not in the chain; marker frames are: {', '.join(self.frames)}")
        return [self.model.getFrameId(n) for n in names]

    def frame_positions(self, names: Iterable[str], q) -> np.ndarray:
        """World positions (m) of several frames from one forward kinematics a configuration: (k, 3) for q of
        shape (nq,), (N, k, 3) for (N, nq)."""
        ids = self._frame_ids(names)

        def one(qi):
            pin.forwardKinematics(self.model, self.data, qi)
            return np.array([pin.updateFramePlacement(self.model, self.data, i).translation for i in ids])
        return self._batched(q, one)

    def frame_jacobians(self, names: Iterable[str], q) -> np.ndarray:
        """Translational Jacobians (LOCAL_WORLD_ALIGNED, m/rad) of several frames, d p_k / d q: (k, 3, nq) or
        (N, k, 3, nq); one ``pin.computeJointJacobians`` a configuration."""
        ids = self._frame_ids(names)

        def one(qi):
            pin.computeJointJacobians(self.model, self.data, qi)
            return np.array([pin.getFrameJacobian(self.model, self.data, i, pin.LOCAL_WORLD_ALIGNED)[:3] for i in ids])
        return self._batched(q, one)

    def frame_position(self, name: str, q) -> np.ndarray:
        """World position (m) of frame ``name``: (3,) or (N, 3)."""
        return self.frame_positions([name], q)[..., 0, :]

    def frame_jacobian3(self, name: str, q) -> np.ndarray:
        """Translational Jacobian of frame ``name`` (LOCAL_WORLD_ALIGNED): (3, nq) or (N, 3, nq)."""
        return self.frame_jacobians([name], q)[..., 0, :, :]

    def frame_fk(self, name: str, q) -> np.ndarray:
        """Position of frame ``name`` in the sagittal plane (m), as ``fk`` for the tip: (2,) or (N, 2)."""
        self._need_plane()
        return self.frame_position(name, q)[..., list(self.plane)]

    def frame_jacobian(self, name: str, q) -> np.ndarray:
        """Sagittal rows of frame ``name``'s Jacobian, as ``jacobian`` for the tip: (2, nq) or (N, 2, nq)."""
        self._need_plane()
        return self.frame_jacobian3(name, q)[..., list(self.plane), :]

    def random_configurations(self, n: int, seed: int = 0, margin: float = 0.0) -> np.ndarray:
        """n configurations drawn uniformly inside the limits (eq. 2), shrunk by ``margin`` rad on each side."""
        for name, value in (("n", n), ("seed", seed)):
            if not is_count(value, 0):
                raise ConfigurationError(f"{name} must be a non-negative integer, got {value!r}")
        rng = np.random.default_rng(seed)
        lo, hi = self.lower + margin, self.upper - margin
        return lo + rng.random((int(n), self.nq)) * (hi - lo)

    def __repr__(self):
        src = self.urdf_path.name if self.urdf_path else "URDF text"
        return f"Leg({src!r}, tip={self.tip!r}, joints={self.joint_names})"


def check_leg(leg, where: str = "leg") -> Leg:
    """``leg`` itself if it is a :class:`Leg`, else an :class:`~pinleg.errors.OptionError` naming what it is."""
    if not isinstance(leg, Leg):
        from ..errors import OptionError

        raise OptionError(f"{where} must be a pinleg.Leg (Leg.from_urdf), got {type(leg).__name__}")
    return leg


# ---------------------------------------------------------------------- the steps of Leg.from_urdf
def _urdf_source(path) -> UrdfSource:
    """Read: the reference leg for None, else a file or URDF text."""
    return read_urdf(REFERENCE_URDF if path is None else path)


def _check_tip_and_joints(tip, joints) -> tuple[str, list[str] | None]:
    """The tip frame's name and the list of joint names (read once from any iterable), or a ModelError."""
    if not isinstance(tip, str):
        raise ModelError(f"tip must be the name of a frame, got {tip!r}")
    if joints is None:
        return tip, None
    if isinstance(joints, str) or not isinstance(joints, Iterable):
        raise ModelError(f"joints must be a list of joint names, got {joints!r}")
    joints = list(joints)
    if not all(isinstance(j, str) for j in joints):
        raise ModelError(f"joints must be a list of joint names, got {joints!r}")
    return tip, joints


def _kept_joints(model: pin.Model, joints: list[str] | None, label: str) -> list[str]:
    """Choose joints: the ones that move (every actuated joint for None)."""
    actuated = [model.names[j] for j in range(1, model.njoints) if model.joints[j].nq > 0]
    if joints is None:
        return actuated
    missing = [j for j in joints if j not in actuated]
    if missing:
        raise ModelError(f"joint(s) {missing} not movable in {label}; movable joints: {actuated}")
    if not joints:
        raise ModelError("joints is empty: the chain needs at least one movable joint")
    return joints


def _check_frame(model: pin.Model, name: str, label: str) -> None:
    if not model.existFrame(name):
        frames = sorted({f.name for f in model.frames if f.name != "universe"})
        raise ModelError(f"tip frame {name!r} is not in {label}; frames are: {', '.join(frames)}")


def _lock_others(model: pin.Model, visual, keep: list[str]):
    """Lock: every actuated joint not kept, at its neutral clipped into its limits (``pin.buildReducedModel``)."""
    lock = [model.getJointId(model.names[j]) for j in range(1, model.njoints)
            if model.joints[j].nq > 0 and model.names[j] not in keep]
    if not lock:
        return model, visual
    q_ref = np.clip(pin.neutral(model), model.lowerPositionLimit, model.upperPositionLimit)
    if visual is not None:
        return pin.buildReducedModel(model, visual, lock, q_ref)
    return pin.buildReducedModel(model, lock, q_ref), None


def _add_point_frame(model: pin.Model, name, frame: str, offset, what: str = "point") -> str:
    """An operational frame ``name`` at ``offset`` (x, y, z) m in frame ``frame``'s coordinates; its name."""
    if not isinstance(frame, str) or not model.existFrame(frame):
        raise ModelError(f"{what} {name!r}: frame {frame!r} is not in the model")
    try:
        xyz = np.array(offset, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ModelError(f"{what} offset must be (x, y, z) in m in the frame {frame!r}, got {offset!r}") from None
    if not np.all(np.isfinite(xyz)):
        raise ModelError(f"{what} offset must be finite (x, y, z) in m, got {offset!r}")
    if not isinstance(name, str) or model.existFrame(name):
        raise ModelError(f"{what} name {name!r} must be a new frame name (give another name)")
    parent = model.frames[model.getFrameId(frame)]
    placement = parent.placement * pin.SE3(np.eye(3), xyz)
    model.addFrame(pin.Frame(name, parent.parentJoint, model.getFrameId(frame), placement, pin.FrameType.OP_FRAME))
    return name


def _add_points(model: pin.Model, points) -> None:
    """Marker points: ``points`` maps new frame names to (frame, (x, y, z) m in that frame)."""
    if points is None:
        return
    if not isinstance(points, Mapping):
        raise ModelError(f"points must map new frame names to (frame, (x, y, z)), got {points!r}")
    for name, spec in points.items():
        try:
            frame, offset = spec
        except (TypeError, ValueError):
            raise ModelError(f"point {name!r} must be (frame, (x, y, z)), got {spec!r}") from None
        _add_point_frame(model, name, frame, offset)


def _add_tip_frame(model: pin.Model, tip: str, offset, name: str | None) -> str:
    """Tip frame: an operational frame at ``offset`` (x, y, z) m in frame ``tip``'s coordinates; its name."""
    return _add_point_frame(model, f"{tip}_tip" if name is None else name, tip, offset, what="tip")


def _choose_comfort(source: UrdfSource, keep: list[str], comfort, share) -> Mapping | None:
    """Comfort: the caller's zones; else none when the 35 % rule is forced; else the URDF's comfort elements; else
    the sidecar NAME.comfort.json; else none (the 35 % rule). Zones of joints that do not move here are dropped."""
    if comfort is not None:
        return comfort
    if share is not None:
        return None
    zones = comfort_elements(source.text)
    if not zones and source.path is not None and comfort_path(source.path).is_file():
        zones = load_comfort(comfort_path(source.path))
    return {k: v for k, v in zones.items() if k in keep} or None


def _check_joints_move_tip(leg: Leg, samples: int = 8) -> None:
    """A kept joint whose tip Jacobian column vanishes at the neutral and at ``samples`` random configurations
    (seed 0) cannot move the tip: a ModelError naming it and suggesting a tip offset."""
    q = np.vstack([leg.neutral, leg.random_configurations(samples, seed=0)])
    norms = np.linalg.norm(leg.jacobian3(q), axis=1)  # (N, nq)
    still = [name for name, n in zip(leg.joint_names, norms.T) if np.all(n < STILL_COLUMN)]
    if still:
        raise ModelError(f"joint(s) {still} do not move the tip frame {leg.tip!r} (it sits on their axis: a zero "
                         f"Jacobian column at every sampled configuration); put the tip off the axis with "
                         f"tip_offset=(x, y, z) in m in that frame, choose another tip, or leave the joint out")
