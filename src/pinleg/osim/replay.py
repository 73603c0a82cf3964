"""A self-contained HTML replay of an OpenSim model moving: :func:`save_replay_html`.

What is drawn. Each body is one meshcat node placed at the body's pose in ground (``OsimModel.body_transforms``,
the model's own compiled kinematics), animated with one position and one quaternion track. Under it: the
body's meshes (the ``mesh_file`` of its attached geometry, found and read by :mod:`pinleg.osim.geometry`,
scaled by the mesh's ``scale_factors``), and the model's markers at their locations in the body frame. A body
whose meshes are not all found or readable, or that names none, is drawn as capsules from its origin (the
centre of the joint that moves it) to the origins of its child bodies at the default pose, or, for a body
without children, to twice its centre of mass. The measured markers are balls with a position track, hidden
while a marker is missing (NaN).

Display frame: OpenSim's y up is meshcat's z, its x (forward, the direction of walking) stays x, and the
camera looks from the model's right side (OpenSim's +z) with forward to the right of the screen. The page is
the viewer's (:mod:`pinleg.viz.recorder`, :func:`pinleg.viz.replay.animation_html`): it plays offline, and
``FILE.html#t=0.5`` opens it paused at 0.5 s of replay time.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import meshcat.geometry as mg
import numpy as np
from meshcat.animation import Animation

from ..errors import ConfigurationError, DataError, TrajectoryError
from ..io.atomic import write_atomic
from ..viz.replay import animation_html, key_frames
from ..viz.scene import SIDE_VIEW, Camera, css_colour, draw_stage, frame_points
from .geometry import SurfaceMesh, find_mesh_file, read_surface
from .model import OsimModel
from .tree import GROUND

#: OpenSim's ground (x forward, y up, z to the right) turned to meshcat's (z up): p_meshcat = R p_opensim
Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
BONE = (0.80, 0.70, 0.52)
GROUND_GEOMETRY = (0.55, 0.57, 0.62)  # a treadmill, a floor: grey, not bone
MODEL_MARKER = (0.90, 0.20, 0.55)
MEASURED_MARKER = (0.12, 0.47, 0.71)
MARKER_RADIUS_M = 0.012
CAPSULE_RADIUS_M = 0.02
PAD_M = 0.1


class ReplayFile(NamedTuple):
    """A saved replay: its ``path``, ``size`` in bytes, ``frames`` (keyframes in the animation), ``meshes``
    (the mesh files drawn), ``missing`` (one line per mesh the model names but the replay could not draw, with
    why) and ``capsules`` (the bodies drawn as capsules)."""

    path: Path
    size: int
    frames: int
    meshes: tuple[str, ...]
    missing: tuple[str, ...]
    capsules: tuple[str, ...]


class Measured(NamedTuple):
    """Measured markers at the replay's times: ``names`` (K,) and ``positions`` (N, K, 3) m in ground, NaN
    where a marker is missing."""

    names: tuple[str, ...]
    positions: np.ndarray


def _node(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_+.\-]", "_", str(name)) or "_"


def _material(rgb, opacity: float = 1.0):
    r, g, b = (int(round(255 * c)) for c in rgb)
    return mg.MeshLambertMaterial(color=(r << 16) + (g << 8) + b, opacity=opacity, transparent=opacity < 1)


class _ShadedMesh(mg.TriangularMeshGeometry):
    """meshcat's triangle mesh with vertex normals (the viewer then shades it smoothly)."""

    def __init__(self, mesh: SurfaceMesh):
        super().__init__(mesh.vertices, mesh.faces)
        self.normals = np.ascontiguousarray(mesh.normals, dtype=np.float32)

    def lower(self, object_data):
        out = super().lower(object_data)
        out["data"]["attributes"]["normal"] = mg.pack_numpy_array(self.normals.T)
        return out


# ---------------------------------------------------------------------------------------------- the inputs
def motion_arrays(model: OsimModel, motion) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,) s, q (N, n) rad or m) from an IK result (``.time``, ``.values`` and, if it has them,
    ``.coordinate_names`` in model order) or a pair (t, q)."""
    if hasattr(motion, "time") and hasattr(motion, "values"):
        names = getattr(motion, "coordinate_names", None)
        if names is not None and tuple(names) != model.coordinate_names:
            raise ConfigurationError("the result's coordinates are not the model's (in model order): replay a "
                                     "result with the model it was solved on")
        t, q = motion.time, motion.values
    elif isinstance(motion, Sequence) and len(motion) == 2:
        t, q = motion
    else:
        raise ConfigurationError(f"motion must be an IK result (time, values) or a pair (t, q), got {type(motion)}")
    try:
        t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError("t and q must be arrays of numbers") from None
    n = len(model.coordinates)
    if t.ndim != 1 or t.size < 2 or np.any(~np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise TrajectoryError(f"t must be (N,) finite, strictly increasing times in s with N >= 2, got {t.shape}")
    if q.shape != (t.size, n) or not np.all(np.isfinite(q)):
        raise ConfigurationError(f"q must be ({t.size}, {n}) finite values (the model's coordinates in model "
                                 f"order, rad and m), got shape {q.shape}")
    return t, q


def measured_markers(measured, t: np.ndarray) -> Measured | None:
    """The measured markers at times t: from marker data (``.t``, ``.names``, ``.positions`` {name: (M, 3)}
    m, as :func:`pinleg.io.readers.read_markers` gives; the row nearest each time) or a dict {name: (N, 3)}
    m aligned with t."""
    if measured is None:
        return None
    if hasattr(measured, "positions") and hasattr(measured, "t"):
        rows = _nearest_rows(np.asarray(measured.t, dtype=float), t)
        source = {name: np.asarray(measured.positions[name], dtype=float)[rows] for name in measured.names}
    elif isinstance(measured, dict):
        source = {str(k): np.asarray(v, dtype=float) for k, v in measured.items()}
    else:
        raise DataError(f"measured must be marker data or a dict {{name: (N, 3) m}}, got {type(measured)}")
    for name, p in source.items():
        if p.shape != (t.size, 3):
            raise DataError(f"measured marker {name!r} must have shape ({t.size}, 3) to match t, got {p.shape}")
    names = tuple(source)
    positions = np.stack([source[n] for n in names], axis=1) if names else np.zeros((t.size, 0, 3))
    return Measured(names, positions)


def _nearest_rows(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The row of ``times`` nearest each of t; t must lie within the rows (half a sample of slack)."""
    step = float(np.median(np.diff(times))) if times.size > 1 else 0.0
    if t[0] < times[0] - step / 2 - 1e-9 or t[-1] > times[-1] + step / 2 + 1e-9:
        raise DataError(f"the measured markers cover {times[0]:g}-{times[-1]:g} s, the motion "
                        f"{t[0]:g}-{t[-1]:g} s: give the markers of the trial the motion was solved on")
    right = np.clip(np.searchsorted(times, t), 1, max(times.size - 1, 1))
    left = right - 1
    return np.where(np.abs(times[np.minimum(right, times.size - 1)] - t) < np.abs(times[left] - t),
                    np.minimum(right, times.size - 1), left)


# ---------------------------------------------------------------------------------------------- the bodies
class _BodyDrawing(NamedTuple):
    """What one body (or the ground) carries: meshes (mesh, 4x4 placement in the body frame, the mesh's scale
    included), capsules ((3,) start, (3,) end in the body frame) and markers (name, (3,) location)."""

    meshes: list[tuple[SurfaceMesh, np.ndarray]]
    capsules: list[tuple[np.ndarray, np.ndarray]]
    markers: list[tuple[str, np.ndarray]]

    def local_points(self) -> np.ndarray:
        """Points in the body frame whose box holds everything drawn (for framing the camera)."""
        pts = [np.zeros((1, 3))]
        for mesh, placement in self.meshes:
            lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            pts.append(corners @ placement[:3, :3].T + placement[:3, 3])
        pts += [np.array(c) for c in self.capsules]
        pts += [loc[None] for _, loc in self.markers]
        return np.concatenate(pts)


def _capsules(model: OsimModel) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """Per body path, capsules in its frame: to each child body's origin at the default pose, or to twice the
    centre of mass for a body without children (none when that is under 2 cm)."""
    R, p = model.body_transforms(model.default_q)
    index = {b.path: i for i, b in enumerate(model.bodies)}
    out: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {b.path: [] for b in model.bodies}
    for tb in model.tree:
        parent = model.tree[tb.parent].path if tb.parent >= 0 else None
        if parent in index and tb.path in index:
            i, j = index[parent], index[tb.path]
            end = R[i].T @ (p[j] - p[i])
            if np.linalg.norm(end) > 1e-3:
                out[parent].append((np.zeros(3), end))
    for body in model.bodies:
        if not out[body.path] and np.linalg.norm(body.com) > 0.01:
            out[body.path].append((np.zeros(3), 2 * np.asarray(body.com, dtype=float)))
    return out


def _mesh_placement(model: OsimModel, mesh) -> tuple[str, np.ndarray]:
    """The body (or ``/ground``) a mesh moves with, and its 4x4 placement in that body's frame (the frame's
    offset, then the mesh's scale factors)."""
    body, offset = model.frame_placement(mesh.frame)
    T = _pose(offset.R, offset.p)
    return body, T @ np.diag([*np.asarray(mesh.scale, dtype=float), 1.0])


def _read_meshes(model: OsimModel, search, max_triangles: int):
    """{body path: [(mesh, placement)]}, the files drawn, the lines of the missing ones and the bodies whose
    meshes are not all drawn."""
    meshes: dict[str, list[tuple[SurfaceMesh, np.ndarray]]] = {}
    incomplete, drawn, missing = set(), [], []
    for m in model.meshes:
        body, placement = _mesh_placement(model, m)
        found = None if search is None else find_mesh_file(m.file, model.path, search)
        try:
            if found is None:
                raise DataError("meshes not drawn" if search is None else "not found")
            meshes.setdefault(body, []).append((read_surface(found, max_triangles), placement))
            drawn.append(str(found))
        except DataError as exc:
            missing.append(f"{m.file} ({m.frame}): {exc}")
            incomplete.add(body)
    return meshes, drawn, missing, incomplete


def body_drawings(model: OsimModel, search, max_triangles: int) -> tuple[dict[str, _BodyDrawing], ReplayFile]:
    """Per body path (and ``/ground``), what it carries; and the record of what was drawn (meshes, missing,
    capsules; the ReplayFile's path, size and frames are left empty)."""
    meshes, drawn, missing, incomplete = _read_meshes(model, search, max_triangles)
    capsules = _capsules(model)
    markers: dict[str, list[tuple[str, np.ndarray]]] = {}
    for mk in model.markers:
        markers.setdefault(mk.body, []).append((mk.name, np.asarray(mk.location, dtype=float)))
    out, capsuled = {}, []
    for b in model.bodies:
        use = b.path in incomplete or not meshes.get(b.path)
        if use:
            capsuled.append(b.name)
        out[b.path] = _BodyDrawing(meshes.get(b.path, []), capsules[b.path] if use else [], markers.get(b.path, []))
    out[GROUND] = _BodyDrawing(meshes.get(GROUND, []), [], [m for body, ms in markers.items()
                                                            if body not in out for m in ms])
    record = ReplayFile(Path(), 0, 0, tuple(drawn), tuple(missing), tuple(capsuled))
    return out, record


# ---------------------------------------------------------------------------------------------- the scene
class OsimScene:
    """An OpenSim model, a time base, its coordinates over time and (optionally) measured markers, ready to
    draw and animate with :func:`pinleg.viz.replay.animation_html` (the interface of
    :class:`pinleg.viz.LegScene`). ``search``: extra folders for the meshes, or None to draw capsules only."""

    def __init__(self, model: OsimModel, motion, measured=None, camera: Camera | None = None,
                 search: Sequence[str | Path] | None = (), max_triangles: int = 20000):
        self.model = model
        self.t, self.q = motion_arrays(model, motion)
        self.measured = measured_markers(measured, self.t)
        self.camera = camera or SIDE_VIEW
        self.drawings, self.record = body_drawings(model, search, max_triangles)
        self.poses = [model.body_transforms(qk) for qk in self.q]
        self._frame()

    @property
    def names(self) -> list[str]:
        return [self.model.name or "OpenSim model"]

    def __len__(self) -> int:
        return self.t.size

    def legend(self) -> list[tuple[str, str]]:
        items = [("model markers", css_colour(MODEL_MARKER))]
        if self.measured is not None and self.measured.names:
            items.append(("measured markers", css_colour(MEASURED_MARKER)))
        return items

    def _frame(self) -> None:
        local = [self.drawings[b.path].local_points() for b in self.model.bodies]
        pts = []
        for k in range(0, self.t.size, max(1, self.t.size // 50)):
            R, p = self.poses[k]
            pts += [loc @ R[i].T + p[i] for i, loc in enumerate(local)]
        if self.measured is not None:
            finite = self.measured.positions[np.all(np.isfinite(self.measured.positions), axis=2)]
            pts.append(finite.reshape(-1, 3))
        pts.append(self.drawings[GROUND].local_points())
        self.stage = frame_points(np.concatenate(pts), Y_UP, PAD_M, self.camera)
        self.camera_position, self.floor_z = self.stage.camera_position, self.stage.floor_z

    def _body_node(self, i: int) -> str:
        return f"bodies/{_node(self.model.bodies[i].name)}"

    def draw(self, vis, k: int = 0) -> None:
        """Send the whole scene to a meshcat ``Visualizer``, the model at sample k."""
        draw_stage(vis, self.stage, self.camera)
        root = vis["pinleg"]
        root.delete()
        root.set_transform(self.stage.root_transform)
        for i, body in enumerate(self.model.bodies):
            _draw_body(root[self._body_node(i)], self.drawings[body.path])
        _draw_body(root["ground"], self.drawings[GROUND], GROUND_GEOMETRY)
        if self.measured is not None:
            for name in self.measured.names:
                root[f"measured/{_node(name)}"].set_object(mg.Sphere(MARKER_RADIUS_M), _material(MEASURED_MARKER))
        self.send_frame(vis, k)

    def send_frame(self, vis, k: int) -> None:
        """Move every body and measured marker to sample k."""
        root = vis["pinleg"]
        R, p = self.poses[k]
        for i in range(len(self.model.bodies)):
            root[self._body_node(i)].set_transform(_pose(R[i], p[i]))
        if self.measured is not None:
            for j, name in enumerate(self.measured.names):
                x = self.measured.positions[k, j]
                node = root[f"measured/{_node(name)}"]
                node.set_property("visible", bool(np.all(np.isfinite(x))))
                node.set_transform(_pose(np.eye(3), np.nan_to_num(x)))

    def animation(self, vis, speed: float = 1.0, frames=None) -> Animation:
        """meshcat Animation: keyframes at (t_k - t_0)/speed seconds (clip fps 1), at sample indices
        ``frames`` (None: all); a measured marker with gaps also gets a visibility track."""
        anim = Animation(default_framerate=1)
        root = vis["pinleg"]
        ks = range(self.t.size) if frames is None else frames
        gappy = self._gappy_markers()
        for k in ks:
            R, p = self.poses[int(k)]
            with anim.at_frame(root, float(self.t[k] - self.t[0]) / speed) as frame:
                for i in range(len(self.model.bodies)):
                    frame[self._body_node(i)].set_transform(_pose(R[i], p[i]))
                for j, name in self._measured_items():
                    x = self._shown_position(j, int(k))
                    frame[f"measured/{_node(name)}"].set_property("position", "vector3", [float(v) for v in x])
                    if j in gappy:
                        frame[f"measured/{_node(name)}"].set_property("visible", "boolean", self._seen(j, int(k)))
        return anim

    def _measured_items(self):
        return [] if self.measured is None else list(enumerate(self.measured.names))

    def _gappy_markers(self) -> set[int]:
        if self.measured is None or not self.measured.names:
            return set()
        return set(np.nonzero(~np.all(np.isfinite(self.measured.positions), axis=(0, 2)))[0].tolist())

    def _seen(self, j: int, k: int) -> bool:
        return self.measured is not None and bool(np.all(np.isfinite(self.measured.positions[k, j])))

    def _shown_position(self, j: int, k: int) -> np.ndarray:
        """Marker j at sample k, or where it was last seen (first seen) while it is missing: hidden there."""
        assert self.measured is not None
        track = self.measured.positions[:, j]
        ok = np.nonzero(np.all(np.isfinite(track), axis=1))[0]
        if ok.size == 0:
            return np.zeros(3)
        before = ok[ok <= k]
        return track[before[-1]] if before.size else track[ok[0]]


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _draw_body(node, drawing: _BodyDrawing, colour=BONE) -> None:
    """A body's meshes, capsules and markers under its node (in the body frame)."""
    for i, (mesh, placement) in enumerate(drawing.meshes):
        node[f"mesh{i}"].set_object(mg.Mesh(_ShadedMesh(mesh), _material(colour)))
        node[f"mesh{i}"].set_transform(placement)
    for i, (a, b) in enumerate(drawing.capsules):
        _draw_capsule(node[f"capsule{i}"], a, b)
    for name, loc in drawing.markers:
        T = np.eye(4)
        T[:3, 3] = loc
        node[f"markers/{_node(name)}"].set_object(mg.Sphere(MARKER_RADIUS_M), _material(MODEL_MARKER))
        node[f"markers/{_node(name)}"].set_transform(T)


def _draw_capsule(node, a: np.ndarray, b: np.ndarray) -> None:
    """A capsule from a to b: a cylinder along meshcat's cylinder axis (y) turned onto b - a, and two balls."""
    d = b - a
    length = float(np.linalg.norm(d))
    y = d / length
    helper = np.eye(3)[int(np.argmin(np.abs(y)))]
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    node.set_transform(_pose(np.column_stack([x, y, np.cross(x, y)]), (a + b) / 2))
    node["cylinder"].set_object(mg.Cylinder(length, CAPSULE_RADIUS_M), _material(BONE))
    for end, s in (("end0", -0.5), ("end1", 0.5)):
        node[end].set_object(mg.Sphere(CAPSULE_RADIUS_M), _material(BONE))
        node[end].set_transform(_pose(np.eye(3), np.array([0.0, s * length, 0.0])))


# ---------------------------------------------------------------------------------------------- the file
def save_replay_html(model: OsimModel, motion, path, measured=None, *, speed: float = 1.0,
                     camera: Camera | None = None, title: str | None = None, max_fps: float = 120.0,
                     geometry: Sequence[str | Path] | None = (), max_triangles: int = 20000) -> ReplayFile:
    """Save the replay of an OpenSim model moving as ONE self-contained HTML file (written whole or not at all).

    ``motion``: an IK result (``.time`` (N,) s, ``.values`` (N, n) in model order) or a pair (t, q);
    ``measured``: the trial's markers (marker data from :func:`pinleg.io.readers.read_markers`, or a dict
    {name: (N, 3) m in ground}), drawn beside the model's own markers. Keywords: ``speed`` (0.5: half real
    time); ``camera`` (:class:`pinleg.viz.Camera`; default the side view from the right); ``title``;
    ``max_fps`` keyframes per second of replay at most (the viewer interpolates); ``geometry``: more folders
    to look for the meshes in after the model's folder and its ``Geometry/`` (None: capsules only);
    ``max_triangles``: a mesh with more is decimated to about that many. A mesh the model names but that is
    not found or not readable is drawn as capsules and listed in the result's ``missing``."""
    scene = OsimScene(model, motion, measured, camera, geometry, int(max_triangles))
    page = animation_html(scene, speed=speed, loop=True, title=title or f"pinleg: {scene.names[0]}",
                          max_fps=max_fps)
    out = write_atomic(Path(path), page)
    frames = len(key_frames(scene.t, float(speed), float(max_fps)))
    return scene.record._replace(path=out, size=out.stat().st_size, frames=frames)


__all__ = ["save_replay_html", "ReplayFile", "OsimScene", "Measured", "motion_arrays", "measured_markers",
           "Y_UP"]
