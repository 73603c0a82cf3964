"""The leg scene: one or several joint trajectories of a :class:`~pinleg.Leg` drawn in meshcat.

Geometry. A leg with a Pinocchio ``visual_model`` (the reference leg's cylinders, boxes and spheres, or the
human model's STL meshes) is loaded into meshcat by Pinocchio's own ``MeshcatVisualizer``; each geometry
object ``g`` is then placed at ``oMg(q)`` from ``pin.updateGeometryPlacements``. A leg without a visual model
is drawn as sticks and balls through ``Leg.joint_positions(q)`` (segment lengths are fixed, so each stick is
a rigid cylinder moved by a transform).

Display frame. The leg's world frame (for the reference leg the paper's R0: x down, y forward, z lateral)
is turned so that "down" is meshcat's -z and "forward" meshcat's +x: with down d, forward f and lateral
l = d x f, the rows of the rotation are (f, -l, -d). "Down" is the direction from the first joint to the
last at the neutral configuration, projected on the sagittal plane; forward is n x d with n the plane's
normal (e_a x e_b for ``Leg.plane = (a, b)``; for a 3-D chain, the first joint's axis). The scene is also
shifted so that the centre of the box around every drawn point is meshcat's origin: meshcat 0.3.2's orbit
controls always look at the world origin (its ``setCameraTarget`` is missing), so centring the scene is how the
camera is aimed.

Several trajectories are shown as coloured ghost legs (transparent copies in one place, ``layout="ghost"``)
or side by side (``layout="side"``, copies offset along the lateral axis, seen from an oblique camera). The
target path and each tip path are drawn as lines; a small ball marks the current target.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import NamedTuple

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation

from ..errors import ConfigurationError, OptionError, TargetError, TrajectoryError
from ..model.leg import Leg, check_leg

LAYOUTS = ("ghost", "side")
#: matplotlib's tab10, one colour per method
PALETTE = ((0.122, 0.467, 0.706), (1.0, 0.498, 0.055), (0.173, 0.627, 0.173), (0.839, 0.153, 0.157),
           (0.580, 0.404, 0.741), (0.549, 0.337, 0.294), (0.890, 0.467, 0.761), (0.498, 0.498, 0.498),
           (0.737, 0.741, 0.133), (0.090, 0.745, 0.812))
TARGET_COLOUR = (0.05, 0.05, 0.05)
GHOST_OPACITY = 0.5
SIDE_SPACING_M = 0.45
GRID_SCALE = 0.15
ASPECT = 16 / 9  # framing assumes a landscape window (the screenshots are 1280 x 720)


@dataclass(frozen=True)
class Camera:
    """Where the camera looks from: ``azimuth_deg`` about the vertical from the pure side view (0: looking
    along the lateral axis, forward to the right), ``elevation_deg`` above the horizontal, vertical field of
    view ``fov_deg``, and ``margin`` (1.05: 5 % more room around the leg and its padding)."""

    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    fov_deg: float = 45.0
    margin: float = 1.05


SIDE_VIEW = Camera()
OBLIQUE_VIEW = Camera(azimuth_deg=35.0, elevation_deg=12.0)


class Stage(NamedTuple):
    """Where a scene stands in meshcat: ``root_transform`` (4x4: the display rotation, then the shift that puts
    the centre of the box around the drawn points at meshcat's origin), ``floor_z`` (the bottom of the box,
    where the grid goes), the ``camera_position`` in the y-up frame of meshcat's camera node and its
    ``camera_distance`` from the origin."""

    root_transform: np.ndarray
    floor_z: float
    camera_position: list[float]
    camera_distance: float


def frame_points(points, rotation, pad: float, camera: Camera, from_left: bool = False) -> Stage:
    """The stage of a scene whose drawn points (P, 3) in its own world are shown turned by ``rotation`` (to
    meshcat's z-up world), with ``pad`` m of room around them, seen by ``camera`` from the right (meshcat -y;
    ``from_left``: from +y) so that the whole padded box fits a 16:9 window."""
    R = np.asarray(rotation, dtype=float)
    pts = np.asarray(points, dtype=float).reshape(-1, 3) @ R.T
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    centre = (lo + hi) / 2
    root = np.eye(4)
    root[:3, :3] = R
    root[:3, 3] = -centre
    # camera direction (towards the camera) and the screen axes, in meshcat's world
    az = math.radians(camera.azimuth_deg + (180.0 if from_left else 0.0))
    el = math.radians(camera.elevation_deg)
    back = np.array([math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)])
    right = np.array([math.cos(az), math.sin(az), 0.0])
    up = np.cross(back, right)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    corners = (corners - centre) * camera.margin
    tan_v = math.tan(math.radians(camera.fov_deg) / 2)
    tan_h = tan_v * ASPECT
    need = corners @ back + np.maximum(np.abs(corners @ right) / tan_h, np.abs(corners @ up) / tan_v)
    distance = float(max(need.max(), 0.3))
    world = back * distance
    # the camera node sits under /Cameras/default/rotated, turned +90 deg about x (three.js is y-up)
    return Stage(root, float(lo[2] - centre[2]), [float(world[0]), float(world[2]), float(-world[1])], distance)


def draw_stage(vis, stage, camera: Camera) -> None:
    """The camera of a :class:`Stage` (or of anything with its ``camera_position`` and ``floor_z``), a white to
    grey-blue background, no axes and a 3 m floor grid at the stage's floor."""
    vis["/Cameras/default"].set_transform(np.eye(4))
    cam = vis["/Cameras/default/rotated/<object>"]
    cam.set_property("position", stage.camera_position)
    cam.set_property("fov", float(camera.fov_deg))
    cam.set_property("zoom", 1.0)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.82, 0.85, 0.9])
    vis["/Axes"].set_property("visible", False)
    grid = np.diag([GRID_SCALE, GRID_SCALE, 1.0, 1.0])  # meshcat's 20 m grid shrunk to a 3 m floor patch
    grid[2, 3] = stage.floor_z
    vis["/Grid"].set_transform(grid)


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * float(c))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def css_colour(rgb) -> str:
    return f"#{_hex(rgb):06x}"


def _node_name(name: str) -> str:
    """A method name as a meshcat path element (no slashes or spaces)."""
    return re.sub(r"[^A-Za-z0-9_+.\-]", "_", str(name)) or "_"


def _look_rotation(direction) -> np.ndarray:
    """A rotation taking meshcat's cylinder axis (+y) onto ``direction``."""
    d = np.asarray(direction, dtype=float)
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d / np.linalg.norm(d)).toRotationMatrix()


def display_rotation(leg: Leg) -> np.ndarray:
    """R such that p_meshcat = R p_leg: the leg's down to -z, its forward to +x (see the module docstring)."""
    joints = leg.joint_positions(leg.neutral)
    down = joints[-2] - joints[0] if len(joints) > 2 else joints[-1] - joints[0]
    if leg.plane is not None:
        a, b = leg.plane
        normal = np.cross(np.eye(3)[a], np.eye(3)[b])
        down = down - (down @ normal) * normal
    if np.linalg.norm(down) < 1e-9:
        down = np.array([1.0, 0.0, 0.0])
    down = down / np.linalg.norm(down)
    if leg.plane is None:  # a 3-D chain: the first joint's axis (hip flexion first) stands for the normal
        data = leg.model.createData()
        pin.computeJointJacobians(leg.model, data, leg.neutral)
        normal = pin.getJointJacobian(leg.model, data, 1, pin.ReferenceFrame.WORLD)[3:, 0]
        normal = normal - (normal @ down) * down
        if np.linalg.norm(normal) < 1e-6:
            normal = np.eye(3)[int(np.argmin(np.abs(down)))]
            normal = normal - (normal @ down) * down
        normal /= np.linalg.norm(normal)
    forward = np.cross(normal, down)
    lateral = np.cross(down, forward)
    return np.array([forward, -lateral, -down])


def check_inputs(leg: Leg, t, q_by_name, targets=None):
    """Validated copies: t (N,) s, {name: q (N, nq) rad}, targets (N, 3) m in the leg's world or None."""
    check_leg(leg)
    t = _check_times(t)
    qs = _check_postures(leg, t.size, q_by_name)
    if targets is not None:
        targets = _check_targets(leg, t.size, targets, first_q=next(iter(qs.values()))[0])
    return t, qs, targets


def _check_times(t) -> np.ndarray:
    """t as a finite, strictly increasing (N,) float array of seconds, N >= 1."""
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"t must be an array of times in seconds, got {t!r}") from None
    if t.ndim != 1 or t.size < 1:
        raise TrajectoryError(f"t must have shape (N,) with N >= 1, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise TrajectoryError("t has NaN or infinite values")
    if np.any(np.diff(t) <= 0):
        raise TrajectoryError("t must be strictly increasing")
    return t


def _check_postures(leg: Leg, n: int, q_by_name) -> dict[str, np.ndarray]:
    """{name: q (n, nq) rad} checked against the leg, each name with its own display node."""
    if not isinstance(q_by_name, dict) or not q_by_name:
        raise ConfigurationError("q_by_name must be a non-empty dict {method name: q (N, nq)}")
    qs: dict[str, np.ndarray] = {}
    seen: set[str] = set()
    for name, q in q_by_name.items():
        q = leg.check_q(q, name=f"q of {name!r}")
        if q.ndim != 2 or q.shape[0] != n:
            raise ConfigurationError(f"q of {name!r} must have shape ({n}, {leg.nq}) to match t, got {q.shape}")
        node = _node_name(name)
        if node in seen:
            raise OptionError(f"two methods have the same display name {node!r}")
        seen.add(node)
        qs[str(name)] = q
    return qs


def _check_targets(leg: Leg, n: int, targets, first_q: np.ndarray) -> np.ndarray:
    """targets (n, 2) or (n, 3) m as (n, 3) m in the leg's world: 2-D targets (a planar chain only) take the
    off-plane coordinate of the tip at ``first_q``."""
    try:
        targets = np.asarray(targets, dtype=float)
    except (TypeError, ValueError):
        raise TargetError(f"targets must be an array of shape (N, 2) or (N, 3), got {targets!r}") from None
    if targets.ndim != 2 or targets.shape[0] != n or targets.shape[1] not in (2, 3):
        raise TargetError(f"targets must have shape ({n}, 2) or ({n}, 3), got {targets.shape}")
    if not np.all(np.isfinite(targets)):
        raise TargetError("targets have NaN or infinite values")
    if targets.shape[1] == 3:
        return targets
    if leg.plane is None:
        raise TargetError("2-D targets need a planar chain: give 3-D targets")
    full = np.tile(leg.position(first_q), (n, 1))  # the off-plane coordinate of the tip
    full[:, list(leg.plane)] = targets
    return full


class _GeometryLeg:
    """A leg drawn with its Pinocchio visual model (loaded by ``pinocchio.visualize.MeshcatVisualizer``)."""

    def __init__(self, leg: Leg, colour):
        from pinocchio.visualize import MeshcatVisualizer

        self.leg = leg
        self.colour = colour
        self.viz = MeshcatVisualizer(leg.model, None, leg.visual_model)
        gm = leg.visual_model
        self.moving = [i for i, g in enumerate(gm.geometryObjects) if g.parentJoint != 0]
        self.static = [i for i, g in enumerate(gm.geometryObjects) if g.parentJoint == 0]

    def load(self, node):
        self.viz.initViewer(viewer=node)
        self.viz.loadViewerModel(rootNodeName="model", visual_color=self.colour)

    def poses(self, q, moving_only=True):
        """(node path, 4x4 placement without scale, mesh scale) for each geometry object at q."""
        m, d, gm, gd = self.leg.model, self.viz.data, self.viz.visual_model, self.viz.visual_data
        pin.forwardKinematics(m, d, q)
        pin.updateGeometryPlacements(m, d, gm, gd)
        ids = self.moving if moving_only else self.moving + self.static
        return [(self.viz.getViewerNodeName(gm.geometryObjects[i], pin.GeometryType.VISUAL),
                 gd.oMg[i].homogeneous, np.asarray(gm.geometryObjects[i].meshScale, dtype=float)) for i in ids]


class _StickLeg:
    """A leg without a visual model: a stick per segment and a ball per joint, from ``joint_positions``."""

    def __init__(self, leg: Leg, colour):
        self.leg = leg
        self.colour = colour  # None: skin-coloured sticks and grey joints, as in models/leg.urdf
        p = leg.joint_positions(leg.neutral)
        self.lengths = np.linalg.norm(np.diff(p, axis=0), axis=1)
        self.segments = [i for i, length in enumerate(self.lengths) if length > 1e-6]
        self.radius = 0.03 * max(float(self.lengths.sum()), 0.1)

    def load(self, node):
        rgba = self.colour or (0.87, 0.72, 0.6, 1.0)
        joint_rgba = self.colour or (0.3, 0.3, 0.35, 1.0)
        for i in self.segments:
            node[f"sticks/segment{i}"].set_object(mg.Cylinder(float(self.lengths[i]), 0.5 * self.radius),
                                                  _material(rgba))
        for j in range(len(self.lengths) + 1):
            node[f"sticks/joint{j}"].set_object(mg.Sphere(self.radius if j < len(self.lengths) else
                                                          0.5 * self.radius), _material(joint_rgba))

    def poses(self, q, moving_only=True):
        p = self.leg.joint_positions(q)
        out, one = [], np.ones(3)
        for i in self.segments:
            T = np.eye(4)
            T[:3, :3] = _look_rotation(p[i + 1] - p[i])
            T[:3, 3] = (p[i] + p[i + 1]) / 2
            out.append((f"sticks/segment{i}", T, one))
        for j, pj in enumerate(p):
            T = np.eye(4)
            T[:3, 3] = pj
            out.append((f"sticks/joint{j}", T, one))
        return out


def _material(rgba):
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return mg.MeshLambertMaterial(color=_hex(rgba), opacity=opacity, transparent=opacity < 1)


def _line(points, rgb):
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
    return mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=_hex(rgb), linewidth=2))


class LegScene:
    """One leg, a time base and one joint trajectory per method, ready to draw, stream or animate.

    ``t`` (N,) s; ``q_by_name`` {name: q (N, nq) rad}; ``targets`` (N, 2) sagittal or (N, 3) m, or None;
    ``layout`` "ghost" (default for several methods; one method is drawn in the URDF's colours) or "side";
    ``camera``: a :class:`Camera` (default: the pure side view, or an oblique view for ``layout="side"``).
    """

    def __init__(self, leg: Leg, t, q_by_name: dict, targets=None, layout: str = "ghost",
                 camera: Camera | None = None):
        if layout not in LAYOUTS:
            raise OptionError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
        self.leg = leg
        self.t, self.q, self.targets = check_inputs(leg, t, q_by_name, targets)
        self.layout = layout
        self.camera = camera or (OBLIQUE_VIEW if layout == "side" and len(self.q) > 1 else SIDE_VIEW)
        self.rotation = display_rotation(leg)
        lateral = -self.rotation[1]  # the leg's lateral axis l (its image is meshcat's -y)
        several = len(self.q) > 1
        self.legs, self.offsets, self.colours = {}, {}, {}
        for k, name in enumerate(self.q):
            rgb = PALETTE[k % len(PALETTE)]
            self.colours[name] = rgb
            if not several:
                rgba = None  # the URDF's own colours
            else:
                rgba = (*rgb, GHOST_OPACITY if layout == "ghost" else 1.0)
            self.offsets[name] = (k * SIDE_SPACING_M * lateral if layout == "side" else np.zeros(3))
            cls = _GeometryLeg if leg.visual_model is not None else _StickLeg
            self.legs[name] = cls(leg, rgba)
        self.tip_paths = {name: leg.position(q) for name, q in self.q.items()}
        self._frame_scene()

    @property
    def names(self) -> list[str]:
        return list(self.q)

    def __len__(self) -> int:
        return self.t.size

    def legend(self) -> list[tuple[str, str]]:
        items = [(name, css_colour(self.colours[name])) for name in self.q]
        if self.targets is not None:
            items.append(("target", css_colour(TARGET_COLOUR)))
        return items

    # ------------------------------------------------------------------ framing
    def _frame_scene(self):
        R = self.rotation
        pts = []
        step = max(1, self.t.size // 50)
        for name, q in self.q.items():
            jp = np.array([self.leg.joint_positions(qi) for qi in q[::step]] + [self.leg.joint_positions(q[-1])])
            pts.append(jp.reshape(-1, 3) + self.offsets[name])
            pts.append(self.tip_paths[name] + self.offsets[name])
        if self.targets is not None:
            pts.append(self.targets)
        # room for the bodies around the joint centres (the reference leg's pelvis block reaches 0.1 m above
        # the hip, and nearer bodies look bigger): 15 % of the chain's reach, at least 5 cm
        reach = float(np.linalg.norm(np.diff(self.leg.joint_positions(self.leg.neutral), axis=0), axis=1).sum())
        # the camera looks at the chain from its own side of the body (the reference right leg from the right,
        # forward to the right of the screen; a left leg from the left, so that the other leg does not hide it)
        own_side = float((self.leg.joint_positions(self.leg.neutral)[0] @ R.T)[1])
        stage = frame_points(np.concatenate(pts), R, max(0.05, 0.15 * reach), self.camera, from_left=own_side > 1e-9)
        self.root_transform, self.floor_z = stage.root_transform, stage.floor_z
        self.camera_distance, self.camera_position = stage.camera_distance, stage.camera_position

    # ------------------------------------------------------------------ drawing
    def _leg_node(self, name):
        return f"legs/{_node_name(name)}"

    def draw(self, vis, k: int = 0) -> None:
        """Send the whole scene to a meshcat ``Visualizer`` (live or recorded), legs at sample ``k``."""
        draw_stage(vis, self, self.camera)
        root = vis["pinleg"]
        root.delete()
        root.set_transform(self.root_transform)
        several = len(self.q) > 1
        for name, drawing in self.legs.items():
            node = root[self._leg_node(name)]
            offset = np.eye(4)
            offset[:3, 3] = self.offsets[name]
            node.set_transform(offset)
            drawing.load(node)
            for path, T, scale in drawing.poses(self.q[name][k], moving_only=False):
                node[path].set_transform(T @ np.diag([*scale, 1.0]))
            node["tip_path"].set_object(_line(self.tip_paths[name], self.colours[name] if several else PALETTE[0]))
        if self.targets is not None:
            for base in self._target_bases():
                root[f"{base}/path"].set_object(_line(self.targets, TARGET_COLOUR))
                root[f"{base}/marker"].set_object(mg.Sphere(0.012), _material((*TARGET_COLOUR, 1.0)))
        self.send_frame(vis, k)

    def _target_bases(self):
        if self.layout == "side" and len(self.q) > 1:
            return [f"{self._leg_node(name)}/target" for name in self.q]
        return ["target"]

    def poses(self, k: int):
        """Every moving node at sample k: (path under the ``pinleg`` node, 4x4 without scale, scale)."""
        out = []
        for name, drawing in self.legs.items():
            base = self._leg_node(name)
            out += [(f"{base}/{path}", T, s) for path, T, s in drawing.poses(self.q[name][k])]
        if self.targets is not None:
            T = np.eye(4)
            T[:3, 3] = self.targets[k]
            out += [(f"{base}/marker", T, np.ones(3)) for base in self._target_bases()]
        return out

    def send_frame(self, vis, k: int) -> int:
        """Move every leg to sample k in a live or recorded viewer; returns the number of commands sent."""
        root = vis["pinleg"]
        poses = self.poses(k)
        for path, T, scale in poses:
            root[path].set_transform(T @ np.diag([*scale, 1.0]) if np.any(scale != 1) else T)
        return len(poses)

    def animation(self, vis, speed: float = 1.0, frames=None) -> Animation:
        """meshcat Animation of the trajectory: keyframes at (t_k - t_0)/speed seconds (clip fps = 1, so a
        keyframe's "frame" is its time in seconds). ``frames``: sample indices to key (None: all)."""
        anim = Animation(default_framerate=1)
        root = vis["pinleg"]
        ks = range(self.t.size) if frames is None else frames
        for k in ks:
            with anim.at_frame(root, float(self.t[k] - self.t[0]) / speed) as frame:
                for path, T, _ in self.poses(int(k)):
                    frame[path].set_transform(T)
        return anim


__all__ = ["LegScene", "Stage", "frame_points", "draw_stage", "Camera", "SIDE_VIEW", "OBLIQUE_VIEW", "LAYOUTS",
           "display_rotation", "check_inputs",
           "css_colour"]
